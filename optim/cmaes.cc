// `cmaes` (DESIGN.md §8): our own CMA-ES, following N. Hansen, "The CMA Evolution Strategy: A Tutorial"
// (arXiv:1604.00772, 2016), Table 1 defaults with positive recombination weights (no active update).
//
// Why not pagmo2's pagmo::cmaes (2.18): it is not ask/tell. Its evolve(population) samples, evaluates
// (serially, through problem::fitness; no batch evaluator support) and updates in one call, so our
// per-generation parallel batch with per-evaluation seeds (DESIGN.md §9) could only be had by running
// evolve on a side thread behind a blocking problem, as for NLopt. Its adapted state (mean, C, B, D,
// paths, sigma) lives in private `mutable` members, saved only through Boost.Serialization archives (no
// JSON, no field-level checks), and it draws its samples with std::normal_distribution over
// std::mt19937, whose outputs are implementation-defined, so a checkpoint would not be portable and a
// resumed run would depend on the standard library. CMA-ES is ~150 lines, so an own implementation with
// the whole state as plain JSON data is simpler and fully deterministic.
//
// Box handling: candidates x_k = m + sigma B D z_k are sampled unconstrained; Ask() hands out x_k clipped
// to [0, 1] (so the objective is f(clip(x))), periodic genes (the phase) wrapped mod 1 instead; the update
// uses the unclipped x_k, and the new mean is put into the box the same way. sigma is capped at kMaxSigma (a
// flat objective would otherwise grow it without bound). Scores are maximised (candidates ranked best first).
//
// State: mean, sigma, C, the evolution paths p_sigma and p_c, the eigendecomposition B, D of C as of
// generation eigen_generation (updated lazily, every `eigen_interval` generations, as the tutorial
// recommends), the current unclipped candidates and the generator.
#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <utility>

#include "base/demand.h"
#include "optim/algorithms.h"
#include "optim/json_util.h"
#include "optim/registry.h"

namespace optim::internal {

// The configuration of `cmaes`.
struct CmaesConfig {
  int population = 0;   // lambda; 0 for Hansen's default 4 + floor(3 ln d)
  double sigma0 = 0.3;  // the initial step size, in genome units
};

namespace {

// Reads `population`: 0 (the default lambda) or [2, kMaxPopulation].
void ReadLambda(const nlohmann::json& v, const std::string& path, CmaesConfig& out,
                base::FieldErrors& errors) {
  const auto x = base::Fields<CmaesConfig>::ReadInteger(v, path, 0, kMaxPopulation, errors);
  if (!x) return;
  if (*x == 1)
    return errors.Add(path, "must be 0 (default) or in [2, " + std::to_string(kMaxPopulation) + "], got 1");
  out.population = static_cast<int>(*x);
}

// Reads `sigma0`: a number in (0, 1].
void ReadSigma0(const nlohmann::json& v, const std::string& path, CmaesConfig& out,
                base::FieldErrors& errors) {
  const auto x = base::Fields<CmaesConfig>::ReadNumber(v, path, 0.0, 1.0, errors);
  if (!x) return;
  if (!(*x > 0.0)) return errors.Add(path, "must be in (0, 1], got " + v.dump());
  out.sigma0 = *x;
}

const base::Fields<CmaesConfig>& CmaesFields() {
  static const auto* fields = [] {
    auto* f = new base::Fields<CmaesConfig>("CMA-ES (Hansen 2016), our own implementation.");
    f->Custom(
         "population", "integer", ("0 or [2, " + std::to_string(kMaxPopulation) + "]").c_str(),
         {{"type", "integer"}, {"minimum", 0}, {"maximum", kMaxPopulation}, {"not", {{"enum", {1}}}}},
         ReadLambda, [](const CmaesConfig& c) { return nlohmann::json(c.population); }, "",
         "lambda, candidates sampled per generation; 0 for Hansen's default 4 + floor(3 ln d) (17 for 96 "
         "genes)")
        .Custom(
            "sigma0", "number", "(0, 1]", {{"type", "number"}, {"exclusiveMinimum", 0}, {"maximum", 1}},
            ReadSigma0, [](const CmaesConfig& c) { return nlohmann::json(c.sigma0); }, "",
            "the initial step size sigma_0, in genome units (the box is [0, 1])");
    return f;
  }();
  return *fields;
}

constexpr double kMaxSigma = 10.0;  // [genome units]; 30x the box width of sigma0's default scale

// Strategy parameters (Hansen 2016, Table 1) for dimension n and population lambda.
struct CmaesParams {
  int lambda = 0;
  int mu = 0;
  std::vector<double> weights;  // mu positive weights summing to 1
  double mu_eff = 0.0;
  double c_sigma = 0.0, d_sigma = 0.0, c_c = 0.0, c_1 = 0.0, c_mu = 0.0;
  double chi_n = 0.0;  // E||N(0, I)||
  int eigen_interval = 1;
};

CmaesParams MakeParams(int n, int population) {
  CmaesParams p;
  const double dn = n;
  p.lambda = population > 0 ? population : 4 + static_cast<int>(std::floor(3.0 * std::log(dn)));
  p.mu = p.lambda / 2;
  double sum = 0.0;
  for (int i = 0; i < p.mu; ++i) {
    p.weights.push_back(std::log((p.lambda + 1) / 2.0) - std::log(i + 1.0));
    sum += p.weights.back();
  }
  double sum_sq = 0.0;
  for (double& w : p.weights) {
    w /= sum;
    sum_sq += w * w;
  }
  p.mu_eff = 1.0 / sum_sq;
  p.c_sigma = (p.mu_eff + 2.0) / (dn + p.mu_eff + 5.0);
  p.d_sigma = 1.0 + 2.0 * std::max(0.0, std::sqrt((p.mu_eff - 1.0) / (dn + 1.0)) - 1.0) + p.c_sigma;
  p.c_c = (4.0 + p.mu_eff / dn) / (dn + 4.0 + 2.0 * p.mu_eff / dn);
  p.c_1 = 2.0 / ((dn + 1.3) * (dn + 1.3) + p.mu_eff);
  p.c_mu =
      std::min(1.0 - p.c_1, 2.0 * (p.mu_eff - 2.0 + 1.0 / p.mu_eff) / ((dn + 2.0) * (dn + 2.0) + p.mu_eff));
  p.chi_n = std::sqrt(dn) * (1.0 - 1.0 / (4.0 * dn) + 1.0 / (21.0 * dn * dn));
  p.eigen_interval = std::max(1, static_cast<int>(p.lambda / (p.c_1 + p.c_mu) / dn / 10.0));
  return p;
}

// Eigendecomposition of the symmetric n x n matrix `a` (row-major) by cyclic Jacobi rotations
// (Golub & Van Loan, Matrix Computations, §8.5): a = V diag(values) V^T with orthonormal columns of V.
void SymmetricEigen(std::vector<double> a, int n, std::vector<double>& values, std::vector<double>& vectors) {
  const auto N = static_cast<size_t>(n);
  vectors.assign(N * N, 0.0);
  for (size_t i = 0; i < N; ++i) vectors[i * N + i] = 1.0;
  double total = 0.0;
  for (double x : a) total += x * x;
  for (int sweep = 0; sweep < 60; ++sweep) {
    // Converged when the off-diagonal part is negligible against the whole matrix.
    double off = 0.0;
    for (size_t p = 0; p < N; ++p) {
      for (size_t q = p + 1; q < N; ++q) off += a[p * N + q] * a[p * N + q];
    }
    if (off <= 1e-32 * total) break;
    for (size_t p = 0; p < N; ++p) {
      for (size_t q = p + 1; q < N; ++q) {
        const double apq = a[p * N + q];
        if (apq == 0.0) continue;
        // The rotation that zeroes a[p][q] (sym.schur2).
        const double tau = (a[q * N + q] - a[p * N + p]) / (2.0 * apq);
        const double t = tau >= 0.0 ? 1.0 / (tau + std::sqrt(1.0 + tau * tau))
                                    : -1.0 / (-tau + std::sqrt(1.0 + tau * tau));
        const double c = 1.0 / std::sqrt(1.0 + t * t), s = t * c;
        // a <- a J (columns p, q), then a <- J^T a (rows p, q), then V <- V J.
        for (size_t k = 0; k < N; ++k) {
          const double akp = a[k * N + p], akq = a[k * N + q];
          a[k * N + p] = c * akp - s * akq;
          a[k * N + q] = s * akp + c * akq;
        }
        for (size_t k = 0; k < N; ++k) {
          const double apk = a[p * N + k], aqk = a[q * N + k];
          a[p * N + k] = c * apk - s * aqk;
          a[q * N + k] = s * apk + c * aqk;
        }
        a[p * N + q] = a[q * N + p] = 0.0;
        for (size_t k = 0; k < N; ++k) {
          const double vkp = vectors[k * N + p], vkq = vectors[k * N + q];
          vectors[k * N + p] = c * vkp - s * vkq;
          vectors[k * N + q] = s * vkp + c * vkq;
        }
      }
    }
  }
  values.resize(N);
  for (size_t i = 0; i < N; ++i) values[i] = a[i * N + i];
}

// Reads an array of `size` finite numbers saved as `what` ("C", "candidates[2]"); otherwise an
// invalid_state Error on "state.<what>", or on the offending number ("state.C[4]").
Result<std::vector<double>> FiniteVector(const nlohmann::json& j, size_t size, const std::string& what) {
  const std::string field = "state." + what;
  if (!j.is_array() || j.size() != size) {
    return InvalidState(field, what + " must have " + std::to_string(size) + " numbers");
  }
  std::vector<double> out;
  out.reserve(size);
  for (size_t i = 0; i < size; ++i) {
    // A non-number is not finite: it is refused here, not by nlohmann::json's get.
    const double x = j[i].is_number() ? j[i].get<double>() : std::nan("");
    if (!std::isfinite(x))
      return InvalidState(field + "[" + std::to_string(i) + "]", what + " must be finite");
    out.push_back(x);
  }
  return out;
}

class Cmaes final : public Optimizer {
 public:
  Cmaes(const AlgorithmConfig& config, const CmaesConfig& cmaes, int dimension, uint64_t seed,
        const Problem& problem)
      : Optimizer(config, dimension, seed, problem),
        params_(MakeParams(dimension, cmaes.population)),
        rng_(DerivedSeed(kCmaesDomain, seed, 0)) {
    const auto n = static_cast<size_t>(dimension_);
    // Initial distribution: a uniform random mean, sigma0, C = B = D = I, zero paths.
    mean_ = UniformGenome(dimension_, rng_);
    sigma_ = cmaes.sigma0;
    C_.assign(n * n, 0.0);
    B_.assign(n * n, 0.0);
    for (size_t i = 0; i < n; ++i) C_[i * n + i] = B_[i * n + i] = 1.0;
    D_.assign(n, 1.0);
    p_sigma_.assign(n, 0.0);
    p_c_.assign(n, 0.0);
    SampleCandidates();
  }

  std::vector<Genome> Ask() override {
    std::vector<Genome> batch;
    batch.reserve(candidates_.size());
    for (const auto& x : candidates_) batch.push_back(IntoBox(x));
    return batch;
  }

  void Tell(std::span<const double> scores) override {
    BASE_DEMAND(!scores.empty() && scores.size() <= candidates_.size());
    RecordScores(Ask(), scores);
    // A truncated generation (the end of an evaluations budget) is too few samples to adapt on: keep the
    // distribution, draw the next candidates.
    if (scores.size() < candidates_.size()) {
      ++generation_;
      SampleCandidates();
      return;
    }
    const auto n = static_cast<size_t>(dimension_);
    const CmaesParams& p = params_;

    // Selection and recombination: y_i = (x_i:lambda - m) / sigma, y_w = sum w_i y_i (eq. 41-42).
    const std::vector<int> order = RankDescending(scores);
    std::vector<std::vector<double>> y(static_cast<size_t>(p.mu), std::vector<double>(n));
    std::vector<double> y_w(n, 0.0);
    for (size_t i = 0; i < y.size(); ++i) {
      const auto& x = candidates_[static_cast<size_t>(order[i])];
      for (size_t g = 0; g < n; ++g) {
        y[i][g] = (x[g] - mean_[g]) / sigma_;
        y_w[g] += p.weights[i] * y[i][g];
      }
    }

    // Step-size path with C^{-1/2} y_w = B D^{-1} B^T y_w (eq. 43).
    std::vector<double> t(n, 0.0), inv_sqrt_c_y(n, 0.0);
    for (size_t j = 0; j < n; ++j) {
      for (size_t i = 0; i < n; ++i) t[j] += B_[i * n + j] * y_w[i];
      t[j] /= D_[j];
    }
    for (size_t i = 0; i < n; ++i) {
      for (size_t j = 0; j < n; ++j) inv_sqrt_c_y[i] += B_[i * n + j] * t[j];
    }
    const double cs_factor = std::sqrt(p.c_sigma * (2.0 - p.c_sigma) * p.mu_eff);
    double norm_sq = 0.0;
    for (size_t i = 0; i < n; ++i) {
      p_sigma_[i] = (1.0 - p.c_sigma) * p_sigma_[i] + cs_factor * inv_sqrt_c_y[i];
      norm_sq += p_sigma_[i] * p_sigma_[i];
    }
    const double norm_p_sigma = std::sqrt(norm_sq);

    // Covariance path with the stall indicator h_sigma (eq. 45 and the h_sigma definition).
    const double generations_done = static_cast<double>(generation_ + 1);
    const double h_threshold = (1.4 + 2.0 / (dimension_ + 1.0)) * p.chi_n;
    const bool h_sigma =
        norm_p_sigma / std::sqrt(1.0 - std::pow(1.0 - p.c_sigma, 2.0 * generations_done)) < h_threshold;
    const double cc_factor = std::sqrt(p.c_c * (2.0 - p.c_c) * p.mu_eff);
    for (size_t i = 0; i < n; ++i) p_c_[i] = (1.0 - p.c_c) * p_c_[i] + (h_sigma ? cc_factor * y_w[i] : 0.0);

    // Covariance update: rank-one plus rank-mu (eq. 47 with positive weights, sum w = 1).
    const double delta_h = h_sigma ? 0.0 : p.c_c * (2.0 - p.c_c);
    const double keep = 1.0 - p.c_1 - p.c_mu + p.c_1 * delta_h;
    for (size_t i = 0; i < n; ++i) {
      for (size_t j = 0; j <= i; ++j) {
        double rank_mu = 0.0;
        for (size_t k = 0; k < y.size(); ++k) rank_mu += p.weights[k] * y[k][i] * y[k][j];
        const double c = keep * C_[i * n + j] + p.c_1 * p_c_[i] * p_c_[j] + p.c_mu * rank_mu;
        C_[i * n + j] = C_[j * n + i] = c;
      }
    }

    // The new mean m + sigma y_w (c_m = 1, eq. 41), into the box (clipped; periodic genes wrapped, a
    // shift by a whole period the objective cannot see), then the step size (eq. 44).
    for (size_t i = 0; i < n; ++i) mean_[i] += sigma_ * y_w[i];
    mean_ = IntoBox(mean_);
    sigma_ = std::min(kMaxSigma, sigma_ * std::exp((p.c_sigma / p.d_sigma) * (norm_p_sigma / p.chi_n - 1.0)));
    ++generation_;

    // Lazy eigendecomposition, then the next candidates.
    if (generation_ - eigen_generation_ >= p.eigen_interval) UpdateEigen();
    SampleCandidates();
  }

  nlohmann::json Save() const override {
    return SaveEnvelope({{"mean", mean_},
                         {"sigma", sigma_},
                         {"C", C_},
                         {"p_sigma", p_sigma_},
                         {"p_c", p_c_},
                         {"B", B_},
                         {"D", D_},
                         {"eigen_generation", eigen_generation_},
                         {"candidates", candidates_},
                         {"rng", rng_}});
  }

  nlohmann::json population(MemberPage page) const override {
    PopulationPager pager(page);
    pager.Add("candidates", candidates_.size(),
              [&](size_t i) { return MemberView(IntoBox(candidates_[i]), -HUGE_VAL, 0); });
    return std::move(pager).Finish({{"algorithm", "cmaes"},
                                    {"generation", generation_},
                                    {"mean", mean_},
                                    {"sigma", sigma_},
                                    {"lambda", params_.lambda}});
  }

  // Restores the state; an invalid_state Error when it is malformed.
  Status LoadState(const nlohmann::json& saved) {
    if (Status loaded = LoadProgress(saved); !loaded) return loaded;
    const auto& state = saved.at("state");
    const auto n = static_cast<size_t>(dimension_);
    // The distribution: mean, step size, covariance and its paths, eigendecomposition.
    BASE_TRY(mean, GenesFromJson(state.at("mean"), n, "state.mean"));
    mean_ = std::move(mean).value();
    sigma_ = state.at("sigma").get<double>();
    if (!(sigma_ > 0.0 && sigma_ <= kMaxSigma)) return InvalidState("state.sigma", "sigma out of range");
    for (const auto& [key, size, vector] : {std::tuple{"C", n * n, &C_},
                                            {"p_sigma", n, &p_sigma_},
                                            {"p_c", n, &p_c_},
                                            {"B", n * n, &B_},
                                            {"D", n, &D_}}) {
      BASE_TRY(read, FiniteVector(state.at(key), size, key));
      *vector = std::move(read).value();
    }
    for (size_t i = 0; i < D_.size(); ++i) {
      if (!(D_[i] > 0.0)) return InvalidState("state.D[" + std::to_string(i) + "]", "D must be positive");
    }
    eigen_generation_ = state.at("eigen_generation").get<int64_t>();
    if (eigen_generation_ < 0 || eigen_generation_ > generation_) {
      return InvalidState("state.eigen_generation", "bad eigen_generation");
    }
    // The current generation's candidates.
    const auto& candidates = state.at("candidates");
    if (!candidates.is_array() || candidates.size() != static_cast<size_t>(params_.lambda)) {
      return InvalidState("state.candidates", "candidates must have lambda entries");
    }
    for (size_t k = 0; k < candidates_.size(); ++k) {
      BASE_TRY(candidate, FiniteVector(candidates[k], n, "candidates[" + std::to_string(k) + "]"));
      candidates_[k] = std::move(candidate).value();
    }
    BASE_TRY(rng, RngFromJson(state.at("rng"), "state.rng"));
    rng_ = *rng;
    return CheckCandidateCount(params_.lambda);
  }

 private:
  // Draws lambda candidates x_k = m + sigma B (D z_k), z_k ~ N(0, I) (eq. 38-40).
  void SampleCandidates() {
    const auto n = static_cast<size_t>(dimension_);
    candidates_.assign(static_cast<size_t>(params_.lambda), std::vector<double>(n));
    std::vector<double> dz(n);
    for (auto& x : candidates_) {
      for (size_t j = 0; j < n; ++j) dz[j] = D_[j] * rng_.Normal();
      for (size_t i = 0; i < n; ++i) {
        double yi = 0.0;
        for (size_t j = 0; j < n; ++j) yi += B_[i * n + j] * dz[j];
        x[i] = mean_[i] + sigma_ * yi;
      }
    }
  }

  // Recomputes B and D from C (symmetric by construction); eigenvalues are floored at a tiny positive
  // value against round-off.
  void UpdateEigen() {
    std::vector<double> values;
    SymmetricEigen(C_, dimension_, values, B_);
    D_.resize(values.size());
    for (size_t i = 0; i < values.size(); ++i) D_[i] = std::sqrt(std::max(values[i], 1e-300));
    eigen_generation_ = generation_;
  }

  CmaesParams params_;
  Rng rng_;
  std::vector<double> mean_;
  double sigma_ = 0.0;
  std::vector<double> C_, B_, D_;  // C and B row-major n x n; B's columns are C's eigenvectors
  std::vector<double> p_sigma_, p_c_;
  int64_t eigen_generation_ = 0;
  std::vector<std::vector<double>> candidates_;  // unclipped
};

}  // namespace

const Algorithm& CmaesAlgorithm() {
  static const auto* row = new AlgorithmRow<CmaesConfig>({
      .name = "cmaes",
      .summary = "CMA-ES, a reference evolution strategy beyond the paper (Hansen 2016).",
      .fields = &CmaesFields(),
      .population_extras = nlohmann::json::object(
          {{"mean",
            {{"type", "array"},
             {"items", {{"type", "number"}}},
             {"description", "the distribution's mean, in the unit box"}}},
           {"sigma", {{"type", "number"}, {"description", "the step size"}}},
           {"lambda",
            {{"type", "integer"}, {"minimum", 0}, {"description", "the candidates per generation"}}}}),
      // The step limit's bound as documented in docs/jobs.md: `population` as given (the default lambda,
      // 0 here, depends on the dimension and counts as 1).
      .largest_batch = [](const CmaesConfig& c, int dimension) -> int64_t {
        return MakeParams(dimension, c.population).lambda;
      },
      .check_dimension =
          [](const CmaesConfig& c, int dimension) {
            if (auto error = CheckMatrixDimension("cmaes", dimension)) return error;
            return CheckGenesInFlight(c.population, dimension, "algorithm.population");
          },
      .make = MakeOf<Cmaes, CmaesConfig>,
      .load = LoadOf<Cmaes, CmaesConfig>,
  });
  return *row;
}

}  // namespace optim::internal
