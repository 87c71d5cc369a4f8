// A SQLite VFS shim for fault-injection tests (internal to store/): it forwards everything to the
// default VFS, but asks a hook before each write, sync and truncate of a file and fails that call as a
// failing disk would (SQLITE_IOERR_WRITE / _FSYNC / _TRUNCATE, or SQLITE_FULL).
#pragma once

#include <sqlite3.h>

#include <memory>
#include <string>

#include "store/error.h"
#include "store/store.h"

namespace store::internal {

// One registered shim VFS, with a unique name; unregistered on destruction. It must outlive every
// connection opened with it.
class FaultVfs {
 public:
  // Registers a shim over the default VFS that consults `hook`. "internal" when SQLite refuses.
  static Result<std::unique_ptr<FaultVfs>> Register(FileFaultHook hook);
  ~FaultVfs();
  FaultVfs(const FaultVfs&) = delete;
  FaultVfs& operator=(const FaultVfs&) = delete;

  // The name to pass to sqlite3_open_v2.
  const char* name() const { return name_.c_str(); }

  // The hook's verdict on `operation` of file `file_name` ("write", "sync", "truncate").
  InjectedFault Ask(const char* operation, const char* file_name) const;

  sqlite3_vfs* real() const { return real_; }

 private:
  explicit FaultVfs(FileFaultHook hook);

  FileFaultHook hook_;
  std::string name_;
  sqlite3_vfs* real_ = nullptr;
  sqlite3_vfs vfs_{};
};

}  // namespace store::internal
