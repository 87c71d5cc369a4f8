tensegrity_gtest(NAME server_test
  SOURCES problem_test.cc runner_test.cc http_test.cc http_server_test.cc routes_test.cc daemon_test.cc events_test.cc seeds_test.cc token_test.cc
  LIBS tensegrity_http_internal tensegrity_client
  QUICK TIMEOUT 120)
target_compile_definitions(server_test PRIVATE TENSEGRITY_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/tests/fixtures")
