// The errors of optim/: expected failures (bad configuration, a corrupt or mismatching saved state,
// a cancelled batch) are returned, never thrown. optim throws nothing of its own: nlohmann::json's
// exceptions on a malformed saved state (a missing key, a value of the wrong type) stop at optim::Load,
// their one boundary, which returns them as invalid_state; nlopt::forced_stop, NLopt's one way to end its
// loop from the objective callback, is thrown and caught inside nlopt_optimizer.cc. Broken invariants
// abort (BASE_DEMAND, base/demand.h).
#pragma once

#include <string>
#include <utility>

#include "base/result.h"

namespace optim {

// optim's errors are base::Error (base/error.h), with the codes kInvalidField (a configuration value),
// kInvalidState (a saved state that does not load, `field` its path: "state.records[5].x"),
// kReplayMismatch, kCancelled, kObjectiveFailed (the objective threw) and kOptimizerFailed (NLopt stopped
// unexpectedly).
using base::Error;
using base::ErrorCode;
using base::InvalidField;
using base::InvalidState;
using base::Result;
using base::Status;

}  // namespace optim
