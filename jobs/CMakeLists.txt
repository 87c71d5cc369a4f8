# jobs/: job specs (decoded once at the door, and from the store without today's limits) and running one
# job in-process, producing the store's record types (tensegrity_records) but not the store, and speaking
# no HTTP: its errors are base::Error values (jobs/error.h), mapped to problem details only by server/. The daemon's
# runner and the `tensegrity optimize` CLI verb run jobs with it (DESIGN.md §2).
add_library(tensegrity_jobs STATIC
  estimate.cc
  evaluation_job.cc
  experiment.cc
  job.cc
  spec.cc
  task.cc
  test_fitness.cc
)
tensegrity_headers(tensegrity_jobs
  PUBLIC
    error.h
    estimate.h
    evaluation_job.h
    experiment.h
    job.h
    spec.h
    task.h
    test_fitness.h
)
target_link_libraries(tensegrity_jobs
  PUBLIC tensegrity_sim tensegrity_optim tensegrity_records nlohmann_json::nlohmann_json Threads::Threads)
