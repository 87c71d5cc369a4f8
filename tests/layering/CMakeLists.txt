# The layering (DESIGN.md §2) is enforced by the include paths (tensegrity_headers() in the top
# CMakeLists.txt): each test compiles `#include "<header>"` with the exact compile command of one real
# source of a target and checks that the header is VISIBLE or HIDDEN (not found) there. The VISIBLE cases
# show that a HIDDEN one fails for the right reason. Seconds in all.

# layering_check(<name> <source, from the repository root> <header> VISIBLE|HIDDEN)
function(layering_check name source header expect)
  add_test(NAME layering_${name}
           COMMAND ${CMAKE_COMMAND} -DCOMPILE_COMMANDS=${PROJECT_BINARY_DIR}/compile_commands.json
                   -DSOURCE=${PROJECT_SOURCE_DIR}/${source} -DHEADER=${header} -DEXPECT=${expect}
                   -DPROBE=${CMAKE_CURRENT_BINARY_DIR}/probes/${name}.cc
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_include.cmake)
  set_tests_properties(layering_${name} PROPERTIES LABELS "layering;quick" TIMEOUT 60)
endfunction()

# sim, optim and store know nothing of each other, nor of jobs or server; all of them see base.
layering_check(sim_own_internal      sim/robot.cc    sim/world.h            VISIBLE)
layering_check(sim_base              sim/robot.cc    base/result.h          VISIBLE)
layering_check(sim_optim             sim/robot.cc    optim/optimizer.h      HIDDEN)
layering_check(sim_store             sim/robot.cc    store/store.h          HIDDEN)
layering_check(sim_jobs              sim/robot.cc    jobs/job.h             HIDDEN)
layering_check(optim_own_internal    optim/driver.cc optim/json_util.h      VISIBLE)
layering_check(optim_sim             optim/driver.cc sim/evaluate.h         HIDDEN)
layering_check(optim_store           optim/driver.cc store/store.h          HIDDEN)
layering_check(store_own_internal    store/store.cc  store/store_internal.h VISIBLE)
layering_check(store_sim             store/store.cc  sim/robot.h            HIDDEN)
layering_check(store_server          store/store.cc  server/runner.h        HIDDEN)
# jobs (no store, no HTTP) <- runner (the store) <- http (the daemon); a module's internals stay inside it.
layering_check(jobs_sim              jobs/job.cc    sim/evaluate.h        VISIBLE)
layering_check(jobs_optim            jobs/job.cc    optim/driver.h        VISIBLE)
layering_check(jobs_sim_internal     jobs/job.cc    sim/world.h           HIDDEN)
layering_check(jobs_records          jobs/job.cc    store/records.h       VISIBLE)
layering_check(jobs_store            jobs/job.cc    store/store.h         HIDDEN)
layering_check(jobs_runner           jobs/job.cc    server/runner.h       HIDDEN)
layering_check(jobs_http             jobs/spec.cc   server/problem.h      HIDDEN)
layering_check(http_problem          server/routes.cc server/problem.h    VISIBLE)
layering_check(runner_problem        server/runner.cc server/problem.h    HIDDEN)
layering_check(runner_store          server/runner.cc store/store.h         VISIBLE)
layering_check(runner_store_internal server/runner.cc store/db.h            HIDDEN)
layering_check(runner_http           server/runner.cc server/routes.h       HIDDEN)
layering_check(http_runner           server/daemon.cc server/runner.h       VISIBLE)
layering_check(http_optim_internal   server/daemon.cc optim/json_util.h     HIDDEN)
layering_check(http_client           server/daemon.cc server/client.h       HIDDEN)
layering_check(client_jobs           server/client.cc jobs/job.h          HIDDEN)
# The CLI: local runs through sim, optim and jobs, the daemon through the client; never the store.
layering_check(cli_jobs              clients/main.cc  jobs/job.h          VISIBLE)
layering_check(cli_problem           clients/main.cc  server/problem.h    HIDDEN)
layering_check(cli_client            clients/main.cc  server/client.h       VISIBLE)
layering_check(cli_store             clients/main.cc  store/store.h         HIDDEN)
layering_check(cli_runner            clients/main.cc  server/runner.h       HIDDEN)
layering_check(cli_daemon            clients/main.cc  server/daemon.h       HIDDEN)
layering_check(cli_sim_internal      clients/main.cc  sim/world.h           HIDDEN)
layering_check(bench_sim_internal    clients/bench/bench.cc sim/placement.h VISIBLE)
layering_check(bench_store           clients/bench/bench.cc store/store.h   HIDDEN)

# And at link time: the CLI binary contains no store code and loads no SQLite.
add_test(NAME layering_cli_links_no_store
         COMMAND bash -c "! nm -C \"$1\" | grep -E ' store::Store\\b| sqlite3_' && ! ldd \"$1\" | grep sqlite"
                 check $<TARGET_FILE:tensegrity>)
set_tests_properties(layering_cli_links_no_store PROPERTIES LABELS "layering;quick" TIMEOUT 60)
