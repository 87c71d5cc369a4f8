// libFuzzer harness of the job-spec decoder (server::ParseJobSpec, the body of POST /v1/jobs).
// Properties: no exception and no sanitizer finding for any input; a refused spec's problem+json body
// serialises as the daemon sends it; an accepted spec's normal form (ToJson) decodes again to itself.
#include "server/problem.h"
#include "server/spec.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<nlohmann::json> input = fuzz::ParseInput(data, size);
  if (!input) return 0;
  server::Expected<server::JobSpec> spec = server::ParseJobSpec(*input);
  if (!spec) {
    (void)server::ProblemJson(spec.error(), "/v1/jobs").dump();
    return 0;
  }
  const nlohmann::json normal = server::ToJson(*spec);
  server::Expected<server::JobSpec> again = server::ParseJobSpec(normal);
  FUZZ_CHECK(again.ok());
  FUZZ_CHECK(server::ToJson(*again) == normal);
  return 0;
}
