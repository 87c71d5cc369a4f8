// Command-line options of tensegrityd (DESIGN.md §13).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace jobs {
class RemoteEvaluator;
}

namespace server {

// Everything the daemon is configured with. Defaults are DESIGN.md §13's. Thread safety: constant.
struct DaemonOptions {
  std::string db_path = "data/tensegrity.db";
  std::string host = "127.0.0.1";     // loopback by default
  int port = 8080;                    // 0: any free port (tests)
  int threads = 0;                    // evaluation threads; 0 = all cores
  int concurrent_jobs = 2;            // jobs running at once, sharing the episode pool
  size_t body_limit_bytes = 1 << 20;  // 1 MiB (DESIGN.md §11: 413 past it)
  int read_timeout_s = 10;
  int write_timeout_s = 10;
  int http_threads = 512;                    // most HTTP threads (one per open connection), started on demand
  std::vector<std::string> allowed_origins;  // --allow-origin: may change state, and get CORS headers
  std::vector<std::string> allowed_hosts;    // --allow-host: Host names served besides IP literals, localhost
                                             // and the --listen host ("*": any)
  int max_heavy_requests = 2;                // heavy requests (routes declared heavy) at once; more get 503
  bool insecure = false;                     // --insecure: allow a non-loopback --listen with --no-token
  // The bearer token (server/token.h, docs/http.md "Tokens"): that of --token-file, else (unless
  // --no-token) the default one kept beside the database, filled by ResolveDefaultToken on rank 0.
  std::string token;       // empty: no authentication
  std::string token_file;  // --token-file as given ("": none)
  bool no_token = false;   // --no-token: no token at all (a non-loopback --listen then needs --insecure)
  // The store's limits (docs/store.md, docs/jobs.md "Admission").
  int max_unfinished_jobs = 1000;   // --max-unfinished-jobs (old name --max-queued-jobs): 503 past it
  int64_t max_store_mib = 10240;    // --max-store-mib: job-creating requests get 507 past it; 0: none
  std::string backup_dir;           // --backup-dir: where backups may go; "" = the --db file's folder
  int64_t backup_reserve_mib = 64;  // --backup-reserve-mib: free space a backup must leave [MiB]
  std::string fault_spec;           // hidden: store fault injection for anomaly tests ("" = none)
  // --mpi-watchdog-s: under mpirun, an evaluator rank that answers nothing (no result, no reply to a
  // ping) for this long makes /healthz degraded and interrupts the jobs waiting on it (docs/mpi.md);
  // 0 turns the watchdog off.
  double mpi_watchdog_s = 60.0;
  // The log on stderr (server/log.h, docs/operations.md): --log-format text|json, --log-level
  // trace|debug|info|warn|error.
  std::string log_format = "text";
  std::string log_level = "info";
  // Not a flag: under mpirun, rank 0's evaluator ranks (server/mpi.h, docs/mpi.md); null runs here.
  std::shared_ptr<jobs::RemoteEvaluator> remote;
};

// The folder backups go to: --backup-dir, else the folder of the --db file (made absolute).
std::string BackupFolder(const DaemonOptions& options);

// Parses argv. On --help prints usage and returns exit code 0 in `exit_code`; on bad flags prints a message
// naming the flag and sets `exit_code` = 2. Reads --token-file (server/token.h: ReadTokenFile); the
// default token is not made here (ResolveDefaultToken). Refuses (exit 2) --no-token with --token-file.
// (A --listen that binds a non-loopback address without a token, i.e. with --no-token and without
// --insecure, is refused by Daemon::Create, on the address actually bound.)
struct ParsedOptions {
  std::optional<DaemonOptions> options;
  int exit_code = 0;
};
ParsedOptions ParseDaemonOptions(int argc, char** argv);

}  // namespace server
