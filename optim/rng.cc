#include "optim/rng.h"

#include <cmath>
#include <limits>

#include "optim/error.h"

namespace optim {
namespace {

constexpr uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ULL;
// Domain constants separating the seed streams (arbitrary distinct 64-bit values).
constexpr uint64_t kEvaluationDomain = 0x6576616c75617465ULL;    // "evaluate"
constexpr uint64_t kReevaluationDomain = 0x72656576616c7561ULL;  // "reevalua"

uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

uint64_t Mix64(uint64_t x) {
  uint64_t z = x + kGoldenGamma;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

uint64_t DerivedSeed(uint64_t domain, uint64_t seed, uint64_t index) {
  // Nested mixing: each input passes through a full bijective mix before the next is folded in, so that
  // swapping inputs between positions gives unrelated outputs.
  return Mix64(Mix64(Mix64(domain) ^ seed) ^ index);
}

uint64_t EvaluationSeed(uint64_t job_seed, uint64_t generation, uint64_t index) {
  return Mix64(DerivedSeed(kEvaluationDomain, job_seed, generation) ^ index);
}

uint64_t ReevaluationSeed(uint64_t job_seed, uint64_t stream, uint64_t index) {
  return Mix64(DerivedSeed(kReevaluationDomain, job_seed, stream) ^ index);
}

Rng::Rng(uint64_t seed) {
  // SplitMix64 outputs of consecutive counters are distinct, so at most one word is zero: the state is
  // never the all-zero fixed point.
  for (auto& word : s_) {
    word = Mix64(seed);
    seed += kGoldenGamma;
  }
}

Rng Rng::FromState(const std::array<uint64_t, 4>& words) {
  Rng rng;
  rng.s_ = words;
  OPTIM_DEMAND(rng.seeded());
  return rng;
}

uint64_t Rng::Next() {
  OPTIM_DEMAND(seeded());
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

double Rng::Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

double Rng::Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }

uint64_t Rng::UniformInt(uint64_t n) {
  OPTIM_DEMAND(n >= 1);
  // Accept only draws below the largest multiple of n, so every residue is equally likely.
  const uint64_t max = std::numeric_limits<uint64_t>::max();
  const uint64_t limit = max - (max % n + 1) % n;
  uint64_t x = Next();
  while (x > limit) x = Next();
  return x % n;
}

double Rng::Normal() {
  double u = 0.0, v = 0.0, s = 0.0;
  do {
    u = 2.0 * Uniform() - 1.0;
    v = 2.0 * Uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  return u * std::sqrt(-2.0 * std::log(s) / s);
}

void to_json(nlohmann::json& j, const Rng& rng) {
  const auto& s = rng.state();
  j = nlohmann::json{{"xoshiro256ss", {s[0], s[1], s[2], s[3]}}};
}

void from_json(const nlohmann::json& j, Rng& rng) {
  // Four unsigned 64-bit integers (get() refuses another count or a non-array); anything else (a float, which
  // would convert with undefined behaviour, or a negative number) is a malformed state.
  const nlohmann::json& stored = j.at("xoshiro256ss");
  for (const nlohmann::json& word : stored) {
    const bool is_uint64 =
        word.is_number_unsigned() || (word.is_number_integer() && word.get<int64_t>() >= 0);
    if (!is_uint64) throw std::invalid_argument("xoshiro256ss: a word is not a uint64");
  }
  const auto words = stored.get<std::array<uint64_t, 4>>();
  if (words[0] == 0 && words[1] == 0 && words[2] == 0 && words[3] == 0) {
    throw std::invalid_argument("all-zero xoshiro256** state");
  }
  rng = Rng::FromState(words);
}

}  // namespace optim
