// libFuzzer harness of the job-spec decoders: jobs::ParseJobSpec (the body of POST /v1/jobs) and
// jobs::JobSpecFromStored (a stored spec, decoded without request limits at every resume).
// Properties: no exception and no sanitizer finding for any input, through either; a refused spec's
// problem+json body serialises as the daemon sends it; an accepted spec's normal form (ToJson) decodes
// again to itself, as a request and as a stored spec; a stored spec that decodes re-decodes from its
// normal form to the same.
#include "base/demand.h"
#include "jobs/spec.h"
#include "server/problem.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<nlohmann::json> input = fuzz::ParseInput(data, size);
  if (!input) return 0;
  if (base::Result<jobs::JobSpec> stored = jobs::JobSpecFromStored(*input)) {
    const nlohmann::json normal = jobs::ToJson(*stored);
    base::Result<jobs::JobSpec> again = jobs::JobSpecFromStored(normal);
    BASE_DEMAND(again.ok());
    BASE_DEMAND(jobs::ToJson(*again) == normal);
  }
  base::Result<jobs::JobSpec> spec = jobs::ParseJobSpec(*input);
  if (!spec) {
    (void)server::ProblemJson(server::ProblemOf(spec.error()), "/v1/jobs").dump();
    return 0;
  }
  const nlohmann::json normal = jobs::ToJson(*spec);
  base::Result<jobs::JobSpec> again = jobs::ParseJobSpec(normal);
  BASE_DEMAND(again.ok());
  BASE_DEMAND(jobs::ToJson(*again) == normal);
  base::Result<jobs::JobSpec> resumed = jobs::JobSpecFromStored(normal);
  BASE_DEMAND(resumed.ok());
  BASE_DEMAND(jobs::ToJson(*resumed) == normal);
  return 0;
}
