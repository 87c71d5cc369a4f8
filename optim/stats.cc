#include "optim/stats.h"

#include <algorithm>
#include <boost/math/distributions/non_central_t.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "base/demand.h"
#include "optim/error.h"

namespace optim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The type-7 quantile of sorted values.
double SortedQuantile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return kNaN;
  const double position = static_cast<double>(sorted.size() - 1) * p;
  const std::size_t below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return sorted[below] + fraction * (sorted[above] - sorted[below]);
}

}  // namespace

double StudentTQuantile(double p, double df) {
  BASE_DEMAND(df > 0.0 && p > 0.0 && p < 1.0);
  return boost::math::quantile(boost::math::students_t_distribution<double>(df), p);
}

double Quantile(std::span<const double> values, double p) {
  BASE_DEMAND(p >= 0.0 && p <= 1.0);
  std::vector<double> sorted(values.begin(), values.end());
  std::sort(sorted.begin(), sorted.end());
  return SortedQuantile(sorted, p);
}

SampleSummary Summarize(std::span<const double> values) {
  SampleSummary summary;
  summary.n = values.size();
  if (values.empty()) {
    summary.mean = summary.sd = summary.se = summary.ci95_low = summary.ci95_high = kNaN;
    summary.min = summary.q1 = summary.median = summary.q3 = summary.max = kNaN;
    return summary;
  }
  std::vector<double> sorted(values.begin(), values.end());
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(sorted.size());
  double sum = 0.0;
  for (double v : values) sum += v;  // in the given order, so that the mean does not depend on sorting
  summary.mean = sum / n;
  if (sorted.size() > 1) {
    double squares = 0.0;
    for (double v : values) squares += (v - summary.mean) * (v - summary.mean);
    summary.sd = std::sqrt(squares / (n - 1.0));
    summary.se = summary.sd / std::sqrt(n);
    const double t = StudentTQuantile(0.975, n - 1.0);
    summary.ci95_low = summary.mean - t * summary.se;
    summary.ci95_high = summary.mean + t * summary.se;
  } else {
    summary.sd = summary.se = summary.ci95_low = summary.ci95_high = kNaN;
  }
  summary.min = sorted.front();
  summary.max = sorted.back();
  summary.q1 = SortedQuantile(sorted, 0.25);
  summary.median = SortedQuantile(sorted, 0.5);
  summary.q3 = SortedQuantile(sorted, 0.75);
  return summary;
}

double NormalCdf(double x) { return boost::math::cdf(boost::math::normal_distribution<double>(), x); }

double NormalQuantile(double p) {
  BASE_DEMAND(p > 0.0 && p < 1.0);
  return boost::math::quantile(boost::math::normal_distribution<double>(), p);
}

WelchTest Welch(std::span<const double> a, std::span<const double> b) {
  WelchTest test;
  test.t = test.df = test.p_value = test.cohens_d = kNaN;
  if (a.size() < 2 || b.size() < 2) return test;
  const SampleSummary sa = Summarize(a);
  const SampleSummary sb = Summarize(b);
  const double na = static_cast<double>(a.size());
  const double nb = static_cast<double>(b.size());
  const double va = sa.sd * sa.sd / na;
  const double vb = sb.sd * sb.sd / nb;
  const double pooled =
      std::sqrt(((na - 1.0) * sa.sd * sa.sd + (nb - 1.0) * sb.sd * sb.sd) / (na + nb - 2.0));
  if (pooled > 0.0) test.cohens_d = (sa.mean - sb.mean) / pooled;
  if (va + vb <= 0.0) return test;
  test.t = (sa.mean - sb.mean) / std::sqrt(va + vb);
  test.df = (va + vb) * (va + vb) / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
  const boost::math::students_t_distribution<double> t_distribution(test.df);
  test.p_value =
      std::min(1.0, 2.0 * boost::math::cdf(boost::math::complement(t_distribution, std::fabs(test.t))));
  return test;
}

namespace {

// P(U >= u) under the null hypothesis for samples of sizes m and n without ties: the number of
// orderings of m x's and n y's with U = u (x's above y's) obeys N(i, j, u) = N(i - 1, j, u - j) +
// N(i, j - 1, u) (the largest value is an x, beating all j y's, or a y); counts held as doubles (only
// additions, so relative error stays near the rounding unit).
double ExactUpperTail(std::size_t m, std::size_t n, double u) {
  if (m > n) std::swap(m, n);
  const std::size_t top = m * n;
  std::vector<std::vector<double>> counts(m + 1, std::vector<double>(top + 1, 0.0));
  for (auto& row : counts) row[0] = 1.0;  // no y's yet: U = 0
  for (std::size_t j = 1; j <= n; ++j) {
    for (std::size_t i = 1; i <= m; ++i) {
      // counts[i] holds layer j - 1, counts[i - 1] already layer j.
      for (std::size_t v = top; v + 1 > j; --v) counts[i][v] += counts[i - 1][v - j];
    }
  }
  const std::vector<double>& distribution = counts[m];
  const double total = std::accumulate(distribution.begin(), distribution.end(), 0.0);
  double tail = 0.0;
  for (std::size_t v = 0; v <= top; ++v) {
    if (static_cast<double>(v) >= u) tail += distribution[v];
  }
  return tail / total;
}

// The groups of equal keys of a sequence sorted by key: visit(start, end, midrank) for each group
// [start, end) (midrank: the mean of its 1-based ranks); returns the tie term sum of t^3 - t over the
// groups, t their sizes (0 when no two keys are equal).
template <class Equal, class Visit>
double ForEachTiedGroup(std::size_t size, Equal equal, Visit visit) {
  double tie_term = 0.0;
  for (std::size_t start = 0; start < size;) {
    std::size_t end = start;
    while (end < size && equal(end, start)) ++end;
    visit(start, end, (static_cast<double>(start + 1) + static_cast<double>(end)) / 2.0);
    const double group = static_cast<double>(end - start);
    tie_term += group * group * group - group;
    start = end;
  }
  return tie_term;
}

// P(Z > z) for a standard normal Z.
double NormalUpperTail(double z) {
  return boost::math::cdf(boost::math::complement(boost::math::normal_distribution<double>(), z));
}

}  // namespace

MannWhitneyTest MannWhitney(std::span<const double> a, std::span<const double> b, MannWhitneyMethod method) {
  MannWhitneyTest test;
  test.u = test.p_value = test.a12 = kNaN;
  if (a.empty() || b.empty()) return test;
  // Midranks of the pooled sample (1-based), and the sizes of the tied groups.
  struct Item {
    double value;
    bool first;
  };
  std::vector<Item> pooled;
  for (double v : a) pooled.push_back({v, true});
  for (double v : b) pooled.push_back({v, false});
  std::sort(pooled.begin(), pooled.end(), [](const Item& x, const Item& y) { return x.value < y.value; });
  double rank_sum_a = 0.0;
  const double tie_term = ForEachTiedGroup(
      pooled.size(), [&](std::size_t i, std::size_t j) { return pooled[i].value == pooled[j].value; },
      [&](std::size_t start, std::size_t end, double midrank) {
        for (std::size_t k = start; k < end; ++k) {
          if (pooled[k].first) rank_sum_a += midrank;
        }
      });
  const bool ties = tie_term > 0.0;
  const double na = static_cast<double>(a.size());
  const double nb = static_cast<double>(b.size());
  test.u = rank_sum_a - na * (na + 1.0) / 2.0;
  test.a12 = test.u / (na * nb);
  const double u_max = std::max(test.u, na * nb - test.u);
  if (method == MannWhitneyMethod::kAuto) {
    const bool small = std::min(a.size(), b.size()) <= kMannWhitneyExactMax;
    method = small && !ties ? MannWhitneyMethod::kExact : MannWhitneyMethod::kAsymptotic;
  }
  if (method == MannWhitneyMethod::kExact && !ties) {
    test.exact = true;
    test.p_value = std::min(1.0, 2.0 * ExactUpperTail(a.size(), b.size(), u_max));
    return test;
  }
  const double n = na + nb;
  const double sd = std::sqrt(na * nb / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0))));
  if (!(sd > 0.0)) return test;  // every value tied: no test (scipy gives NaN too)
  const double z = (u_max - na * nb / 2.0 - 0.5) / sd;
  test.p_value = std::min(1.0, 2.0 * NormalUpperTail(z));
  return test;
}

WilcoxonTest Wilcoxon(std::span<const double> a, std::span<const double> b) {
  BASE_DEMAND(a.size() == b.size());
  WilcoxonTest test;
  test.statistic = test.w_plus = test.p_value = kNaN;
  std::vector<double> d;  // the nonzero differences
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i]) d.push_back(a[i] - b[i]);
  }
  test.n = d.size();
  if (d.empty()) return test;
  std::sort(d.begin(), d.end(), [](double x, double y) { return std::abs(x) < std::abs(y); });
  double w_plus = 0.0;
  const double tie_term = ForEachTiedGroup(
      d.size(), [&](std::size_t i, std::size_t j) { return std::abs(d[i]) == std::abs(d[j]); },
      [&](std::size_t start, std::size_t end, double midrank) {
        for (std::size_t k = start; k < end; ++k) {
          if (d[k] > 0) w_plus += midrank;
        }
      });
  const double n = static_cast<double>(d.size());
  const double total = n * (n + 1.0) / 2.0;
  test.w_plus = w_plus;
  test.statistic = std::min(w_plus, total - w_plus);
  if (d.size() == a.size() && d.size() <= kWilcoxonExactMax && tie_term == 0.0) {
    // Under the null each rank's sign is a fair coin: counts[s] subsets of {1..n} sum to s.
    const auto top = static_cast<std::size_t>(total);
    std::vector<double> counts(top + 1, 0.0);
    counts[0] = 1.0;
    for (std::size_t k = 1; k <= d.size(); ++k) {
      for (std::size_t s = top; s >= k; --s) counts[s] += counts[s - k];
    }
    double lower = 0.0;
    for (std::size_t s = 0; static_cast<double>(s) <= test.statistic; ++s) lower += counts[s];
    test.exact = true;
    test.p_value = std::min(1.0, 2.0 * lower / std::ldexp(1.0, static_cast<int>(d.size())));
    return test;
  }
  const double sd = std::sqrt((n * (n + 1.0) * (2.0 * n + 1.0) - 0.5 * tie_term) / 24.0);
  const double z = (test.statistic - total / 2.0) / sd;
  test.p_value = std::min(1.0, 2.0 * NormalUpperTail(std::abs(z)));
  return test;
}

std::vector<double> HolmAdjusted(std::span<const double> p_values) {
  // The family: the indices of the p-values that exist, ascending by p (ties in index order).
  std::vector<std::size_t> family;
  for (std::size_t i = 0; i < p_values.size(); ++i) {
    if (std::isnan(p_values[i])) continue;
    BASE_DEMAND(p_values[i] >= 0.0 && p_values[i] <= 1.0);
    family.push_back(i);
  }
  std::stable_sort(family.begin(), family.end(),
                   [&](std::size_t x, std::size_t y) { return p_values[x] < p_values[y]; });
  // Step down: the i-th smallest (from 0) is multiplied by m - i, and the running maximum keeps the
  // adjusted values in the order of the raw ones.
  std::vector<double> adjusted(p_values.size(), kNaN);
  const std::size_t m = family.size();
  double running = 0.0;
  for (std::size_t i = 0; i < m; ++i) {
    running = std::min(1.0, std::max(running, static_cast<double>(m - i) * p_values[family[i]]));
    adjusted[family[i]] = running;
  }
  return adjusted;
}

namespace {

// Boost.Math's distributions that answer NaN instead of throwing when they cannot evaluate (no
// exception may leave a request's handler).
using QuietPolicy = boost::math::policies::policy<
    boost::math::policies::domain_error<boost::math::policies::ignore_error>,
    boost::math::policies::pole_error<boost::math::policies::ignore_error>,
    boost::math::policies::overflow_error<boost::math::policies::ignore_error>,
    boost::math::policies::evaluation_error<boost::math::policies::ignore_error>>;

}  // namespace

double TwoSampleTPower(double effect_size, std::size_t n_per_arm, double alpha) {
  BASE_DEMAND(n_per_arm >= 2 && alpha > 0.0 && alpha < 1.0 && std::isfinite(effect_size));
  const double n = static_cast<double>(n_per_arm);
  const double df = 2.0 * n - 2.0;
  const double critical =
      boost::math::quantile(boost::math::students_t_distribution<double, QuietPolicy>(df), 1.0 - alpha / 2.0);
  const boost::math::non_central_t_distribution<double, QuietPolicy> shifted(
      df, std::fabs(effect_size) * std::sqrt(n / 2.0));
  return boost::math::cdf(boost::math::complement(shifted, critical)) + boost::math::cdf(shifted, -critical);
}

std::size_t RunsForPower(double effect_size, double power, double alpha) {
  BASE_DEMAND(power > 0.0 && power < 1.0 && alpha > 0.0 && alpha < 1.0);
  if (!std::isfinite(effect_size) || effect_size == 0.0) return 0;
  const auto enough = [&](std::size_t n) { return TwoSampleTPower(effect_size, n, alpha) >= power; };
  // Start from the normal approximation n = 2 (z_(1 - alpha/2) + z_power)^2 / d^2, within a run or two of
  // the answer (the t's heavier tails need a little more), then step to the smallest n that is enough:
  // the power grows with n, so the answer is where enough() turns true.
  const double z = NormalQuantile(1.0 - alpha / 2.0) + NormalQuantile(power);
  const double guess = std::ceil(2.0 * z * z / (effect_size * effect_size));
  std::size_t n = guess >= static_cast<double>(kMaxRunsForPower)
                      ? kMaxRunsForPower
                      : std::max<std::size_t>(2, static_cast<std::size_t>(guess));
  if (enough(n)) {
    while (n > 2 && enough(n - 1)) --n;
    return n;
  }
  while (++n <= kMaxRunsForPower) {
    if (enough(n)) return n;
  }
  return 0;  // (a NaN power is never enough either)
}

std::vector<double> CurveGrid(std::span<const RunCurve> runs) {
  if (runs.empty()) return {};
  double from = -std::numeric_limits<double>::infinity();
  double to = std::numeric_limits<double>::infinity();
  for (const RunCurve& run : runs) {
    if (run.x.empty()) return {};
    from = std::max(from, run.x.front());
    to = std::min(to, run.x.back());
  }
  std::vector<double> grid;
  for (const RunCurve& run : runs) {
    for (double x : run.x) {
      if (x >= from && x <= to) grid.push_back(x);
    }
  }
  std::sort(grid.begin(), grid.end());
  grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
  return grid;
}

std::vector<CurvePoint> MeanCurve(std::span<const RunCurve> runs, std::span<const double> grid) {
  std::vector<CurvePoint> curve;
  std::vector<std::size_t> next(runs.size(), 0);  // per run: the first row beyond the current point
  std::vector<double> values;
  for (double x : grid) {
    values.clear();
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const RunCurve& run = runs[r];
      while (next[r] < run.x.size() && run.x[next[r]] <= x) ++next[r];
      if (next[r] > 0) values.push_back(run.best_so_far[next[r] - 1]);
    }
    const SampleSummary summary = Summarize(values);
    curve.push_back({x, summary.n, summary.mean, summary.se});
  }
  return curve;
}

}  // namespace optim
