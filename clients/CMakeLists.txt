# tensegrity: the command-line client (DESIGN.md §13). `bench` runs the lead's benchmarks when the
# tensegrity_bench library (tests/bench) is part of the build.
add_executable(tensegrity main.cc)
target_link_libraries(tensegrity PRIVATE tensegrity_server CLI11::CLI11 $<TARGET_NAME_IF_EXISTS:tensegrity_bench>)
target_compile_definitions(tensegrity PRIVATE $<$<TARGET_EXISTS:tensegrity_bench>:TENSEGRITY_HAVE_BENCH>
                                              TENSEGRITY_VERSION="${PROJECT_VERSION}")
