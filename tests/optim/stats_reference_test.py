#!/usr/bin/env python3
"""optim/stats against scipy.stats: runs the stats_reference program (argv[1]), which prints its figures
for fixed samples, and checks every p-value, t, df and quantile within 1e-6 of scipy's (Debian's
python3-scipy, from .ci/install-deps)."""
import json
import math
import subprocess
import sys
import warnings

import numpy as np
from scipy import stats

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

if checked < 5:
    failures.append(f"only {checked} cases")
for f in failures:
    print("FAIL", f)
print(f"{checked} cases, {paired} paired cases, {len(failures)} failures")
sys.exit(1 if failures else 0)
