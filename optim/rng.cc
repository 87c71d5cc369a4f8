#include "optim/rng.h"

namespace optim {
namespace {

// Domain constants separating the seed streams (arbitrary distinct 64-bit values).
constexpr uint64_t kEvaluationDomain = 0x6576616c75617465ULL;    // "evaluate"
constexpr uint64_t kReevaluationDomain = 0x72656576616c7561ULL;  // "reevalua"
constexpr uint64_t kTestDomain = 0x68656c646f757474ULL;          // "heldoutt"

}  // namespace

uint64_t EvaluationSeed(uint64_t job_seed, uint64_t generation, uint64_t index) {
  return Mix64(DerivedSeed(kEvaluationDomain, job_seed, generation) ^ index);
}

uint64_t ReevaluationSeed(uint64_t job_seed, uint64_t stream, uint64_t index) {
  return Mix64(DerivedSeed(kReevaluationDomain, job_seed, stream) ^ index);
}

uint64_t TestSeed(uint64_t job_seed, uint64_t index) { return DerivedSeed(kTestDomain, job_seed, index); }

}  // namespace optim
