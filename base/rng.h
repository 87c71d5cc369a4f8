// Seeded, portable randomness for every module: a xoshiro256** generator (Blackman & Vigna 2018) seeded
// by SplitMix64, with our own uniform, integer and normal transforms (never std::*_distribution, whose
// outputs differ between standard libraries), and the seed mixer the modules derive their streams with.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "base/demand.h"
#include "base/result.h"

namespace base {

inline constexpr uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ULL;

// The SplitMix64 output function applied to x + golden gamma: a bijective 64-bit mixer with
// Mix64(0) != 0. Pure.
inline uint64_t Mix64(uint64_t x) {
  uint64_t z = x + kGoldenGamma;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// A derived seed: a hash of (domain, seed, index) where `domain` is a constant naming the use. Each input
// passes through a full bijective mix before the next is folded in, so swapping inputs between positions
// gives unrelated outputs, and distinct domains give unrelated streams. Pure.
inline uint64_t DerivedSeed(uint64_t domain, uint64_t seed, uint64_t index) {
  return Mix64(Mix64(Mix64(domain) ^ seed) ^ index);
}

// A xoshiro256** generator. Its whole state is four 64-bit words. A default-constructed Rng is unseeded
// (all-zero state, which xoshiro cannot leave) and aborts when used: every generator is seeded
// explicitly. Thread safety: none (one generator per evaluation or per algorithm).
class Rng {
 public:
  // An unseeded generator (only a placeholder to be assigned or loaded; using it aborts).
  Rng() = default;
  // A generator whose state is four SplitMix64 outputs starting from `seed`. SplitMix64 outputs of
  // consecutive counters are distinct, so at most one word is zero: never the all-zero fixed point.
  explicit Rng(uint64_t seed) {
    for (auto& word : s_) {
      word = Mix64(seed);
      seed += kGoldenGamma;
    }
  }
  // A generator with the given state words (as returned by state()). Precondition: not all zero.
  static Rng FromState(const std::array<uint64_t, 4>& words) {
    Rng rng;
    rng.s_ = words;
    BASE_DEMAND(rng.seeded());
    return rng;
  }

  // The next 64 random bits. Precondition: seeded.
  uint64_t Next() {
    BASE_DEMAND(seeded());
    const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  // A uniform double in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  // A uniform double in [lo, hi) (lo + (hi - lo) * Uniform()).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // A uniform integer in [0, n) without modulo bias (rejection sampling). Precondition: n >= 1.
  uint64_t UniformInt(uint64_t n) {
    BASE_DEMAND(n >= 1);
    // Accept only draws below the largest multiple of n, so every residue is equally likely.
    const uint64_t max = std::numeric_limits<uint64_t>::max();
    const uint64_t limit = max - (max % n + 1) % n;
    uint64_t x = Next();
    while (x > limit) x = Next();
    return x % n;
  }
  // Puts `items` in a uniformly random order (Fisher-Yates, from the back), drawing items.size() - 1
  // integers.
  template <class T>
  void Shuffle(std::vector<T>& items) {
    for (size_t i = items.size(); i > 1; --i) std::swap(items[i - 1], items[UniformInt(i)]);
  }
  // A standard normal sample by the Marsaglia polar method; the spare value is discarded, so the state
  // stays the four words.
  double Normal() {
    double u = 0.0, v = 0.0, s = 0.0;
    do {
      u = 2.0 * Uniform() - 1.0;
      v = 2.0 * Uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    return u * std::sqrt(-2.0 * std::log(s) / s);
  }

  // The four state words (all zero when unseeded).
  const std::array<uint64_t, 4>& state() const { return s_; }
  // Whether the generator was seeded or loaded from a valid state.
  bool seeded() const { return s_[0] != 0 || s_[1] != 0 || s_[2] != 0 || s_[3] != 0; }

  friend bool operator==(const Rng& a, const Rng& b) { return a.s_ == b.s_; }

 private:
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<uint64_t, 4> s_{};
};

// The JSON of a generator: {"xoshiro256ss": [w0, w1, w2, w3]} with unsigned 64-bit words (how saved
// optimiser states keep it).
inline void to_json(nlohmann::json& j, const Rng& rng) {
  const auto& s = rng.state();
  j = nlohmann::json{{"xoshiro256ss", {s[0], s[1], s[2], s[3]}}};
}

// Restores a generator from its JSON (what to_json writes), or an invalid_state Error at `field` (the
// value's dotted path) that says what is wrong with it: not that shape, a word that is not a uint64 (a
// float would convert with undefined behaviour, a negative number wrap), or an all-zero state. Never
// throws.
inline Result<Rng> RngFromJson(const nlohmann::json& j, const std::string& field) {
  if (!j.is_object() || !j.contains("xoshiro256ss") || !j["xoshiro256ss"].is_array() ||
      j["xoshiro256ss"].size() != 4) {
    return InvalidState(field, "must be {\"xoshiro256ss\": [four uint64 words]}");
  }
  std::array<uint64_t, 4> words{};
  for (size_t i = 0; i < words.size(); ++i) {
    const nlohmann::json& word = j["xoshiro256ss"][i];
    const bool is_uint64 =
        word.is_number_unsigned() || (word.is_number_integer() && word.get<int64_t>() >= 0);
    if (!is_uint64) return InvalidState(field, "xoshiro256ss: a word is not a uint64");
    words[i] = word.get<uint64_t>();
  }
  if (words[0] == 0 && words[1] == 0 && words[2] == 0 && words[3] == 0) {
    return InvalidState(field, "all-zero xoshiro256** state");
  }
  return Rng::FromState(words);
}

}  // namespace base
