# The paper's experiments E1-E3 and E5 in the simulator (README.md here).
add_executable(paper_experiments paper_experiments.cpp)
# E5's filter keeps 40 SLAM landmarks: pvcoat_msckf_landmarks holds it.
target_link_libraries(paper_experiments PRIVATE pvcoat::pvcoat pvcoat_msckf_landmarks pvcoat_warnings)
