# Usage examples (they may do I/O; the library never does).
add_executable(hover_line hover_line.cpp)
target_link_libraries(hover_line PRIVATE pvcoat::pvcoat pvcoat_warnings)
# The coating plan for given corners, as CSV for another flight stack.
add_executable(plan_coverage plan_coverage.cpp)
target_link_libraries(plan_coverage PRIVATE pvcoat::pvcoat pvcoat_warnings)
# The whole mission in the simulator (the README's main job).
find_package(Threads REQUIRED)
add_executable(coat_panel coat_panel.cpp)
target_link_libraries(coat_panel PRIVATE pvcoat::pvcoat pvcoat_msckf pvcoat_warnings Threads::Threads)

# The paper's experiments and the dataset tools (PVCOAT_BUILD_PAPER).
if(PVCOAT_BUILD_PAPER)
  add_subdirectory(paper)
  add_subdirectory(tools)
endif()
