#include "optim/stats.h"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>
#include <vector>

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
  OPTIM_DEMAND(df > 0.0 && p > 0.0 && p < 1.0);
  return boost::math::quantile(boost::math::students_t_distribution<double>(df), p);
}

double Quantile(std::span<const double> values, double p) {
  OPTIM_DEMAND(p >= 0.0 && p <= 1.0);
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

}  // namespace optim
