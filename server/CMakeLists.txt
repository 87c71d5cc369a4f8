# server/: four libraries, one way (DESIGN.md §2). Only http and client include httplib; only runner and
# http include the store.

# tensegrity_jobs: job specs (validation, problem details) and running one job in-process, producing the
# store's record types (tensegrity_records) but not the store: the `tensegrity optimize` CLI verb runs
# jobs with it.
add_library(tensegrity_jobs STATIC
  evaluation.cc
  experiment.cc
  job.cc
  problem.cc
  spec.cc
  task.cc
)
tensegrity_headers(tensegrity_jobs
  PUBLIC
    evaluation.h
    experiment.h
    job.h
    problem.h
    spec.h
    task.h
)
target_link_libraries(tensegrity_jobs
  PUBLIC tensegrity_sim tensegrity_optim tensegrity_records nlohmann_json::nlohmann_json Threads::Threads)

# tensegrity_runner: the daemon's jobs on the store (queue, evaluation pool, checkpoints) and its metrics.
add_library(tensegrity_runner STATIC
  metrics.cc
  runner.cc
)
tensegrity_headers(tensegrity_runner
  PUBLIC
    metrics.h
    runner.h
)
target_link_libraries(tensegrity_runner
  PUBLIC tensegrity_jobs tensegrity_store Threads::Threads
  PRIVATE spdlog::spdlog)

# tensegrity_http: the daemon itself: options, the API's operations (service), routes and the HTTP layer.
add_library(tensegrity_http STATIC
  daemon.cc
  http.cc
  openapi.cc
  options.cc
  routes.cc
  service.cc
  service_experiments.cc
)
tensegrity_headers(tensegrity_http
  PUBLIC
    daemon.h
    options.h
  INTERNAL
    http.h
    openapi.h
    routes.h
    service.h
    service_internal.h
)
target_link_libraries(tensegrity_http
  PUBLIC tensegrity_runner tensegrity_jobs tensegrity_store nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::HTTPLIB CLI11::CLI11 spdlog::spdlog)

# tensegrity_client: the HTTP client of the `tensegrity` CLI.
add_library(tensegrity_client STATIC
  client.cc
)
tensegrity_headers(tensegrity_client
  PUBLIC
    client.h
)
target_link_libraries(tensegrity_client PRIVATE PkgConfig::HTTPLIB)

target_compile_definitions(tensegrity_http PRIVATE TENSEGRITY_VERSION="${PROJECT_VERSION}")

# tensegrity_mpi: rank 0's communicator and the evaluator ranks of `mpirun -np N tensegrityd` (docs/mpi.md);
# without MPI it is rank 0 of 1.
add_library(tensegrity_mpi STATIC
  mpi.cc
)
tensegrity_headers(tensegrity_mpi
  PUBLIC
    mpi.h
)
target_link_libraries(tensegrity_mpi PUBLIC tensegrity_jobs PRIVATE spdlog::spdlog)
if(MPI_CXX_FOUND)
  # The C API only (no C++ bindings).
  target_compile_definitions(tensegrity_mpi PRIVATE TENSEGRITY_HAVE_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(tensegrity_mpi PRIVATE MPI::MPI_CXX)
endif()

add_executable(tensegrityd main.cc)
target_link_libraries(tensegrityd PRIVATE tensegrity_http tensegrity_mpi spdlog::spdlog)
