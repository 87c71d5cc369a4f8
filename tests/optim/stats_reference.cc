// Prints optim/stats' figures for fixed samples as JSON, for tests/optim/stats_reference_test.py to
// compare with an independent reference (scipy.stats).
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <vector>

#include "optim/stats.h"

namespace {

// NaN as null (JSON has no NaN).
nlohmann::json Number(double x) { return x == x ? nlohmann::json(x) : nlohmann::json(nullptr); }

struct Case {
  const char* name;
  std::vector<double> a;
  std::vector<double> b;
};

}  // namespace

int main() {
  const std::vector<Case> cases = {
      {"small_ties", {1, 2, 3, 4}, {2, 4, 6, 8, 10}},
      {"small_exact", {1, 3, 5}, {2, 4, 6, 8}},
      {"exact_5_6", {12.5, 30.1, 7.25, 55.0, 21.0}, {3.5, 9.75, 1.0, 14.0, 6.5, 2.25}},
      {"exact_3_20", {40.0, 41.5, 39.0}, {1,  2,  3,  4,  5,  6,  7,  8,  9,  10,
                                          11, 12, 13, 14, 15, 16, 17, 18, 19, 42}},
      {"asymptotic_12_15",
       {137.5, 56.1, 104.5, 88.0, 91.25, 120.0, 77.7, 66.6, 140.2, 99.9, 101.1, 85.0},
       {56.1, 40.0, 61.5, 38.2, 77.0, 50.5, 45.25, 59.0, 52.0, 48.8, 63.3, 41.1, 39.9, 70.0, 55.5}},
      {"heavy_tailed_ties",
       {0.5, 0.5, 1.0, 2.0, 50.0, 0.5, 3.0, 1.0, 400.0, 2.0},
       {0.25, 0.5, 1.0, 1.0, 0.75, 5.0, 0.5, 2.0, 1.5, 0.25, 0.125}},
      {"equal_means", {1, 2, 3, 4, 5, 6, 7, 8, 9}, {5, 5, 5, 5, 5, 4, 6, 4, 6}},
  };
  nlohmann::json out = nlohmann::json::array();
  for (const Case& c : cases) {
    const optim::WelchTest w = optim::Welch(c.a, c.b);
    const optim::MannWhitneyTest m = optim::MannWhitney(c.a, c.b);
    const optim::MannWhitneyTest asym = optim::MannWhitney(c.a, c.b, optim::MannWhitneyMethod::kAsymptotic);
    const optim::MannWhitneyTest exact = optim::MannWhitney(c.a, c.b, optim::MannWhitneyMethod::kExact);
    const optim::SampleSummary s = optim::Summarize(c.a);
    out.push_back({{"name", c.name},
                   {"a", c.a},
                   {"b", c.b},
                   {"mean_a", Number(s.mean)},
                   {"sd_a", Number(s.sd)},
                   {"ci95_a", {Number(s.ci95_low), Number(s.ci95_high)}},
                   {"welch", {{"t", Number(w.t)}, {"df", Number(w.df)}, {"p", Number(w.p_value)}}},
                   {"mann_whitney",
                    {{"u", Number(m.u)},
                     {"p_auto", Number(m.p_value)},
                     {"auto_exact", m.exact},
                     {"p_asymptotic", Number(asym.p_value)},
                     {"p_exact", exact.exact ? Number(exact.p_value) : nlohmann::json(nullptr)}}}});
  }
  // Paired samples for the signed-rank test: Darwin's differences (scipy's example), ties, zeros, one
  // pair left, more than 50 pairs, and every equal-sized case above.
  std::vector<Case> paired = {
      {"darwin", {6, 8, 14, 16, 23, 24, 28, 29, 41, -48, 49, 56, 60, -67, 75}, std::vector<double>(15, 0.0)},
      {"paired_ties", {1, 2, 2, -3, 4, 5, 6, 7}, std::vector<double>(8, 0.0)},
      {"paired_zeros", {1, 2, 3, 4, 5, 6}, {1, 2.5, 3, 3, 7, 5.5}},
      {"one_pair_left", {1, 2, 3}, {1, 2, 3.5}},
      {"runs_of_two_arms",
       {41.2, 38.9, 55.0, 47.3, 39.8, 60.1, 44.4, 52.6, 49.9, 58.2},
       {35.5, 40.1, 47.7, 41.0, 33.9, 51.2, 45.8, 40.3, 42.2, 50.0}},
  };
  std::vector<double> many_a, many_b;
  for (int i = 0; i < 60; ++i) {
    many_a.push_back(std::sin(i * 1.7) * 10.0 + 0.3 * i);
    many_b.push_back(std::cos(i * 0.9) * 10.0);
  }
  paired.push_back({"sixty_pairs", many_a, many_b});
  for (const Case& c : cases) {
    if (c.a.size() == c.b.size()) paired.push_back(c);
  }
  nlohmann::json wilcoxon = nlohmann::json::array();
  for (const Case& c : paired) {
    const optim::WilcoxonTest w = optim::Wilcoxon(c.a, c.b);
    wilcoxon.push_back({{"name", c.name},
                        {"a", c.a},
                        {"b", c.b},
                        {"n", w.n},
                        {"statistic", Number(w.statistic)},
                        {"w_plus", Number(w.w_plus)},
                        {"p", Number(w.p_value)},
                        {"exact", w.exact}});
  }
  nlohmann::json quantiles = nlohmann::json::array();
  for (double p : {0.001, 0.025, 0.5, 0.9, 0.975}) {
    quantiles.push_back({{"p", p},
                         {"normal", optim::NormalQuantile(p)},
                         {"normal_cdf_of_1_5", optim::NormalCdf(1.5)},
                         {"t_3", optim::StudentTQuantile(p, 3)},
                         {"t_7_5", optim::StudentTQuantile(p, 7.5)}});
  }
  // Holm's adjustment of families of p-values: the Welch p's of the cases above (all pairs in one family,
  // as an experiment's comparisons are), the Mann-Whitney p's, with a missing p and ties.
  std::vector<std::vector<double>> families;
  std::vector<double> welch_family, mann_whitney_family;
  for (const Case& c : cases) {
    welch_family.push_back(optim::Welch(c.a, c.b).p_value);
    mann_whitney_family.push_back(optim::MannWhitney(c.a, c.b).p_value);
  }
  families.push_back(welch_family);
  families.push_back(mann_whitney_family);
  families.push_back({0.01, 0.04, 0.03, std::nan(""), 0.005});
  families.push_back({0.02, 0.02, 0.5, 0.01, 0.9, 0.03, 0.02});
  families.push_back({0.7, 0.6});
  nlohmann::json holm = nlohmann::json::array();
  for (const std::vector<double>& family : families) {
    nlohmann::json raw = nlohmann::json::array(), adjusted = nlohmann::json::array();
    for (double p : family) raw.push_back(Number(p));
    for (double p : optim::HolmAdjusted(family)) adjusted.push_back(Number(p));
    holm.push_back({{"p", raw}, {"holm", adjusted}});
  }
  // The power of the two-sample t-test, and the runs for 80 % of it, at the effects of the cases above
  // and a few more.
  nlohmann::json power = nlohmann::json::array();
  std::vector<double> effects = {0.2, 0.5, 0.8, 1.0, 1.4, 3.36, 6.9, -2.5};
  for (const Case& c : cases) effects.push_back(optim::Welch(c.a, c.b).cohens_d);
  for (double d : effects) {
    if (!std::isfinite(d)) continue;
    nlohmann::json at = nlohmann::json::object();
    for (std::size_t n : {2u, 3u, 5u, 10u, 30u, 200u})
      at[std::to_string(n)] = optim::TwoSampleTPower(d, n, 0.05);
    power.push_back({{"d", d}, {"power", at}, {"runs_for_80", optim::RunsForPower(d, 0.8, 0.05)}});
  }
  std::printf("%s\n", nlohmann::json{{"cases", out},
                                     {"wilcoxon", wilcoxon},
                                     {"quantiles", quantiles},
                                     {"holm", holm},
                                     {"power", power},
                                     {"max_runs_for_power", optim::kMaxRunsForPower}}
                          .dump(2)
                          .c_str());
  return 0;
}
