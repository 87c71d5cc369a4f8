# The libFuzzer harnesses: a CMake project of its own, configured and built with clang by
# run_fuzzers.sh (never part of the main g++ build). It compiles the decoders' modules (base, sim, optim
# through their own CMake lists, the decoders of jobs/, and server/problem.cc that maps their errors) with
# -fsanitize=fuzzer-no-link,address,undefined, and links each harness with -fsanitize=fuzzer.
cmake_minimum_required(VERSION 3.25)
project(tensegrity_fuzz LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
get_filename_component(repo ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

# Sanitizers everywhere; a UBSan finding aborts like an ASan one, so the fuzzer reports it.
set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
add_compile_options(-O1 -gline-tables-only ${sanitizers} -fsanitize=fuzzer-no-link -fno-fast-math -ffp-contract=off)
add_link_options(${sanitizers})
# The whole repository is on the include path here, so the modules' header lists (tensegrity_headers()
# in the top CMakeLists.txt, which enforces the layering in the main build) have nothing to do.
include_directories(${repo})
function(tensegrity_headers target)
endfunction()

find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)  # Boost.Math in optim/stats.cc
find_package(spdlog REQUIRED)      # server/problem.cc logs the errors it maps to 5xx

add_subdirectory(${repo}/base base)
add_subdirectory(${repo}/sim sim)
add_subdirectory(${repo}/optim optim)
# The request decoders and the MPI task messages of jobs/, and the problem details of server/ (the rest
# of server/ needs the store and the runner).
add_library(fuzz_server_spec STATIC ${repo}/jobs/spec.cc ${repo}/server/problem.cc
            ${repo}/jobs/job.cc ${repo}/jobs/experiment.cc ${repo}/jobs/task.cc ${repo}/jobs/test_fitness.cc
            ${repo}/store/records.cc)
target_link_libraries(fuzz_server_spec PUBLIC tensegrity_sim tensegrity_optim nlohmann_json::nlohmann_json
                                              spdlog::spdlog_header_only)

foreach(harness job_spec policy condition optim_load experiment_request evaluation_request task_message)
  add_executable(${harness}_fuzzer ${harness}_fuzzer.cc)
  target_link_options(${harness}_fuzzer PRIVATE -fsanitize=fuzzer)
endforeach()

# nlohmann/json.hpp dominates every file's compile time under the sanitizers: precompile it once.
target_precompile_headers(tensegrity_sim PRIVATE <nlohmann/json.hpp> <vector> <string>)
foreach(target tensegrity_optim fuzz_server_spec job_spec_fuzzer policy_fuzzer condition_fuzzer optim_load_fuzzer
       experiment_request_fuzzer evaluation_request_fuzzer task_message_fuzzer)
  target_precompile_headers(${target} REUSE_FROM tensegrity_sim)
endforeach()
target_link_libraries(job_spec_fuzzer PRIVATE fuzz_server_spec)
target_link_libraries(policy_fuzzer PRIVATE tensegrity_sim)
target_link_libraries(condition_fuzzer PRIVATE tensegrity_sim)
target_link_libraries(optim_load_fuzzer PRIVATE tensegrity_optim)
target_link_libraries(experiment_request_fuzzer PRIVATE fuzz_server_spec)
target_link_libraries(evaluation_request_fuzzer PRIVATE fuzz_server_spec)
target_link_libraries(task_message_fuzzer PRIVATE fuzz_server_spec)
