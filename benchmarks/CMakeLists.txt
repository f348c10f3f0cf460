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

# Instruction budgets (callgrind): pvcoat_budget runs one case under
# check_budgets.py, which compares instructions per call with budgets.txt and
# fails on +10 % (only for the compiler the baseline was taken with).
find_path(PVCOAT_CALLGRIND_INCLUDE valgrind/callgrind.h)
find_program(PVCOAT_VALGRIND valgrind)
find_package(Python3 COMPONENTS Interpreter)
if(PVCOAT_CALLGRIND_INCLUDE AND PVCOAT_VALGRIND AND Python3_Interpreter_FOUND)
  add_executable(pvcoat_budget budget.cpp)
  target_include_directories(pvcoat_budget SYSTEM PRIVATE ${PVCOAT_CALLGRIND_INCLUDE})
  target_link_libraries(pvcoat_budget PRIVATE pvcoat::pvcoat pvcoat_msckf pvcoat_warnings)
  target_compile_definitions(pvcoat_budget PRIVATE NDEBUG)
  if(PVCOAT_BUILD_TESTS)
    string(TOUPPER "${CMAKE_BUILD_TYPE}" pvcoat_bt)
    string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${pvcoat_bt}}" pvcoat_flags)
    add_test(NAME instruction_budgets
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_budgets.py --valgrind ${PVCOAT_VALGRIND}
                     --program $<TARGET_FILE:pvcoat_budget> --budgets ${CMAKE_CURRENT_SOURCE_DIR}/budgets.txt
                     --compiler "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${pvcoat_flags}"
                     --work ${CMAKE_CURRENT_BINARY_DIR}/budget_work)
    set_tests_properties(instruction_budgets PROPERTIES LABELS integration SKIP_RETURN_CODE 77)
  endif()
else()
  message(STATUS "pvcoat: valgrind or its callgrind.h not found, instruction budgets not built")
endif()
