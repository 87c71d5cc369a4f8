// tensegrityd: parses flags, blocks SIGTERM/SIGINT before any thread starts, serves until one arrives.
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <thread>

#include "server/daemon.h"
#include "server/options.h"

int main(int argc, char** argv) {
  // Logs go to stderr (option warnings included); stdout carries only the "listening on" line.
  spdlog::set_default_logger(spdlog::stderr_color_mt("tensegrityd"));
  auto parsed = server::ParseDaemonOptions(argc, argv);
  if (!parsed.options) return parsed.exit_code;

  // Block the stop signals in every thread; one thread waits for them with sigwait.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  auto daemon = server::Daemon::Create(*parsed.options);
  if (!daemon) {
    spdlog::error("{}", daemon.error().message);
    return daemon.error().code == server::StartErrorCode::kInvalidOption ? 2 : 1;
  }
  server::Daemon& d = *daemon.value();
  // Tests read the chosen port from this line when --listen asks for port 0.
  std::printf("listening on %s:%d\n", parsed.options->host.c_str(), d.port());
  std::fflush(stdout);

  std::thread stopper([&d, stop_signals] {
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    spdlog::info("signal {}: stopping", signal_number);
    d.Stop(/*grace_ms=*/1000);
  });

  const bool served = d.Serve();
  if (!served) kill(getpid(), SIGTERM);  // wakes the stopper
  stopper.join();
  spdlog::info("stopped");
  spdlog::default_logger()->flush();
  // Jobs still inside an evaluation have nothing unacknowledged to write: leave without joining them.
  std::fflush(nullptr);
  _exit(served ? 0 : 1);
}
