// libFuzzer harness of the job-spec decoders: server::ParseJobSpec (the body of POST /v1/jobs) and
// server::JobSpecFromStored (a stored spec, decoded without request limits at every resume).
// Properties: no exception and no sanitizer finding for any input, through either; a refused spec's
// problem+json body serialises as the daemon sends it; an accepted spec's normal form (ToJson) decodes
// again to itself, as a request and as a stored spec; a stored spec that decodes re-decodes from its
// normal form to the same.
#include "base/demand.h"
#include "server/problem.h"
#include "server/spec.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<nlohmann::json> input = fuzz::ParseInput(data, size);
  if (!input) return 0;
  if (server::Expected<server::JobSpec> stored = server::JobSpecFromStored(*input)) {
    const nlohmann::json normal = server::ToJson(*stored);
    server::Expected<server::JobSpec> again = server::JobSpecFromStored(normal);
    BASE_DEMAND(again.ok());
    BASE_DEMAND(server::ToJson(*again) == normal);
  }
  server::Expected<server::JobSpec> spec = server::ParseJobSpec(*input);
  if (!spec) {
    (void)server::ProblemJson(spec.error(), "/v1/jobs").dump();
    return 0;
  }
  const nlohmann::json normal = server::ToJson(*spec);
  server::Expected<server::JobSpec> again = server::ParseJobSpec(normal);
  BASE_DEMAND(again.ok());
  BASE_DEMAND(server::ToJson(*again) == normal);
  server::Expected<server::JobSpec> resumed = server::JobSpecFromStored(normal);
  BASE_DEMAND(resumed.ok());
  BASE_DEMAND(server::ToJson(*resumed) == normal);
  return 0;
}
