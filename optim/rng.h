// The seed hashes of DESIGN.md §9: which seed each evaluation, re-evaluation and test episode of a job
// uses. The generator itself is base::Rng.
#pragma once

#include <cstdint>

#include "base/rng.h"

namespace optim {

// The generator and the seed mixer are base's (base/rng.h).
using base::DerivedSeed;
using base::Mix64;
using base::Rng;
using base::RngFromJson;

// The seed of evaluation `index` of generation `generation` of the job seeded `job_seed` (DESIGN.md §9):
// a hash of the three numbers only, never of a thread or rank. Which index an episode of a candidate
// uses is CandidateEpisodeSeed's (optim/config.h). Pure.
uint64_t EvaluationSeed(uint64_t job_seed, uint64_t generation, uint64_t index);

// The seed of re-evaluation `index` in re-evaluation stream `stream` of a job (see Reevaluate): a hash in
// a domain distinct from EvaluationSeed, so that re-evaluations never reuse a generation's seed. Pure.
uint64_t ReevaluationSeed(uint64_t job_seed, uint64_t stream, uint64_t index);

// The seed of held-out test episode `index` of the policies of the job seeded `job_seed` (DESIGN.md §9,
// the test of a reported best): a hash in a domain of its own, distinct from EvaluationSeed's and
// ReevaluationSeed's, so that a test never reuses a seed that training or re-evaluation saw. Pure.
uint64_t TestSeed(uint64_t job_seed, uint64_t index);

}  // namespace optim
