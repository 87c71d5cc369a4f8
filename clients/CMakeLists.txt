# tensegrity: the command-line client (DESIGN.md §13). It runs policies and jobs locally (sim, optim and
# the store-free jobs library) and talks to a daemon through the HTTP client; it links neither the store
# nor the daemon (tests/layering checks both).
add_subdirectory(bench)

add_executable(tensegrity main.cc)
target_link_libraries(tensegrity PRIVATE tensegrity_client tensegrity_jobs tensegrity_sim tensegrity_bench
                                         nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_definitions(tensegrity PRIVATE TENSEGRITY_VERSION="${PROJECT_VERSION}")
