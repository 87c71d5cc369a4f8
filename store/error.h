// The errors of store/: expected failures (unknown ids, wrong job states, disk errors, a busy or corrupt
// database) are returned, never thrown (an exception from a library call inside a transaction's body is
// caught there and returned as kInternal); broken invariants abort (BASE_DEMAND, base/demand.h).
#pragma once

#include <string>
#include <utility>

#include "base/result.h"

namespace store {

// store's errors are base::Error (base/error.h), with the codes kNotFound (no job, policy or experiment
// with that id), kConflict (a record in the wrong state, a generation that does not follow the last
// committed one or contradicts it), kInvalidId (an id or page token not of its form), kInvalidField (any
// other input the store refuses), kIoError, kBusy, kCorrupt (not a database, damaged, or undecodable
// data), kUnsupportedSchema, kInternal (any other SQLite failure; `message` carries SQLite's text),
// kLimitReached and kInsufficientSpace (Admission, or a backup's file system). `field` names the offending
// input value ("page_token", "stats.generation").
using base::Conflict;
using base::Done;
using base::Error;
using base::ErrorCode;
using base::InvalidField;
using base::InvalidId;
using base::NotFound;
using base::Result;
using base::Status;
using base::ToString;

}  // namespace store
