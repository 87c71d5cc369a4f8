// What each simulation field declares it does to an evaluation (sim/field_effect.h), checked against the
// simulation itself, and the two facts derived from the declarations: sim::Stochastic (the optimiser's
// `noisy`) and sim::SettleKey (the settle cache's key).
#include "sim/field_effect.h"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "sim/controller.h"
#include "sim/evaluate.h"
#include "sim_test_util.h"

namespace sim {
namespace {

using testing::SameBits;

// A field of a block with effects cannot be declared without its effect: the call does not compile
// (base::Fields takes the tag as the adders' last argument). A block without tags takes none.
template <class F>
concept DeclaresNoiseWithoutAnEffect = requires(F& fields) {
  fields.Number("gust", &Condition::noise, 0.0, 1.0, "", "a field added later");
};
template <class F>
concept DeclaresNoiseWithAnEffect = requires(F& fields) {
  fields.Number("gust", &Condition::noise, 0.0, 1.0, "", "a field added later",
                FieldEffect<Condition>::Deterministic(Settle::kIndependent));
};
static_assert(!DeclaresNoiseWithoutAnEffect<SimFields<Condition>>);
static_assert(DeclaresNoiseWithAnEffect<SimFields<Condition>>);
static_assert(DeclaresNoiseWithoutAnEffect<base::Fields<Condition>>);
static_assert(!DeclaresNoiseWithAnEffect<base::Fields<Condition>>);

// A robot, condition and episode.
struct Setting {
  RobotSpec robot;
  Condition condition;
  Episode episode;
};

// The base set-up: every default, short episodes (0.5 s settle, 1 s control: the physics per step is the
// full episode's) with JSON merge patch `patch` applied ({"robot": {...}, "condition": {...}, ...}).
Setting Patched(const nlohmann::json& patch) {
  nlohmann::json j = {{"robot", nlohmann::json::object()},
                      {"condition", nlohmann::json::object()},
                      {"episode", {{"settle_s", 0.5}, {"duration_s", 1.0}, {"dt_s", 0.001}}}};
  j.merge_patch(patch);
  auto robot = RobotFromJson(j["robot"]);
  auto condition = ConditionFromJson(j["condition"]);
  auto episode = EpisodeFromJson(j["episode"]);
  EXPECT_TRUE(robot.ok() && condition.ok() && episode.ok()) << j.dump();
  return {robot.value_or(RobotSpec{}), condition.value_or(Condition{}), episode.value_or(Episode{})};
}

// An obstacle field under the robot from the start of control (no clearance, dense, small extent), so
// that its layout changes the outcome of a 1 s episode: the base of the perturbations of its fields.
const nlohmann::json kDenseField = {
    {"density_per_100m2", 50}, {"extent_m", 20}, {"clearance_m", 0}, {"layout_seed", 5}};
nlohmann::json DenseField(const nlohmann::json& patch = nlohmann::json::object()) {
  nlohmann::json field = kDenseField;
  field.merge_patch(patch);
  return {{"condition", {{"obstacles", field}}}};
}

// Rough terrain under the robot (a fixed draw, rough enough to change a 1 s episode, a small extent to
// keep the height field small): the base of the perturbations of its fields.
const nlohmann::json kRoughTerrain = {{"amplitude_m", 0.3}, {"extent_m", 30}, {"layout_seed", 5}};
nlohmann::json RoughTerrain(const nlohmann::json& patch = nlohmann::json::object()) {
  nlohmann::json terrain = kRoughTerrain;
  terrain.merge_patch(patch);
  return {{"condition", {{"terrain", terrain}}}};
}

// One change of one declared field (its dotted name as the reference tables have it, below its block):
// the set-ups before and after, as patches of the base.
struct Perturbation {
  std::string field;
  nlohmann::json before;
  nlohmann::json after;
  // The controller family evaluated: the sensors' fields are read by closed-loop controllers only.
  PolicyKind kind = PolicyKind::kSinusoid;
};

nlohmann::json Robot(const char* key, nlohmann::json value) { return {{"robot", {{key, value}}}}; }
nlohmann::json Cond(const char* key, nlohmann::json value) { return {{"condition", {{key, value}}}}; }
nlohmann::json Ep(const char* key, nlohmann::json value) { return {{"episode", {{key, value}}}}; }

// A perturbation of every declared field (and more than one where the field's effect depends on its
// value). A field added to a block needs one here (EveryDeclaredFieldIsPerturbed), which then checks its
// declaration against the simulation.
std::vector<Perturbation> Perturbations() {
  const nlohmann::json base = nlohmann::json::object();
  return {
      {"robot.rod_length_m", base, Robot("rod_length_m", 10.5)},
      {"robot.rod_radius_m", base, Robot("rod_radius_m", 0.3)},
      {"robot.rod_mass_kg", base, Robot("rod_mass_kg", 12.0)},
      {"robot.payload_radius_m", base, Robot("payload_radius_m", 1.2)},
      {"robot.payload_mass_kg", base, Robot("payload_mass_kg", 25.0)},
      {"robot.stiffness_N_per_m", base, Robot("stiffness_N_per_m", 2200.0)},
      {"robot.damping_N_s_per_m", base, Robot("damping_N_s_per_m", 60.0)},
      {"robot.settle_damping_N_s_per_m", base, Robot("settle_damping_N_s_per_m", 150.0)},
      {"robot.payload_stiffness_N_per_m", base, Robot("payload_stiffness_N_per_m", 2500.0)},
      {"robot.payload_damping_N_s_per_m", base, Robot("payload_damping_N_s_per_m", 70.0)},
      {"robot.payload_rest_ratio", base, Robot("payload_rest_ratio", 0.95)},
      {"robot.settle_rest_ratio", base, Robot("settle_rest_ratio", 0.88)},
      {"robot.cable_anchor_offset_m", base, Robot("cable_anchor_offset_m", 0.2)},
      {"robot.rod_axial_damping_N_m_s_per_rad", base, Robot("rod_axial_damping_N_m_s_per_rad", 2.0)},
      {"robot.friction", base, Robot("friction", 0.8)},
      {"robot.restitution", base, Robot("restitution", 0.2)},
      {"robot.gravity_m_per_s2", base, Robot("gravity_m_per_s2", 9.0)},
      {"robot.drop_height_m", base, Robot("drop_height_m", 0.1)},
      {"robot.ground", base, Robot("ground", false)},
      {"robot.max_stretch", base, Robot("max_stretch", 0.1)},
      {"robot.preset", base, Robot("preset", "superball")},
      {"robot.rod_inertia", base, Robot("rod_inertia", "bullet_capsule_box")},
      {"condition.noise", base, Cond("noise", 0.1)},
      {"condition.broken_cables", base, Cond("broken_cables", {5})},
      {"condition.obstacles", base, DenseField()},
      {"condition.obstacles", base, DenseField({{"layout_seed", nullptr}})},
      {"condition.obstacles.density_per_100m2", DenseField(), DenseField({{"density_per_100m2", 30}})},
      {"condition.obstacles.density_per_100m2",
       DenseField({{"layout_seed", nullptr}, {"density_per_100m2", 0}}),
       DenseField({{"layout_seed", nullptr}})},
      {"condition.obstacles.radius_min_m", DenseField(), DenseField({{"radius_min_m", 0.8}})},
      {"condition.obstacles.radius_max_m", DenseField(), DenseField({{"radius_max_m", 2.0}})},
      {"condition.obstacles.extent_m", DenseField(), DenseField({{"extent_m", 25}})},
      {"condition.obstacles.layout_seed", DenseField(), DenseField({{"layout_seed", 6}})},
      {"condition.obstacles.layout_seed", DenseField(), DenseField({{"layout_seed", nullptr}})},
      {"condition.obstacles.clearance_m", DenseField(), DenseField({{"clearance_m", 3}})},
      {"condition.max_speed_m_s", base, Cond("max_speed_m_s", 2.0)},
      {"condition.max_acceleration_m_s2", base, Cond("max_acceleration_m_s2", 20.0)},
      {"condition.start_jitter_m", base, Cond("start_jitter_m", 0.1)},
      {"condition.start_yaw_jitter_rad",
       Cond("start_jitter_m", 0.1),
       {{"condition", {{"start_jitter_m", 0.1}, {"start_yaw_jitter_rad", 0.3}}}}},
      {"condition.slope_deg", base, Cond("slope_deg", 10.0)},
      {"condition.slope_direction_rad",
       Cond("slope_deg", 10.0),
       {{"condition", {{"slope_deg", 10.0}, {"slope_direction_rad", 1.0}}}}},
      {"condition.start_face", base, Cond("start_face", 3)},
      {"condition.sensors", base, Cond("sensors", {{"orientation_noise_rad", 0.2}}), PolicyKind::kFeedback},
      {"condition.sensors.rate_hz", Cond("sensors", nlohmann::json::object()),
       Cond("sensors", {{"rate_hz", 5}}), PolicyKind::kFeedback},
      {"condition.sensors.length_noise_m", Cond("sensors", nlohmann::json::object()),
       Cond("sensors", {{"length_noise_m", 0.01}}), PolicyKind::kFeedback},
      {"condition.sensors.tension_noise_rel", Cond("sensors", nlohmann::json::object()),
       Cond("sensors", {{"tension_noise_rel", 0.1}}), PolicyKind::kFeedback},
      {"condition.sensors.orientation_noise_rad", Cond("sensors", nlohmann::json::object()),
       Cond("sensors", {{"orientation_noise_rad", 0.2}}), PolicyKind::kFeedback},
      {"condition.sensors.rate_noise_rad_s", Cond("sensors", nlohmann::json::object()),
       Cond("sensors", {{"rate_noise_rad_s", 0.5}}), PolicyKind::kFeedback},
      {"condition.sensors.accel_noise_m_s2", Cond("sensors", nlohmann::json::object()),
       Cond("sensors", {{"accel_noise_m_s2", 0.5}}), PolicyKind::kFeedback},
      {"condition.sensors.contact_miss_probability", Cond("sensors", nlohmann::json::object()),
       Cond("sensors", {{"contact_miss_probability", 0.5}}), PolicyKind::kFeedback},
      {"condition.terrain", base, RoughTerrain()},
      {"condition.terrain", base, RoughTerrain({{"layout_seed", nullptr}})},
      {"condition.terrain.amplitude_m", RoughTerrain(), RoughTerrain({{"amplitude_m", 0.5}})},
      {"condition.terrain.amplitude_m", RoughTerrain({{"layout_seed", nullptr}, {"amplitude_m", 0}}),
       RoughTerrain({{"layout_seed", nullptr}})},
      {"condition.terrain.wavelength_m", RoughTerrain(), RoughTerrain({{"wavelength_m", 5.0}})},
      {"condition.terrain.extent_m", RoughTerrain(), RoughTerrain({{"extent_m", 40}})},
      {"condition.terrain.layout_seed", RoughTerrain(), RoughTerrain({{"layout_seed", 6}})},
      {"condition.terrain.layout_seed", RoughTerrain(), RoughTerrain({{"layout_seed", nullptr}})},
      {"episode.settle_s", base, Ep("settle_s", 0.6)},
      {"episode.duration_s", base, Ep("duration_s", 1.2)},
      {"episode.dt_s", base, Ep("dt_s", 0.0009)},
      {"episode.ramp_s", base, Ep("ramp_s", 0.3)},
  };
}

// Every declared field's dotted name (nested blocks' fields below theirs), from the reference tables.
std::set<std::string> DeclaredFields() {
  std::set<std::string> names;
  for (const base::FieldDoc& row : RobotFields().Docs()) names.insert("robot." + row.name);
  for (const base::FieldDoc& row : ConditionFields().Docs()) names.insert("condition." + row.name);
  for (const base::FieldDoc& row : EpisodeFields().Docs()) names.insert("episode." + row.name);
  return names;
}

// The declared settle dependence of a field by its dotted name (a nested block's field also through its
// block's).
template <class S>
Settle DeclaredSettle(const SimFields<S>& fields, const std::string& name) {
  std::optional<Settle> settle;
  fields.ForEachTag([&](const std::string& n, const FieldEffect<S>& effect, const auto&) {
    if (n == name) settle = effect.settle();
  });
  EXPECT_TRUE(settle.has_value()) << name;
  return settle.value_or(Settle::kDepends);
}
Settle DeclaredSettle(const std::string& field) {
  const auto below = [&](const std::string& prefix) { return field.substr(prefix.size()); };
  if (field.starts_with("robot.")) return DeclaredSettle(RobotFields(), below("robot."));
  if (field.starts_with("episode.")) return DeclaredSettle(EpisodeFields(), below("episode."));
  if (field.starts_with("condition.sensors.")) {
    const bool both = DeclaredSettle(ConditionFields(), "sensors") == Settle::kDepends &&
                      DeclaredSettle(SensorFields(), below("condition.sensors.")) == Settle::kDepends;
    return both ? Settle::kDepends : Settle::kIndependent;
  }
  if (field.starts_with("condition.obstacles.")) {
    const bool both = DeclaredSettle(ConditionFields(), "obstacles") == Settle::kDepends &&
                      DeclaredSettle(ObstaclesFields(), below("condition.obstacles.")) == Settle::kDepends;
    return both ? Settle::kDepends : Settle::kIndependent;
  }
  if (field.starts_with("condition.terrain.")) {
    const bool both = DeclaredSettle(ConditionFields(), "terrain") == Settle::kDepends &&
                      DeclaredSettle(TerrainFields(), below("condition.terrain.")) == Settle::kDepends;
    return both ? Settle::kDepends : Settle::kIndependent;
  }
  return DeclaredSettle(ConditionFields(), below("condition."));
}

Evaluation EvaluateIn(const Setting& s, const Policy& policy, uint64_t seed, SettledCache* cache = nullptr) {
  return Evaluate(s.robot, s.condition, s.episode, policy, seed, cache);
}

Policy RandomPolicy(const RobotSpec& robot, PolicyKind kind = PolicyKind::kSinusoid) {
  internal::Rng rng(7);
  return GenomeToPolicy(kind, testing::RandomGenome(rng, FamilyOf(kind).genome_size), robot);
}

TEST(FieldEffectTest, EveryDeclaredFieldIsPerturbed) {
  std::set<std::string> perturbed;
  for (const Perturbation& p : Perturbations()) perturbed.insert(p.field);
  for (const std::string& field : DeclaredFields()) {
    EXPECT_TRUE(perturbed.contains(field)) << field << " is declared but has no perturbation here: add one";
  }
  for (const std::string& field : perturbed) EXPECT_TRUE(DeclaredFields().contains(field)) << field;
}

// The settle cache's key changes exactly with the fields the settle depends on, and the cache never
// changes a result: an evaluation of the changed set-up with a cache that holds the unchanged one's settle
// equals one that settles afresh. A field the settle reads but whose declaration says it does not (so
// that the key misses it) reuses a stale settle here and fails.
TEST(FieldEffectTest, TheSettleKeyHoldsWhatTheSettleDependsOn) {
  for (const Perturbation& p : Perturbations()) {
    SCOPED_TRACE(p.field + ": " + p.before.dump() + " -> " + p.after.dump());
    const Setting before = Patched(p.before), after = Patched(p.after);
    const bool key_changed = SettleKey(before.robot, before.condition, before.episode, 1) !=
                             SettleKey(after.robot, after.condition, after.episode, 1);
    EXPECT_EQ(key_changed, DeclaredSettle(p.field) == Settle::kDepends);

    const Policy policy = RandomPolicy(after.robot, p.kind);
    SettledCache cache;
    EvaluateIn(before, policy, 1, &cache);
    EXPECT_TRUE(SameBits(EvaluateIn(after, policy, 1, &cache), EvaluateIn(after, policy, 1)));
  }
}

// sim::Stochastic says whether evaluations on different seeds can differ: where it says no, two seeds
// give the same bits (a field that draws from the seed but is not declared stochastic fails here); where
// it says yes, the perturbation makes two seeds differ (so that the first check is not vacuous).
TEST(FieldEffectTest, StochasticSaysWhetherTheSeedChangesTheEvaluation) {
  int stochastic = 0;
  for (const Perturbation& p : Perturbations()) {
    SCOPED_TRACE(p.field + ": " + p.after.dump());
    const Setting after = Patched(p.after);
    const Policy policy = RandomPolicy(after.robot, p.kind);
    const Evaluation one = EvaluateIn(after, policy, 1), two = EvaluateIn(after, policy, 2);
    if (Stochastic(after.robot, after.condition, after.episode)) {
      ++stochastic;
      EXPECT_FALSE(SameBits(one, two));
    } else {
      EXPECT_TRUE(SameBits(one, two));
    }
  }
  // Noise, start jitter and its yaw, the three obstacle fields and the three terrain fields without a layout
  // seed, and the noise of the sensors a closed-loop controller reads (its block and three of its fields:
  // orientation, rate, contacts).
  EXPECT_EQ(stochastic, 13);
}

TEST(FieldEffectTest, ObstaclesAreStochasticExactlyWithoutALayoutSeed) {
  const auto stochastic = [](const nlohmann::json& patch) {
    const Setting s = Patched(patch);
    return Stochastic(s.robot, s.condition, s.episode);
  };
  EXPECT_FALSE(stochastic(nlohmann::json::object()));
  EXPECT_FALSE(stochastic(Cond("start_yaw_jitter_rad", 0.3)));  // no start jitter: no yaw turn either
  EXPECT_TRUE(stochastic({{"condition", {{"start_jitter_m", 0.1}, {"start_yaw_jitter_rad", 0}}}}));
  EXPECT_TRUE(stochastic(Cond("obstacles", "default")));
  EXPECT_TRUE(stochastic({{"condition", "obstacles"}}));
  EXPECT_FALSE(stochastic(Cond("obstacles", {{"layout_seed", 3}})));
  EXPECT_FALSE(stochastic(Cond("obstacles", {{"density_per_100m2", 0}})));
  // Stochastic fields add to each other; a fixed layout takes away only the obstacles' part.
  EXPECT_TRUE(stochastic({{"condition", {{"obstacles", {{"layout_seed", 3}}}, {"noise", 0.1}}}}));
}

// Under start jitter, and on terrain drawn from each seed, the settle depends on the evaluation seed (its
// key holds it); otherwise it does not.
TEST(FieldEffectTest, TheSettleKeyHoldsTheSeedOnlyWhenTheSettleIsStochastic) {
  for (const nlohmann::json& patch : {nlohmann::json::object(), Cond("noise", 0.1),
                                      DenseField({{"layout_seed", nullptr}}), Cond("broken_cables", {5})}) {
    const Setting s = Patched(patch);
    EXPECT_EQ(SettleKey(s.robot, s.condition, s.episode, 1), SettleKey(s.robot, s.condition, s.episode, 2))
        << patch.dump();
  }
  for (const nlohmann::json& patch :
       {Cond("start_jitter_m", 0.1), RoughTerrain({{"layout_seed", nullptr}})}) {
    const Setting s = Patched(patch);
    EXPECT_NE(SettleKey(s.robot, s.condition, s.episode, 1), SettleKey(s.robot, s.condition, s.episode, 2))
        << patch.dump();
  }
  // A fixed terrain settles alike on every seed.
  const Setting fixed = Patched(RoughTerrain());
  EXPECT_EQ(SettleKey(fixed.robot, fixed.condition, fixed.episode, 1),
            SettleKey(fixed.robot, fixed.condition, fixed.episode, 2));
}

// A block declared the same way, with a field added later: both derived facts pick it up from its
// declaration alone.
struct Weather {
  double gust_m_s = 0.0;   // stochastic when positive; the settle depends on it
  double rain_mm_h = 0.0;  // neither
};
TEST(FieldEffectTest, AFieldAddedLaterReachesBothDerivedFactsFromItsDeclaration) {
  using Effect = FieldEffect<Weather>;
  SimFields<Weather> fields;
  fields.Number("gust_m_s", &Weather::gust_m_s, 0.0, 50.0, "m/s", "gusts",
                Effect::Stochastic(Settle::kDepends, [](const Weather& w) { return w.gust_m_s > 0; }));
  fields.Number("rain_mm_h", &Weather::rain_mm_h, 0.0, 500.0, "mm/h", "rain",
                Effect::Deterministic(Settle::kIndependent));
  const auto key = [&](const Weather& w, bool* seeded) {
    nlohmann::json k;
    *seeded = false;
    AddSettleKey(fields, w, k, *seeded);
    return k;
  };
  bool seeded = true;
  EXPECT_EQ(key({}, &seeded), (nlohmann::json{{"gust_m_s", 0.0}}));
  EXPECT_FALSE(seeded);
  EXPECT_FALSE(AnyStochastic(fields, Weather{}));
  EXPECT_EQ(key({0.0, 3.0}, &seeded), (nlohmann::json{{"gust_m_s", 0.0}}));
  EXPECT_EQ(key({2.0, 0.0}, &seeded), (nlohmann::json{{"gust_m_s", 2.0}}));
  EXPECT_TRUE(seeded);
  EXPECT_TRUE(AnyStochastic(fields, Weather{2.0, 0.0}));
}

}  // namespace
}  // namespace sim
