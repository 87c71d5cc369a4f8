# The benchmarks of `tensegrity bench` (DESIGN.md §15; not run by CTest), linked into the CLI. The bare
# Bullet baseline rebuilds the robot's world itself, so it uses sim's internals (placement, RNG).
add_library(tensegrity_bench STATIC
  bare_bullet.cc
  bench.cc
  optim_overhead.cc
)
tensegrity_headers(tensegrity_bench
  PUBLIC
    bench.h
    optim_overhead.h
  INTERNAL
    bare_bullet.h
)
target_link_libraries(tensegrity_bench
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE tensegrity_sim_internal tensegrity_optim PkgConfig::BULLET Threads::Threads)
