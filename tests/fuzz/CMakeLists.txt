# libFuzzer targets: one program per entry-point family, each a single
# translation unit that instantiates (and so instruments) what it drives.
# Built by the asan preset (clang++ with ASan + UBSan); each also runs as a
# CTest test from its committed seed corpus (corpus/<name>/, read-only) into a
# scratch corpus in the build tree, for a fixed number of inputs with a fixed
# seed: the same tree gives the same run on any machine, so CI cannot pass or
# fail by how fast it is (about 8 s each on the 2-core build machine;
# PVCOAT_FUZZ_MAX_SECONDS caps a slow machine). A crash, a sanitizer report or
# a broken invariant fails the test and leaves the input as crash-* in the
# build's tests/fuzz/ folder: commit it to corpus/<name>/ with the fix and a
# GoogleTest regression test (README.md here).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PVCOAT_BUILD_FUZZERS needs clang++ (libFuzzer): ${CMAKE_CXX_COMPILER_ID}")
endif()
set(PVCOAT_FUZZ_MAX_SECONDS 60 CACHE STRING "Upper bound on each fuzz target's CTest run (s)")

# name:inputs (inputs per CTest run, from each target's speed under ASan).
set(PVCOAT_FUZZ_TARGETS geometry:60000 coverage:1200 perception:5000 cascade:1200 mixer:40000
    ground_effect:40000 payload:20000 msckf:120 stage_manager:40000)
foreach(entry IN LISTS PVCOAT_FUZZ_TARGETS)
  string(REPLACE ":" ";" entry "${entry}")
  list(GET entry 0 name)
  list(GET entry 1 runs)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_link_libraries(fuzz_${name} PRIVATE pvcoat::pvcoat pvcoat_warnings)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer -fno-exceptions -fno-rtti)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
  file(MAKE_DIRECTORY ${work})
  add_test(NAME fuzz_${name}
           COMMAND fuzz_${name} -runs=${runs} -seed=1 -max_total_time=${PVCOAT_FUZZ_MAX_SECONDS}
                   -rss_limit_mb=2048 -print_final_stats=1 ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz)
endforeach()
