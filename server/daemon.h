// tensegrityd as an object: the store, the runner, the metrics and the HTTP server wired together, so
// that main() and in-process tests start the same thing.
#pragma once

#include <memory>
#include <string>

#include "base/result.h"
#include "server/options.h"

namespace server {

class DaemonImpl;

// Why the daemon cannot start: a base::Error whose message says what failed, for the log, with the code
// kInvalidField (an option is malformed: main exits with 2, as for a usage error) or kIoError (the
// database folder or file cannot be created or opened, or the listening socket cannot be bound).

// Thread safety: Stop() may be called from any thread; the rest from the owning thread.
class Daemon {
 public:
  // Creates the database folder, opens the store (running migrations), recovers interrupted jobs and
  // binds the listening socket (options.port 0: any free port). The error says what failed.
  static base::Result<std::unique_ptr<Daemon>> Create(const DaemonOptions& options);
  ~Daemon();

  // The bound port.
  int port() const;

  // Starts the runner and serves HTTP until Stop(); returns false if the server failed.
  bool Serve();

  // Stops serving (the listening socket closes at once) and asks running jobs to stop at their next
  // safe point, waiting at most `grace_ms` for them. Jobs still running stay `running` in the store
  // with their last checkpoint and resume at the next start.
  void Stop(int grace_ms = 1000);

 private:
  explicit Daemon(std::unique_ptr<DaemonImpl> impl);
  std::unique_ptr<DaemonImpl> impl_;
};

}  // namespace server
