// Shared by the libFuzzer harnesses: the fuzzer's bytes as a JSON document, as the daemon decodes a
// request body (nlohmann parse without exceptions; not JSON means nothing to decode), and a check that
// aborts (a crash the fuzzer reports) when a property of the decoder does not hold.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>

#include "base/demand.h"

namespace fuzz {

// The input as JSON, absent when it does not parse.
inline std::optional<nlohmann::json> ParseInput(const uint8_t* data, size_t size) {
  nlohmann::json value = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) return std::nullopt;
  return value;
}

}  // namespace fuzz

// Aborts with file, line and the failed property when `cond` is false (a crash the fuzzer reports).
#define FUZZ_CHECK(cond) BASE_DEMAND(cond)
