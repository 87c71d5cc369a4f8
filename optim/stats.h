// Descriptive statistics of a sample (an experiment arm's final distances, a robustness sweep's
// evaluations): what the experiment summaries and the evaluation summaries report (DESIGN.md §12).
// Quantiles of the Student-t and normal distributions come from Boost.Math.
#pragma once

#include <cstddef>
#include <span>

namespace optim {

// The summary of a sample of n values. With n = 0 every figure is NaN; with n = 1 the spread figures
// (sd, se, ci95) are NaN and the others equal the value.
struct SampleSummary {
  std::size_t n = 0;
  double mean = 0.0;
  double sd = 0.0;        // sample standard deviation (divisor n - 1)
  double se = 0.0;        // standard error of the mean, sd / sqrt(n)
  double ci95_low = 0.0;  // two-sided 95 % confidence interval of the mean: mean -+ t(0.975, n - 1) se
  double ci95_high = 0.0;
  double min = 0.0;
  double q1 = 0.0;      // quartiles by linear interpolation between order statistics (R's type 7, numpy's
  double median = 0.0;  // default): the p-quantile is x[(n - 1) p] interpolated
  double q3 = 0.0;
  double max = 0.0;
};

// The summary of `values` (any order; NaN values are the caller's to remove). Pure.
SampleSummary Summarize(std::span<const double> values);

// The p-quantile (0 <= p <= 1) of `values` by R's type 7 rule; NaN when empty. Pure.
double Quantile(std::span<const double> values, double p);

// The two-sided (1 - alpha) quantile of Student's t with `df` degrees of freedom (df > 0), e.g.
// StudentTQuantile(0.975, 9) = 2.262157. Pure.
double StudentTQuantile(double p, double df);

}  // namespace optim
