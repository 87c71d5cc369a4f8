# base: the header-only library below sim, optim and store (error values, invariants, the RNG, declared
# JSON fields). It depends on the standard library and nlohmann/json only.
add_library(tensegrity_base INTERFACE)
tensegrity_headers(tensegrity_base
  PUBLIC
    demand.h
    fields.h
    history.h
    json.h
    reduced_genome.h
    error.h
    result.h
    rng.h
    seeds.h
    task.h
    wire.h
)
target_link_libraries(tensegrity_base INTERFACE nlohmann_json::nlohmann_json)
target_compile_features(tensegrity_base INTERFACE cxx_std_23)
