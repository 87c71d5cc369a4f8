// Seeded, portable randomness for optim/: a xoshiro256** generator (seeded by SplitMix64) with our own
// uniform, integer and normal transforms (never std::*_distribution, whose outputs differ between
// standard libraries), and the seed hashes of DESIGN.md §9.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace optim {

// The SplitMix64 output function applied to x + golden gamma: a bijective 64-bit mixer with
// Mix64(0) != 0. Pure.
uint64_t Mix64(uint64_t x);

// The seed of evaluation `index` of generation `generation` of the job seeded `job_seed` (DESIGN.md §9):
// a hash of the three numbers only, never of a thread or rank. With repeats R, repeat r of candidate j
// of a batch uses index (first_index + j) * R + r (see EvaluateBatch). Pure.
uint64_t EvaluationSeed(uint64_t job_seed, uint64_t generation, uint64_t index);

// The seed of re-evaluation `index` in re-evaluation stream `stream` of a job (see Reevaluate): a hash in
// a domain distinct from EvaluationSeed, so that re-evaluations never reuse a generation's seed. Pure.
uint64_t ReevaluationSeed(uint64_t job_seed, uint64_t stream, uint64_t index);

// A derived seed for internal use by an algorithm: a hash of (domain, seed, index) where `domain` is a
// constant naming the use (e.g. the NLopt restart seeds). Distinct domains give unrelated streams. Pure.
uint64_t DerivedSeed(uint64_t domain, uint64_t seed, uint64_t index);

// A xoshiro256** generator (Blackman & Vigna 2018). Its whole state is four 64-bit words, saved with
// to_json and restored with from_json. A default-constructed Rng is unseeded (all-zero state, which
// xoshiro cannot leave) and aborts when used: every generator must be seeded explicitly.
// Thread safety: none.
class Rng {
 public:
  // An unseeded generator (only a placeholder to be assigned or loaded; using it aborts).
  Rng() = default;
  // A generator whose state is four SplitMix64 outputs starting from `seed`.
  explicit Rng(uint64_t seed);
  // A generator with the given state words (as returned by state()). Precondition: not all zero.
  static Rng FromState(const std::array<uint64_t, 4>& words);

  // The next 64 random bits. Precondition: seeded.
  uint64_t Next();
  // A uniform double in [0, 1) with 53 random bits.
  double Uniform();
  // A uniform double in [lo, hi) (lo + (hi - lo) * Uniform()).
  double Uniform(double lo, double hi);
  // A uniform integer in [0, n) without modulo bias (rejection sampling). Precondition: n >= 1.
  uint64_t UniformInt(uint64_t n);
  // A standard normal sample by the Marsaglia polar method; the spare value is discarded, so the state
  // stays the four words.
  double Normal();

  // The four state words (all zero when unseeded).
  const std::array<uint64_t, 4>& state() const { return s_; }
  // Whether the generator was seeded or loaded from a valid state.
  bool seeded() const { return s_[0] != 0 || s_[1] != 0 || s_[2] != 0 || s_[3] != 0; }

  friend bool operator==(const Rng& a, const Rng& b) { return a.s_ == b.s_; }

 private:
  std::array<uint64_t, 4> s_{};
};

// The JSON of a generator: {"xoshiro256ss": [w0, w1, w2, w3]} with unsigned 64-bit words.
void to_json(nlohmann::json& j, const Rng& rng);
// Restores a generator from its JSON. Throws nlohmann::json::exception on a malformed value and
// std::invalid_argument on an all-zero state (callers at module boundaries turn these into an Error).
void from_json(const nlohmann::json& j, Rng& rng);

}  // namespace optim
