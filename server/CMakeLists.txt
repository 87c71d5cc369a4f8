# server/: four libraries on jobs/, one way (DESIGN.md §2). Only client includes httplib (the daemon's
# HTTP wire is server/http_server.cc, on Boost.Beast's parser); only runner and http include the store;
# only http speaks HTTP (problem.h maps the errors of jobs and the store to problem details).

add_library(tensegrity_runner STATIC
  metrics.cc
  runner.cc
)
tensegrity_headers(tensegrity_runner
  PUBLIC
    metrics.h
    runner.h
)
target_link_libraries(tensegrity_runner
  PUBLIC tensegrity_jobs tensegrity_store Threads::Threads
  PRIVATE spdlog::spdlog)

# tensegrity_http: the daemon itself: options, the API's operations (service), routes and the HTTP layer.
add_library(tensegrity_http STATIC
  daemon.cc
  events.cc
  http.cc
  http_server.cc
  log.cc
  openapi.cc
  options.cc
  problem.cc
  routes.cc
  seeds.cc
  service.cc
  service_events.cc
  service_experiments.cc
  trajectory_stream.cc
  token.cc
  work_stream.cc
)
tensegrity_headers(tensegrity_http
  PUBLIC
    daemon.h
    log.h
    options.h
    token.h
  INTERNAL
    events.h
    http.h
    http_server.h
    openapi.h
    problem.h
    routes.h
    seeds.h
    service.h
    service_internal.h
    trajectory_stream.h
    web_assets.h
    work_stream.h
)
target_link_libraries(tensegrity_http
  PUBLIC tensegrity_runner tensegrity_jobs tensegrity_store nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE CLI11::CLI11 spdlog::spdlog)

# tensegrity_client: the HTTP client of the `tensegrity` CLI.
add_library(tensegrity_client STATIC
  client.cc
)
tensegrity_headers(tensegrity_client
  PUBLIC
    client.h
)
target_link_libraries(tensegrity_client PRIVATE PkgConfig::HTTPLIB)

target_compile_definitions(tensegrity_http PRIVATE TENSEGRITY_VERSION="${PROJECT_VERSION}")
# The git commit of tensegrity_build_info (/metrics): -DTENSEGRITY_GIT_COMMIT=... when given (the
# Dockerfile's build context has no .git), else git's short commit at configure time (with "-dirty" for
# uncommitted changes), else "unknown". On service.cc alone, so that a new commit recompiles one file.
if(NOT DEFINED TENSEGRITY_GIT_COMMIT OR TENSEGRITY_GIT_COMMIT STREQUAL "")
  set(TENSEGRITY_GIT_COMMIT unknown)
  find_package(Git QUIET)
  if(GIT_FOUND)
    execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --abbrev=12 --match=NeVeR
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE git_commit
                    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE git_result)
    if(git_result EQUAL 0 AND NOT git_commit STREQUAL "")
      set(TENSEGRITY_GIT_COMMIT ${git_commit})
    endif()
  endif()
endif()
message(STATUS "tensegrity_build_info commit: ${TENSEGRITY_GIT_COMMIT}")
set_property(SOURCE service.cc APPEND PROPERTY COMPILE_DEFINITIONS TENSEGRITY_COMMIT="${TENSEGRITY_GIT_COMMIT}")

# tensegrity_mpi: rank 0's communicator and the evaluator ranks of `mpirun -np N tensegrityd` (docs/mpi.md);
# without MPI it is rank 0 of 1.
add_library(tensegrity_mpi STATIC
  mpi.cc
)
tensegrity_headers(tensegrity_mpi
  PUBLIC
    mpi.h
)
target_link_libraries(tensegrity_mpi PUBLIC tensegrity_jobs PRIVATE spdlog::spdlog)
if(MPI_CXX_FOUND)
  # The C API only (no C++ bindings).
  target_compile_definitions(tensegrity_mpi PRIVATE TENSEGRITY_HAVE_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(tensegrity_mpi PRIVATE MPI::MPI_CXX)
endif()

add_executable(tensegrityd main.cc)
target_link_libraries(tensegrityd PRIVATE tensegrity_http tensegrity_mpi spdlog::spdlog)

# The dashboard (docs/dashboard.md): server/web's page, style and modules, and the two libraries it
# imports, vendored from server/web/node_modules (npm ci, pinned by server/web/package-lock.json; run by
# .ci/install-deps), embedded in tensegrityd with the assembler's .incbin (server/web/embed.cmake) and served from them.
set(web ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(web_vendor
  ${web}/node_modules/three/build/three.module.js
  ${web}/node_modules/three/build/three.core.js
  ${web}/node_modules/uplot/dist/uPlot.esm.js
  ${web}/node_modules/uplot/dist/uPlot.min.css)
foreach(file ${web_vendor})
  if(NOT EXISTS ${file})
    message(FATAL_ERROR "${file} is missing: run .ci/install-deps (it runs npm ci in server/web)")
  endif()
endforeach()
file(GLOB web_modules CONFIGURE_DEPENDS ${web}/src/*.js)
set(web_files ${web}/index.html ${web}/style.css ${web_modules} ${web_vendor})
set(web_list "")
foreach(file ${web_files})
  get_filename_component(name ${file} NAME)
  string(APPEND web_list "${name}|${file}\n")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/web_assets.list.tmp "${web_list}")
file(COPY_FILE ${CMAKE_CURRENT_BINARY_DIR}/web_assets.list.tmp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.list
     ONLY_IF_DIFFERENT)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets_data.cc
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/web_gz
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets_data.cc
          -DLIST=${CMAKE_CURRENT_BINARY_DIR}/web_assets.list -DGZDIR=${CMAKE_CURRENT_BINARY_DIR}/web_gz
          -P ${web}/embed.cmake
  DEPENDS ${web_files} ${web}/embed.cmake ${CMAKE_CURRENT_BINARY_DIR}/web_assets.list
  COMMENT "Embedding the dashboard's files"
  VERBATIM)
target_sources(tensegrity_http PRIVATE web_assets.cc ${CMAKE_CURRENT_BINARY_DIR}/web_assets_data.cc)
