// Shared by the libFuzzer harnesses: the fuzzer's bytes as a JSON document, as the daemon decodes a
// request body (base::ParseJson: not JSON, or nested deeper than base::kMaxJsonDepth, means nothing to
// decode). A property of the decoder that does not hold is a BASE_DEMAND (base/demand.h): it aborts, a
// crash the fuzzer reports.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <utility>

#include "base/json.h"

namespace fuzz {

// The input as JSON, absent when it does not parse or nests too deep.
inline std::optional<nlohmann::json> ParseInput(const uint8_t* data, size_t size) {
  auto value = base::ParseJson(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!value) return std::nullopt;
  return std::move(value).value();
}

}  // namespace fuzz
