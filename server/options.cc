#include "server/options.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "server/log.h"
#include "server/token.h"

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

std::string BackupFolder(const DaemonOptions& options) {
  if (!options.backup_dir.empty()) return options.backup_dir;
  std::error_code ec;
  const std::filesystem::path db = std::filesystem::absolute(options.db_path, ec);
  return (ec ? std::filesystem::path(options.db_path) : db).parent_path().string();
}

ParsedOptions ParseDaemonOptions(int argc, char** argv) {
  DaemonOptions options;
  CLI::App app{"tensegrityd: optimisation jobs for a six-rod tensegrity robot, over HTTP"};
  app.set_version_flag("--version", "tensegrityd " TENSEGRITY_VERSION);
  std::string listen = options.host + ":" + std::to_string(options.port);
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
  // The token (server/token.h): --token-file, else the default file beside --db, else none (--no-token).
  CLI::Option* token_file_option =
      app.add_option(
             "--token-file", options.token_file,
             "file holding the bearer token (default: one made beside --db, e.g. data/tensegrity.token)")
          ->check(CLI::ExistingFile);
  app.add_flag("--no-token", options.no_token,
               "no bearer token: anyone who can connect may use the API (loopback only, unless --insecure)")
      ->excludes(token_file_option);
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
  app.add_option(
         "--allow-origin", options.allowed_origins,
         "a web origin (scheme://host[:port]) that may change state and gets CORS headers; repeatable")
      ->take_all();
  app.add_option("--allow-host", options.allowed_hosts,
                 "a Host name to serve besides IP literals, localhost and the --listen host (\"*\": any; "
                 "for a reverse proxy or a DNS name of this machine); repeatable")
      ->take_all();
  app.add_option("--max-heavy-requests", options.max_heavy_requests,
                 "heavy requests (trajectories, histories, populations, experiment summaries, backups) "
                 "served at once; more get 503 with Retry-After")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_flag("--insecure", options.insecure,
               "allow a non-loopback --listen with --no-token (unauthenticated)");
  // The store's limits: unfinished jobs, the database's size, where backups go (docs/store.md).
  app.add_option(
         "--max-unfinished-jobs,--max-queued-jobs", options.max_unfinished_jobs,
         "unfinished jobs (queued, running, paused, interrupted) past which requests that create jobs "
         "get 503 (--max-queued-jobs: its old name)")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option(
         "--max-store-mib", options.max_store_mib,
         "database size [MiB] past which requests that create jobs get 507 (running jobs go on); 0: no "
         "limit")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 30))
      ->capture_default_str();
  app.add_option("--backup-dir", options.backup_dir,
                 "the folder POST /v1/backup may write in (and below); default: the --db file's folder")
      ->check(CLI::ExistingDirectory);
  app.add_option("--backup-reserve-mib", options.backup_reserve_mib,
                 "free space [MiB] a backup must leave on its file system, beyond the database's size")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 30))
      ->capture_default_str();
  // The MPI watchdog (docs/mpi.md).
  app.add_option(
         "--mpi-watchdog-s", options.mpi_watchdog_s,
         "under mpirun: an evaluator rank silent this long makes /healthz degraded and interrupts its "
         "jobs (0: off)")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  // The log (server/log.h): its format and the lowest level written.
  app.add_option("--log-format", options.log_format,
                 "the log on stderr: text, or json (one object per line: ts, level, logger, msg and fields)")
      ->check(CLI::IsMember(kLogFormats))
      ->capture_default_str();
  app.add_option("--log-level", options.log_level,
                 "the lowest level logged: trace, debug, info (one access line per request), warn or error")
      ->check(CLI::IsMember(kLogLevels))
      ->capture_default_str();
  // Anomaly tests only: "write:N" fails the Nth store write after start-up (see store/ fault injection).
  app.add_option("--fault-injection", options.fault_spec)->group("");

  ParsedOptions parsed;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    parsed.exit_code = app.exit(e);
    return parsed;
  } catch (const CLI::CallForVersion& e) {
    parsed.exit_code = app.exit(e);  // prints the version on stdout, exit code 0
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
  if (!options.token_file.empty()) {
    auto token = ReadTokenFile(options.token_file);
    if (!token) {
      std::cerr << "tensegrityd: --token-file: " << token.error().message << "\n";
      parsed.exit_code = 2;
      return parsed;
    }
    options.token = std::move(token).value();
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
