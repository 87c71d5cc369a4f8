// tensegrityd: blocks SIGTERM/SIGINT before any thread starts, parses flags, serves until one arrives.
// Under mpirun (docs/mpi.md) rank 0 is the daemon, its evaluations run on ranks 1..N-1, which serve
// tasks until rank 0 stops them.
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "server/daemon.h"
#include "server/log.h"
#include "server/mpi.h"
#include "server/options.h"
#include "server/token.h"

int main(int argc, char** argv) {
  // Logs go to stderr (option warnings included); stdout carries only the "listening on" line. Text at
  // info until the flags say otherwise (--log-format, --log-level).
  server::InstallLogger("tensegrityd", "text", "info");
  // Block the stop signals in every thread (MPI's own threads too: before MPI starts them); one thread
  // waits for them with sigwait.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);
  // Every file and folder the daemon makes (the database folder, the database and its WAL, the token
  // files, backups) is its user's alone: another user of the machine could otherwise read every job
  // with sqlite3, whatever the token.
  umask(077);
  const server::MpiWorld world = server::InitMpi(&argc, &argv);
  auto parsed = server::ParseDaemonOptions(argc, argv);
  if (!parsed.options) {
    server::FinalizeMpi(world);
    return parsed.exit_code;
  }
  const std::string logger_name =
      world.rank > 0 ? "tensegrityd-rank" + std::to_string(world.rank) : "tensegrityd";
  server::InstallLogger(logger_name, parsed.options->log_format, parsed.options->log_level);

  // An evaluator rank: the stop signals stay blocked (mpirun forwards them; rank 0 stops it).
  if (world.rank > 0) {
    const int code = server::ServeMpiTasks(world, parsed.options->threads);
    server::FinalizeMpi(world);
    return code;
  }
  const std::shared_ptr<server::MpiEvaluator> evaluators =
      server::StartMpiEvaluator(world, parsed.options->mpi_watchdog_s);
  parsed.options->remote = evaluators;
  // Stops the evaluator ranks and finalises MPI (every rank calls MPI_Finalize).
  auto end_mpi = [&] {
    if (evaluators) evaluators->Shutdown();
    server::FinalizeMpi(world);
  };

  // The default token (server/token.h): made beside the database at the first start, read after.
  if (auto token = server::ResolveDefaultToken(*parsed.options); !token) {
    spdlog::error("{}", token.error().message);
    end_mpi();
    return token.error().code == base::ErrorCode::kIoError ? 1 : 2;
  }

  auto daemon = server::Daemon::Create(*parsed.options);
  if (!daemon) {
    spdlog::error("{}", daemon.error().message);
    end_mpi();
    return daemon.error().code == base::ErrorCode::kInvalidField ? 2 : 1;
  }
  server::Daemon& d = *daemon.value();
  // Tests read the chosen port from this line when --listen asks for port 0.
  std::printf("listening on %s:%d\n", parsed.options->host.c_str(), d.port());
  std::fflush(stdout);
  // The dashboard's URL, with the default token in its fragment (as Jupyter prints its URL), and where
  // clients find the token.
  const server::DaemonOptions& options = *parsed.options;
  spdlog::info("dashboard: {}", server::DashboardUrl(options, d.port()));
  if (server::UsesDefaultToken(options)) {
    const server::DefaultTokenFiles files = server::DefaultTokenFilesOf(options.db_path);
    spdlog::info("bearer token in {} (the CLI and the Python client read it from there; curl -H @{})",
                 files.token_path, files.header_path);
  } else if (options.no_token) {
    spdlog::warn("--no-token: no bearer token; whoever can connect may use and delete everything");
  } else {
    spdlog::info("bearer token of --token-file {}", options.token_file);
  }

  std::thread stopper([&d, stop_signals] {
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    spdlog::info("signal {}: stopping", signal_number);
    d.Stop(/*grace_ms=*/1000);
  });

  const bool served = d.Serve();
  if (!served) kill(getpid(), SIGTERM);  // wakes the stopper
  stopper.join();
  end_mpi();
  spdlog::info("stopped");
  spdlog::default_logger()->flush();
  // Jobs still inside an evaluation have nothing unacknowledged to write: leave without joining them.
  std::fflush(nullptr);
  _exit(served ? 0 : 1);
}
