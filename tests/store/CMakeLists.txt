# Tests of store/ (tensegrity_store). The raw SQLite connection of store_test_util.h checks the file
# independently of the store, so the tests link SQLite too.
tensegrity_gtest(NAME store_test QUICK TIMEOUT 120
  SOURCES
    store_test.cc
    records_test.cc
    jobs_test.cc
    generations_test.cc
    policies_test.cc
    experiments_test.cc
    concurrency_test.cc
    fault_injection_test.cc
    close_backup_test.cc
    space_test.cc
  LIBS tensegrity_store_internal SQLite::SQLite3 Threads::Threads)

# Forks children and kills them with SIGKILL; a separate executable so that no other test's threads
# exist at fork().
tensegrity_gtest(NAME store_crash_test QUICK TIMEOUT 120
  SOURCES crash_test.cc
  LIBS tensegrity_store_internal SQLite::SQLite3)
