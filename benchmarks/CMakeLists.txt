find_package(benchmark REQUIRED)

# One benchmark binary; each bench_*.cpp is a translation unit of it.
add_executable(pvcoat_bench
  bench_control.cpp
  bench_aero.cpp
  bench_estimation.cpp
  bench_model.cpp
  bench_payload.cpp
)
target_link_libraries(pvcoat_bench PRIVATE pvcoat::pvcoat pvcoat_warnings benchmark::benchmark benchmark::benchmark_main)
