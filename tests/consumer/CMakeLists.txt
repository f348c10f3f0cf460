# A flight-stack-like consumer of pvcoat, built by the package_consumers test
# both ways: find_package after install, and add_subdirectory of the source.
cmake_minimum_required(VERSION 3.21)
project(pvcoat_consumer LANGUAGES CXX)
if(PVCOAT_SOURCE_DIR)
  add_subdirectory(${PVCOAT_SOURCE_DIR} pvcoat)
  if(PVCOAT_BUILD_TESTS)
    message(FATAL_ERROR "pvcoat's tests must default OFF when it is not the top-level project")
  endif()
else()
  find_package(pvcoat 0.1 CONFIG REQUIRED)
endif()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pvcoat::pvcoat)
