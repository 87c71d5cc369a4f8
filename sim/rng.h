// Internal: sim's randomness is base's portable generator (xoshiro256**, seeded by SplitMix64, with our
// own uniform and normal transforms), so that results do not depend on the standard library.
#pragma once

#include "base/rng.h"

namespace sim::internal {

using Rng = base::Rng;

}  // namespace sim::internal
