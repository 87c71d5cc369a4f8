cmake_minimum_required(VERSION 3.25)
project(tensegrityd VERSION 0.1.0 LANGUAGES C CXX)

# C++23 (std::expected), no compiler extensions, and no value-changing floating-point optimisations: results must be
# bit-identical for one build whatever the thread count (DESIGN.md §9).
set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TENSEGRITY_WERROR "Treat compiler warnings as errors" OFF)
option(TENSEGRITY_BUILD_TESTS "Build the test suite" ON)

add_compile_options(-Wall -Wextra -fno-fast-math -ffp-contract=off)
if(TENSEGRITY_WERROR)
  add_compile_options(-Werror)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(pagmo REQUIRED)

add_subdirectory(base)
add_subdirectory(sim)
add_subdirectory(optim)
add_subdirectory(store)
add_subdirectory(server)
# The benchmarks are part of the CLI (`tensegrity bench`), so they build with or without the tests.
add_subdirectory(tests/bench)
add_subdirectory(clients)

if(TENSEGRITY_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
