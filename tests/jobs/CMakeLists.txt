# Job specs, evaluation jobs and experiments: decoding, defaults, levels and statistics, no simulation.
tensegrity_gtest(NAME jobs_test
  SOURCES spec_test.cc evaluation_job_test.cc experiment_test.cc
  LIBS tensegrity_jobs
  QUICK TIMEOUT 120)
target_compile_definitions(jobs_test PRIVATE TENSEGRITY_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/tests/fixtures")

# The optimisers on the real simulator (issue 3): seconds each, so not in the quick tier.
tensegrity_gtest(NAME jobs_run_test
  SOURCES job_test.cc
  LIBS tensegrity_jobs
  LABELS optim-sim TIMEOUT 300)

# The held-out test of a policy (jobs/test_fitness.h) on tiny episodes.
tensegrity_gtest(NAME jobs_test_fitness_test
  SOURCES test_fitness_test.cc
  LIBS tensegrity_jobs
  QUICK TIMEOUT 120)

# Evaluation tasks (the MPI wire form) and a job run through a loopback remote evaluator: tiny episodes.
tensegrity_gtest(NAME jobs_task_test
  SOURCES task_test.cc
  LIBS tensegrity_jobs
  QUICK TIMEOUT 120)

# The cost of a job before it runs (jobs/estimate.h): episode counts against whole optimiser runs.
tensegrity_gtest(NAME jobs_estimate_test
  SOURCES estimate_test.cc
  LIBS tensegrity_jobs
  QUICK TIMEOUT 120)
