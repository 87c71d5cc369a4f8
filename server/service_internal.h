// What the Service's source files share (service.cc, service_experiments.cc): the store's errors as API
// errors, and path ids.
#pragma once

#include <cstdint>
#include <string>

#include "server/problem.h"
#include "store/store.h"

namespace server {

// A store error as an ApiError. Ids that do not parse are 404s (no such resource can exist); disk and
// lock trouble is 503; anything else is a 500 that says nothing more.
ApiError FromStoreError(const store::Error& error, const std::string& what);

// Every path id goes through store::ParseId before it reaches SQL; one that does not parse is a 404.
Expected<int64_t> ParsePathId(const std::string& text, const std::string& what);

}  // namespace server
