// What the Service's source files share (service.cc, service_experiments.cc): path ids.
#pragma once

#include <cstdint>
#include <string>

#include "server/problem.h"
#include "store/store.h"

namespace server {

// Every path id goes through store::ParseId before it reaches SQL; one that does not parse is a 404.
Expected<int64_t> ParsePathId(const std::string& text, const std::string& what);

}  // namespace server
