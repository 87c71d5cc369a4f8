// libFuzzer harness of the condition and episode decoders (sim::ConditionFromJson and
// sim::EpisodeFromJson, the "condition" and "episode" blocks of job specs, evaluation requests and
// `tensegrity eval`). Properties: no exception and no sanitizer finding; an accepted block's normal form
// (ToJson) decodes again to itself.
#include "base/demand.h"
#include "sim/condition.h"
#include "tests/fuzz/fuzz_json.h"

namespace {

// Decodes `input` with `decode`; when accepted, checks that ToJson is a fixed point of decoding.
template <class Decode>
void CheckDecoder(const nlohmann::json& input, Decode decode) {
  auto decoded = decode(input);
  if (!decoded) {
    (void)nlohmann::json{{"field", decoded.error().field}, {"message", decoded.error().message}}.dump();
    return;
  }
  const nlohmann::json normal = sim::ToJson(*decoded);
  auto again = decode(normal);
  BASE_DEMAND(again.ok());
  BASE_DEMAND(sim::ToJson(*again) == normal);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<nlohmann::json> input = fuzz::ParseInput(data, size);
  if (!input) return 0;
  CheckDecoder(*input, [](const nlohmann::json& j) { return sim::ConditionFromJson(j); });
  CheckDecoder(*input, [](const nlohmann::json& j) { return sim::EpisodeFromJson(j); });
  return 0;
}
