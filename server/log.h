// The daemon's log (docs/operations.md, "Logs"): one logger on stderr, in text or JSON lines, at a
// level; and log lines that carry named fields (the access log), which JSON keeps as members and text
// writes as key=value after the message.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace server {

// The values of --log-format and --log-level, in the order docs list them.
inline const std::vector<std::string> kLogFormats = {"text", "json"};
inline const std::vector<std::string> kLogLevels = {"trace", "debug", "info", "warn", "error"};

// Makes the process's default logger a logger `name` on stderr: `format` "text" ("[ts] [name] [level]
// message", coloured on a terminal) or "json" (one object per line: ts (RFC 3339, UTC, milliseconds),
// level, logger, msg, then the line's fields); lines below `level` are dropped. Precondition: `format`
// is one of kLogFormats and `level` one of kLogLevels (options.cc checks them).
void InstallLogger(const std::string& name, const std::string& format, const std::string& level);

// Logs `message` at info with `fields` (a JSON object of scalars, in the order they are written): JSON lines
// add them as members (never replacing ts, level, logger or msg), text lines as " key=value" (a string with
// spaces or quotes JSON-quoted).
void LogInfoWithFields(std::string_view message, const nlohmann::ordered_json& fields);

}  // namespace server
