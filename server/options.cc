#include "server/options.h"

#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

namespace server {

namespace {

// "host:port" or ":port" or "port" -> host and port; false when malformed.
bool SplitListen(const std::string& listen, std::string& host, int& port) {
  const auto colon = listen.rfind(':');
  std::string port_text = colon == std::string::npos ? listen : listen.substr(colon + 1);
  if (colon != std::string::npos && colon > 0) host = listen.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (port_text.empty() || port_text.size() > 5) return false;
  for (char c : port_text) {
    if (c < '0' || c > '9') return false;
  }
  port = std::stoi(port_text);
  return port >= 0 && port <= 65535;
}

}  // namespace

bool IsLoopbackHost(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

ParsedOptions ParseDaemonOptions(int argc, char** argv) {
  DaemonOptions options;
  CLI::App app{"tensegrityd: optimisation jobs for a six-rod tensegrity robot, over HTTP"};
  std::string listen = options.host + ":" + std::to_string(options.port);
  std::string token_file;
  app.add_option("--db", options.db_path, "SQLite database file (its folder is created)")
      ->capture_default_str();
  app.add_option("--listen", listen, "host:port to bind (port 0: any free port; the last one given wins)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
      ->capture_default_str();
  app.add_option("--threads", options.threads, "evaluation threads shared by all jobs (0: all cores)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  app.add_option("--concurrent-jobs", options.concurrent_jobs, "jobs running at once")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--token-file", token_file,
                 "file holding a bearer token; then every route but /healthz needs it")
      ->check(CLI::ExistingFile);
  app.add_option("--body-limit-bytes", options.body_limit_bytes, "largest accepted request body")
      ->check(CLI::Range(size_t{1024}, size_t{1} << 30))
      ->capture_default_str();
  app.add_option("--read-timeout-s", options.read_timeout_s, "HTTP read timeout")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  app.add_option("--write-timeout-s", options.write_timeout_s, "HTTP write timeout")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  app.add_option("--http-threads", options.http_threads,
                 "most HTTP threads, one per open connection, started on demand (more connections wait)")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option("--max-queued-jobs", options.max_queued_jobs, "queued jobs past which submissions get 503")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option(
         "--allow-origin", options.allowed_origins,
         "a web origin (scheme://host[:port]) that may change state and gets CORS headers; repeatable")
      ->take_all();
  app.add_flag("--insecure", options.insecure, "allow a non-loopback --listen without --token-file");
  // The MPI watchdog (docs/mpi.md).
  app.add_option(
         "--mpi-watchdog-s", options.mpi_watchdog_s,
         "under mpirun: an evaluator rank silent this long makes /healthz degraded and interrupts its "
         "jobs (0: off)")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  // Anomaly tests only: "write:N" fails the Nth store write after start-up (see store/ fault injection).
  app.add_option("--fault-injection", options.fault_spec)->group("");

  ParsedOptions parsed;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    parsed.exit_code = app.exit(e);
    return parsed;
  } catch (const CLI::ParseError& e) {
    std::cerr << "tensegrityd: " << e.what() << "\n";
    parsed.exit_code = 2;
    return parsed;
  }

  // Checks that span values CLI11 cannot express.
  if (!SplitListen(listen, options.host, options.port)) {
    std::cerr << "tensegrityd: --listen: expected host:port, got '" << listen << "'\n";
    parsed.exit_code = 2;
    return parsed;
  }
  if (options.mpi_watchdog_s > 0 && options.mpi_watchdog_s < 1) {
    std::cerr << "tensegrityd: --mpi-watchdog-s: must be 0 (off) or at least 1, got "
              << options.mpi_watchdog_s << "\n";
    parsed.exit_code = 2;
    return parsed;
  }
  if (options.db_path.empty()) {
    std::cerr << "tensegrityd: --db: must not be empty\n";
    parsed.exit_code = 2;
    return parsed;
  }
  if (!token_file.empty()) {
    std::ifstream in(token_file);
    std::stringstream text;
    text << in.rdbuf();
    std::string token = text.str();
    while (!token.empty() &&
           (token.back() == '\n' || token.back() == '\r' || token.back() == ' ' || token.back() == '\t')) {
      token.pop_back();
    }
    if (!in || token.empty()) {
      std::cerr << "tensegrityd: --token-file: '" << token_file << "' holds no token\n";
      parsed.exit_code = 2;
      return parsed;
    }
    options.token = token;
    // A token others can read protects nothing.
    struct stat info {};
    if (stat(token_file.c_str(), &info) == 0 && (info.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
      spdlog::warn("--token-file {} is readable by group or others (mode {:o}); chmod 600 it", token_file,
                   info.st_mode & 0777);
    }
  }
  // Listening rule: only loopback is reachable without a token.
  if (!IsLoopbackHost(options.host) && options.token.empty() && !options.insecure) {
    std::cerr << "tensegrityd: --listen " << listen
              << ": a non-loopback address needs --token-file (or --insecure to serve it unauthenticated)\n";
    parsed.exit_code = 2;
    return parsed;
  }
  for (const std::string& origin : options.allowed_origins) {
    if (origin.find("://") == std::string::npos || origin.back() == '/') {
      std::cerr << "tensegrityd: --allow-origin: expected scheme://host[:port] without a path, got '"
                << origin << "'\n";
      parsed.exit_code = 2;
      return parsed;
    }
  }
  parsed.options = options;
  return parsed;
}

}  // namespace server
