# tensegrity_store: the SQLite store (store/store.h). Only this target includes sqlite3.h.

# Embed the numbered migrations (store/migrations/NNN_name.sql) into a generated source.
file(GLOB store_migrations CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/migrations/*.sql)
set(store_migrations_cc ${CMAKE_CURRENT_BINARY_DIR}/migrations_embedded.cc)
add_custom_command(
  OUTPUT ${store_migrations_cc}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${store_migrations_cc} "-DSOURCES=${store_migrations}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${store_migrations} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding store migrations"
  VERBATIM)

# tensegrity_records: the store's record types (jobs, policies, the typed generation commit) and their
# JSON, without SQLite: the job runner produces them, and the CLI runs jobs without the store.
add_library(tensegrity_records STATIC
  records.cc
)
tensegrity_headers(tensegrity_records
  PUBLIC
    error.h
    records.h
  INTERNAL
    store.h
)
target_link_libraries(tensegrity_records PUBLIC tensegrity_base nlohmann_json::nlohmann_json)

add_library(tensegrity_store STATIC
  db.cc
  fault_vfs.cc
  store.cc
  jobs.cc
  generations.cc
  policies.cc
  experiments.cc
  ${store_migrations_cc}
)
tensegrity_headers(tensegrity_store
  PUBLIC
    store.h
  INTERNAL
    db.h
    fault_vfs.h
    migration.h
    store_internal.h
)
target_link_libraries(tensegrity_store
  PUBLIC tensegrity_records tensegrity_base nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE SQLite::SQLite3)
