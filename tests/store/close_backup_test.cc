// Tests of Store::Close (the database file stands alone after a clean stop) and Store::Backup (a
// consistent copy taken while generations commit).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "base/demand.h"
#include "store/store.h"
#include "tests/store/store_test_util.h"

namespace store {
namespace {

namespace fs = std::filesystem;
using testing::MakeCommit;
using testing::MakeJob;
using testing::Move;
using testing::OpenOrDie;
using testing::RawDb;
using testing::SizeOrZero;
using testing::TempDir;

// A running job of `store` with generations 1..generations committed; returns its id.
int64_t JobWithGenerations(Store& store, int64_t generations) {
  const int64_t job = store.CreateJob(MakeJob()).value().id;
  BASE_DEMAND(store.TransitionJob(job, Move({JobState::kQueued}, JobState::kRunning)).ok());
  for (int64_t g = 1; g <= generations; ++g) BASE_DEMAND(store.CommitGeneration(job, MakeCommit(g)).ok());
  return job;
}

// Whether the file list of `dir` holds a name starting with `prefix` (a leftover temporary file).
bool HasFileStartingWith(const std::string& dir, const std::string& prefix) {
  for (const fs::directory_entry& entry : fs::directory_iterator(dir)) {
    if (entry.path().filename().string().starts_with(prefix)) return true;
  }
  return false;
}

TEST(StoreCloseTest, TheDatabaseFileAloneHoldsEverythingAfterClose) {
  TempDir dir;
  const std::string path = dir.File("t.db");
  std::unique_ptr<Store> store = OpenOrDie(path);
  const int64_t job = JobWithGenerations(*store, 5);

  // While open, the commits sit in the WAL (synchronous=FULL appends there; nothing checkpoints 5 small
  // commits, the auto-checkpoint needs 1000 pages).
  EXPECT_GT(SizeOrZero(path + "-wal"), 0);

  ASSERT_TRUE(store->Close().ok());
  EXPECT_EQ(SizeOrZero(path + "-wal"), 0);

  // Only the .db travels: a copy in another folder, opened on its own, has the job and its generations.
  TempDir other;
  const std::string copy = other.File("copy.db");
  fs::copy_file(path, copy);
  RawDb raw(copy);
  EXPECT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
  EXPECT_EQ(raw.Int("SELECT count(*) FROM jobs WHERE id = " + std::to_string(job)), 1);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM generations WHERE job_id = " + std::to_string(job)), 5);
  EXPECT_EQ(raw.Int("SELECT generation FROM jobs WHERE id = " + std::to_string(job)), 5);
}

TEST(StoreCloseTest, EveryCallFailsAfterCloseAndCloseIsIdempotent) {
  TempDir dir;
  const std::string path = dir.File("t.db");
  std::unique_ptr<Store> store = OpenOrDie(path);
  const int64_t job = JobWithGenerations(*store, 2);
  ASSERT_TRUE(store->Close().ok());
  ASSERT_TRUE(store->Close().ok());

  // A job thread that outlives the daemon's stop can neither write nor read.
  Result<CommitOutcome> late = store->CommitGeneration(job, MakeCommit(3));
  ASSERT_FALSE(late.ok());
  EXPECT_EQ(late.error().code, base::ErrorCode::kIoError);
  EXPECT_EQ(store->GetJob(job).error().code, base::ErrorCode::kIoError);
  EXPECT_EQ(store->Settings().error().code, base::ErrorCode::kIoError);
  EXPECT_EQ(store->Backup(dir.File("b.db"), {dir.File("")}).error().code, base::ErrorCode::kIoError);

  // The file still holds generation 2 only.
  store.reset();
  RawDb raw(path);
  EXPECT_EQ(raw.Int("SELECT max(generation) FROM generations"), 2);
}

TEST(StoreCloseTest, AReaderStillLeasedAtCloseDoesNotKeepTheWalFull) {
  // A read running on another thread while Close runs: it finishes, Close waits for it in the checkpoint
  // (busy timeout) and the WAL ends empty.
  TempDir dir;
  const std::string path = dir.File("t.db");
  std::atomic<bool> reading{true};
  std::unique_ptr<Store> store = OpenOrDie(path);
  const int64_t job = JobWithGenerations(*store, 3);
  std::thread reader([&] {
    while (reading.load()) {
      if (!store->ListGenerations(job).ok()) break;  // closed
    }
  });
  std::this_thread::yield();
  Status closed = store->Close();
  reading = false;
  reader.join();
  ASSERT_TRUE(closed.ok()) << closed.error().message;
  EXPECT_EQ(SizeOrZero(path + "-wal"), 0);
}

TEST(StoreBackupTest, BackupIsACompleteSingleFile) {
  TempDir dir;
  std::unique_ptr<Store> store = OpenOrDie(dir.File("t.db"));
  const int64_t job = JobWithGenerations(*store, 4);

  const std::string target = dir.File("backup.db");
  Result<BackupInfo> backup = store->Backup(target, {dir.File("")});
  ASSERT_TRUE(backup.ok()) << backup.error().message;
  EXPECT_EQ(backup->path, target);
  EXPECT_EQ(backup->size_bytes, static_cast<int64_t>(fs::file_size(target)));
  EXPECT_FALSE(HasFileStartingWith(dir.File(""), std::string(kPartialBackupPrefix)));

  // A rollback-journal file: no -wal appears beside it, and it opens as the same data.
  RawDb raw(target);
  EXPECT_EQ(raw.Text("PRAGMA journal_mode"), "delete");
  EXPECT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
  EXPECT_EQ(raw.Int("SELECT count(*) FROM generations WHERE job_id = " + std::to_string(job)), 4);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), Store::LatestSchemaVersion());
}

TEST(StoreBackupTest, BackupsTakenWhileGenerationsCommitAreConsistent) {
  // A writer commits generations as fast as it can while backups are taken. Each backup is the state of
  // one commit: the job's progress equals its newest history row, the history is 1..g without a gap,
  // and the newest checkpoint is g's.
  TempDir dir;
  std::unique_ptr<Store> store = OpenOrDie(dir.File("t.db"));
  const int64_t job = JobWithGenerations(*store, 1);
  constexpr int64_t kGenerations = 200;
  std::thread writer([&] {
    for (int64_t g = 2; g <= kGenerations; ++g) BASE_DEMAND(store->CommitGeneration(job, MakeCommit(g)).ok());
  });
  std::vector<int64_t> seen;
  for (int i = 0; i < 8; ++i) {
    std::string name = std::to_string(i);
    name += ".db";
    const std::string target = dir.File(name);
    Result<BackupInfo> backup = store->Backup(target, {dir.File("")});
    ASSERT_TRUE(backup.ok()) << backup.error().message;
    RawDb raw(target);
    ASSERT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
    const std::string id = std::to_string(job);
    const int64_t progress = raw.Int("SELECT generation FROM jobs WHERE id = " + id);
    EXPECT_EQ(raw.Int("SELECT max(generation) FROM generations WHERE job_id = " + id), progress);
    EXPECT_EQ(raw.Int("SELECT count(*) FROM generations WHERE job_id = " + id), progress);
    EXPECT_EQ(raw.Int("SELECT max(generation) FROM checkpoints WHERE job_id = " + id), progress);
    seen.push_back(progress);
  }
  writer.join();
  // Backups follow each other in time, so what they hold never goes back.
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_LE(seen[i - 1], seen[i]);
}

TEST(StoreBackupTest, BadPathsAreRefusedNamingThePath) {
  TempDir dir;
  std::unique_ptr<Store> store = OpenOrDie(dir.File("t.db"));
  const std::string existing = dir.File("existing.db");
  std::ofstream(existing) << "keep me";
  for (const std::string& path :
       {std::string("relative.db"), std::string(""), dir.File("sub/../x.db"), dir.File("./x.db"),
        dir.File("x.txt"), dir.File("missing/x.db"), existing, dir.File("")}) {
    Result<BackupInfo> backup = store->Backup(path, {dir.File("")});
    ASSERT_FALSE(backup.ok()) << path;
    EXPECT_EQ(backup.error().code, base::ErrorCode::kInvalidField) << path;
    EXPECT_EQ(backup.error().field, "path") << path;
  }
  // The existing file is untouched and no temporary file is left.
  std::ifstream in(existing);
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "keep me");
  EXPECT_FALSE(HasFileStartingWith(dir.File(""), std::string(kPartialBackupPrefix)));
}

TEST(StoreBackupTest, BackupsStayInTheBackupFolderWithSymbolicLinksResolved) {
  // The backup folder is root/; outside/ is beside it. A symbolic link may lead within the folder, never
  // out of it, and is never the backup file itself.
  TempDir dir;
  std::unique_ptr<Store> store = OpenOrDie(dir.File("t.db"));
  JobWithGenerations(*store, 1);
  fs::create_directories(dir.File("root/sub"));
  fs::create_directories(dir.File("outside"));
  fs::create_directory_symlink(dir.File("outside"), dir.File("root/escape"));
  fs::create_directory_symlink(dir.File("root/sub"), dir.File("root/alias"));
  fs::create_symlink(dir.File("outside/target.db"), dir.File("root/dangling.db"));
  const BackupPolicy policy{dir.File("root")};

  for (const std::string& path :
       {dir.File("outside/x.db"), dir.File("x.db"), dir.File("root/escape/x.db"),
        dir.File("root/dangling.db"), std::string("/dev/shm/x.db"), std::string("/proc/self/x.db")}) {
    Result<BackupInfo> backup = store->Backup(path, policy);
    ASSERT_FALSE(backup.ok()) << path;
    EXPECT_EQ(backup.error().code, base::ErrorCode::kInvalidField) << path;
    EXPECT_EQ(backup.error().field, "path") << path;
  }
  EXPECT_TRUE(fs::is_empty(dir.File("outside")));
  EXPECT_FALSE(fs::exists(dir.File("x.db")));

  // Inside: the folder itself, a subfolder, and a subfolder through a link that stays inside.
  for (const std::string& path :
       {dir.File("root/a.db"), dir.File("root/sub/b.db"), dir.File("root/alias/c.db")}) {
    Result<BackupInfo> backup = store->Backup(path, policy);
    ASSERT_TRUE(backup.ok()) << path << ": " << backup.error().message;
    EXPECT_EQ(backup->path, path);
  }
  EXPECT_TRUE(fs::exists(dir.File("root/sub/c.db")));
  // Mode 0600: a copy of the database is as private as the database.
  EXPECT_EQ(fs::status(dir.File("root/a.db")).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_FALSE(HasFileStartingWith(dir.File("root"), std::string(kPartialBackupPrefix)));
}

TEST(StoreBackupTest, TooLittleFreeSpaceIsRefusedBeforeAnythingIsWritten) {
  // A reserve larger than any disk: the check fails before a byte is written.
  TempDir dir;
  std::unique_ptr<Store> store = OpenOrDie(dir.File("t.db"));
  JobWithGenerations(*store, 1);
  Result<BackupInfo> backup = store->Backup(dir.File("full.db"), {dir.File(""), int64_t{1} << 60});
  ASSERT_FALSE(backup.ok());
  EXPECT_EQ(backup.error().code, base::ErrorCode::kInsufficientSpace);
  EXPECT_EQ(backup.error().field, "path");
  EXPECT_NE(backup.error().message.find("bytes free"), std::string::npos) << backup.error().message;
  EXPECT_FALSE(fs::exists(dir.File("full.db")));
  EXPECT_FALSE(HasFileStartingWith(dir.File(""), std::string(kPartialBackupPrefix)));
  // Without the reserve, the same backup fits.
  EXPECT_TRUE(store->Backup(dir.File("full.db"), {dir.File("")}).ok());
}

TEST(StoreBackupTest, StaleTemporaryFilesAreRemovedAndNothingElse) {
  TempDir dir;
  const std::string folder = dir.File("backups");
  fs::create_directories(folder);
  auto touch = [&](const std::string& name) { std::ofstream(folder + "/" + name) << "x"; };
  // What killed backups leave: this version's temporary name and the older one, with their journals.
  const std::vector<std::string> stale = {".partial-backup-AbC123",     ".partial-backup-AbC123-journal",
                                          "study.db.partial-Zz9X01",    "study.db.partial-Zz9X01-journal",
                                          ".partial-backup-q1w2e3-wal", ".partial-backup-q1w2e3-shm"};
  for (const std::string& name : stale) touch(name);
  // Names that only look alike, a link and a folder with a temporary name, a link's target.
  const std::vector<std::string> kept = {
      "notes.txt", ".partial-backup-short",  ".partial-backup-ABCDEFG", "study.db.partial-abc",
      "study.db",  ".partial-backup-AbC12!", "x.partial-AbC123",        ".partial-backup-AbC123-journal.bak"};
  for (const std::string& name : kept) touch(name);
  std::ofstream(dir.File("precious")) << "keep";
  fs::create_symlink(dir.File("precious"), folder + "/.partial-backup-LINK01");
  fs::create_directory(folder + "/.partial-backup-DIR001");
  // A backup still copying holds its lock: its files stay.
  touch(".partial-backup-LIVE01");
  touch(".partial-backup-LIVE01-journal");
  const int live = open((folder + "/.partial-backup-LIVE01").c_str(), O_RDONLY | O_CLOEXEC);
  ASSERT_GE(live, 0);
  ASSERT_EQ(flock(live, LOCK_EX), 0);

  Result<std::vector<std::string>> removed = RemoveStaleBackupFiles(folder);
  close(live);
  ASSERT_TRUE(removed.ok()) << removed.error().message;
  std::vector<std::string> expected = stale;
  std::ranges::sort(expected);
  std::vector<std::string> got = *removed;
  std::ranges::sort(got);
  EXPECT_EQ(got, expected);
  for (const std::string& name : stale) EXPECT_FALSE(fs::exists(folder + "/" + name)) << name;
  for (const std::string& name : kept) EXPECT_TRUE(fs::exists(folder + "/" + name)) << name;
  EXPECT_TRUE(fs::is_symlink(folder + "/.partial-backup-LINK01"));
  EXPECT_TRUE(fs::exists(dir.File("precious")));
  EXPECT_TRUE(fs::is_directory(folder + "/.partial-backup-DIR001"));
  EXPECT_TRUE(fs::exists(folder + "/.partial-backup-LIVE01"));
  EXPECT_TRUE(fs::exists(folder + "/.partial-backup-LIVE01-journal"));
  EXPECT_EQ(RemoveStaleBackupFiles(dir.File("missing")).error().code, base::ErrorCode::kIoError);
}

}  // namespace
}  // namespace store
