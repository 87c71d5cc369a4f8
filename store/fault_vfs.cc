#include "store/fault_vfs.h"

#include <cstdio>
#include <string>
#include <utility>

namespace store::internal {
namespace {

// A file of the shim: SQLite's view (base, first), then the real VFS's file right after it.
struct FaultFile {
  sqlite3_file base;
  const FaultVfs* vfs;
  const char* name;  // valid until xClose (SQLite keeps the name it passed to xOpen)
  sqlite3_file* Real() { return reinterpret_cast<sqlite3_file*>(this + 1); }
};
static_assert(sizeof(FaultFile) % 8 == 0, "the real file after FaultFile must be 8-byte aligned");

FaultFile* Self(sqlite3_file* file) { return reinterpret_cast<FaultFile*>(file); }
sqlite3_file* Real(sqlite3_file* file) { return Self(file)->Real(); }

// The result code of an injected fault of `operation` (kNone: run it).
int Injected(sqlite3_file* file, const char* operation, int io_error) {
  FaultFile* self = Self(file);
  switch (self->vfs->Ask(operation, self->name != nullptr ? self->name : "")) {
    case InjectedFault::kNone:
      return SQLITE_OK;
    case InjectedFault::kIoError:
      return io_error;
    case InjectedFault::kDiskFull:
      return SQLITE_FULL;
  }
  return SQLITE_OK;
}

// --- io methods: forward, asking first for writes, syncs and truncates ---------------------------------

int Close(sqlite3_file* file) {
  sqlite3_file* real = Real(file);
  return real->pMethods != nullptr ? real->pMethods->xClose(real) : SQLITE_OK;
}
int Read(sqlite3_file* file, void* buffer, int amount, sqlite3_int64 offset) {
  return Real(file)->pMethods->xRead(Real(file), buffer, amount, offset);
}
int Write(sqlite3_file* file, const void* buffer, int amount, sqlite3_int64 offset) {
  if (int rc = Injected(file, "write", SQLITE_IOERR_WRITE); rc != SQLITE_OK) return rc;
  return Real(file)->pMethods->xWrite(Real(file), buffer, amount, offset);
}
int Truncate(sqlite3_file* file, sqlite3_int64 size) {
  if (int rc = Injected(file, "truncate", SQLITE_IOERR_TRUNCATE); rc != SQLITE_OK) return rc;
  return Real(file)->pMethods->xTruncate(Real(file), size);
}
int Sync(sqlite3_file* file, int flags) {
  if (int rc = Injected(file, "sync", SQLITE_IOERR_FSYNC); rc != SQLITE_OK) return rc;
  return Real(file)->pMethods->xSync(Real(file), flags);
}
int FileSize(sqlite3_file* file, sqlite3_int64* size) {
  return Real(file)->pMethods->xFileSize(Real(file), size);
}
int Lock(sqlite3_file* file, int level) { return Real(file)->pMethods->xLock(Real(file), level); }
int Unlock(sqlite3_file* file, int level) { return Real(file)->pMethods->xUnlock(Real(file), level); }
int CheckReservedLock(sqlite3_file* file, int* out) {
  return Real(file)->pMethods->xCheckReservedLock(Real(file), out);
}
int FileControl(sqlite3_file* file, int op, void* arg) {
  return Real(file)->pMethods->xFileControl(Real(file), op, arg);
}
int SectorSize(sqlite3_file* file) { return Real(file)->pMethods->xSectorSize(Real(file)); }
int DeviceCharacteristics(sqlite3_file* file) {
  return Real(file)->pMethods->xDeviceCharacteristics(Real(file));
}
int ShmMap(sqlite3_file* file, int page, int page_size, int extend, void volatile** out) {
  return Real(file)->pMethods->xShmMap(Real(file), page, page_size, extend, out);
}
int ShmLock(sqlite3_file* file, int offset, int n, int flags) {
  return Real(file)->pMethods->xShmLock(Real(file), offset, n, flags);
}
void ShmBarrier(sqlite3_file* file) { Real(file)->pMethods->xShmBarrier(Real(file)); }
int ShmUnmap(sqlite3_file* file, int delete_flag) {
  return Real(file)->pMethods->xShmUnmap(Real(file), delete_flag);
}
int Fetch(sqlite3_file* file, sqlite3_int64 offset, int amount, void** out) {
  return Real(file)->pMethods->xFetch(Real(file), offset, amount, out);
}
int Unfetch(sqlite3_file* file, sqlite3_int64 offset, void* page) {
  return Real(file)->pMethods->xUnfetch(Real(file), offset, page);
}

constexpr sqlite3_io_methods kIoMethods = {
    3,
    Close,
    Read,
    Write,
    Truncate,
    Sync,
    FileSize,
    Lock,
    Unlock,
    CheckReservedLock,
    FileControl,
    SectorSize,
    DeviceCharacteristics,
    ShmMap,
    ShmLock,
    ShmBarrier,
    ShmUnmap,
    Fetch,
    Unfetch,
};

// --- vfs methods: forward to the real VFS; xOpen wraps the file ---------------------------------------

sqlite3_vfs* RealVfs(sqlite3_vfs* vfs) { return static_cast<FaultVfs*>(vfs->pAppData)->real(); }

int Open(sqlite3_vfs* vfs, const char* name, sqlite3_file* file, int flags, int* out_flags) {
  FaultFile* self = Self(file);
  self->base.pMethods = nullptr;
  self->vfs = static_cast<FaultVfs*>(vfs->pAppData);
  self->name = name;
  sqlite3_file* real = self->Real();
  real->pMethods = nullptr;
  const int rc = RealVfs(vfs)->xOpen(RealVfs(vfs), name, real, flags, out_flags);
  // SQLite calls xClose exactly when pMethods is set, so set it exactly when the real file needs closing.
  if (real->pMethods != nullptr) self->base.pMethods = &kIoMethods;
  return rc;
}
int Delete(sqlite3_vfs* vfs, const char* name, int sync_dir) {
  return RealVfs(vfs)->xDelete(RealVfs(vfs), name, sync_dir);
}
int Access(sqlite3_vfs* vfs, const char* name, int flags, int* out) {
  return RealVfs(vfs)->xAccess(RealVfs(vfs), name, flags, out);
}
int FullPathname(sqlite3_vfs* vfs, const char* name, int size, char* out) {
  return RealVfs(vfs)->xFullPathname(RealVfs(vfs), name, size, out);
}
void* DlOpen(sqlite3_vfs* vfs, const char* name) { return RealVfs(vfs)->xDlOpen(RealVfs(vfs), name); }
void DlError(sqlite3_vfs* vfs, int size, char* out) { RealVfs(vfs)->xDlError(RealVfs(vfs), size, out); }
void (*DlSym(sqlite3_vfs* vfs, void* handle, const char* symbol))(void) {
  return RealVfs(vfs)->xDlSym(RealVfs(vfs), handle, symbol);
}
void DlClose(sqlite3_vfs* vfs, void* handle) { RealVfs(vfs)->xDlClose(RealVfs(vfs), handle); }
int Randomness(sqlite3_vfs* vfs, int size, char* out) {
  return RealVfs(vfs)->xRandomness(RealVfs(vfs), size, out);
}
int Sleep(sqlite3_vfs* vfs, int microseconds) { return RealVfs(vfs)->xSleep(RealVfs(vfs), microseconds); }
int CurrentTime(sqlite3_vfs* vfs, double* out) { return RealVfs(vfs)->xCurrentTime(RealVfs(vfs), out); }
int GetLastError(sqlite3_vfs* vfs, int size, char* out) {
  return RealVfs(vfs)->xGetLastError(RealVfs(vfs), size, out);
}
int CurrentTimeInt64(sqlite3_vfs* vfs, sqlite3_int64* out) {
  return RealVfs(vfs)->xCurrentTimeInt64(RealVfs(vfs), out);
}

}  // namespace

FaultVfs::FaultVfs(FileFaultHook hook) : hook_(std::move(hook)) {}

Result<std::unique_ptr<FaultVfs>> FaultVfs::Register(FileFaultHook hook) {
  auto shim = std::unique_ptr<FaultVfs>(new FaultVfs(std::move(hook)));
  shim->real_ = sqlite3_vfs_find(nullptr);
  if (shim->real_ == nullptr) return Error{ErrorCode::kInternal, "", "SQLite has no default VFS"};

  // A name unique in the process: the shim's address.
  char name[64];
  std::snprintf(name, sizeof name, "tensegrity-fault-%p", static_cast<void*>(shim.get()));
  shim->name_ = name;

  sqlite3_vfs& vfs = shim->vfs_;
  vfs.iVersion = 2;
  vfs.szOsFile = static_cast<int>(sizeof(FaultFile)) + shim->real_->szOsFile;
  vfs.mxPathname = shim->real_->mxPathname;
  vfs.zName = shim->name_.c_str();
  vfs.pAppData = shim.get();
  vfs.xOpen = Open;
  vfs.xDelete = Delete;
  vfs.xAccess = Access;
  vfs.xFullPathname = FullPathname;
  vfs.xDlOpen = DlOpen;
  vfs.xDlError = DlError;
  vfs.xDlSym = DlSym;
  vfs.xDlClose = DlClose;
  vfs.xRandomness = Randomness;
  vfs.xSleep = Sleep;
  vfs.xCurrentTime = CurrentTime;
  vfs.xGetLastError = GetLastError;
  vfs.xCurrentTimeInt64 = CurrentTimeInt64;
  if (const int rc = sqlite3_vfs_register(&vfs, /*makeDflt=*/0); rc != SQLITE_OK) {
    return Error{ErrorCode::kInternal, "",
                 std::string("cannot register the fault VFS: ") + sqlite3_errstr(rc)};
  }
  return shim;
}

FaultVfs::~FaultVfs() { sqlite3_vfs_unregister(&vfs_); }

InjectedFault FaultVfs::Ask(const char* operation, const char* file_name) const {
  if (!hook_) return InjectedFault::kNone;
  std::string what = operation;
  what += " ";
  what += file_name;
  return hook_(what);
}

}  // namespace store::internal
