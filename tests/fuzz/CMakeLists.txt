# libFuzzer targets: one program per entry-point family, each a single
# translation unit that instantiates (and so instruments) what it drives.
# Built by the asan preset (clang++ with ASan + UBSan); each also runs as a
# CTest test for PVCOAT_FUZZ_SECONDS from its committed seed corpus
# (corpus/<name>/, read-only) into a scratch corpus in the build tree. A
# crash, a sanitizer report or a broken invariant fails the test and leaves
# the input as crash-* in the build's fuzz/ folder; commit it to corpus/<name>/
# with the fix and a GoogleTest regression test.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PVCOAT_BUILD_FUZZERS needs clang++ (libFuzzer): ${CMAKE_CXX_COMPILER_ID}")
endif()
set(PVCOAT_FUZZ_SECONDS 15 CACHE STRING "Seconds each fuzz target runs in CTest")

set(PVCOAT_FUZZ_TARGETS geometry coverage perception cascade mixer ground_effect payload msckf stage_manager)
foreach(name IN LISTS PVCOAT_FUZZ_TARGETS)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
    continue()
  endif()
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_link_libraries(fuzz_${name} PRIVATE pvcoat::pvcoat pvcoat_warnings)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer -fno-exceptions -fno-rtti)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
  file(MAKE_DIRECTORY ${work})
  # -seed fixes libFuzzer's own mutation sequence, so a CI failure reproduces
  # on the same tree as far as a time-bounded run allows.
  add_test(NAME fuzz_${name}
           COMMAND fuzz_${name} -max_total_time=${PVCOAT_FUZZ_SECONDS} -seed=1 -rss_limit_mb=2048
                   -print_final_stats=1 ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz)
endforeach()
