cmake_minimum_required(VERSION 3.21)  # PROJECT_IS_TOP_LEVEL
project(pvcoat VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only control and estimation for close-proximity coating quadcopters")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
include(GNUInstallDirs)

add_library(pvcoat INTERFACE)
add_library(pvcoat::pvcoat ALIAS pvcoat)
target_compile_features(pvcoat INTERFACE cxx_std_17)
target_link_libraries(pvcoat INTERFACE Eigen3::Eigen)
target_include_directories(pvcoat INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

option(PVCOAT_BUILD_TESTS "Build pvcoat's tests" ${PROJECT_IS_TOP_LEVEL})
option(PVCOAT_BUILD_BENCHMARKS "Build pvcoat's benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(PVCOAT_BUILD_EXAMPLES "Build pvcoat's examples" ${PROJECT_IS_TOP_LEVEL})

# --- install + export: find_package(pvcoat CONFIG REQUIRED) ------------------
include(CMakePackageConfigHelpers)
install(TARGETS pvcoat EXPORT pvcoatTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT pvcoatTargets NAMESPACE pvcoat::
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/pvcoat)
# The config template is written here so the top level stays as the design card fixes it.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/pvcoatConfig.cmake.in [=[
@PACKAGE_INIT@
include(CMakeFindDependencyMacro)
find_dependency(Eigen3 3.4 NO_MODULE)
include("${CMAKE_CURRENT_LIST_DIR}/pvcoatTargets.cmake")
check_required_components(pvcoat)
]=])
configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/pvcoatConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pvcoatConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/pvcoat)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pvcoatConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pvcoatConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/pvcoatConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/pvcoat)

# --- our own targets: strict warnings (never on the INTERFACE target) --------
if(PVCOAT_BUILD_TESTS OR PVCOAT_BUILD_BENCHMARKS OR PVCOAT_BUILD_EXAMPLES)
  add_library(pvcoat_warnings INTERFACE)
  target_compile_options(pvcoat_warnings INTERFACE
    -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
    -Wdouble-promotion -Wnon-virtual-dtor -Werror)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    # GoogleTest's TYPED_TEST_SUITE(name, types) expands to an empty variadic
    # argument, which clang's -Wpedantic flags; the code is valid C++20.
    target_compile_options(pvcoat_warnings INTERFACE -Wno-gnu-zero-variadic-macro-arguments)
  endif()
endif()

if(PVCOAT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PVCOAT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(PVCOAT_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
