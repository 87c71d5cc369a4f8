# End-to-end tests: the real tensegrityd and tensegrity binaries, real curl and sqlite3, bash scripts.
add_executable(e2e_json json_get.cc)
target_link_libraries(e2e_json PRIVATE nlohmann_json::nlohmann_json)

foreach(name api cli crash_resume lifecycle bad_input input_bounds http_limits fault_injection job_failure http_hardening database stop race steps_limit dry_run slow_clients all_algorithms readme docs_tables openapi dockerfile robustness examples experiment paper_scripts mpi bench_scripts events browser token concurrency_fuzz disk test_fitness terrain task slurm labels observability)
  add_test(NAME e2e_${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${name}_test.sh $<TARGET_FILE:tensegrityd>
                   $<TARGET_FILE:tensegrity> $<TARGET_FILE:e2e_json>
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(e2e_${name} PROPERTIES LABELS "e2e" TIMEOUT 300)
endforeach()
# mpi_test.sh skips (77) only without mpirun or with a daemon built without MPI.
set_tests_properties(e2e_mpi PROPERTIES SKIP_RETURN_CODE 77)
# slurm_test.sh (the README's Slurm recipe under a private single-node Slurm, about a minute) skips (77)
# only when not root.
set_tests_properties(e2e_slurm PROPERTIES SKIP_RETURN_CODE 77)

# The packages (docs/install.md): cpack's tarball run by nobody in a root of the C and C++ runtimes only,
# and the .deb's metadata (about 25 s of CPU, most of it cpack).
add_test(NAME e2e_package
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh $<TARGET_FILE:tensegrityd>
                 $<TARGET_FILE:tensegrity> $<TARGET_FILE:e2e_json> ${CMAKE_CPACK_COMMAND}
                 ${PROJECT_BINARY_DIR}/CPackConfig.cmake
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(e2e_package PROPERTIES LABELS "e2e" TIMEOUT 300)

# The HTTP fuzz: 10,000 malformed requests, /healthz checked after each (about 15 s).
add_test(NAME e2e_http_fuzz
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/http_fuzz_test.sh $<TARGET_FILE:tensegrityd>
                 $<TARGET_FILE:tensegrity> $<TARGET_FILE:e2e_json>
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(e2e_http_fuzz PROPERTIES LABELS "e2e;fuzz" TIMEOUT 180)

# The HTTP fuzz's concurrency mode (issue 18): parallel extends and job control on live jobs (about 5 s).
set_tests_properties(e2e_concurrency_fuzz PROPERTIES LABELS "e2e;fuzz")

# The OpenAPI lint: Redocly's recommended rules on the live document, 0 errors (npm, pinned lock file).
add_test(NAME openapi_lint
         COMMAND bash ${PROJECT_SOURCE_DIR}/tests/openapi/lint_test.sh $<TARGET_FILE:tensegrityd>
                 $<TARGET_FILE:tensegrity> $<TARGET_FILE:e2e_json>
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(openapi_lint PROPERTIES LABELS "e2e" TIMEOUT 300)

# The Python client (clients/python/) against a live daemon that the test starts (tests/python/); standard
# library only, Python 3.11 as Debian 12 has it.
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter)
add_test(NAME e2e_python_client
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/python/test_client.py $<TARGET_FILE:tensegrityd>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/tests/python)
set_tests_properties(e2e_python_client PROPERTIES LABELS "e2e" TIMEOUT 300)
# The Python client as a user installs it: a fresh venv (Debian's python3 -m venv --system-site-packages),
# pip install --no-build-isolation --no-index ./clients/python, then tests/python/test_installed.py with
# that venv's python against a live daemon (version, typed frames, a two-arm experiment to a PNG plot,
# events-based waits, find by name/tag/attr, if_exists). About 40 s, most of it pip.
add_test(NAME e2e_python_package
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/python/test_package.py $<TARGET_FILE:tensegrityd>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/tests/python)
set_tests_properties(e2e_python_package PROPERTIES LABELS "e2e" TIMEOUT 300)
# The paper scripts' sweep statistics (clients/experiments/common.py: Student's t, paired and Welch tests,
# Holm, a sweep table), no daemon.
add_test(NAME paper_statistics COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/python/test_paper_stats.py)
set_tests_properties(paper_statistics PROPERTIES LABELS "quick" TIMEOUT 60 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
