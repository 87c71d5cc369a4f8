// libFuzzer harness of the MPI message decoder (server::DecodeMessage, server/task.h: the bytes an
// evaluator rank or rank 0 receives) and of the set-up decoder (server::DecodeSetup, the set-up text of
// a task). Properties: no exception and no sanitizer finding; an accepted message encodes back to the
// same bytes; an accepted set-up's text decodes again to the same text.
#include <string_view>

#include "base/demand.h"
#include "server/task.h"
#include "tests/fuzz/fuzz_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  if (auto message = server::DecodeMessage(bytes)) {
    BASE_DEMAND(server::EncodeMessage(*message) == bytes);
    if (const auto* task = std::get_if<server::TaskMessage>(&*message)) {
      if (auto setup = server::DecodeSetup(task->setup)) {
        const server::EncodedSetup encoded = server::EncodeSetup(*setup);
        auto again = server::DecodeSetup(encoded.text);
        BASE_DEMAND(again.ok());
        BASE_DEMAND(server::EncodeSetup(*again).text == encoded.text);
      }
    }
  }
  if (auto setup = server::DecodeSetup(bytes)) {
    const server::EncodedSetup encoded = server::EncodeSetup(*setup);
    auto again = server::DecodeSetup(encoded.text);
    BASE_DEMAND(again.ok());
    BASE_DEMAND(server::EncodeSetup(*again).text == encoded.text);
  }
  return 0;
}
