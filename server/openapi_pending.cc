// TEMPORARY (lead's branch only): the request-body schemas come from the field declarations of the
// spec work (server/spec.h, sim/); replaced at merge.
#include <nlohmann/json.hpp>

namespace server {
nlohmann::json JobSpecSchema() { return {{"type", "object"}}; }
nlohmann::json EvaluationRequestSchema() { return {{"type", "object"}}; }
}  // namespace server
namespace sim {
nlohmann::json PolicySchema() { return {{"type", "object"}}; }
nlohmann::json ConditionSchema() { return {{"type", "object"}}; }
nlohmann::json EpisodeSchema() { return {{"type", "object"}}; }
}  // namespace sim
