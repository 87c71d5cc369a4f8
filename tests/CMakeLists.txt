include(GoogleTest)

# The tests' include root: "tests/..." and nothing else of the source tree.
set(tests_include_root ${PROJECT_BINARY_DIR}/include/tests)
file(REMOVE_RECURSE ${tests_include_root})
file(MAKE_DIRECTORY ${tests_include_root})
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR} ${tests_include_root}/tests SYMBOLIC)

# tensegrity_gtest(NAME <target> SOURCES <files...> LIBS <targets...> [QUICK])
# One GoogleTest executable; every test in it is registered with CTest, labelled "quick" when QUICK is
# given (the sub-two-minute tier, `ctest --preset quick`).
function(tensegrity_gtest)
  cmake_parse_arguments(T "QUICK" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  # Tests include their shared helpers as "tests/<module>/<helper>.h"; a module's internal headers only
  # through its <target>_internal library.
  target_include_directories(${T_NAME} PRIVATE ${tests_include_root})
  set(labels ${T_LABELS})
  if(T_QUICK)
    list(APPEND labels quick)
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  # One label word: gtest_discover_tests (CMake 3.25) splits a list of labels into separate, misaligned
  # property arguments. ctest -L takes a regular expression, so "optim-quick" matches both -L optim and
  # -L quick.
  list(JOIN labels "-" labels)
  set(properties TIMEOUT ${T_TIMEOUT})
  if(labels)
    list(APPEND properties LABELS ${labels})
  endif()
  gtest_discover_tests(${T_NAME} PROPERTIES ${properties} DISCOVERY_TIMEOUT 60)
endfunction()

foreach(dir base sim optim store jobs server e2e layering)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The libFuzzer harnesses of the decoders (tests/fuzz): built with clang in a build tree of their own by
# run_fuzzers.sh, then run for a fixed count each; exit 77 (skipped) only when clang cannot build them.
add_test(NAME fuzz_decoders COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzzers.sh ${CMAKE_BINARY_DIR}/fuzz)
set_tests_properties(fuzz_decoders PROPERTIES LABELS fuzz TIMEOUT 900 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
