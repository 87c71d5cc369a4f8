// The errors of jobs/, values and never exceptions (base/result.h). There are two kinds: a request or a
// spec that is refused (SpecError, naming every bad field), and a run that cannot go on (JobError).
// Neither speaks HTTP: server/problem.h maps a SpecError to problem details at the door, the runner turns
// a JobError into the job's failure, and the CLI prints both (ToString).
#pragma once

#include <string>
#include <vector>

#include "base/fields.h"
#include "base/result.h"

namespace jobs {

// Why a request or a spec is refused.
enum class SpecErrorCode {
  kInvalid,   // values are refused: `errors` names each offending field (at least one)
  kConflict,  // the request contradicts what it applies to (extending a job that ended by itself)
  kCorrupt,   // a stored value is not what this service writes (a damaged store or a bug)
};

// A refused request or spec: `detail` is a sentence for people (kConflict, kCorrupt), `errors` the bad
// fields (kInvalid).
struct SpecError {
  SpecErrorCode code = SpecErrorCode::kInvalid;
  std::string detail;
  std::vector<base::FieldError> errors;
};

template <class T>
using SpecResult = base::Result<T, SpecError>;

// kInvalid with every error of `errors`, or with the one field.
SpecError Invalid(const base::FieldErrors& errors);
SpecError InvalidField(std::string field, std::string message);
SpecError Conflict(std::string detail);
SpecError Corrupt(std::string detail);

// "field: message; field: message" (kInvalid) or the detail: what the CLI prints.
std::string ToString(const SpecError& error);

// Why a run or an evaluation chunk cannot go on. These never reach a client as such: the runner fails
// (or, when stopped, leaves) the job with the message, the CLI prints it.
enum class JobErrorCode {
  kStopped,            // the stop token was raised: nothing of the generation or chunk is kept
  kInvalidSpec,        // the stored spec, algorithm, budget or policy is invalid (`field` names it)
  kInvalidCheckpoint,  // the checkpoint, with the evaluations it replays, does not load
  kEvaluationFailed,   // an evaluation failed
  kOptimizerFailed,    // the optimiser failed (nlopt) or had nothing to ask
};

struct JobError {
  JobErrorCode code = JobErrorCode::kOptimizerFailed;
  std::string field;
  std::string message;
};

template <class T>
using JobResult = base::Result<T, JobError>;

}  // namespace jobs
