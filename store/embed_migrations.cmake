# Generates a C++ source that embeds the numbered migrations store/migrations/NNN_name.sql as string
# literals (run at build time by store/CMakeLists.txt: cmake -DOUTPUT=<file.cc> -DSOURCES=<a;b;...> -P).
# Fails the build when the numbers are not 1, 2, 3, ... or a file could not be embedded safely.
cmake_minimum_required(VERSION 3.25)

set(delimiter "tgsql")
list(SORT SOURCES)
set(entries "")
set(expected 1)
foreach(source IN LISTS SOURCES)
  get_filename_component(file_name "${source}" NAME)
  if(NOT file_name MATCHES "^([0-9][0-9][0-9])_([a-z0-9_]+)\\.sql$")
    message(FATAL_ERROR "migration ${file_name}: the name must be NNN_name.sql (lower case)")
  endif()
  set(name "${CMAKE_MATCH_2}")
  math(EXPR version "${CMAKE_MATCH_1}")
  if(NOT version EQUAL expected)
    message(FATAL_ERROR "migration ${file_name}: expected number ${expected} (numbers are consecutive from 1)")
  endif()
  file(READ "${source}" sql)
  string(FIND "${sql}" ")${delimiter}\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "migration ${file_name} contains the raw-string delimiter )${delimiter}\"")
  endif()
  string(APPEND entries "    {${version}, \"${name}\", R\"${delimiter}(${sql})${delimiter}\"},\n")
  math(EXPR expected "${expected} + 1")
endforeach()
if(expected EQUAL 1)
  message(FATAL_ERROR "no migrations given")
endif()

set(content "// Generated from store/migrations/*.sql by store/embed_migrations.cmake. Do not edit.
#include \"store/migration.h\"

namespace store::internal {
namespace {

constexpr Migration kMigrations[] = {
${entries}};

}  // namespace

std::span<const Migration> EmbeddedMigrations() { return kMigrations; }

}  // namespace store::internal
")
# Rewrite only on change, so that an unchanged set of migrations does not recompile the store.
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" old)
  if(old STREQUAL content)
    return()
  endif()
endif()
file(WRITE "${OUTPUT}" "${content}")
