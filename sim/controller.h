// The controller families behind one interface (docs/model.md, "Controllers"): one row per family
// (`policy.kind`) with its genome layout, bounds and how CCEA may split it, and the runtime Controller that
// the motor stage asks for every cable's target each control step.
#pragma once

#include <array>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "sim/policy.h"
#include "sim/robot.h"
#include "sim/sensors.h"

namespace sim {

// One family's row. Rows are constant and made once.
struct PolicyFamily {
  PolicyKind kind;
  std::string name;     // its `policy.kind`
  std::string summary;  // one line
  int genome_size = 0;  // genes in [0, 1]
  // Genes per cable when cable i owns genes [i g, (i + 1) g) (CCEA can give each cable an agent); 0 when
  // every gene is shared by all cables (CCEA can only split it gene by gene).
  int genes_per_cable = 0;
  std::vector<std::string> gene_names;  // of one cable's genes (per-cable families) or of every gene
  std::vector<int> periodic_genes;      // genes that wrap around (phases)
  bool closed_loop = false;             // it reads the sensors and the goal
};

// Every family, in PolicyKind order; the row of one.
const std::vector<PolicyFamily>& PolicyFamilies();
const PolicyFamily& FamilyOf(PolicyKind kind);

// A policy running in one episode: every control step the motor stage asks it for every cable's target
// rest length. Thread safety: none (one per episode).
class Controller {
 public:
  virtual ~Controller() = default;
  // The targets at control time t_s (steps of the episode's dt from 0, one call per step, in order), given
  // the latest sensor reading (its t_s says when it was taken) and the goal's unit horizontal direction
  // (GoalDirection at the current centre of mass; (1, 0) without a goal). Open-loop families read
  // neither.
  virtual void Targets(double t_s, const SensorReading& reading, const std::array<double, 2>& goal,
                       std::array<double, kNumCables>& targets) = 0;
  // Each cable's amplitude A_i, the scale of the actuation noise (Condition::noise).
  const std::array<double, kNumCables>& amplitudes_m() const { return amplitudes_m_; }

 protected:
  std::array<double, kNumCables> amplitudes_m_{};
};

// The controller of `policy` on `robot`, stepped every `dt_s`, with gravity along the unit vector `down`.
std::unique_ptr<Controller> MakeController(const Policy& policy, const RobotSpec& robot, double dt_s,
                                           const Vector3& down);

}  // namespace sim
