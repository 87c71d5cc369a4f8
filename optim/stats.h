// Descriptive statistics of a sample (an experiment arm's final distances, a robustness sweep's
// evaluations): what the experiment summaries and the evaluation summaries report (DESIGN.md §12).
// Quantiles of the Student-t and normal distributions come from Boost.Math.
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <vector>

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

// The figures of a SampleSummary besides n, each declared once with its name and meaning: every reply
// that shows a summary writes them, and documents them in its schema, by iterating this list.
struct SummaryFigure {
  const char* name;
  double SampleSummary::*member;
  const char* description;
};
inline constexpr std::array<SummaryFigure, 10> kSummaryFigures = {{
    {"mean", &SampleSummary::mean, "mean"},
    {"sd", &SampleSummary::sd, "sample standard deviation (divisor n - 1)"},
    {"se", &SampleSummary::se, "standard error of the mean"},
    {"ci95_low", &SampleSummary::ci95_low,
     "lower end of the two-sided 95 % confidence interval of the mean (Student t)"},
    {"ci95_high", &SampleSummary::ci95_high, "upper end of the 95 % confidence interval of the mean"},
    {"min", &SampleSummary::min, "smallest value"},
    {"q1", &SampleSummary::q1, "first quartile (type 7)"},
    {"median", &SampleSummary::median, "median"},
    {"q3", &SampleSummary::q3, "third quartile (type 7)"},
    {"max", &SampleSummary::max, "largest value"},
}};

// The summary of `values` (any order; NaN values are the caller's to remove). Pure.
SampleSummary Summarize(std::span<const double> values);

// The p-quantile (0 <= p <= 1) of `values` by R's type 7 rule; NaN when empty. Pure.
double Quantile(std::span<const double> values, double p);

// The two-sided (1 - alpha) quantile of Student's t with `df` degrees of freedom (df > 0), e.g.
// StudentTQuantile(0.975, 9) = 2.262157. Pure.
double StudentTQuantile(double p, double df);

// The standard normal distribution's cdf and p-quantile (0 < p < 1), from Boost.Math. Pure.
double NormalCdf(double x);
double NormalQuantile(double p);

// Welch's unequal-variances t-test of the means of samples a and b (two-sided). With fewer than two
// values in a sample, or both variances zero, every figure is NaN.
struct WelchTest {
  double t = 0.0;         // (mean_a - mean_b) / sqrt(s_a^2 / n_a + s_b^2 / n_b)
  double df = 0.0;        // Welch-Satterthwaite: (v_a + v_b)^2 / (v_a^2 / (n_a - 1) + v_b^2 / (n_b - 1)),
                          // v = s^2 / n
  double p_value = 0.0;   // 2 P(T_df > |t|), Boost.Math's Student-t complement cdf
  double cohens_d = 0.0;  // (mean_a - mean_b) / pooled sd, pooled sd^2 = ((n_a-1) s_a^2 + (n_b-1) s_b^2)
                          // / (n_a + n_b - 2); NaN when the pooled sd is zero
};
WelchTest Welch(std::span<const double> a, std::span<const double> b);

// The two-sided Mann-Whitney U test of samples a and b, as scipy.stats.mannwhitneyu. NaN figures when a
// sample is empty.
struct MannWhitneyTest {
  double u = 0.0;        // U of the first sample: R_a - n_a (n_a + 1) / 2, R_a its midrank sum
  double p_value = 0.0;  // two-sided
  bool exact = false;    // p from the exact null distribution of U (else the normal approximation)
  double a12 = 0.0;      // Vargha-Delaney A12 = U / (n_a n_b): P(a > b) + P(a = b) / 2
};
// The p-value follows scipy's method="auto" (scipy 1.10, Debian 12): exact when either sample has at
// most kMannWhitneyExactMax values and there are no ties, otherwise the normal approximation with tie
// correction and continuity correction (method="asymptotic"). `exact` forces the choice (an exact p
// with ties is refused: asymptotic is used).
inline constexpr std::size_t kMannWhitneyExactMax = 8;
enum class MannWhitneyMethod { kAuto, kExact, kAsymptotic };
MannWhitneyTest MannWhitney(std::span<const double> a, std::span<const double> b,
                            MannWhitneyMethod method = MannWhitneyMethod::kAuto);

// The two-sided Wilcoxon signed-rank test of paired samples (a[i] with b[i]), as scipy.stats.wilcoxon(a,
// b) with its defaults (scipy 1.10, Debian 12): zero differences are dropped; the statistic is the
// smaller of the rank sums of the positive and of the negative differences (midranks of |a - b|); the
// p-value comes from the exact null distribution when there are at most kWilcoxonExactMax pairs, no zero
// difference and no tie among |a - b|, else from the normal approximation with tie correction (no
// continuity correction). With ties scipy 1.10 still takes the exact distribution of untied ranks (and
// warns that it is wrong); here they take the approximation. NaN figures when no nonzero difference
// remains. Precondition: a.size() == b.size().
struct WilcoxonTest {
  std::size_t n = 0;       // the pairs with a nonzero difference
  double statistic = 0.0;  // min(W+, W-)
  double w_plus = 0.0;     // the rank sum of the pairs with a > b
  double p_value = 0.0;    // two-sided
  bool exact = false;      // p from the exact null distribution (else the normal approximation)
};
inline constexpr std::size_t kWilcoxonExactMax = 50;
WilcoxonTest Wilcoxon(std::span<const double> a, std::span<const double> b);

// Holm's step-down adjustment of a family of p-values (Holm 1979; statsmodels' multipletests(method=
// "holm")): the NaN entries are not part of the family and stay NaN; the m others, sorted ascending as
// p_(1) <= ... <= p_(m) (ties in index order), get p~_(i) = min(1, max over j <= i of (m - j + 1) p_(j)).
// Rejecting the hypotheses with p~ <= alpha keeps the family-wise error rate at most alpha under any
// dependence between the tests. Precondition: every non-NaN entry is in [0, 1]. Pure.
std::vector<double> HolmAdjusted(std::span<const double> p_values);

// The exact power of the two-sided two-sample Student t-test at level `alpha` with n_per_arm runs in
// each of two arms and a true standardised effect `effect_size` (Cohen's d = difference of the means /
// the common standard deviation): with df = 2 n - 2, delta = |d| sqrt(n / 2) and t_c the 1 - alpha / 2
// quantile of Student's t(df), the power is P(T > t_c) + P(T < -t_c) for T ~ noncentral t(df, delta)
// (Boost.Math's non_central_t). NaN when Boost cannot evaluate it. Preconditions: n_per_arm >= 2,
// 0 < alpha < 1, effect_size finite. Pure.
double TwoSampleTPower(double effect_size, std::size_t n_per_arm, double alpha);

// The smallest runs per arm n >= 2 at which TwoSampleTPower(effect_size, n, alpha) >= power, searched
// up to kMaxRunsForPower from the normal approximation's n (the power grows with n); 0 when the effect
// is zero or not finite or needs more than kMaxRunsForPower runs. Preconditions: 0 < power < 1,
// 0 < alpha < 1. Pure.
inline constexpr std::size_t kMaxRunsForPower = 1000;
std::size_t RunsForPower(double effect_size, double power, double alpha);

// One run's learning curve: its history rows' x (generation or evaluation count, ascending) and the
// best-so-far fitness at each.
struct RunCurve {
  std::vector<double> x;
  std::vector<double> best_so_far;
};

// One point of a mean learning curve: at x, the n runs' best-so-far (each run's value at x is that of its
// last row with x_row <= x) summarised by their mean and standard error (NaN below n = 2).
struct CurvePoint {
  double x = 0.0;
  std::size_t n = 0;
  double mean = 0.0;
  double se = 0.0;
};

// The grid of a set of runs compared at equal cost: the union of their x values from the largest first
// x to the smallest last x, so that every run has a value at every point (empty when there are no
// runs, or a run has no rows, or the ranges do not overlap). Pure.
std::vector<double> CurveGrid(std::span<const RunCurve> runs);

// The mean curve of `runs` on `grid` (ascending); a run without a row at or below a point is left out
// of it. Pure.
std::vector<CurvePoint> MeanCurve(std::span<const RunCurve> runs, std::span<const double> grid);

}  // namespace optim
