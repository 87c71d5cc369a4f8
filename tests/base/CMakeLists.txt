tensegrity_gtest(NAME base_unit_tests QUICK LABELS base
  SOURCES
  fields_test.cc
  json_test.cc
  LIBS tensegrity_base nlohmann_json::nlohmann_json)
