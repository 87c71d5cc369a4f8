#include "jobs/task.h"

#include <bit>
#include <limits>
#include <type_traits>

#include "base/json.h"
#include "sim/controller.h"

namespace jobs {

base::Result<TaskSetup> PolicySetup(const sim::RobotSpec& robot, const sim::Condition& condition,
                                    const sim::Episode& episode, const nlohmann::json& policy_json) {
  BASE_TRY(policy, sim::PolicyFromJson(policy_json, robot));
  TaskSetup setup;
  setup.robot = robot;
  setup.condition = condition;
  setup.episode = episode;
  setup.policy_json = policy_json;
  setup.policy = std::move(policy).value();
  return setup;
}

std::optional<std::string> TaskGenomeError(const TaskSetup& setup, std::span<const double> genome) {
  if (setup.policy) {
    if (!genome.empty()) return "a task of a fixed policy takes no genome";
    return std::nullopt;
  }
  const size_t genes = setup.reduced_genome ? sim::kHandcodedGenomeSize
                                            : static_cast<size_t>(sim::FamilyOf(setup.kind).genome_size);
  if (genome.size() != genes) {
    return "the genome has " + std::to_string(genome.size()) + " genes, not " + std::to_string(genes);
  }
  return std::nullopt;
}

sim::Policy TaskPolicy(const TaskSetup& setup, std::span<const double> genome) {
  if (setup.policy) return *setup.policy;
  return setup.reduced_genome ? sim::HandcodedGenomeToPolicy(genome, setup.robot)
                              : sim::GenomeToPolicy(setup.kind, genome, setup.robot);
}

sim::Evaluation RunTask(const TaskSetup& setup, std::span<const double> genome, uint64_t seed,
                        sim::SettledCache* cache, std::stop_token stop) {
  return sim::Evaluate(setup.robot, setup.condition, setup.episode, TaskPolicy(setup, genome), seed, cache,
                       std::move(stop), sim::DrawGoal(setup.task, seed));
}

EncodedSetup EncodeSetup(const TaskSetup& setup) {
  nlohmann::json j = {{"robot", sim::ToJson(setup.robot)},
                      {"condition", sim::ToJson(setup.condition)},
                      {"episode", sim::ToJson(setup.episode)},
                      {"task", base::TaskFields().Write(setup.task)}};
  if (setup.policy) {
    j["policy"] = setup.policy_json;
  } else {
    j["reduced_genome"] = setup.reduced_genome;
    j["policy_kind"] = sim::PolicyKindName(setup.kind);
  }
  EncodedSetup encoded;
  encoded.text = j.dump();
  uint64_t hash = 14695981039346656037ull;  // FNV-1a 64
  for (unsigned char c : encoded.text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  encoded.key = hash;
  return encoded;
}

base::Result<TaskSetup> DecodeSetup(std::string_view text) {
  auto parsed = base::ParseJson(text);
  if (!parsed) return sim::InvalidField("setup", parsed.error().message);
  const nlohmann::json& j = *parsed;
  if (!j.is_object()) return sim::InvalidField("setup", "must be a JSON object");
  for (const char* key : {"robot", "condition", "episode"}) {
    if (!j.contains(key)) return sim::InvalidField(key, "is required");
  }
  BASE_TRY(robot, sim::RobotFromJson(j.at("robot")));
  BASE_TRY(condition, sim::ConditionFromJson(j.at("condition")));
  BASE_TRY(episode, sim::EpisodeFromJson(j.at("episode")));
  base::Task task;
  if (const auto given = j.find("task"); given != j.end()) {
    base::FieldErrors errors;
    task = base::TaskFields().Read(*given, "task", errors);
    if (!errors.empty()) return sim::InvalidField(errors.front().field, errors.front().message);
  }
  if (j.contains("policy")) {
    BASE_TRY(setup, PolicySetup(*robot, *condition, *episode, j.at("policy")));
    setup->task = task;
    return setup;
  }
  const auto reduced = j.find("reduced_genome");
  if (reduced == j.end() || !reduced->is_boolean())
    return sim::InvalidField("reduced_genome", "must be a boolean");
  TaskSetup setup;
  setup.robot = std::move(robot).value();
  setup.condition = std::move(condition).value();
  setup.episode = std::move(episode).value();
  setup.reduced_genome = reduced->get<bool>();
  setup.task = task;
  const auto kind = j.find("policy_kind");
  const auto named =
      kind != j.end() && kind->is_string() ? sim::PolicyKindNamed(kind->get<std::string>()) : std::nullopt;
  if (!named) return sim::InvalidField("policy_kind", "must name a controller family");
  setup.kind = *named;
  return setup;
}

// ---- the wire form -------------------------------------------------------------------------------

namespace {

enum class Type : uint8_t { kHello = 1, kTask = 2, kCancel = 3, kResult = 4, kStop = 5, kPing = 6 };

class Writer {
 public:
  void U8(uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void U64(uint64_t v) {
    for (int i = 0; i < 8; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  }
  void I64(int64_t v) { U64(static_cast<uint64_t>(v)); }
  void F64(double v) { U64(std::bit_cast<uint64_t>(v)); }
  void Bool(bool v) { U8(v ? 1 : 0); }
  void U32(uint32_t v) {
    for (int i = 0; i < 4; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  }
  void Text(std::string_view s) {
    U32(static_cast<uint32_t>(s.size()));
    out_.append(s);
  }
  // An evaluation's field, by its type.
  void Field(double v) { F64(v); }
  void Field(int v) { I64(v); }
  void Field(bool v) { Bool(v); }
  void Field(uint64_t v) { U64(v); }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

// Reads fields off the bytes; any failure sticks (`ok` false) and later reads return zeros.
class Reader {
 public:
  explicit Reader(std::string_view bytes) : in_(bytes) {}
  bool ok() const { return ok_; }
  bool AtEnd() const { return pos_ == in_.size(); }
  uint8_t U8() {
    if (!Need(1)) return 0;
    return static_cast<uint8_t>(in_[pos_++]);
  }
  uint32_t U32() {
    if (!Need(4)) return 0;
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<uint8_t>(in_[pos_++])) << (8 * i);
    return v;
  }
  uint64_t U64() {
    if (!Need(8)) return 0;
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(static_cast<uint8_t>(in_[pos_++])) << (8 * i);
    return v;
  }
  int64_t I64() { return static_cast<int64_t>(U64()); }
  double F64() { return std::bit_cast<double>(U64()); }
  // An evaluation's field, by its type.
  void Field(double& v) { v = F64(); }
  void Field(int& v) {
    const int64_t wide = I64();
    if (wide < std::numeric_limits<int>::min() || wide > std::numeric_limits<int>::max()) ok_ = false;
    v = static_cast<int>(wide);
  }
  void Field(bool& v) { v = Bool(); }
  void Field(uint64_t& v) { v = U64(); }
  bool Bool() {
    const uint8_t v = U8();
    if (v > 1) ok_ = false;
    return v == 1;
  }
  std::string Text(size_t limit) {
    const size_t size = U32();
    if (size > limit || !Need(size)) {
      ok_ = false;
      return {};
    }
    std::string s(in_.substr(pos_, size));
    pos_ += size;
    return s;
  }
  std::vector<double> Genes(size_t limit) {
    const size_t count = U32();
    if (count > limit || !Need(count * 8)) {
      ok_ = false;
      return {};
    }
    std::vector<double> genes(count);
    for (double& gene : genes) gene = F64();
    return genes;
  }

 private:
  bool Need(size_t n) {
    if (!ok_ || in_.size() - pos_ < n) ok_ = false;
    return ok_;
  }
  std::string_view in_;
  size_t pos_ = 0;
  bool ok_ = true;
};

// Calls fn on every field of sim::Evaluation, in declaration order: the one list of its wire form.
template <class E, class Fn>
void ForEachField(E& e, Fn&& fn) {
  fn(e.distance_m);
  fn(e.path_length_m);
  for (auto& x : e.final_com_m) fn(x);
  fn(e.rotation_rad);
  fn(e.face_changes);
  fn(e.rod_axial_spin_rad_s);
  fn(e.airborne_fraction);
  fn(e.energy_J);
  fn(e.peak_tension_N);
  fn(e.peak_motor_speed_m_s);
  fn(e.stretch_blocked_fraction);
  fn(e.speed_capped_fraction);
  fn(e.acceleration_capped_fraction);
  fn(e.froude_number);
  fn(e.rotation_rate_rpm);
  fn(e.obstacles_touched);
  fn(e.noise_rest_length_dev_rel);
  fn(e.goal_heading_rad);
  fn(e.heading_displacement_m);
  fn(e.target_progress_m);
  fn(e.stable);
  fn(e.stopped);
  fn(e.seed);
}

void WriteEvaluation(Writer& w, const sim::Evaluation& e) {
  ForEachField(e, [&w](const auto& field) { w.Field(field); });
}

sim::Evaluation ReadEvaluation(Reader& r) {
  sim::Evaluation e;
  ForEachField(e, [&r](auto& field) { r.Field(field); });
  return e;
}

}  // namespace

std::string EncodeMessage(const Message& message) {
  Writer w;
  std::visit(
      [&w](const auto& m) {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, HelloMessage>) {
          w.U8(static_cast<uint8_t>(Type::kHello));
          w.I64(m.threads);
        } else if constexpr (std::is_same_v<M, TaskMessage>) {
          w.U8(static_cast<uint8_t>(Type::kTask));
          w.U64(m.id);
          w.U64(m.key);
          w.Bool(m.reset);
          w.Text(m.setup);
          w.U32(static_cast<uint32_t>(m.genome.size()));
          for (double gene : m.genome) w.F64(gene);
          w.U64(m.seed);
        } else if constexpr (std::is_same_v<M, CancelMessage>) {
          w.U8(static_cast<uint8_t>(Type::kCancel));
          w.U64(m.id);
        } else if constexpr (std::is_same_v<M, ResultMessage>) {
          w.U8(static_cast<uint8_t>(Type::kResult));
          w.U64(m.id);
          w.U8(static_cast<uint8_t>(m.status));
          WriteEvaluation(w, m.evaluation);
          w.F64(m.seconds);
          w.Text(m.error);
        } else if constexpr (std::is_same_v<M, PingMessage>) {
          w.U8(static_cast<uint8_t>(Type::kPing));
        } else {
          w.U8(static_cast<uint8_t>(Type::kStop));
        }
      },
      message);
  return w.Take();
}

std::optional<Message> DecodeMessage(std::string_view bytes) {
  Reader r(bytes);
  Message message;
  switch (static_cast<Type>(r.U8())) {
    case Type::kHello: {
      const int64_t threads = r.I64();
      if (threads < 1 || threads > 1 << 20) return std::nullopt;
      message = HelloMessage{static_cast<int32_t>(threads)};
      break;
    }
    case Type::kTask: {
      TaskMessage m;
      m.id = r.U64();
      m.key = r.U64();
      m.reset = r.Bool();
      m.setup = r.Text(kMaxMessageText);
      m.genome = r.Genes(kMaxMessageGenes);
      m.seed = r.U64();
      message = std::move(m);
      break;
    }
    case Type::kCancel:
      message = CancelMessage{r.U64()};
      break;
    case Type::kResult: {
      ResultMessage m;
      m.id = r.U64();
      const uint8_t status = r.U8();
      if (status > static_cast<uint8_t>(TaskStatus::kFailed)) return std::nullopt;
      m.status = static_cast<TaskStatus>(status);
      m.evaluation = ReadEvaluation(r);
      m.seconds = r.F64();
      m.error = r.Text(kMaxMessageText);
      message = std::move(m);
      break;
    }
    case Type::kStop:
      message = StopMessage{};
      break;
    case Type::kPing:
      message = PingMessage{};
      break;
    default:
      return std::nullopt;
  }
  if (!r.ok() || !r.AtEnd()) return std::nullopt;
  return message;
}

}  // namespace jobs
