# Dataset tools: a simulated flight as EuRoC / Kalibr files, and the filter on such files.
add_executable(vio_export vio_export.cpp)
target_link_libraries(vio_export PRIVATE pvcoat::pvcoat pvcoat_warnings)
find_package(yaml-cpp QUIET)
if(yaml-cpp_FOUND)
  add_executable(vio_replay vio_replay.cpp)
  # The four filters it chooses among at run time are compiled once, in
  # pvcoat_msckf and pvcoat_msckf_landmarks (top-level CMakeLists.txt).
  target_link_libraries(vio_replay PRIVATE pvcoat::pvcoat pvcoat_msckf_landmarks pvcoat_warnings yaml-cpp)
  if(PVCOAT_BUILD_TESTS)
    # vio_export -> files -> vio_replay: formats, clocks and the filter end to end.
    add_test(NAME vio_replay_roundtrip COMMAND ${CMAKE_COMMAND}
      -DEXPORT=$<TARGET_FILE:vio_export> -DREPLAY=$<TARGET_FILE:vio_replay>
      -DWORK=${CMAKE_CURRENT_BINARY_DIR}/replay_work -P ${PROJECT_SOURCE_DIR}/tests/replay/check.cmake)
    set_tests_properties(vio_replay_roundtrip PROPERTIES LABELS integration)
  endif()
else()
  message(STATUS "yaml-cpp not found: vio_replay is not built")
endif()
