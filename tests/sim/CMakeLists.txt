tensegrity_gtest(NAME sim_unit_tests QUICK
  SOURCES robot_test.cc condition_test.cc policy_test.cc json_fuzz_test.cc
  LIBS tensegrity_sim)
tensegrity_gtest(NAME sim_physics_tests QUICK
  SOURCES world_test.cc
  LIBS tensegrity_sim)
tensegrity_gtest(NAME sim_episode_tests
  SOURCES evaluate_test.cc
  LIBS tensegrity_sim)
