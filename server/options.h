// Command-line options of tensegrityd (DESIGN.md §13).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace server {

class RemoteEvaluator;

// Everything the daemon is configured with. Defaults are DESIGN.md §13's. Thread safety: constant.
struct DaemonOptions {
  std::string db_path = "data/tensegrity.db";
  std::string host = "127.0.0.1";     // loopback by default
  int port = 8080;                    // 0: any free port (tests)
  int threads = 0;                    // evaluation threads; 0 = all cores
  int concurrent_jobs = 2;            // jobs running at once, sharing the evaluation pool
  std::string token;                  // empty: no authentication; read from --token-file
  size_t body_limit_bytes = 1 << 20;  // 1 MiB (DESIGN.md §11: 413 past it)
  int read_timeout_s = 10;
  int write_timeout_s = 10;
  int http_threads = 512;                    // most HTTP threads (one per open connection), started on demand
  int max_queued_jobs = 1000;                // queued jobs past which POST /v1/jobs answers 503
  std::vector<std::string> allowed_origins;  // --allow-origin: may change state, and get CORS headers
  bool insecure = false;                     // --insecure: allow a non-loopback --listen without a token
  std::string fault_spec;                    // hidden: store fault injection for anomaly tests ("" = none)
  // --mpi-watchdog-s: under mpirun, an evaluator rank that answers nothing (no result, no reply to a
  // ping) for this long makes /healthz degraded and interrupts the jobs waiting on it (docs/mpi.md);
  // 0 turns the watchdog off.
  double mpi_watchdog_s = 60.0;
  // Not a flag: under mpirun, rank 0's evaluator ranks (server/mpi.h, docs/mpi.md); null runs here.
  std::shared_ptr<RemoteEvaluator> remote;
};

// True for a loopback host: "localhost", 127.0.0.0/8 or ::1 (a wildcard such as 0.0.0.0 is not).
bool IsLoopbackHost(const std::string& host);

// Parses argv. On --help prints usage and returns exit code 0 in `exit_code`; on bad flags prints a message
// naming the flag and sets `exit_code` = 2. Reads the token file (trailing whitespace removed) and warns
// when group or others may read it. Refuses (exit 2) a non-loopback --listen without --token-file
// unless --insecure is given.
struct ParsedOptions {
  std::optional<DaemonOptions> options;
  int exit_code = 0;
};
ParsedOptions ParseDaemonOptions(int argc, char** argv);

}  // namespace server
