# Unit tests of optim/ (tests/optim/<file>_test.cc tests optim/<file>.cc), all in the quick tier and
# labelled "optim" (`ctest -L optim`).
foreach(name rng stats config registry evaluator driver ccea centralized handcoded wave_grid random_search cmaes nlopt_optimizer optimizer)
  tensegrity_gtest(NAME optim_${name}_test SOURCES ${name}_test.cc LIBS tensegrity_optim_internal LABELS optim QUICK TIMEOUT 120)
endforeach()
# The registry test compares docs/algorithms.md with the tables it generates.
target_compile_definitions(optim_registry_test PRIVATE TENSEGRITY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The handcoded test loads a state an earlier version saved (tests/fuzz/corpus/optim_load).
target_compile_definitions(optim_handcoded_test PRIVATE TENSEGRITY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Builds and smoke-tests the overhead benchmark the `tensegrity bench` command calls (timing is printed by
# the benchmark, never asserted).
tensegrity_gtest(NAME optim_overhead_test
  SOURCES optim_overhead_test.cc
  LIBS tensegrity_bench tensegrity_optim LABELS optim QUICK TIMEOUT 120)

# optim/stats against an independent reference: a small program prints its figures for fixed samples
# and a Python script compares them with scipy.stats (Debian's python3-scipy at /usr/bin/python3, as
# .ci/install-deps installs it).
add_executable(stats_reference stats_reference.cc)
target_link_libraries(stats_reference PRIVATE tensegrity_optim_internal nlohmann_json::nlohmann_json)
add_test(NAME optim_stats_reference
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/stats_reference_test.py
                 $<TARGET_FILE:stats_reference>)
set_tests_properties(optim_stats_reference PROPERTIES LABELS "optim-quick" TIMEOUT 120)
