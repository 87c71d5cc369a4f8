// Analytic objectives on [0,1]^d written as maximisation, and small helpers shared by the optim tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <numbers>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "base/demand.h"
#include "optim/config.h"
#include "optim/driver.h"
#include "optim/evaluator.h"
#include "optim/optimizer.h"
#include "optim/rng.h"

namespace optim::testing {

// The optimum of the shifted objectives: c_i = 0.25 + 0.5 frac(i phi), spread over [0.25, 0.75] (inside
// the box, away from its faces, so that clipping never helps).
inline double Centre(size_t i) {
  const double golden = 0.6180339887498949;
  const double t = static_cast<double>(i) * golden;
  return 0.25 + 0.5 * (t - std::floor(t));
}

// Shifted sphere: f(x) = -sum (x_i - c_i)^2, maximum 0 at x = c. Ignores the seed.
inline double ShiftedSphere(std::span<const double> x, uint64_t /*seed*/) {
  double sum = 0.0;
  for (size_t i = 0; i < x.size(); ++i) sum += (x[i] - Centre(i)) * (x[i] - Centre(i));
  return -sum;
}

// E[-f] for x uniform in [0,1]^d: per gene E[(u - c)^2] = Var(u) + (1/2 - c)^2 = 1/12 + (1/2 - c)^2.
inline double SphereUniformMeanError(size_t d) {
  double sum = 0.0;
  for (size_t i = 0; i < d; ++i) sum += 1.0 / 12.0 + (0.5 - Centre(i)) * (0.5 - Centre(i));
  return sum;
}

// The per-gene variance of (u - c_i)^2 for u ~ U(0,1): E[(u-c)^4] - E[(u-c)^2]^2 with
// E[(u-c)^2] = ((1-c)^3 + c^3) / 3 and E[(u-c)^4] = ((1-c)^5 + c^5) / 5. Summed over genes it is the
// variance of -f at a uniform random genome (genes are independent).
inline double SphereUniformVariance(size_t d) {
  double sum = 0.0;
  for (size_t i = 0; i < d; ++i) {
    const double c = Centre(i);
    const double m2 = (std::pow(1.0 - c, 3) + std::pow(c, 3)) / 3.0;
    const double m4 = (std::pow(1.0 - c, 5) + std::pow(c, 5)) / 5.0;
    sum += m4 - m2 * m2;
  }
  return sum;
}

// Scale from genome units to the usual Rastrigin domain: z = kRastriginScale (x - c), so x in [0,1]
// covers about [-7.7, 7.7] around the optimum, ~15 local optima per gene.
inline constexpr double kRastriginScale = 10.24;

// Separable Rastrigin: f(x) = -sum [z_i^2 - 10 cos(2 pi z_i) + 10], z_i = 10.24 (x_i - c_i); maximum 0 at
// x = c. Ignores the seed.
inline double SeparableRastrigin(std::span<const double> x, uint64_t /*seed*/) {
  double sum = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double z = kRastriginScale * (x[i] - Centre(i));
    sum += z * z - 10.0 * std::cos(2.0 * std::numbers::pi * z) + 10.0;
  }
  return -sum;
}

// Mean and variance of -f for the separable Rastrigin at a uniform random genome: per gene the moments of
// h(u) = z^2 - 10 cos(2 pi z) + 10, z = 10.24 (u - c_i), by composite Simpson quadrature over u in [0, 1]
// with 20000 intervals (error bound (1/20000)^4 max|h^(4)| / 180, below 1e-6 per gene), summed over genes.
inline std::pair<double, double> RastriginUniformMoments(size_t d) {
  constexpr int kIntervals = 20000;
  double mean = 0.0, variance = 0.0;
  for (size_t i = 0; i < d; ++i) {
    double m1 = 0.0, m2 = 0.0;
    for (int k = 0; k <= kIntervals; ++k) {
      const double u = static_cast<double>(k) / kIntervals;
      const double z = kRastriginScale * (u - Centre(i));
      const double h = z * z - 10.0 * std::cos(2.0 * std::numbers::pi * z) + 10.0;
      const double weight = (k == 0 || k == kIntervals) ? 1.0 : (k % 2 == 1 ? 4.0 : 2.0);
      m1 += weight * h;
      m2 += weight * h * h;
    }
    m1 /= 3.0 * kIntervals;
    m2 /= 3.0 * kIntervals;
    mean += m1;
    variance += m2 - m1 * m1;
  }
  return {mean, variance};
}

// A seed-dependent objective (sphere plus seeded noise in [0, 0.01)): its value depends on which seed
// each evaluation gets, so it exposes any dependence of seeds on threads or order.
inline double NoisySphere(std::span<const double> x, uint64_t seed) {
  Rng rng(seed);
  return ShiftedSphere(x, seed) + 0.01 * rng.Uniform();
}

// The configuration parsed from JSON; aborts the test binary on a bad literal (a test bug).
inline AlgorithmConfig Config(const nlohmann::json& j) {
  auto config = AlgorithmFromJson(j);
  BASE_DEMAND(config.ok());
  return config.value();
}

// A fresh optimiser; aborts on a bad configuration (a test bug).
// A problem whose objective evaluates each candidate `repeats` times (on common random numbers if `crn`).
inline Problem WithRepeats(int repeats, bool crn = false) {
  Problem problem;
  problem.objective = ObjectiveSpec{repeats, crn};
  return problem;
}

inline std::unique_ptr<Optimizer> Make(const nlohmann::json& j, int dimension, uint64_t seed,
                                       const Problem& problem = {}) {
  auto optimizer = MakeOptimizer(Config(j), dimension, seed, problem);
  BASE_DEMAND(optimizer.ok());
  return std::move(optimizer).value();
}

// Runs `optimizer` to `budget` on `objective` and returns the history rows (wall_s zeroed, so rows can be
// compared exactly). The evaluations an optimiser replays on Load (nlopt) are appended to `evaluations`
// when given, as the daemon stores them.
inline std::vector<nlohmann::json> RunToBudget(Optimizer& optimizer, ThreadPool& pool,
                                               const Objective& objective, uint64_t job_seed,
                                               const Budget& budget,
                                               std::vector<EvaluationRecord>* evaluations = nullptr) {
  std::vector<nlohmann::json> rows;
  auto outcome =
      RunGenerations(optimizer, pool, objective, job_seed, budget, [&](const GenerationOutcome& g) {
        GenerationStats copy = g.stats;
        copy.wall_s = 0.0;
        rows.push_back(base::HistoryRowJson(copy, 0.0));  // no robot here: no Froude factor
        if (evaluations) evaluations->insert(evaluations->end(), g.evaluations.begin(), g.evaluations.end());
        return true;
      });
  BASE_DEMAND(outcome.ok());
  return rows;
}

}  // namespace optim::testing
