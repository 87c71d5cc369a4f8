// Bounded JSON reading: the one parser of every JSON text that comes from outside a process (request
// bodies and JSON query parameters, stored specs, states and records read back from SQLite, MPI task
// messages, the CLI's files and arguments). It refuses nesting deeper than kMaxJsonDepth while parsing,
// through nlohmann's SAX interface, so that no deep document is ever built: every recursion over a parsed
// document (copying, comparing, dumping, the spec readers) is then bounded by kMaxJsonDepth levels.
#pragma once

#include <cstddef>
#include <cstdint>
#include <exception>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "base/result.h"

namespace base {

// The deepest nesting of objects and arrays accepted: a document of depth 64 ({"a": 1} has depth 1,
// [[1]] depth 2) reads, one of depth 65 is refused. The deepest document the project itself writes
// (a job spec, an optimiser state, a policy, an experiment) has depth 6.
inline constexpr size_t kMaxJsonDepth = 64;

// Why a text did not read as JSON: bad syntax (or bytes after the document), or nesting past
// kMaxJsonDepth. `offset` is the byte where a syntax error was met (0 for kTooDeep); `message` says what
// is wrong, for people, without the parser's internals, as a predicate ("is not valid JSON (at byte 12)").
struct JsonError {
  enum class Kind { kSyntax, kTooDeep };
  Kind kind = Kind::kSyntax;
  size_t offset = 0;
  std::string message;
};

namespace internal {

// A SAX handler that builds the document as nlohmann's own DOM parser does, but stops (returns false)
// at the first object or array that would open level kMaxJsonDepth + 1. Thread safety: none.
class BoundedJsonBuilder {
 public:
  using json = nlohmann::json;

  explicit BoundedJsonBuilder(json& root) : root_(root) {}

  bool null() { return Put(nullptr); }
  bool boolean(bool value) { return Put(value); }
  bool number_integer(json::number_integer_t value) { return Put(value); }
  bool number_unsigned(json::number_unsigned_t value) { return Put(value); }
  bool number_float(json::number_float_t value, const json::string_t&) { return Put(value); }
  bool string(json::string_t& value) { return Put(std::move(value)); }
  bool binary(json::binary_t& value) { return Put(json::binary(std::move(value))); }
  bool start_object(std::size_t) { return Open(json::value_t::object); }
  bool key(json::string_t& key) {
    // A repeated key keeps its last value, as nlohmann's DOM parser does.
    element_ = &(*open_.back())[key];
    return true;
  }
  bool end_object() { return Close(); }
  bool start_array(std::size_t) { return Open(json::value_t::array); }
  bool end_array() { return Close(); }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::json::exception&) {
    error_ = JsonError{JsonError::Kind::kSyntax, position > 0 ? position - 1 : 0, ""};
    return false;
  }

  // Whether reading stopped at the depth bound; the syntax error met otherwise.
  bool too_deep() const { return too_deep_; }
  const JsonError& error() const { return error_; }

 private:
  template <class V>
  json* Place(V&& value) {
    if (open_.empty()) {
      root_ = json(std::forward<V>(value));
      return &root_;
    }
    json& parent = *open_.back();
    if (parent.is_array()) {
      parent.emplace_back(std::forward<V>(value));
      return &parent.back();
    }
    *element_ = json(std::forward<V>(value));
    return element_;
  }
  template <class V>
  bool Put(V&& value) {
    Place(std::forward<V>(value));
    return true;
  }
  bool Open(json::value_t type) {
    if (open_.size() >= kMaxJsonDepth) {
      too_deep_ = true;
      error_.kind = JsonError::Kind::kTooDeep;
      return false;
    }
    open_.push_back(Place(type));
    return true;
  }
  bool Close() {
    open_.pop_back();
    return true;
  }

  json& root_;
  std::vector<json*> open_;  // the objects and arrays not yet closed, outermost first
  json* element_ = nullptr;  // where the value after the last key goes
  bool too_deep_ = false;
  JsonError error_;
};

// Reads `input` in `format` with the bounded builder; `format_name` ("JSON") and `containers` ("objects
// and arrays") word the errors.
inline Result<nlohmann::json, JsonError> ParseBounded(std::string_view input,
                                                      nlohmann::json::input_format_t format,
                                                      const char* format_name, const char* containers) {
  nlohmann::json root;
  BoundedJsonBuilder builder(root);
  bool ok = false;
  try {
    ok = nlohmann::json::sax_parse(input, &builder, format, /*strict=*/true);
  } catch (const nlohmann::json::exception&) {
    ok = false;
  }
  if (ok) return root;
  JsonError error = builder.error();
  error.message =
      builder.too_deep()
          ? "nests deeper than " + std::to_string(kMaxJsonDepth) + " levels of " + containers
          : std::string("is not valid ") + format_name + " (at byte " + std::to_string(error.offset) + ")";
  return error;
}

}  // namespace internal

// Reads `text` as one JSON document (RFC 8259; nothing but whitespace after it), refusing nesting deeper
// than kMaxJsonDepth as soon as it is met. Errors: kTooDeep ("nests deeper than 64 levels of objects and
// arrays"), kSyntax ("is not valid JSON (at byte N)"). Never throws (but std::bad_alloc).
// Thread safety: constant.
inline Result<nlohmann::json, JsonError> ParseJson(std::string_view text) {
  return internal::ParseBounded(text, nlohmann::json::input_format_t::json, "JSON", "objects and arrays");
}

// The same for a MessagePack document (the store's checkpoints): kTooDeep "nests deeper than 64 levels of
// maps and arrays", kSyntax "is not valid MessagePack (at byte N)".
inline Result<nlohmann::json, JsonError> ParseMessagePack(std::string_view bytes) {
  return internal::ParseBounded(bytes, nlohmann::json::input_format_t::msgpack, "MessagePack",
                                "maps and arrays");
}

}  // namespace base
