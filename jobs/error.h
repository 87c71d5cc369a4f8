// The errors of jobs/ are base::Error values (base/error.h), never exceptions, and speak no HTTP: a
// refused request or spec is kInvalidField naming every bad field (`errors`), kConflict (the request
// contradicts what it applies to: extending a job that ended by itself) or kCorrupt (a stored value this
// service did not write); a run that cannot go on is kCancelled (its stop token was raised: nothing of the
// generation or chunk is kept), kInvalidField (the stored spec, algorithm, budget or policy), kInvalidState
// (the checkpoint, with the evaluations it replays, does not load), kObjectiveFailed or kOptimizerFailed.
// server/problem.h maps them to problem details at the door, the runner turns a run's error into the job's
// failure, and the CLI prints them (base::Describe).
#pragma once

#include "base/error.h"
#include "base/fields.h"
#include "base/result.h"

namespace jobs {

using base::Error;
using base::ErrorCode;
using base::InvalidField;
using base::InvalidFields;
using base::Result;

}  // namespace jobs
