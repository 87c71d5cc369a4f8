# Benchmarks run by `tensegrity bench` (not by CTest): linked into the CLI as a library.
add_library(tensegrity_bench STATIC bench.cc bare_bullet.cc optim_overhead.cc)
target_include_directories(tensegrity_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tensegrity_bench PUBLIC tensegrity_sim tensegrity_optim)
