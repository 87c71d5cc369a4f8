// Which values of a JSON document are seeds (DESIGN.md §3, docs/http.md "Seeds"), declared once for the
// daemon's replies (server/seeds.h: ?seeds=string) and the CLI's output (--seed-format string). A seed is
// an unsigned 64-bit integer, past the 2^53 that JavaScript numbers and jq 1.6 keep exactly; written as a
// string of its decimal digits, it reads back into any seed field of a request (base::DecimalUint64).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace base {

// The keys whose integer value is a seed, and those whose array holds seeds (an integer under one of
// these is a count: test.seeds, reevaluation.seeds).
inline constexpr std::array<std::string_view, 3> kSeedKeys = {"seed", "evaluation_seed", "layout_seed"};
inline constexpr std::array<std::string_view, 2> kSeedArrayKeys = {"seeds", "episode_seeds"};
// The user's own object, whatever its keys are called: never rewritten.
inline constexpr std::string_view kUserAttrsKey = "user_attrs";

inline bool IsSeedKey(std::string_view key) { return std::ranges::find(kSeedKeys, key) != kSeedKeys.end(); }
inline bool IsSeedArrayKey(std::string_view key) {
  return std::ranges::find(kSeedArrayKeys, key) != kSeedArrayKeys.end();
}

// Calls `visit` on every object in `root`, depth first with a stack of its own (no recursion), except
// inside a user_attrs object; `visit` may change an object's values but not its keys.
template <class Visit>
void ForEachObject(nlohmann::json& root, Visit visit) {
  std::vector<nlohmann::json*> stack = {&root};
  while (!stack.empty()) {
    nlohmann::json& node = *stack.back();
    stack.pop_back();
    if (node.is_object()) visit(node);
    if (node.is_array()) {
      for (nlohmann::json& item : node) stack.push_back(&item);
    } else if (node.is_object()) {
      for (auto& [key, child] : node.items()) {
        if (key != kUserAttrsKey && child.is_structured()) stack.push_back(&child);
      }
    }
  }
}

// Writes every seed in `value` as a string of its decimal digits: the integer values of the kSeedKeys,
// and the integer elements of arrays under the kSeedArrayKeys. Anything else stays as it is.
inline void WriteSeedsAsStrings(nlohmann::json& value) {
  const auto to_digits = [](nlohmann::json& v) {
    if (v.is_number_unsigned()) {
      v = std::to_string(v.get<uint64_t>());
    } else if (v.is_number_integer()) {
      v = std::to_string(v.get<int64_t>());
    }
  };
  ForEachObject(value, [&](nlohmann::json& object) {
    for (auto& [key, child] : object.items()) {
      if (IsSeedKey(key)) {
        to_digits(child);
      } else if (IsSeedArrayKey(key) && child.is_array()) {
        for (nlohmann::json& seed : child) to_digits(seed);
      }
    }
  });
}

}  // namespace base
