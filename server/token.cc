#include "server/token.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <utility>

namespace server {

namespace {

constexpr size_t kTokenBytes = 32;           // 256 bits from the CSPRNG, written as 64 hex digits
constexpr size_t kMaxTokenFileBytes = 4096;  // a token file longer than this is not a token file
constexpr const char* kHeaderPrefix = "Authorization: Bearer ";

base::Error Fail(base::ErrorCode code, std::string message) {
  return base::Error{code, "", std::move(message)};
}

base::Error IoError(const std::string& what, const std::string& path) {
  return Fail(base::ErrorCode::kIoError, "cannot " + what + " " + path + ": " + std::strerror(errno));
}

// Closes a file descriptor when it goes out of scope.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

// A file mode as chmod writes it ("644").
std::string Octal(unsigned mode) {
  std::string text;
  do {
    text.insert(text.begin(), static_cast<char>('0' + (mode & 7)));
    mode >>= 3;
  } while (mode != 0);
  return text;
}

// Drops trailing white space (a newline written by an editor or `echo`).
std::string TrimEnd(std::string text) {
  while (!text.empty() &&
         (text.back() == '\n' || text.back() == '\r' || text.back() == ' ' || text.back() == '\t'))
    text.pop_back();
  return text;
}

// Reads at most kMaxTokenFileBytes + 1 bytes of an open file.
base::Result<std::string> ReadAll(int fd, const std::string& path) {
  std::string text;
  std::array<char, 1024> buffer{};
  while (text.size() <= kMaxTokenFileBytes) {
    const ssize_t n = read(fd, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return IoError("read", path);
    if (n == 0) break;
    text.append(buffer.data(), static_cast<size_t>(n));
  }
  return text;
}

// Writes all of `text`, then fsyncs.
bool WriteAll(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return fsync(fd) == 0;
}

// A token a header line can carry: 1 to kMaxTokenFileBytes visible ASCII characters, no space.
bool IsTokenText(const std::string& token) {
  if (token.empty() || token.size() > kMaxTokenFileBytes) return false;
  for (const char c : token) {
    if (c <= ' ' || c > '~') return false;
  }
  return true;
}

// 32 bytes of getrandom(2) (the kernel's CSPRNG, blocking only until it is seeded at boot), as hex.
base::Result<std::string> NewToken() {
  std::array<unsigned char, kTokenBytes> bytes{};
  size_t filled = 0;
  while (filled < bytes.size()) {
    const ssize_t n = getrandom(bytes.data() + filled, bytes.size() - filled, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Fail(base::ErrorCode::kIoError, std::string("getrandom: ") + std::strerror(errno));
    filled += static_cast<size_t>(n);
  }
  constexpr const char* kHex = "0123456789abcdef";
  std::string token;
  for (const unsigned char byte : bytes) {
    token += kHex[byte >> 4];
    token += kHex[byte & 15];
  }
  return token;
}

// The mode, owner and type rules of the default token file, on the open file.
base::Result<base::Done> CheckPrivate(int fd, const std::string& path) {
  struct stat info {};
  if (fstat(fd, &info) != 0) return IoError("stat", path);
  const std::string remedy = "; delete " + path + " to have a new token made at the next start";
  if (!S_ISREG(info.st_mode)) return Fail(base::ErrorCode::kUnsafe, path + " is not a regular file" + remedy);
  if (info.st_uid != geteuid()) {
    return Fail(base::ErrorCode::kUnsafe, path + " is owned by uid " + std::to_string(info.st_uid) +
                                              ", not by the daemon's user (uid " + std::to_string(geteuid()) +
                                              ")" + remedy);
  }
  if ((info.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    return Fail(base::ErrorCode::kUnsafe, path + " may be read or written by group or others (mode " +
                                              Octal(info.st_mode & 0777) + "): chmod 600 it" + remedy);
  }
  return base::Done{};
}

// Opens the default token file without following a symlink, checks it, and reads its token.
base::Result<std::string> ReadDefaultToken(const std::string& path) {
  const Fd fd(open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK));
  if (fd.get() < 0 && errno == ELOOP) {
    return Fail(base::ErrorCode::kUnsafe,
                path + " is a symbolic link; the token file must be a file of its own: delete the link");
  }
  if (fd.get() < 0) return IoError("open", path);
  if (auto checked = CheckPrivate(fd.get(), path); !checked) return checked.error();
  BASE_TRY(text, ReadAll(fd.get(), path));
  std::string token = TrimEnd(std::move(text).value());
  if (!IsTokenText(token)) {
    return Fail(base::ErrorCode::kInvalidField,
                path + " holds no token (expected 1 to " + std::to_string(kMaxTokenFileBytes) +
                    " visible ASCII characters, no space); delete it to have a new "
                    "token made at the next start");
  }
  return token;
}

// A new file beside `path` (mkostemp: O_CREAT|O_EXCL, never an existing name or link) with mode 0600,
// holding `text`, fsynced; its name, for link() or rename() into place.
base::Result<std::string> WriteTemporary(const std::string& path, const std::string& text) {
  std::string temporary = path + ".XXXXXX";
  const Fd fd(mkostemp(temporary.data(), O_CLOEXEC));
  if (fd.get() < 0) return IoError("create a file beside", path);
  // mkostemp makes it 0600 whatever the umask; say so once more, as the file's whole point.
  if (fchmod(fd.get(), 0600) != 0 || !WriteAll(fd.get(), text)) {
    const base::Error error = IoError("write", temporary);
    unlink(temporary.c_str());
    return error;
  }
  return temporary;
}

// Creates the default token file, complete or not at all: the token is written to a temporary file
// that is then hard-linked to `path`, and link(2), like O_CREAT|O_EXCL|O_NOFOLLOW, fails on any existing
// name (a symlink included, which it never follows). So neither a kill -9 nor a second daemon starting
// at the same moment can see the name with a partial token. Returns "" when the name exists already
// (then read that file).
base::Result<std::string> CreateDefaultToken(const std::string& path) {
  BASE_TRY(token, NewToken());
  BASE_TRY(temporary, WriteTemporary(path, token.value() + "\n"));
  const int linked = link(temporary->c_str(), path.c_str());
  const int link_errno = errno;
  unlink(temporary->c_str());
  if (linked == 0) return token;
  errno = link_errno;
  if (errno == EEXIST) return std::string();
  return IoError("create", path);
}

// True when `path` is our own private regular file holding exactly `text`.
bool HoldsPrivately(const std::string& path, const std::string& text) {
  const Fd fd(open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK));
  if (fd.get() < 0 || !CheckPrivate(fd.get(), path)) return false;
  auto held = ReadAll(fd.get(), path);
  return held && held.value() == text;
}

// Writes `text` to `path` with mode 0600: a temporary file renamed over it, so the name never shows a
// partial file, and a symlink there is replaced, not followed.
base::Result<base::Done> WritePrivately(const std::string& path, const std::string& text) {
  BASE_TRY(temporary, WriteTemporary(path, text));
  if (rename(temporary->c_str(), path.c_str()) != 0) {
    const base::Error error = IoError("write", path);
    unlink(temporary->c_str());
    return error;
  }
  return base::Done{};
}

}  // namespace

DefaultTokenFiles DefaultTokenFilesOf(const std::string& db_path) {
  std::filesystem::path path(db_path);
  return {path.replace_extension(".token").string(), path.replace_extension(".header").string()};
}

base::Result<std::string> ReadTokenFile(const std::string& path) {
  const Fd fd(open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK));
  if (fd.get() < 0) return IoError("read", path);
  BASE_TRY(text, ReadAll(fd.get(), path));
  std::string token = TrimEnd(std::move(text).value());
  if (token.empty()) return Fail(base::ErrorCode::kInvalidField, "'" + path + "' holds no token");
  // A token others can read protects nothing (a warning only: mounted secrets are often 0444).
  struct stat info {};
  if (fstat(fd.get(), &info) == 0 && (info.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    spdlog::warn("--token-file {} is readable by group or others (mode {:o}); chmod 600 it", path,
                 info.st_mode & 0777);
  }
  return token;
}

base::Result<std::string> LoadOrCreateDefaultToken(const DefaultTokenFiles& files) {
  // The folder (the database's, which the daemon makes anyway).
  const std::filesystem::path folder = std::filesystem::path(files.token_path).parent_path();
  std::error_code ec;
  if (!folder.empty()) std::filesystem::create_directories(folder, ec);
  if (ec) {
    return Fail(base::ErrorCode::kIoError, "cannot create the folder " + folder.string() + " of " +
                                               files.token_path + ": " + ec.message());
  }

  // The token: made at the first start, read at every later one.
  std::string token;
  BASE_TRY(created, CreateDefaultToken(files.token_path));
  token = std::move(created).value();
  if (token.empty()) {
    BASE_TRY(read, ReadDefaultToken(files.token_path));
    token = std::move(read).value();
  } else {
    spdlog::info("made a new bearer token in {}", files.token_path);
  }

  // The header file for curl, rewritten only when it does not hold this token's header.
  const std::string header = kHeaderPrefix + token + "\n";
  if (!HoldsPrivately(files.header_path, header)) {
    if (auto written = WritePrivately(files.header_path, header); !written) return written.error();
  }
  return token;
}

base::Result<base::Done> ResolveDefaultToken(DaemonOptions& options) {
  if (!UsesDefaultToken(options)) return base::Done{};
  const DefaultTokenFiles files = DefaultTokenFilesOf(options.db_path);
  if (files.token_path == options.db_path || files.header_path == options.db_path) {
    return Fail(base::ErrorCode::kUnsafe,
                "--db " + options.db_path + ": the default token files would replace it; name it NAME.db");
  }
  BASE_TRY(token, LoadOrCreateDefaultToken(files));
  options.token = std::move(token).value();
  return base::Done{};
}

bool UsesDefaultToken(const DaemonOptions& options) {
  return !options.no_token && options.token_file.empty();
}

std::string DashboardUrl(const DaemonOptions& options, int port) {
  std::string host = options.host;
  if (host.empty() || host == "0.0.0.0" || host == "::") host = "127.0.0.1";
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  std::string url = "http://" + host + ":" + std::to_string(port) + "/";
  if (UsesDefaultToken(options) && !options.token.empty()) url += "#token=" + options.token;
  return url;
}

}  // namespace server
