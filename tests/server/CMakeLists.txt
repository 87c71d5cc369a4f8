tensegrity_gtest(NAME server_test
  SOURCES spec_test.cc problem_test.cc http_test.cc routes_test.cc daemon_test.cc
  LIBS tensegrity_server
  QUICK TIMEOUT 120)
