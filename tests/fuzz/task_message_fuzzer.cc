// libFuzzer harness of the MPI message decoder (jobs::DecodeMessage, jobs/task.h: the bytes an
// evaluator rank or rank 0 receives) and of the set-up decoder (jobs::DecodeSetup, the set-up text of
// a task). Properties: no exception and no sanitizer finding; an accepted message encodes back to the
// same bytes; an accepted set-up's text decodes again to the same text.
#include <string_view>

#include "base/demand.h"
#include "jobs/task.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  if (auto message = jobs::DecodeMessage(bytes)) {
    BASE_DEMAND(jobs::EncodeMessage(*message) == bytes);
    if (const auto* task = std::get_if<jobs::TaskMessage>(&*message)) {
      if (auto setup = jobs::DecodeSetup(task->setup)) {
        const jobs::EncodedSetup encoded = jobs::EncodeSetup(*setup);
        auto again = jobs::DecodeSetup(encoded.text);
        BASE_DEMAND(again.ok());
        BASE_DEMAND(jobs::EncodeSetup(*again).text == encoded.text);
      }
    }
  }
  if (auto setup = jobs::DecodeSetup(bytes)) {
    const jobs::EncodedSetup encoded = jobs::EncodeSetup(*setup);
    auto again = jobs::DecodeSetup(encoded.text);
    BASE_DEMAND(again.ok());
    BASE_DEMAND(jobs::EncodeSetup(*again).text == encoded.text);
  }
  return 0;
}
