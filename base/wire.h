// How numbers go on the wire (DESIGN.md §12), written once for the history, the evaluation levels and
// the experiment summaries: the shortest text that reads back as the same double; a value that is not
// finite is null in JSON and an empty field in CSV; CSV text is quoted only when it must be (RFC 4180).
#pragma once

#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

namespace base {

// The shortest text that reads back as the same double ("0.1", "1e-05", "inf").
inline std::string ShortestNumber(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, x).ptr;
  return std::string(buffer, end);
}

// `x` as JSON, null when it is not finite (NaN: undefined, such as the sd of one value).
inline nlohmann::json FiniteOrNull(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json();
}

// A CSV number: the shortest exact text, empty when not finite.
inline std::string CsvNumber(double x) { return std::isfinite(x) ? ShortestNumber(x) : ""; }

// A CSV text field, quoted (with doubled quotes) when it holds a comma, a quote or a line break.
inline std::string CsvText(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

// A CSV field of a JSON value: numbers as above (integers as they are), booleans true/false, strings as
// text, anything else (null) empty.
inline std::string CsvCell(const nlohmann::json& value) {
  if (value.is_number_float()) return CsvNumber(value.get<double>());
  if (value.is_number() || value.is_boolean()) return value.dump();
  if (value.is_string()) return CsvText(value.get<std::string>());
  return "";
}

}  // namespace base
