tensegrity_gtest(NAME sim_unit_tests QUICK LABELS sim
  SOURCES robot_test.cc condition_test.cc policy_test.cc json_fuzz_test.cc cable_law_test.cc
    terrain_test.cc goal_test.cc
  LIBS tensegrity_sim_internal)
tensegrity_gtest(NAME sim_physics_tests QUICK LABELS sim
  SOURCES world_test.cc sensors_test.cc controller_test.cc
  LIBS tensegrity_sim_internal)
tensegrity_gtest(NAME sim_episode_tests LABELS sim
  SOURCES evaluate_test.cc evaluate_stop_test.cc gait_test.cc field_effect_test.cc
  LIBS tensegrity_sim_internal)
# gait_test.cc evaluates the policy of tests/fixtures.
target_compile_definitions(sim_episode_tests PRIVATE TENSEGRITY_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/tests/fixtures")
# provenance_test.cc reads docs/model.md's provenance table.
tensegrity_gtest(NAME sim_provenance_test QUICK LABELS sim
  SOURCES provenance_test.cc
  LIBS tensegrity_sim_internal)
target_compile_definitions(sim_provenance_test PRIVATE TENSEGRITY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Episodes on rough terrain (condition.terrain).
tensegrity_gtest(NAME sim_terrain_tests LABELS sim
  SOURCES terrain_episode_test.cc
  LIBS tensegrity_sim_internal)
