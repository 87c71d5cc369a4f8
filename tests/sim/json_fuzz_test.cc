// Deterministic fuzzing of sim's JSON loaders: random type swaps, extreme numbers and dropped or unknown
// keys on valid inputs. Every input must give a value or an Error that names a field; none may crash.
#include <gtest/gtest.h>

#include <limits>

#include "sim/condition.h"
#include "sim/controller.h"
#include "sim/policy.h"
#include "sim/rng.h"

namespace sim {
namespace {

nlohmann::json Mutant(internal::Rng& rng) {
  switch (rng.Next() % 10) {
    case 0:
      return nullptr;
    case 1:
      return "x";
    case 2:
      return -1e308;
    case 3:
      return std::numeric_limits<double>::max();
    case 4:
      return nlohmann::json::array({1, 2});
    case 5:
      return nlohmann::json::object({{"a", 1}});
    case 6:
      return true;
    case 7:
      return static_cast<int64_t>(rng.Next());
    case 8:
      return std::numeric_limits<uint64_t>::max();
    default:
      return rng.Uniform(-10, 10);
  }
}

// Replaces, deletes or adds one value somewhere in `j`.
void Mutate(nlohmann::json& j, internal::Rng& rng, int depth = 0) {
  if (j.is_object() && !j.empty() && depth < 4) {
    auto it = j.begin();
    std::advance(it, rng.Next() % j.size());
    const int what = rng.Next() % 4;
    if (what == 0) return (void)j.erase(it);
    if (what == 1) return (void)(j["unknown_" + std::to_string(rng.Next() % 3)] = Mutant(rng));
    if (what == 2) return Mutate(it.value(), rng, depth + 1);
    it.value() = Mutant(rng);
  } else if (j.is_array() && !j.empty() && depth < 4) {
    auto& item = j[rng.Next() % j.size()];
    if (rng.Next() % 2) return Mutate(item, rng, depth + 1);
    item = Mutant(rng);
  } else {
    j = Mutant(rng);
  }
}

template <class T>
void ExpectValueOrNamedError(const Result<T>& result, const nlohmann::json& input) {
  if (!result.ok()) {
    EXPECT_FALSE(result.error().field.empty()) << input.dump();
    EXPECT_FALSE(result.error().message.empty()) << input.dump();
  }
}

TEST(JsonFuzzTest, LoadersNeverCrashAndNameTheField) {
  const RobotSpec robot;
  const nlohmann::json robot_json = ToJson(robot);
  Condition rich;
  rich.obstacles = Obstacles{};
  rich.terrain = Terrain{};
  rich.terrain->layout_seed = 3;
  rich.broken_cables = {1, 2};
  rich.sensors = SensorSpec{};
  rich.sensors->orientation_noise_rad = 0.01;
  rich.start_face = 5;
  const nlohmann::json condition_json = ToJson(rich);
  const nlohmann::json episode_json = ToJson(Episode{});
  // A policy of each controller family.
  std::vector<nlohmann::json> policies;
  for (const PolicyFamily& family : PolicyFamilies())
    policies.push_back(ToJson(GenomeToPolicy(family.kind, std::vector<double>(family.genome_size, 0.3), robot), robot));
  internal::Rng rng(2024);
  for (int i = 0; i < 3000; ++i) {
    nlohmann::json r = robot_json, c = condition_json, e = episode_json, p = policies[i % policies.size()];
    const int mutations = 1 + rng.Next() % 3;
    for (int m = 0; m < mutations; ++m) Mutate(r, rng), Mutate(c, rng), Mutate(e, rng), Mutate(p, rng);
    ExpectValueOrNamedError(RobotFromJson(r), r);
    ExpectValueOrNamedError(ConditionFromJson(c), c);
    ExpectValueOrNamedError(EpisodeFromJson(e), e);
    ExpectValueOrNamedError(PolicyFromJson(p, robot), p);
  }
}

}  // namespace
}  // namespace sim
