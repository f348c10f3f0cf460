find_package(benchmark REQUIRED)

# One benchmark binary; each bench_*.cpp is a translation unit of it.
add_executable(pvcoat_bench
  bench_control.cpp
  bench_aero.cpp
  bench_estimation.cpp
  bench_mission.cpp
  bench_model.cpp
  bench_payload.cpp
  bench_spray.cpp
)
target_link_libraries(pvcoat_bench PRIVATE pvcoat::pvcoat pvcoat_msckf_landmarks pvcoat_warnings
                      benchmark::benchmark benchmark::benchmark_main)
# Timed as a flight stack builds: without asserts, whatever the build type.
target_compile_definitions(pvcoat_bench PRIVATE NDEBUG)
# Not a unity build (unlike tests/): merging the files changes GCC's inlining
# decisions, and the benchmarks must time the code a user's own translation
# unit gets (measured: the cascade 12-30 % slower when built in one group).
# The filters are compiled once, in pvcoat_msckf and pvcoat_msckf_landmarks
# (with NDEBUG too when benchmarks are built).
