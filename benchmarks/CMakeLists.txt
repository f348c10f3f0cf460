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
# Two unity groups (tests/CMakeLists.txt says why): each group's files share
# one translation unit, so names at file scope are unique across a group.
option(PVCOAT_UNITY_BENCHMARKS "Compile the benchmark files in two unity groups" ON)
if(PVCOAT_UNITY_BENCHMARKS)
  set_target_properties(pvcoat_bench PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
  set_source_files_properties(bench_mission.cpp bench_estimation.cpp PROPERTIES UNITY_GROUP flight_side)
  set_source_files_properties(bench_control.cpp bench_aero.cpp bench_model.cpp bench_payload.cpp bench_spray.cpp
                              PROPERTIES UNITY_GROUP components)
endif()
# The filters are compiled once, in pvcoat_msckf and pvcoat_msckf_landmarks
# (with NDEBUG too when benchmarks are built); the latter raises Eigen's
# fixed-size limit for the E5 filter row (estimation/msckf.hpp).
