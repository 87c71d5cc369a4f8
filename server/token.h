// The daemon's bearer token (docs/http.md, "Tokens"; DESIGN.md §13): the one of --token-file, else a
// random one kept in a file beside the database (made at the first start, reused after), else none with
// --no-token. The check itself is the daemon's (server/daemon.cc): this fills DaemonOptions::token.
#pragma once

#include <string>

#include "base/result.h"
#include "server/options.h"

namespace server {

// Why a token cannot be had: a base::Error (base/error.h) whose `message` names the file and says what
// to do, with the code kUnsafe (the default token file is a symlink, not a regular file, someone else's, or
// open to others), kInvalidField (a token file holds no token: empty, too long, or with characters a
// header cannot carry) or kIoError (a token or header file cannot be created, read or written).

// The default token's files beside the database `db_path` (its extension replaced): for
// data/tensegrity.db, data/tensegrity.token (the token: 64 hex digits, then a newline) and
// data/tensegrity.header (`Authorization: Bearer TOKEN`, for `curl -H @data/tensegrity.header`).
struct DefaultTokenFiles {
  std::string token_path;
  std::string header_path;
};
DefaultTokenFiles DefaultTokenFilesOf(const std::string& db_path);

// The token of a --token-file: its text without trailing white space. Errors (kIo, kNotToken) when it
// cannot be read or holds nothing; warns (log) when group or others may read it, as before.
base::Result<std::string> ReadTokenFile(const std::string& path);

// The default token. When files.token_path does not exist, creates it (and its folder), mode 0600,
// holding 32 bytes of the kernel's CSPRNG (getrandom) as 64 hex digits: written to a temporary file
// (O_CREAT|O_EXCL) and hard-linked into place, which fails on any existing name and follows no symlink,
// so the name never shows a partial token. Otherwise reads it, and refuses (kUnsafe) a symlink, anything but
// a regular file, a file not owned by the effective user, or one whose mode lets group or others read or
// write it, and (kNotToken) a file that holds no token. Then writes files.header_path (mode 0600, atomically
// by rename) unless it already holds that header. Thread safety: none (files).
base::Result<std::string> LoadOrCreateDefaultToken(const DefaultTokenFiles& files);

// Fills options.token from the default files beside options.db_path, unless --token-file gave one or
// --no-token is set. main() calls it on rank 0 only: the evaluator ranks of docs/mpi.md serve no HTTP and
// must not make files on their nodes.
base::Result<base::Done> ResolveDefaultToken(DaemonOptions& options);

// True when options.token is the default one (neither --token-file nor --no-token): only that token
// is shown in the logged dashboard URL, as Jupyter shows only the token it generated.
bool UsesDefaultToken(const DaemonOptions& options);

// The dashboard's address to log: http://HOST:PORT/ (a wildcard host shown as 127.0.0.1, IPv6 in
// brackets), with #token=TOKEN when the token is the default one. A fragment never leaves the browser,
// so the token reaches no request line and no log but this one; the dashboard takes it from there.
std::string DashboardUrl(const DaemonOptions& options, int port);

}  // namespace server
