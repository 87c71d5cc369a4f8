// libFuzzer harness of the policy decoder (sim::PolicyFromJson, policies given to POST /v1/policies and
// `tensegrity eval`), with the default robot. Properties: no exception and no sanitizer finding; an
// accepted policy's JSON (ToJson) is accepted again.
#include "base/demand.h"
#include "sim/policy.h"
#include "sim/robot.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<nlohmann::json> input = fuzz::ParseInput(data, size);
  if (!input) return 0;
  const sim::RobotSpec robot;
  base::Result<sim::Policy> policy = sim::PolicyFromJson(*input, robot);
  if (!policy) {
    (void)nlohmann::json{{"field", policy.error().field}, {"message", policy.error().message}}.dump();
    return 0;
  }
  BASE_DEMAND(sim::PolicyFromJson(sim::ToJson(*policy, robot), robot).ok());
  return 0;
}
