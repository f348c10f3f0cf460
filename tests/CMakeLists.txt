find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable for the whole library keeps CI's build short: every
# test_*.cpp below is a translation unit of it. Add new files to this list.
add_executable(pvcoat_tests
  support/alloc_counter.cpp
  test_control.cpp
  test_aero.cpp
  test_core.cpp
  test_experiments.cpp
  test_flight_stack.cpp
  test_geometry.cpp
  test_camera_triangulation.cpp
  test_imu_propagation.cpp
  test_liquid_budget.cpp
  test_msckf_api.cpp
  test_msckf_calibration.cpp
  test_msckf_consistency.cpp
  test_msckf_landmarks.cpp
  test_msckf_streams.cpp
  test_mission.cpp
  test_model.cpp
  test_mixer.cpp
  test_msckf_theory.cpp
  test_payload.cpp
  test_perception.cpp
  test_planning.cpp
  test_sim.cpp
  test_sim_ground_effect.cpp
  test_spray.cpp
)
target_include_directories(pvcoat_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Unity groups: the test files of one area are compiled as one translation
# unit, so the headers, GoogleTest and the templates they share (plant,
# cascade, simulator, Eigen's kernels) are parsed, instantiated and optimised
# once per group instead of once per file (about a third of the tests' compile
# time). Names at file scope must therefore be unique across a group: shared
# helpers live in support/. Developers who rebuild one file often can turn it
# off.
option(PVCOAT_UNITY_TESTS "Compile the test files in unity groups (faster full builds)" ON)
if(PVCOAT_UNITY_TESTS)
  set_target_properties(pvcoat_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
  # test_msckf_theory.cpp stays alone: it shares little with the others and
  # would make its group the slowest translation unit of the build.
  set_source_files_properties(test_imu_propagation.cpp test_camera_triangulation.cpp
                              PROPERTIES UNITY_GROUP estimation_models)
  set_source_files_properties(test_msckf_api.cpp test_msckf_calibration.cpp test_msckf_landmarks.cpp
                              test_msckf_consistency.cpp PROPERTIES UNITY_GROUP estimation_filter)
  set_source_files_properties(test_flight_stack.cpp test_control.cpp test_mission.cpp test_experiments.cpp
                              PROPERTIES UNITY_GROUP flight)
  set_source_files_properties(test_mixer.cpp test_model.cpp test_core.cpp test_aero.cpp test_sim.cpp
                              test_sim_ground_effect.cpp test_geometry.cpp PROPERTIES UNITY_GROUP vehicle)
  set_source_files_properties(test_planning.cpp test_liquid_budget.cpp test_payload.cpp test_perception.cpp
                              test_spray.cpp
                              PROPERTIES UNITY_GROUP surface)
endif()
# The tests' own small filters, one translation unit each (support/msckf_test_filters.hpp).
pvcoat_add_msckf_instances(pvcoat_msckf_test_filters support/msckf_test_filters.hpp
  "double, pvcoat::testing::SmallMsckfConfig" "float, pvcoat::testing::SmallMsckfConfig"
  "double, pvcoat::testing::SmallCalibratingMsckfConfig"
  "float, pvcoat::testing::SmallCalibratingMsckfConfig"
  "double, pvcoat::testing::SmallLandmarkMsckfConfig")
target_include_directories(pvcoat_msckf_test_filters PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pvcoat_tests PRIVATE pvcoat::pvcoat pvcoat_msckf pvcoat_msckf_test_filters
                      pvcoat_warnings GTest::gtest GTest::gtest_main)
# Where E5's 40-landmark filter is built (with benchmarks or the paper's
# programs), the tests fly it too, in this program without a raised Eigen limit.
if(TARGET pvcoat_msckf_landmarks)
  target_link_libraries(pvcoat_tests PRIVATE pvcoat_msckf_landmarks)
  target_compile_definitions(pvcoat_tests PRIVATE PVCOAT_TESTS_HAVE_E5_FILTER)
endif()
# Eigen asserts when it would allocate inside a NoAllocation scope (support/alloc_counter.hpp).
target_compile_definitions(pvcoat_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC)
# The sanitizer build runs the longest Monte Carlo tests on fewer seeds (support/monte_carlo.hpp).
option(PVCOAT_TEST_FEWER_SEEDS "Run the longest Monte Carlo tests on their first seeds only (sanitizer builds)" OFF)
if(PVCOAT_TEST_FEWER_SEEDS)
  target_compile_definitions(pvcoat_tests PRIVATE PVCOAT_TEST_FEWER_SEEDS)
endif()
# Label `montecarlo`: the tests that fly the simulated VIO filter over many
# seeded runs and judge statistics (NEES, RMSE over runs). `ctest -L montecarlo`
# runs only them, `ctest -LE montecarlo` everything else.
set(PVCOAT_MONTE_CARLO_TESTS
    "Msckf.NeesOverMonteCarloRunsIsConsistent:SimFixture.*:Msckf.KeyframeWindowKeepsItsSpacingAndStaysConsistent"
    ":Msckf.SlamLandmarksAreConsistentAndAddInformation:Msckf.OnlineExtrinsicTranslationIsConsistent"
    ":Msckf.GatingKeepsRmseWithTenPercentGrossOutlierTracks:Msckf.LandmarkLinearityBoundDecidesPromotion"
    ":CalibrationTyped/*.OnlineCalibrationConvergesFromWrongExtrinsicRotationAndTimeOffset"
    ":Msckf.DefaultFilterIsConsistentOnOtherSimulatorsStreamsOverTwentySeeds")
string(JOIN "" PVCOAT_MONTE_CARLO_FILTER ${PVCOAT_MONTE_CARLO_TESTS})
gtest_discover_tests(pvcoat_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-${PVCOAT_MONTE_CARLO_FILTER}"
                     PROPERTIES LABELS unit)
gtest_discover_tests(pvcoat_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "${PVCOAT_MONTE_CARLO_FILTER}"
                     PROPERTIES LABELS montecarlo)

# The flight-stack build: the umbrella header with -fno-exceptions -fno-rtti,
# once for float and once for double (two translation units, one program).
add_library(pvcoat_noexcept_float OBJECT noexcept_build.cpp)
target_compile_definitions(pvcoat_noexcept_float PRIVATE PVCOAT_NOEXCEPT_SCALAR=float)
add_library(pvcoat_noexcept_double OBJECT noexcept_build.cpp)
target_compile_definitions(pvcoat_noexcept_double PRIVATE PVCOAT_NOEXCEPT_SCALAR=double)
add_executable(pvcoat_noexcept noexcept_main.cpp)
foreach(t pvcoat_noexcept pvcoat_noexcept_float pvcoat_noexcept_double)
  # pvcoat_msckf (top-level CMakeLists.txt) is itself compiled with -fno-exceptions -fno-rtti.
  target_link_libraries(${t} PRIVATE pvcoat::pvcoat pvcoat_msckf pvcoat_warnings)
  # PX4 builds with -Werror -Wfloat-equal: the headers say exact comparisons
  # through pvcoat::exactly_equal (core/scalar.hpp) and stay clean under it.
  target_compile_options(${t} PRIVATE -fno-exceptions -fno-rtti -Wfloat-equal)
endforeach()
target_link_libraries(pvcoat_noexcept PRIVATE pvcoat_noexcept_float pvcoat_noexcept_double)
add_test(NAME noexcept_build COMMAND pvcoat_noexcept)

# Both ways a flight stack takes the dependency: find_package after install,
# and add_subdirectory (where pvcoat's own tests must default OFF).
add_test(NAME package_consumers COMMAND ${CMAKE_COMMAND}
  -DBUILD=${PROJECT_BINARY_DIR} -DSOURCE=${PROJECT_SOURCE_DIR}
  -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check.cmake)
set_tests_properties(noexcept_build PROPERTIES LABELS unit)
set_tests_properties(package_consumers PROPERTIES LABELS integration)

# A wrong MSCKF configuration or calibration policy stops at one readable
# static_assert (estimation/msckf/config.hpp, calibration.hpp): each case is
# compiled and must fail with exactly that one error.
set(pvcoat_inc "${PROJECT_SOURCE_DIR}/include|$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>,|>")
add_test(NAME msckf_wrong_config_fails_readably COMMAND ${CMAKE_COMMAND}
  -DCXX=${CMAKE_CXX_COMPILER} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/msckf_wrong_policy.cpp
  "-DINC=${pvcoat_inc}" "-DEXPECT=Config is not an MSCKF configuration"
  -P ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/check.cmake)
add_test(NAME msckf_wrong_calibration_fails_readably COMMAND ${CMAKE_COMMAND}
  -DCXX=${CMAKE_CXX_COMPILER} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/msckf_wrong_policy.cpp
  "-DINC=${pvcoat_inc}" -DDEFINE=PVCOAT_WRONG_CALIBRATION "-DEXPECT=Calibration is not a calibration policy"
  -P ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/check.cmake)
# -ffast-math would let the compiler delete the NaN / Inf input checks: the
# headers refuse to compile under it (core/finite.hpp).
add_test(NAME fast_math_is_refused COMMAND ${CMAKE_COMMAND}
  -DCXX=${CMAKE_CXX_COMPILER} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/fast_math.cpp
  "-DINC=${pvcoat_inc}" -DFLAGS=-ffast-math "-DEXPECT=pvcoat needs IEEE NaN and infinity"
  -P ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/check.cmake)
set_tests_properties(msckf_wrong_config_fails_readably msckf_wrong_calibration_fails_readably
                     fast_math_is_refused PROPERTIES LABELS unit)

# The float flight path cross-built for a Cortex-M4F and its linked image
# checked: no malloc, printf, exception runtime or unexpected soft-double;
# size and worst stack printed (embedded/check_firmware.py). Skipped where
# arm-none-eabi-g++ is not installed.
option(PVCOAT_TEST_FIRMWARE "Test the Cortex-M4F cross-build of the flight path" ON)
find_package(Python3 COMPONENTS Interpreter)
if(PVCOAT_TEST_FIRMWARE AND Python3_Interpreter_FOUND)
  add_test(NAME firmware_cortex_m4 COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/embedded/check_firmware.py
    --source ${CMAKE_CURRENT_SOURCE_DIR}/embedded/firmware_step.cpp --include ${PROJECT_SOURCE_DIR}/include
    "--system-include=$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>,|>"
    --work ${CMAKE_CURRENT_BINARY_DIR}/firmware_work)
  set_tests_properties(firmware_cortex_m4 PROPERTIES LABELS integration SKIP_RETURN_CODE 77)
endif()

# libFuzzer targets (fuzz/CMakeLists.txt), built by the asan preset.
option(PVCOAT_BUILD_FUZZERS "Build the libFuzzer targets and run each briefly as a test (clang++ only)" OFF)
if(PVCOAT_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
