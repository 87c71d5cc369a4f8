cmake_minimum_required(VERSION 3.25)
# The version, written once: the Python client's package (clients/python) reads the same file.
file(STRINGS clients/python/tensegrity_client/VERSION tensegrity_version LIMIT_COUNT 1)
project(tensegrityd VERSION ${tensegrity_version} LANGUAGES C CXX)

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
# Distributed evaluation under mpirun (docs/mpi.md) when MPI is found; OFF builds without it (the daemon is
# then always one process, as it is without mpirun).
option(TENSEGRITY_MPI "Build with MPI (distributed evaluation) when it is found" ON)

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
# Boost.Math (header-only): the Student-t and normal quantiles of the statistics (optim/stats.h).
find_package(Boost 1.74 REQUIRED)
if(TENSEGRITY_MPI)
  find_package(MPI COMPONENTS CXX)
endif()
if(MPI_CXX_FOUND)
  message(STATUS "MPI: distributed evaluation built (MPI ${MPI_CXX_VERSION})")
else()
  message(STATUS "MPI: not built (TENSEGRITY_MPI=${TENSEGRITY_MPI}); tensegrityd runs in one process")
endif()

# tensegrity_headers(<target> [PUBLIC <header>...] [INTERNAL <header>...])
# The include discipline that enforces the layering (DESIGN.md §2): a target's users see only its PUBLIC
# headers, so that including another module's internal header, or a module the target does not link,
# fails to compile. Headers are file names in the calling folder, which names the module ("sim" for
# sim/world.h). They are linked (symbolic links, made at configure time) into
#   <build>/include/<target>/<module>/<header>            the PUBLIC (INTERFACE) include root, and
#   <build>/include/<target>-internal/<module>/<header>   the INTERNAL one, seen by the target's own
#                                                           sources and by <target>_internal's users,
# so that sources keep including "sim/world.h". Tests that need a module's internals link
# <target>_internal; nothing else may.
function(tensegrity_headers target)
  cmake_parse_arguments(H "" "" "PUBLIC;INTERNAL" ${ARGN})
  get_filename_component(module ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  get_target_property(type ${target} TYPE)
  foreach(kind public internal)
    set(root ${PROJECT_BINARY_DIR}/include/${target})
    set(headers ${H_PUBLIC})
    if(kind STREQUAL "internal")
      string(APPEND root -internal)
      set(headers ${H_INTERNAL})
    endif()
    # Made afresh, so that a header taken off a list is no longer visible.
    file(REMOVE_RECURSE ${root})
    file(MAKE_DIRECTORY ${root}/${module})
    foreach(header ${headers})
      if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${header})
        message(FATAL_ERROR "tensegrity_headers(${target}): no ${module}/${header}")
      endif()
      file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${header} ${root}/${module}/${header} SYMBOLIC)
      set_property(GLOBAL APPEND PROPERTY tensegrity_listed_headers ${CMAKE_CURRENT_SOURCE_DIR}/${header})
    endforeach()
  endforeach()
  set_property(GLOBAL APPEND PROPERTY tensegrity_header_dirs ${CMAKE_CURRENT_SOURCE_DIR})
  set(public_root ${PROJECT_BINARY_DIR}/include/${target})
  set(internal_root ${PROJECT_BINARY_DIR}/include/${target}-internal)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${target} INTERFACE ${public_root})
  else()
    target_include_directories(${target} PUBLIC ${public_root} PRIVATE ${internal_root})
  endif()
  add_library(${target}_internal INTERFACE)
  target_include_directories(${target}_internal INTERFACE ${internal_root})
  target_link_libraries(${target}_internal INTERFACE ${target})
endfunction()

# Dependencies point one way (DESIGN.md §2): clients -> server -> {sim, optim, store} -> base. server is four
# libraries: jobs (job specs and running one job in-process: no store, so the CLI can run jobs locally),
# runner (the daemon's queue of jobs on the store), http (the daemon: routes, service, options) and client
# (the HTTP client of the CLI).
add_subdirectory(base)
add_subdirectory(sim)
add_subdirectory(optim)
add_subdirectory(store)
add_subdirectory(jobs)
add_subdirectory(server)
add_subdirectory(clients)

# Every header of a module is on one of its targets' lists: an unlisted one could be included by no one.
get_property(listed GLOBAL PROPERTY tensegrity_listed_headers)
get_property(header_dirs GLOBAL PROPERTY tensegrity_header_dirs)
list(REMOVE_DUPLICATES header_dirs)
foreach(dir ${header_dirs})
  file(GLOB headers ${dir}/*.h)
  foreach(header ${headers})
    if(NOT header IN_LIST listed)
      file(RELATIVE_PATH name ${PROJECT_SOURCE_DIR} ${header})
      message(FATAL_ERROR "${name} is on no tensegrity_headers() list (PUBLIC or INTERNAL) of its folder")
    endif()
  endforeach()
endforeach()

# Packages (docs/install.md): `cpack --config build/release/CPackConfig.cmake` (or the `package` target) makes
#   tensegrityd-<version>-Linux-<arch>.tar.gz  relocatable, for users without root: bin/, lib/ with every
#                                              shared library the two binaries load but the C and C++
#                                              runtimes (below), share/doc/tensegrityd/;
#   tensegrityd_<version>_<arch>.deb           /usr/bin and the docs, depending on Debian's runtime packages.
# Components: Runtime (the binaries), Docs, Bundled (lib/: the tarball only; left out of a plain
# `cmake --install`, which must not copy Debian's libraries into /usr/local/lib).
find_program(TENSEGRITY_PATCHELF patchelf)
# The binaries find lib/ beside bin/ wherever the tarball is unpacked (DT_RUNPATH, so LD_LIBRARY_PATH still
# wins: a cluster's own Open MPI, docs/install.md). Linked so in the build tree too (its build/lib does not
# exist; the libraries are where the system finds them): rewritten at install time, a build-tree run path
# would be padded with empty entries, which the loader reads as the working folder.
set_target_properties(tensegrityd tensegrity PROPERTIES INSTALL_RPATH "$ORIGIN/../lib" BUILD_WITH_INSTALL_RPATH ON)
install(TARGETS tensegrityd tensegrity RUNTIME_DEPENDENCY_SET tensegrity_bundled
        RUNTIME DESTINATION bin COMPONENT Runtime)
# Every library the binaries load (transitively), but those of the packages every Debian 12 (and every
# glibc >= 2.36 system the binaries can run on) has: libc6 (libc, libm, the loader), libstdc++6 and
# libgcc-s1. Open MPI's libraries are bundled so that the daemon starts without Open MPI; it then runs in one
# process, as it does without mpirun (docs/install.md says how to use a system's Open MPI for mpirun).
install(RUNTIME_DEPENDENCY_SET tensegrity_bundled
        DESTINATION lib COMPONENT Bundled EXCLUDE_FROM_ALL
        PRE_EXCLUDE_REGEXES "^ld-linux" "^linux-vdso" "^libc\\.so" "^libm\\.so" "^libstdc\\+\\+\\.so"
                            "^libgcc_s\\.so" "^libpthread\\.so" "^libdl\\.so" "^librt\\.so")
# A bundled library finds the ones it needs beside itself (DT_RUNPATH $ORIGIN): the binaries' DT_RUNPATH
# serves only their own direct dependencies (libmpi's libopen-pal, httplib's libssl are not). CMake cannot
# add a run path to a library that has none, patchelf can.
install(CODE "
  set(lib \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib\")
  file(GLOB bundled LIST_DIRECTORIES false \"\${lib}/*.so*\")
  if(bundled AND NOT EXISTS \"${TENSEGRITY_PATCHELF}\")
    message(FATAL_ERROR \"patchelf is needed to package lib/ (apt-get install patchelf; .ci/install-deps)\")
  endif()
  foreach(file \${bundled})
    if(NOT IS_SYMLINK \"\${file}\")
      execute_process(COMMAND \"${TENSEGRITY_PATCHELF}\" --set-rpath [[\$ORIGIN]] \"\${file}\"
                      COMMAND_ERROR_IS_FATAL ANY)
    endif()
  endforeach()
" COMPONENT Bundled EXCLUDE_FROM_ALL)
install(FILES README.md DESTINATION share/doc/tensegrityd COMPONENT Docs)
install(DIRECTORY docs/ DESTINATION share/doc/tensegrityd/docs COMPONENT Docs)
install(DIRECTORY clients/examples/ DESTINATION share/doc/tensegrityd/examples USE_SOURCE_PERMISSIONS COMPONENT Docs)

set(CPACK_PACKAGE_NAME tensegrityd)
set(CPACK_PACKAGE_VENDOR tensegrityd)
# No mailing address yet: .invalid is the reserved domain that names none (a .deb needs a Maintainer).
set(CPACK_PACKAGE_CONTACT "tensegrityd maintainers <maintainers@tensegrityd.invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Evolves controllers for tensegrity robots (HTTP daemon and CLI)")
set(CPACK_PACKAGE_FILE_NAME ${CPACK_PACKAGE_NAME}-${PROJECT_VERSION}-${CMAKE_SYSTEM_NAME}-${CMAKE_SYSTEM_PROCESSOR})
set(CPACK_GENERATOR TGZ DEB)
set(CPACK_STRIP_FILES ON)
# Packages and cpack's scratch folder in the build tree, wherever cpack is run from (-B overrides).
set(CPACK_PACKAGE_DIRECTORY ${PROJECT_BINARY_DIR}/packages)
set(CPACK_COMPONENTS_ALL Runtime Docs Bundled)
# The .deb is one package of the Runtime and Docs components (its libraries come from Debian's packages, by
# dpkg-shlibdeps); the tarball is one archive of all three.
set(CPACK_ARCHIVE_COMPONENT_INSTALL ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_GROUPING ALL_COMPONENTS_IN_ONE)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
# Read by cpack once per generator, with CPACK_GENERATOR set to it.
file(WRITE ${PROJECT_BINARY_DIR}/CPackProjectConfig.cmake [[
if(CPACK_GENERATOR STREQUAL "DEB")
  set(CPACK_COMPONENTS_ALL Runtime Docs)
else()
  # A component archive has no top folder of its own otherwise.
  set(CPACK_COMPONENT_INCLUDE_TOPLEVEL_DIRECTORY ON)
endif()
]])
set(CPACK_PROJECT_CONFIG_FILE ${PROJECT_BINARY_DIR}/CPackProjectConfig.cmake)
include(CPack)

if(TENSEGRITY_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
