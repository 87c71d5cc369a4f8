#include "sim/controller.h"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>

#include "base/demand.h"

namespace sim {
namespace {

using base::kTwoPi;

constexpr int kCpgGenesPerCable = 7;
constexpr int kFeedbackGenes = 9;

double Clip01(double x) { return std::clamp(x, 0.0, 1.0); }
// An angle's gene: its fraction of a turn, in [0, 1).
double AngleGene(double angle_rad) {
  const double a = std::fmod(std::fmod(angle_rad, kTwoPi) + kTwoPi, kTwoPi);
  return Clip01(a / kTwoPi);
}
// A gain in [-max, max] and its gene.
double Gain(double gene, double max) { return max * (2.0 * gene - 1.0); }
double GainGene(double gain, double max) { return Clip01((gain / max + 1.0) / 2.0); }

// A cable's signal C, A, omega, phi from its first four genes (the sinusoid's mapping, DESIGN.md §5).
CableSignal SignalOfGenes(const double* g, double l_g) {
  return {l_g * (kCMinRatio + (kCMaxRatio - kCMinRatio) * g[0]), l_g * kAMaxRatio * g[1],
          kOmegaMax_rad_s * g[2], kTwoPi * g[3]};
}
void GenesOfSignal(const CableSignal& c, double l_g, double* g) {
  g[0] = Clip01((c.C_m / l_g - kCMinRatio) / (kCMaxRatio - kCMinRatio));
  g[1] = Clip01(c.A_m / (l_g * kAMaxRatio));
  g[2] = Clip01(c.omega_rad_s / kOmegaMax_rad_s);
  g[3] = AngleGene(c.phi_rad);
}

std::vector<int> PerCable(int genes_per_cable, std::initializer_list<int> offsets) {
  std::vector<int> genes;
  for (int cable = 0; cable < kNumCables; ++cable) {
    for (int offset : offsets) genes.push_back(cable * genes_per_cable + offset);
  }
  return genes;
}

// ---- the controllers ----

class SinusoidController final : public Controller {
 public:
  explicit SinusoidController(const Policy& policy) : cables_(policy.cables) {
    for (int i = 0; i < kNumCables; ++i) amplitudes_m_[i] = cables_[i].A_m;
  }
  void Targets(double t_s, const SensorReading&, const std::array<double, 2>&,
               std::array<double, kNumCables>& targets) override {
    for (int i = 0; i < kNumCables; ++i) {
      const CableSignal& c = cables_[i];
      targets[i] = c.C_m + c.A_m * std::sin(c.omega_rad_s * t_s + c.phi_rad);
    }
  }

 private:
  const std::array<CableSignal, kNumCables> cables_;
};

// The two other cables of each cable's closed triangle.
std::array<std::array<int, 2>, kNumCables> TriangleMates() {
  std::array<std::array<int, 2>, kNumCables> mates{};
  for (const auto& triangle : kTriangles) {
    for (int k = 0; k < 3; ++k) mates[triangle[k]] = {triangle[(k + 1) % 3], triangle[(k + 2) % 3]};
  }
  return mates;
}

class CpgController final : public Controller {
 public:
  CpgController(const Policy& policy, double dt_s)
      : cables_(policy.cables), oscillators_(policy.oscillators), mates_(TriangleMates()), dt_s_(dt_s) {
    for (int i = 0; i < kNumCables; ++i) {
      amplitudes_m_[i] = cables_[i].A_m;
      theta_[i] = cables_[i].phi_rad;
    }
  }
  void Targets(double, const SensorReading& reading, const std::array<double, 2>&,
               std::array<double, kNumCables>& targets) override {
    if (started_) {
      // One explicit Euler step of the coupled phases, from the phases of the last step.
      std::array<double, kNumCables> next;
      for (int i = 0; i < kNumCables; ++i) {
        double pull = 0.0;
        for (int j : mates_[i]) {
          pull += std::sin(theta_[j] - theta_[i] - (cables_[j].phi_rad - cables_[i].phi_rad));
        }
        next[i] = theta_[i] + dt_s_ * (cables_[i].omega_rad_s + oscillators_[i].coupling_per_s * pull);
      }
      theta_ = next;
    }
    // A fresh reading: a cable whose rod end has just touched the ground resets its phase.
    if (!started_ || reading.t_s != last_reading_t_s_) {
      const uint32_t touched = started_ ? reading.contacts & ~last_contacts_ : 0u;
      for (int i = 0; touched && i < kNumCables; ++i) {
        if (!(touched >> kCables[i][0] & 1u) && !(touched >> kCables[i][1] & 1u)) continue;
        const CpgOscillator& o = oscillators_[i];
        theta_[i] += o.reset_gain * std::remainder(o.reset_phase_rad - theta_[i], kTwoPi);
      }
      last_contacts_ = reading.contacts;
      last_reading_t_s_ = reading.t_s;
    }
    started_ = true;
    for (int i = 0; i < kNumCables; ++i) {
      theta_[i] = std::fmod(theta_[i], kTwoPi);
      targets[i] = cables_[i].C_m + cables_[i].A_m * std::sin(theta_[i]);
    }
  }

 private:
  const std::array<CableSignal, kNumCables> cables_;
  const std::array<CpgOscillator, kNumCables> oscillators_;
  const std::array<std::array<int, 2>, kNumCables> mates_;
  const double dt_s_;
  std::array<double, kNumCables> theta_{};
  bool started_ = false;
  uint32_t last_contacts_ = 0;
  double last_reading_t_s_ = 0.0;
};

class FeedbackController final : public Controller {
 public:
  FeedbackController(const Policy& policy, const RobotSpec& robot, const Vector3& down)
      : gains_(policy.feedback), up_(-down[0], -down[1], -down[2]) {
    amplitudes_m_.fill(gains_.A_m);
    const NodePositions rest = RestNodePositions(robot.rod_length_m);
    for (int i = 0; i < kNumCables; ++i) {
      const auto& a = rest[kCables[i][0]];
      const auto& b = rest[kCables[i][1]];
      const btVector3 mid((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2);
      midpoint_B_[i] = mid / mid.length();
    }
  }
  void Targets(double, const SensorReading& reading, const std::array<double, 2>& goal,
               std::array<double, kNumCables>& targets) override {
    // The map acts on readings: between two it holds its targets.
    if (!started_ || reading.t_s != last_reading_t_s_ || goal != last_goal_) {
      Compute(reading, goal);
      started_ = true;
      last_reading_t_s_ = reading.t_s;
      last_goal_ = goal;
    }
    targets = targets_;
  }

 private:
  void Compute(const SensorReading& reading, const std::array<double, 2>& goal) {
    const auto& o = reading.orientation_WB;
    const btMatrix3x3 R(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[8]);
    // The goal direction made horizontal (perpendicular to up), and the side direction up x g.
    btVector3 g(goal[0], goal[1], 0.0);
    g -= up_ * up_.dot(g);
    const double g_length = g.length();
    g = g_length > 0 ? g / g_length : btVector3(1, 0, 0);
    const btVector3 side = up_.cross(g);
    const btVector3 rate_W =
        R * btVector3(reading.rate_B_rad_s[0], reading.rate_B_rad_s[1], reading.rate_B_rad_s[2]);
    const double roll = rate_W.dot(side);
    const FeedbackGains& k = gains_;
    for (int i = 0; i < kNumCables; ++i) {
      const btVector3 u = R * midpoint_B_[i];
      const double a = u.dot(g), z = u.dot(up_), l = u.dot(side);
      const double contact =
          0.5 * ((reading.contacts >> kCables[i][0] & 1u) + (reading.contacts >> kCables[i][1] & 1u));
      const double s = k.bias + k.along * a + k.height * z + k.along_height * a * z + k.lateral2 * l * l +
                       k.contact * contact + k.roll_rate * roll * a;
      targets_[i] = k.C_m + k.A_m * std::tanh(s);
    }
  }

  const FeedbackGains gains_;
  const btVector3 up_;
  std::array<btVector3, kNumCables> midpoint_B_;
  std::array<double, kNumCables> targets_{};
  bool started_ = false;
  double last_reading_t_s_ = 0.0;
  std::array<double, 2> last_goal_{};
};

}  // namespace

const std::vector<PolicyFamily>& PolicyFamilies() {
  static const auto* families = new std::vector<PolicyFamily>{
      {PolicyKind::kSinusoid,
       "sinusoid",
       "open loop, y_i(t) = C_i + A_i sin(omega_i t + phi_i) (the paper's)",
       kGenomeSize,
       kGenesPerCable,
       {"C", "A", "omega", "phi"},
       PerCable(kGenesPerCable, {3}),
       false},
      {PolicyKind::kCpg,
       "cpg",
       "coupled oscillators, one per cable, coupled within each cable triangle, with contact-triggered "
       "phase reset",
       kNumCables * kCpgGenesPerCable,
       kCpgGenesPerCable,
       {"C", "A", "omega", "phi", "coupling", "reset_phase", "reset_gain"},
       PerCable(kCpgGenesPerCable, {3, 5}),
       true},
      {PolicyKind::kFeedback,
       "feedback",
       "closed loop: every cable's target from the sensed orientation, contacts, roll rate and the goal, "
       "with gains shared by all cables (acts from any base face, toward any heading)",
       kFeedbackGenes,
       0,
       {"C", "A", "bias", "along", "height", "along_height", "lateral2", "contact", "roll_rate"},
       {},
       true},
  };
  return *families;
}

const PolicyFamily& FamilyOf(PolicyKind kind) { return PolicyFamilies()[static_cast<size_t>(kind)]; }

Policy GenomeToPolicy(PolicyKind kind, std::span<const double> genome, const RobotSpec& robot) {
  BASE_DEMAND(genome.size() == static_cast<size_t>(FamilyOf(kind).genome_size));
  const double l_g = robot.cable_length_m();
  Policy policy;
  policy.kind = kind;
  switch (kind) {
    case PolicyKind::kSinusoid:
      for (int i = 0; i < kNumCables; ++i) policy.cables[i] = SignalOfGenes(&genome[kGenesPerCable * i], l_g);
      break;
    case PolicyKind::kCpg:
      for (int i = 0; i < kNumCables; ++i) {
        const double* g = &genome[kCpgGenesPerCable * i];
        policy.cables[i] = SignalOfGenes(g, l_g);
        policy.oscillators[i] = {kCpgCouplingMax_per_s * g[4], kTwoPi * g[5], g[6]};
      }
      break;
    case PolicyKind::kFeedback: {
      const double* g = genome.data();
      FeedbackGains& k = policy.feedback;
      k.C_m = l_g * (kCMinRatio + (kCMaxRatio - kCMinRatio) * g[0]);
      k.A_m = l_g * kAMaxRatio * g[1];
      double* gains[] = {&k.bias,     &k.along,   &k.height,   &k.along_height,
                         &k.lateral2, &k.contact, &k.roll_rate};
      for (int j = 0; j < 7; ++j) *gains[j] = Gain(g[2 + j], kFeedbackGainMax);
      break;
    }
  }
  return policy;
}

std::vector<double> PolicyToGenome(const Policy& policy, const RobotSpec& robot) {
  const double l_g = robot.cable_length_m();
  std::vector<double> genome(FamilyOf(policy.kind).genome_size);
  switch (policy.kind) {
    case PolicyKind::kSinusoid:
      for (int i = 0; i < kNumCables; ++i) GenesOfSignal(policy.cables[i], l_g, &genome[kGenesPerCable * i]);
      break;
    case PolicyKind::kCpg:
      for (int i = 0; i < kNumCables; ++i) {
        double* g = &genome[kCpgGenesPerCable * i];
        GenesOfSignal(policy.cables[i], l_g, g);
        const CpgOscillator& o = policy.oscillators[i];
        g[4] = Clip01(o.coupling_per_s / kCpgCouplingMax_per_s);
        g[5] = AngleGene(o.reset_phase_rad);
        g[6] = Clip01(o.reset_gain);
      }
      break;
    case PolicyKind::kFeedback: {
      const FeedbackGains& k = policy.feedback;
      genome[0] = Clip01((k.C_m / l_g - kCMinRatio) / (kCMaxRatio - kCMinRatio));
      genome[1] = Clip01(k.A_m / (l_g * kAMaxRatio));
      const double gains[] = {k.bias, k.along, k.height, k.along_height, k.lateral2, k.contact, k.roll_rate};
      for (int j = 0; j < 7; ++j) genome[2 + j] = GainGene(gains[j], kFeedbackGainMax);
      break;
    }
  }
  return genome;
}

Policy GenomeToPolicy(std::span<const double> genome, const RobotSpec& robot) {
  return GenomeToPolicy(PolicyKind::kSinusoid, genome, robot);
}

std::unique_ptr<Controller> MakeController(const Policy& policy, const RobotSpec& robot, double dt_s,
                                           const Vector3& down) {
  switch (policy.kind) {
    case PolicyKind::kCpg:
      return std::make_unique<CpgController>(policy, dt_s);
    case PolicyKind::kFeedback:
      return std::make_unique<FeedbackController>(policy, robot, down);
    case PolicyKind::kSinusoid:
      break;
  }
  return std::make_unique<SinusoidController>(policy);
}

}  // namespace sim
