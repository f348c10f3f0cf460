# Example programs (they may do I/O; the library never does).
add_executable(hover_line hover_line.cpp)
target_link_libraries(hover_line PRIVATE pvcoat::pvcoat pvcoat_warnings)
add_executable(paper_experiments paper_experiments.cpp)
target_link_libraries(paper_experiments PRIVATE pvcoat::pvcoat pvcoat_warnings)
