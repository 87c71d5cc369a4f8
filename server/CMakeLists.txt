# tensegrity_server: the daemon's HTTP layer, validation, runner and the job wiring shared with the
# `tensegrity` CLI. Only this module includes httplib.
add_library(tensegrity_server STATIC
  client.cc
  daemon.cc
  http.cc
  job.cc
  metrics.cc
  openapi.cc
  openapi_pending.cc
  options.cc
  problem.cc
  routes.cc
  runner.cc
  service.cc
  spec.cc
)
target_include_directories(tensegrity_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tensegrity_server
  PUBLIC tensegrity_sim tensegrity_optim tensegrity_store nlohmann_json::nlohmann_json spdlog::spdlog
         Threads::Threads
  PRIVATE PkgConfig::HTTPLIB CLI11::CLI11)

target_compile_definitions(tensegrity_server PRIVATE TENSEGRITY_VERSION="${PROJECT_VERSION}")

add_executable(tensegrityd main.cc)
target_link_libraries(tensegrityd PRIVATE tensegrity_server spdlog::spdlog)
