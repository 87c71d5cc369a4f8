#!/usr/bin/env python3
"""optim/stats against scipy.stats: runs the stats_reference program (argv[1]), which prints its figures
for fixed samples, and checks every p-value, t, df and quantile within 1e-6 of scipy's (Debian's
python3-scipy, from .ci/install-deps); Holm's adjustment against a reference written here from its
definition, and the t-test's power (and the runs for 80 % of it) against scipy.stats.nct."""
import json
import math
import subprocess
import sys
import warnings

import numpy as np
from scipy import integrate, stats

TOL = 1e-6
failures = []


def check(what, ours, theirs):
    if ours is None or theirs is None or (isinstance(theirs, float) and math.isnan(theirs)):
        if not (ours is None and (theirs is None or math.isnan(theirs))):
            failures.append(f"{what}: ours {ours}, scipy {theirs}")
        return
    if abs(ours - theirs) > TOL * max(1.0, abs(theirs)):
        failures.append(f"{what}: ours {ours!r}, scipy {theirs!r}")


report = json.loads(subprocess.run([sys.argv[1]], check=True, capture_output=True, text=True).stdout)
checked = 0
for case in report["cases"]:
    name, a, b = case["name"], np.array(case["a"]), np.array(case["b"])
    check(f"{name} mean", case["mean_a"], float(np.mean(a)))
    check(f"{name} sd", case["sd_a"], float(np.std(a, ddof=1)))
    low, high = stats.t.interval(0.95, len(a) - 1, loc=np.mean(a), scale=stats.sem(a))
    check(f"{name} ci95 low", case["ci95_a"][0], float(low))
    check(f"{name} ci95 high", case["ci95_a"][1], float(high))
    welch = stats.ttest_ind(a, b, equal_var=False)
    check(f"{name} welch t", case["welch"]["t"], float(welch.statistic))
    check(f"{name} welch p", case["welch"]["p"], float(welch.pvalue))
    va, vb = np.var(a, ddof=1) / len(a), np.var(b, ddof=1) / len(b)
    df = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    check(f"{name} welch df", case["welch"]["df"], float(df))
    mw = case["mann_whitney"]
    auto = stats.mannwhitneyu(a, b, alternative="two-sided", method="auto")
    check(f"{name} U", mw["u"], float(auto.statistic))
    check(f"{name} mann-whitney p (auto)", mw["p_auto"], float(auto.pvalue))
    asym = stats.mannwhitneyu(a, b, alternative="two-sided", method="asymptotic")
    check(f"{name} mann-whitney p (asymptotic)", mw["p_asymptotic"], float(asym.pvalue))
    ties = len(np.unique(np.concatenate([a, b]))) < len(a) + len(b)
    if ties:
        if mw["p_exact"] is not None:
            failures.append(f"{name}: an exact p with ties")
    else:
        exact = stats.mannwhitneyu(a, b, alternative="two-sided", method="exact")
        check(f"{name} mann-whitney p (exact)", mw["p_exact"], float(exact.pvalue))
    # scipy 1.10's "auto": exact unless both samples have more than 8 values, or there are ties.
    expect_exact = not ties and min(len(a), len(b)) <= 8
    if mw["auto_exact"] != expect_exact:
        failures.append(f"{name}: auto chose exact={mw['auto_exact']}, scipy's rule says {expect_exact}")
    checked += 1

for q in report["quantiles"]:
    p = q["p"]
    check(f"normal quantile {p}", q["normal"], float(stats.norm.ppf(p)))
    check("normal cdf 1.5", q["normal_cdf_of_1_5"], float(stats.norm.cdf(1.5)))
    check(f"t(3) quantile {p}", q["t_3"], float(stats.t.ppf(p, 3)))
    check(f"t(7.5) quantile {p}", q["t_7_5"], float(stats.t.ppf(p, 7.5)))

# The signed-rank test: the statistic, and the p of the method our rule picks (exact only without
# zeros and ties, at most 50 pairs; scipy 1.10 also takes "exact" with ties, and warns).
paired = 0
for case in report["wilcoxon"]:
    name, a, b = case["name"], np.array(case["a"]), np.array(case["b"])
    d = a - b
    nonzero = d[d != 0]
    ties = len(np.unique(np.abs(nonzero))) < len(nonzero)
    expect_exact = len(nonzero) == len(d) and len(d) <= 50 and not ties
    if case["exact"] != expect_exact:
        failures.append(f"wilcoxon {name}: exact={case['exact']}, the rule says {expect_exact}")
    if case["n"] != len(nonzero):
        failures.append(f"wilcoxon {name}: n {case['n']}, nonzero differences {len(nonzero)}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns about tiny samples for the approximation
        theirs = stats.wilcoxon(a, b, method="exact" if expect_exact else "approx")
    check(f"wilcoxon {name} statistic", case["statistic"], float(theirs.statistic))
    check(f"wilcoxon {name} p", case["p"], float(theirs.pvalue))
    w_minus = len(nonzero) * (len(nonzero) + 1) / 2 - case["w_plus"]
    check(f"wilcoxon {name} min(W+, W-)", case["statistic"], min(case["w_plus"], w_minus))
    paired += 1
if paired < 7:
    failures.append(f"only {paired} paired cases")


def holm_reference(p):
    """Holm's step-down method written from its definition (statsmodels' multipletests(method="holm")
    is not installed): the NaN entries are left out of the family; reject in order while p_(j) <=
    alpha / (m - j + 1); the adjusted p~_(i) is the smallest alpha at which H_(i) is rejected, i.e.
    max over j <= i of min(1, (m - j + 1) p_(j))."""
    family = [i for i, x in enumerate(p) if x is not None]
    order = sorted(family, key=lambda i: (p[i], i))
    m = len(order)
    out = [None] * len(p)
    for rank, i in enumerate(order):
        out[i] = max(min(1.0, (m - j) * p[order[j]]) for j in range(rank + 1))
    return out


holms = 0
for family in report["holm"]:
    theirs = holm_reference(family["p"])
    for k, (ours, ref) in enumerate(zip(family["holm"], theirs)):
        check(f"holm {family['p']}[{k}]", ours, ref)
    holms += 1
if holms < 5:
    failures.append(f"only {holms} Holm families")


def power_reference(d, n, alpha=0.05):
    """The two-sided two-sample t-test's power from scipy.stats.nct: df 2n - 2, noncentrality
    |d| sqrt(n / 2)."""
    df = 2 * n - 2
    critical = stats.t.ppf(1 - alpha / 2, df)
    delta = abs(d) * math.sqrt(n / 2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy 1.10's nct warns (and clips) at df 2
        return float(stats.nct.sf(critical, df, delta) + stats.nct.cdf(-critical, df, delta))


def power_by_integral(d, n, alpha=0.05):
    """The same power from the definition, independently of Boost (which scipy's nct wraps too): T =
    (Z + delta) / sqrt(V / df) with Z standard normal and V chi-squared(df), so P(|T| > c) is the
    integral over v of [P(Z > c sqrt(v / df) - delta) + P(Z < -c sqrt(v / df) - delta)] f_V(v), taken
    over the chi-squared's central 1 - 2e-15."""
    df = 2 * n - 2
    critical = stats.t.ppf(1 - alpha / 2, df)
    delta = abs(d) * math.sqrt(n / 2)

    def integrand(v):
        scaled = critical * math.sqrt(v / df)
        return (stats.norm.sf(scaled - delta) + stats.norm.cdf(-scaled - delta)) * stats.chi2.pdf(v, df)

    low, high = stats.chi2.ppf(1e-15, df), stats.chi2.isf(1e-15, df)
    return integrate.quad(integrand, low, high, limit=200, epsabs=1e-12, epsrel=1e-10)[0]


powers = 0
cap = report["max_runs_for_power"]
for case in report["power"]:
    d = case["d"]
    for n, ours in case["power"].items():
        check(f"power d={d} n={n}", ours, power_reference(d, int(n)))
        check(f"power d={d} n={n} (integral)", ours, power_by_integral(d, int(n)))
    # The smallest n >= 2 with power >= 0.8, by a plain scan up to the cap (0: none within it).
    needed = next((n for n in range(2, cap + 1) if power_reference(d, n) >= 0.8), 0)
    if case["runs_for_80"] != needed:
        failures.append(f"runs for 80 % power at d={d}: ours {case['runs_for_80']}, scipy's scan {needed}")
    powers += 1
if powers < 10:
    failures.append(f"only {powers} power cases")

if checked < 5:
    failures.append(f"only {checked} cases")
for f in failures:
    print("FAIL", f)
print(f"{checked} cases, {paired} paired cases, {holms} Holm families, {powers} power cases, {len(failures)} failures")
sys.exit(1 if failures else 0)
