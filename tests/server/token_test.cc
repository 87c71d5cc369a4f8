// The default token's files (server/token.cc): made once with mode 0600 and reused, the header file kept
// in step, unsafe files refused and left alone, and the dashboard URL. A fresh temp folder each.
#include "server/token.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>
#include <vector>

namespace server {
namespace {

class TokenTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("tensegrity-token-test-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    files_ = DefaultTokenFilesOf((dir_ / "data" / "tensegrity.db").string());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  static std::string Read(const std::string& path) {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  static unsigned Mode(const std::string& path) {
    struct stat info {};
    EXPECT_EQ(lstat(path.c_str(), &info), 0) << path;
    return info.st_mode & 0777;
  }
  static void Write(const std::string& path, const std::string& text, unsigned mode) {
    std::ofstream(path) << text;
    std::filesystem::permissions(path, static_cast<std::filesystem::perms>(mode));
  }

  std::filesystem::path dir_;
  DefaultTokenFiles files_;
};

TEST_F(TokenTest, FilesSitBesideTheDatabase) {
  const DefaultTokenFiles files = DefaultTokenFilesOf("data/tensegrity.db");
  EXPECT_EQ(files.token_path, "data/tensegrity.token");
  EXPECT_EQ(files.header_path, "data/tensegrity.header");
  EXPECT_EQ(DefaultTokenFilesOf("/x/study").token_path, "/x/study.token");
}

TEST_F(TokenTest, FirstStartMakesAPrivateTokenAndHeaderThenReusesThem) {
  const mode_t umask_before = umask(022);
  auto first = LoadOrCreateDefaultToken(files_);
  umask(umask_before);
  ASSERT_TRUE(first.ok()) << first.error().message;
  // 32 bytes as hex: 64 digits.
  ASSERT_EQ(first->size(), 64u);
  EXPECT_EQ(first->find_first_not_of("0123456789abcdef"), std::string::npos) << *first;
  EXPECT_EQ(Read(files_.token_path), *first + "\n");
  EXPECT_EQ(Read(files_.header_path), "Authorization: Bearer " + *first + "\n");
  EXPECT_EQ(Mode(files_.token_path), 0600u);
  EXPECT_EQ(Mode(files_.header_path), 0600u);

  auto second = LoadOrCreateDefaultToken(files_);
  ASSERT_TRUE(second.ok()) << second.error().message;
  EXPECT_EQ(*second, *first);
}

TEST_F(TokenTest, TwoFreshFoldersGetDifferentTokens) {
  auto a = LoadOrCreateDefaultToken(DefaultTokenFilesOf((dir_ / "a" / "t.db").string()));
  auto b = LoadOrCreateDefaultToken(DefaultTokenFilesOf((dir_ / "b" / "t.db").string()));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NE(*a, *b);
}

TEST_F(TokenTest, ConcurrentFirstStartsAgreeOnOneToken) {
  // One creator links its complete file into place; every other start reads that file, never a
  // partial one, and no temporary file is left behind.
  std::vector<std::string> tokens(8);
  std::vector<std::string> errors(8);
  std::vector<std::thread> threads;
  for (size_t i = 0; i < tokens.size(); ++i) {
    threads.emplace_back([&, i] {
      auto token = LoadOrCreateDefaultToken(files_);
      if (token.ok()) tokens[i] = *token;
      if (!token.ok()) errors[i] = token.error().message;
    });
  }
  for (std::thread& t : threads) t.join();
  const std::string kept = Read(files_.token_path);
  for (size_t i = 0; i < tokens.size(); ++i) EXPECT_EQ(tokens[i] + "\n", kept) << errors[i];
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir_ / "data")) files += entry.exists();
  EXPECT_EQ(files, 2u);  // tensegrity.token and tensegrity.header
}

TEST_F(TokenTest, AStaleOrMissingHeaderFileIsWrittenAgain) {
  auto token = LoadOrCreateDefaultToken(files_);
  ASSERT_TRUE(token.ok());
  Write(files_.header_path, "Authorization: Bearer old\n", 0644);
  ASSERT_TRUE(LoadOrCreateDefaultToken(files_).ok());
  EXPECT_EQ(Read(files_.header_path), "Authorization: Bearer " + *token + "\n");
  EXPECT_EQ(Mode(files_.header_path), 0600u);
  std::filesystem::remove(files_.header_path);
  ASSERT_TRUE(LoadOrCreateDefaultToken(files_).ok());
  EXPECT_EQ(Read(files_.header_path), "Authorization: Bearer " + *token + "\n");
}

TEST_F(TokenTest, UnsafeTokenFilesAreRefusedAndLeftAlone) {
  std::filesystem::create_directories(dir_ / "data");
  const std::string good(64, 'a');
  struct Case {
    const char* what;
    std::function<void()> make;
    base::ErrorCode code;
    const char* says;
  };
  const std::string target = (dir_ / "target").string();
  const std::vector<Case> cases = {
      {"group-readable", [&] { Write(files_.token_path, good, 0640); }, base::ErrorCode::kUnsafe,
       "may be read or written by group or others (mode 640)"},
      {"others-writable", [&] { Write(files_.token_path, good, 0602); }, base::ErrorCode::kUnsafe,
       "(mode 602)"},
      {"symlink",
       [&] {
         Write(target, good, 0600);
         std::filesystem::create_symlink(target, files_.token_path);
       },
       base::ErrorCode::kUnsafe, "is a symbolic link"},
      {"dangling symlink", [&] { std::filesystem::create_symlink(dir_ / "nowhere", files_.token_path); },
       base::ErrorCode::kUnsafe, "is a symbolic link"},
      {"folder", [&] { std::filesystem::create_directory(files_.token_path); }, base::ErrorCode::kUnsafe,
       "is not a regular file"},
      {"empty", [&] { Write(files_.token_path, "\n", 0600); }, base::ErrorCode::kInvalidField,
       "holds no token"},
      {"a space", [&] { Write(files_.token_path, "a b\n", 0600); }, base::ErrorCode::kInvalidField,
       "holds no token"},
      {"too long", [&] { Write(files_.token_path, std::string(4097, 'a'), 0600); },
       base::ErrorCode::kInvalidField, "holds no token"},
  };
  for (const Case& c : cases) {
    std::filesystem::remove_all(files_.token_path);
    std::filesystem::remove_all(target);
    c.make();
    const auto before = std::filesystem::symlink_status(files_.token_path);
    auto token = LoadOrCreateDefaultToken(files_);
    ASSERT_FALSE(token.ok()) << c.what;
    EXPECT_EQ(token.error().code, c.code) << c.what;
    EXPECT_NE(token.error().message.find(files_.token_path), std::string::npos) << token.error().message;
    EXPECT_NE(token.error().message.find(c.says), std::string::npos)
        << c.what << ": " << token.error().message;
    const auto after = std::filesystem::symlink_status(files_.token_path);
    EXPECT_EQ(before.type(), after.type()) << c.what;
    EXPECT_EQ(before.permissions(), after.permissions()) << c.what;
    EXPECT_FALSE(std::filesystem::exists(dir_ / "nowhere")) << c.what;
  }
  // Another user's file (only root can make one).
  if (geteuid() == 0) {
    std::filesystem::remove_all(files_.token_path);
    Write(files_.token_path, good, 0600);
    ASSERT_EQ(chown(files_.token_path.c_str(), 65534, 65534), 0);
    auto token = LoadOrCreateDefaultToken(files_);
    ASSERT_FALSE(token.ok());
    EXPECT_NE(token.error().message.find("is owned by uid 65534"), std::string::npos)
        << token.error().message;
  }
}

TEST_F(TokenTest, ResolveFillsTheDefaultTokenOnlyWithoutFlags) {
  DaemonOptions options;
  options.db_path = (dir_ / "data" / "tensegrity.db").string();
  ASSERT_TRUE(ResolveDefaultToken(options).ok());
  EXPECT_EQ(options.token + "\n", Read(files_.token_path));
  EXPECT_TRUE(UsesDefaultToken(options));

  DaemonOptions none;
  none.db_path = (dir_ / "other" / "t.db").string();
  none.no_token = true;
  ASSERT_TRUE(ResolveDefaultToken(none).ok());
  EXPECT_TRUE(none.token.empty());
  EXPECT_FALSE(std::filesystem::exists(dir_ / "other"));

  DaemonOptions given;
  given.db_path = none.db_path;
  given.token_file = "given";
  given.token = "from-the-file";
  ASSERT_TRUE(ResolveDefaultToken(given).ok());
  EXPECT_EQ(given.token, "from-the-file");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "other"));

  // A database named like a token file would be overwritten: refused.
  DaemonOptions clash;
  clash.db_path = (dir_ / "x.token").string();
  auto refused = ResolveDefaultToken(clash);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("--db"), std::string::npos) << refused.error().message;
}

TEST_F(TokenTest, DashboardUrlCarriesOnlyTheDefaultTokenInItsFragment) {
  DaemonOptions options;
  options.token = "abc";
  EXPECT_EQ(DashboardUrl(options, 8080), "http://127.0.0.1:8080/#token=abc");
  options.host = "0.0.0.0";
  EXPECT_EQ(DashboardUrl(options, 1), "http://127.0.0.1:1/#token=abc");
  options.host = "::1";
  EXPECT_EQ(DashboardUrl(options, 2), "http://[::1]:2/#token=abc");
  options.host = "::";
  EXPECT_EQ(DashboardUrl(options, 3), "http://127.0.0.1:3/#token=abc");
  options.token_file = "mine";  // a token of the user's own is never logged
  EXPECT_EQ(DashboardUrl(options, 3), "http://127.0.0.1:3/");
  options.token_file.clear();
  options.token.clear();
  options.no_token = true;
  EXPECT_EQ(DashboardUrl(options, 3), "http://127.0.0.1:3/");
}

TEST_F(TokenTest, ATokenFileOfTheUsersOwnIsTrimmed) {
  std::filesystem::create_directories(dir_);
  const std::string path = (dir_ / "mine").string();
  Write(path, "s3cret \r\n\n", 0600);
  auto token = ReadTokenFile(path);
  ASSERT_TRUE(token.ok()) << token.error().message;
  EXPECT_EQ(*token, "s3cret");
  Write(path, " \n", 0600);
  auto empty = ReadTokenFile(path);
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.error().code, base::ErrorCode::kInvalidField);
  auto missing = ReadTokenFile((dir_ / "missing").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, base::ErrorCode::kIoError);
}

}  // namespace
}  // namespace server
