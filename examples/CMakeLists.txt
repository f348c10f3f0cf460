# Example programs (they may do I/O; the library never does).
find_package(yaml-cpp QUIET)
if(yaml-cpp_FOUND)
  add_executable(vio_replay vio_replay.cpp)
  target_link_libraries(vio_replay PRIVATE pvcoat::pvcoat pvcoat_warnings yaml-cpp)
else()
  message(STATUS "yaml-cpp not found: vio_replay is not built")
endif()
