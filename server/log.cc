#include "server/log.h"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <memory>

namespace server {

namespace {

// A line's fields travel in its payload after this byte, as a JSON object; only the formatters below
// read them (a message's own copies of the byte are replaced before it is logged).
constexpr char kFieldsMark = '\x1f';

// The message and the fields of a payload (an empty object when it has none).
struct Split {
  std::string_view message;
  nlohmann::ordered_json fields = nlohmann::ordered_json::object();
};

Split SplitPayload(std::string_view payload) {
  const size_t mark = payload.rfind(kFieldsMark);
  if (mark == std::string_view::npos) return {payload};
  nlohmann::ordered_json fields =
      nlohmann::ordered_json::parse(payload.substr(mark + 1), nullptr, /*allow_exceptions=*/false);
  if (!fields.is_object()) return {payload};
  return {payload.substr(0, mark), std::move(fields)};
}

std::string Dump(const nlohmann::ordered_json& value) {
  return value.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

// The flag's name of a level (spdlog says "warning" and "critical").
const char* LevelName(spdlog::level::level_enum level) {
  switch (level) {
    case spdlog::level::trace:
      return "trace";
    case spdlog::level::debug:
      return "debug";
    case spdlog::level::info:
      return "info";
    case spdlog::level::warn:
      return "warn";
    case spdlog::level::err:
      return "error";
    case spdlog::level::critical:
      return "critical";
    default:
      return "off";
  }
}

// Whether a string value may stand unquoted after key=: not empty, no space, quote, '=', backslash or
// control byte.
bool IsPlain(const std::string& value) {
  return !value.empty() && std::none_of(value.begin(), value.end(), [](char c) {
    return static_cast<unsigned char>(c) <= ' ' || c == '"' || c == '=' || c == '\\';
  });
}

// Text lines: spdlog's default pattern, the fields as " key=value" after the message.
class TextFormatter final : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    const Split split = SplitPayload({msg.payload.data(), msg.payload.size()});
    std::string text(split.message);
    for (const auto& [key, value] : split.fields.items()) {
      text +=
          " " + key + "=" +
          (value.is_string() && IsPlain(value.get<std::string>()) ? value.get<std::string>() : Dump(value));
    }
    spdlog::details::log_msg line = msg;
    line.payload = text;
    pattern_.format(line, dest);
    // The colour sink reads the level's range from the message it passed.
    msg.color_range_start = line.color_range_start;
    msg.color_range_end = line.color_range_end;
  }
  std::unique_ptr<spdlog::formatter> clone() const override { return std::make_unique<TextFormatter>(); }

 private:
  spdlog::pattern_formatter pattern_;
};

// JSON lines: {"ts", "level", "logger", "msg", fields...}.
class JsonFormatter final : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    const Split split = SplitPayload({msg.payload.data(), msg.payload.size()});
    // RFC 3339 in UTC with milliseconds: 2026-12-21T16:29:35.127Z.
    const auto since_epoch = msg.time.time_since_epoch();
    const std::time_t seconds = std::chrono::duration_cast<std::chrono::seconds>(since_epoch).count();
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(since_epoch).count() % 1000;
    std::tm utc{};
    gmtime_r(&seconds, &utc);
    char ts[40];
    const size_t n = std::strftime(ts, sizeof ts, "%Y-%m-%dT%H:%M:%S", &utc);
    std::snprintf(ts + n, sizeof ts - n, ".%03dZ", static_cast<int>(ms));
    nlohmann::ordered_json line = {{"ts", ts},
                                   {"level", LevelName(msg.level)},
                                   {"logger", std::string(msg.logger_name.data(), msg.logger_name.size())},
                                   {"msg", std::string(split.message)}};
    for (const auto& [key, value] : split.fields.items()) {
      if (!line.contains(key)) line[key] = value;
    }
    const std::string text = Dump(line) + "\n";
    dest.append(text.data(), text.data() + text.size());
  }
  std::unique_ptr<spdlog::formatter> clone() const override { return std::make_unique<JsonFormatter>(); }
};

}  // namespace

void InstallLogger(const std::string& name, const std::string& format, const std::string& level) {
  std::shared_ptr<spdlog::logger> logger;
  if (format == "json") {
    logger = std::make_shared<spdlog::logger>(name, std::make_shared<spdlog::sinks::stderr_sink_mt>());
    logger->set_formatter(std::make_unique<JsonFormatter>());
  } else {
    logger = std::make_shared<spdlog::logger>(name, std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
    logger->set_formatter(std::make_unique<TextFormatter>());
  }
  logger->set_level(spdlog::level::from_str(level));  // "warn" and "error" are spdlog's short names
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(std::move(logger));
}

void LogInfoWithFields(std::string_view message, const nlohmann::ordered_json& fields) {
  if (!spdlog::default_logger_raw()->should_log(spdlog::level::info)) return;
  std::string text(message);
  std::replace(text.begin(), text.end(), kFieldsMark, ' ');
  spdlog::info("{}{}{}", text, kFieldsMark, Dump(fields));
}

}  // namespace server
