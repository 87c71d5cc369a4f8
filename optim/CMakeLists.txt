# optim/: optimisers behind one ask/tell interface, and the parallel batch evaluator (DESIGN.md §2, §8, §9).
add_library(tensegrity_optim STATIC
  rng.cc
  json_util.cc
  config.cc
  registry.cc
  optimizer.cc
  random_search.cc
  centralized.cc
  ccea.cc
  handcoded.cc
  wave_grid.cc
  nlopt_optimizer.cc
  cmaes.cc
  evaluator.cc
  driver.cc
  stats.cc
)
tensegrity_headers(tensegrity_optim
  PUBLIC
    config.h
    driver.h
    error.h
    evaluator.h
    optimizer.h
    registry.h
    rng.h
    stats.h
  INTERNAL
    algorithms.h
    ccea.h
    json_util.h
)
# NLopt's C++ API (nlopt.hpp) is header-only over the C library, so the C library target suffices.
target_link_libraries(tensegrity_optim
  PUBLIC tensegrity_base nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::NLOPT Boost::headers)
