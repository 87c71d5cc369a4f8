// Internal: helpers the algorithms share (seed domains, mutation, ranking, field declarations). Each
// algorithm's row (optim/registry.h) is defined in its own file.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>

#include "base/fields.h"
#include "optim/config.h"
#include "optim/error.h"
#include "optim/optimizer.h"
#include "optim/rng.h"

namespace optim::internal {

// Domain constants of DerivedSeed, one per use (arbitrary distinct values).
inline constexpr uint64_t kRandomDomain = 1;
inline constexpr uint64_t kCentralizedDomain = 2;
inline constexpr uint64_t kCceaDomain = 3;
inline constexpr uint64_t kCmaesDomain = 4;
inline constexpr uint64_t kNloptSrandDomain = 5;
inline constexpr uint64_t kNloptStartDomain = 6;

// Declares the cross-field bound of centralized and ccea on their fields `population` and `survivors`:
// survivors <= population / 2, so that the best k and the worst k never overlap (an error on `survivors`
// otherwise), judged on the two values read (skipped when either was refused).
template <class P>
base::Fields<P>* SurvivorsAtMostHalf(base::Fields<P>& fields) {
  fields.Check({"population", "survivors"},
               [](const P& p, const std::string& prefix, base::FieldErrors& errors) {
                 if (p.survivors > p.population / 2) {
                   errors.Add(base::FieldPath(prefix, "survivors"),
                              "must be at most population / 2 = " + std::to_string(p.population / 2) +
                                  ", got " + std::to_string(p.survivors));
                 }
               });
  return &fields;
}

// Declares the mutation fields of centralized and ccea (members `mutation_scale` and `mutation_rate` of P;
// MutateGenes applies them).
template <class P>
base::Fields<P>& MutationFields(base::Fields<P>& fields) {
  return fields
      .Number(
          "mutation_scale", &P::mutation_scale, 0.0, 1.0, "",
          "a mutated gene gets uniform noise in [-scale, scale), then is clipped to [0, 1] (a phase wraps)")
      .Number("mutation_rate", &P::mutation_rate, 0.0, 1.0, "",
              "the probability that a gene of a copy is mutated");
}

// Mutates genes in place as DESIGN.md §8 defines for centralized and ccea: each gene, with probability
// `rate` (no draw when rate >= 1), gets uniform noise in [-scale, scale) and is clipped to [0, 1], or
// for a periodic gene (periodic[i] != 0, the phase) wrapped mod 1 into [0, 1). Precondition:
// periodic.size() == genes.size().
void MutateGenes(std::span<double> genes, std::span<const char> periodic, double scale, double rate,
                 Rng& rng);

// Indices 0..scores.size()-1 sorted by score, best (largest) first; NaN ranks as -infinity and ties keep
// index order (a stable sort).
std::vector<int> RankDescending(std::span<const double> scores);

// A uniform random genome of `dimension` genes in [0, 1).
Genome UniformGenome(int dimension, Rng& rng);

// A population view member: {"genome", "fitness_m", "history_length"}.
nlohmann::json MemberView(std::span<const double> genome, double fitness, int64_t history_length);

// Builds a population view one page of members at a time (Optimizer::population): populations are
// added in order, and only the members on the page are made. Thread safety: none.
class PopulationPager {
 public:
  explicit PopulationPager(MemberPage page) : page_(page) {}
  // Adds population `name` of `size` members; `member(i)` makes member i's view (MemberView), called
  // only for the members on the page.
  void Add(std::string name, size_t size, const std::function<nlohmann::json(size_t)>& member);
  // `view` with "populations" and "members_total".
  nlohmann::json Finish(nlohmann::json view) &&;

 private:
  MemberPage page_;
  int64_t seen_ = 0;  // members of the populations added so far
  nlohmann::json populations_ = nlohmann::json::array();
};

}  // namespace optim::internal
