"""Shared parts of the scripts that reproduce the paper's results (clients/experiments/README.md).

Each script (fig3_methods.py, ...) declares its arms and calls the functions here: parse the arguments,
create the experiment (POST /v1/experiments) and wait for it with progress, fetch its summary and CSV,
evaluate the best policies with sweeps (POST /v1/policies/{id}/evaluate), describe how each best moves,
and write a markdown report with PNG plots into the output directory (default docs/results/<figure>/).

Scales (--scale):
- paper: the paper's set-up, n = 10, k = 5, s = 50 (clients/examples/ccea_paper.json), 10 runs, 60 s
  episodes after a 5 s settle (DESIGN.md's defaults), 5000 evaluations (100 CCEA generations of 50 teams).
- quick: under 20 minutes per script on 2 cores. The paper's 5 s settle, but 20 s of control instead
  of 60 s, 5 runs per arm, 400 evaluations, and CCEA with s = 10 teams per generation so that it makes 40
  generations in that budget (with s = 50 it would make 8). Why: one 5 s + 60 s evaluation costs about
  0.42 core-seconds (`tensegrity bench`; a 40-evaluation CCEA job of full episodes takes 17 s on 2 cores
  through the daemon), and the settle is computed once per robot and condition, so a 20 s episode costs
  about 0.13 core-seconds. Figure 3's 5 arms x 5 runs x 400 evaluations are 10000 episodes, about 11
  minutes on 2 cores; with full 60 s episodes the same figure would take about 35 minutes. 20 s is also
  long enough for a learning gait to reach the obstacles (none within 8 m of the start, Figure 8).
  Distances are therefore about a third of the paper scale's; the comparisons, not the metres, are
  what the quick scale shows.
  The hand-coded grid has as many points as the budget has evaluations (20 x 20 at quick scale, 100 x 50
  at paper scale), so that it too spends the budget: a grid that ends early would compare a search of
  40 episodes with searches of 400.
- smoke (hidden; for tests/e2e/paper_scripts_test.sh): 0.1 s settle + 0.3 s episodes, 2 runs, 8
  evaluations, tiny populations: seconds, not results.
--runs N overrides the runs of the scale.

Only the standard library, the project's client (clients/python) and matplotlib (python3-matplotlib).
"""

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "clients", "python"))

from tensegrity_client import ApiError, Client  # noqa: E402  (after the path is set)
from tensegrity_client import read_csv as _read_csv  # noqa: E402


def read_csv(text):
    """The rows of a CSV reply as dicts of strings, as the scripts' tables copy them through unchanged."""
    return _read_csv(text, numbers=False)

# The sweep of the paper's Figure 7 (docs/evaluation.md).
NOISE_LEVELS = [0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0]
# The start jitter under which every reported best is described (the 0.1 m).
DESCRIBE_JITTER_M = 0.1
# The daemon's defaults of the spec's test block (docs/jobs.md, "Test fitness"); every sweep and
# description runs at the test's start jitter (sweep_condition), so that "kept" is relative to the test.
TEST_DEFAULTS = {"seeds": 10, "start_jitter_m": 0.05}
# A best whose mean airborne fraction is at least this is called hopping, else rolling.
HOPPING_AIRBORNE_FRACTION = 0.25

SCALES = {
    "paper": {"settle_s": 5.0, "duration_s": 60.0, "runs": 10, "evaluations": 5000, "population": 10,
              "survivors": 5, "samples": 50, "wave_grid": [100, 50], "wave_grid_samples": 50,
              "cmaes_population": 0, "nlopt_samples": 50, "eval_seeds": 10, "repeats": 5, "poll_s": 5.0, "screen_runs": 3,
              "screen_evaluations": 1000},
    "quick": {"settle_s": 5.0, "duration_s": 20.0, "runs": 5, "evaluations": 400, "population": 10,
              "survivors": 5, "samples": 10, "wave_grid": [20, 20], "wave_grid_samples": 20,
              "cmaes_population": 0, "nlopt_samples": 10, "eval_seeds": 5, "repeats": 3, "poll_s": 2.0, "screen_runs": 2,
              "screen_evaluations": 200},
    "smoke": {"settle_s": 0.1, "duration_s": 0.3, "runs": 2, "evaluations": 8, "population": 4,
              "survivors": 2, "samples": 4, "wave_grid": [4, 2], "wave_grid_samples": 4,
              "cmaes_population": 4, "nlopt_samples": 4, "eval_seeds": 2, "repeats": 2, "poll_s": 0.1, "screen_runs": 1,
              "screen_evaluations": 4},
}


def parse_args(figure, doc, scales=None, defaults=None, options=None):
    """The arguments every script takes; figure names the default output directory. A script with scales
    of its own passes them (default SCALES: the same names, quick, paper and the hidden smoke), defaults
    of its own ({"seed": 11}) and options(parser) to add arguments of its own."""
    scales = scales or SCALES
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--url", help="the daemon (default $TENSEGRITY_URL, else http://127.0.0.1:8080)")
    parser.add_argument("--scale", default="quick", help="quick (under 20 minutes on 2 cores) or paper")
    parser.add_argument("--out", help=f"output directory (default docs/results/{figure}/)")
    parser.add_argument("--runs", type=int, help="runs (seeds) per arm, overriding the scale's")
    parser.add_argument("--seed", type=int, default=1, help="the first seed of every arm (default 1)")
    parser.add_argument("--timeout", type=float, default=None, help="give up waiting after this many seconds")
    if options is not None:
        options(parser)
    parser.set_defaults(**(defaults or {}))
    args = parser.parse_args()
    if args.scale not in scales:
        parser.error(f"--scale must be quick or paper, not {args.scale!r}")
    if args.runs is not None and not 1 <= args.runs <= 100:
        parser.error("--runs must be in [1, 100]")
    try:
        import matplotlib  # noqa: F401  (checked now, not after an hour of experiments)
    except ImportError:
        parser.error("matplotlib is missing: apt-get install python3-matplotlib (.ci/install-deps), and run "
                     "the script with that python (/usr/bin/python3)")
    args.figure = figure
    args.figure_script = os.path.basename(sys.argv[0])
    args.params = dict(scales[args.scale])
    if args.runs is not None:
        args.params["runs"] = args.runs
    args.out = args.out or os.path.join(REPO, "docs", "results", figure)
    os.makedirs(args.out, exist_ok=True)
    args.client = Client(args.url)
    args.started = time.monotonic()
    return args


def episode(params):
    return {"settle_s": params["settle_s"], "duration_s": params["duration_s"]}


def base_spec(args, condition=None, algorithm=None):
    """The spec every arm starts from: the scale's episode and budget, the seed, a condition."""
    spec = {"episode": episode(args.params), "budget": {"evaluations": args.params["evaluations"]},
            "seed": args.seed, "condition": condition or {"noise": 0}}
    if algorithm is not None:
        spec["algorithm"] = algorithm
    return spec


# ---- the algorithms at a scale ------------------------------------------------------------------

def ccea(params, **fields):
    return dict({"name": "ccea", "population": params["population"], "survivors": params["survivors"],
                 "samples": params["samples"], "fitness": "historical"}, **fields)


def centralized(params, **fields):
    return dict({"name": "centralized", "population": params["population"], "survivors": params["survivors"]},
                **fields)


# The budget of the hand-set controller: its one candidate (a larger budget is refused at submit).
HAND_SET_BUDGET = {"generations": 1}


def handcoded():
    """The paper's hand-set controller, evaluated as given (docs/algorithms.md); run it on HAND_SET_BUDGET."""
    return {"name": "handcoded"}


def wave_grid(params):
    """The grid search over the hand-set controller's omega and wave direction."""
    return {"name": "wave_grid", "grid": params["wave_grid"], "samples": params["wave_grid_samples"]}


def cmaes(params):
    return {"name": "cmaes", "population": params["cmaes_population"]}


def nlopt(params, method):
    return {"name": "nlopt", "nlopt_algorithm": method, "samples": params["nlopt_samples"]}


# ---- running ------------------------------------------------------------------------------------

def run_experiment(args, name, base, arms, runs=None):
    """Creates the experiment (arms: [(name, {dotted field: value})]; runs: default the scale's), waits
    for it with a progress bar, and returns {"request", "experiment" (with its summary), "runs_csv",
    "curves_csv"}."""
    request = {"name": f"{args.figure} ({args.scale}): {name}", "base": base,
               "arms": [{"name": arm, "set": settings} for arm, settings in arms],
               "runs": runs or args.params["runs"]}
    log(args, f"creating experiment: {request['name']}, {len(arms)} arms x {request['runs']} runs")
    try:
        created = args.client.create_experiment(request)
    except ApiError as error:
        sys.exit(f"{args.figure}: the daemon refused the experiment: {error}")
    experiment = args.client.wait_experiment(created["id"], timeout_s=args.timeout, poll_s=args.params["poll_s"],
                                              progress=True)
    if experiment["state"] != "completed":
        log(args, f"experiment {created['id']} ended {experiment['state']}; reporting its completed runs")
    runs_csv = args.client.experiment_csv(created["id"], table="runs")
    curves_csv = args.client.experiment_csv(created["id"], table="curves")
    tag = slug(name)
    write(args, f"{tag}_runs.csv", runs_csv)
    write(args, f"{tag}_curves.csv", curves_csv)
    return {"name": name, "request": request, "experiment": experiment, "runs_csv": runs_csv,
            "curves_csv": curves_csv}


def best_policies(args, result):
    """{arm: [(run, job_id, policy)]} of the completed runs, by run."""
    out = {}
    for job in result["experiment"]["jobs"]:
        if job["state"] != "completed":
            continue
        policy = args.client.best(job["job_id"])
        out.setdefault(job["arm"], []).append((job["run"], job["job_id"], policy))
    return out


def best_of_arm(policies):
    """The (run, job_id, policy) of the arm's highest reported fitness."""
    return max(policies, key=lambda item: item[2].get("fitness_m") or -math.inf)


def sweep_condition(policy, sweep_levels, condition=None):
    """The condition a sweep of the policy runs under: condition (else the policy's own) with the start
    jitter of the held-out test (TEST_DEFAULTS), so that the sweep's zero level is the policy's test
    measure at zero added perturbation (fresh seeds, jittered starts) and not its one nominal draw. A
    sweep of start_jitter_m sets the jitter itself."""
    base = dict(condition if condition is not None else policy.get("condition") or {})
    if "start_jitter_m" not in sweep_levels:
        base["start_jitter_m"] = TEST_DEFAULTS["start_jitter_m"]
    return base


def submit_sweep(args, policy, sweep_levels, condition=None):
    """Queues an evaluation of the policy on the scale's eval_seeds fresh seeds (1000, 1001, ...) at
    every level of the sweep, under sweep_condition(); returns the job's id."""
    request = {"count": args.params["eval_seeds"], "seed": 1000, "episode": episode(args.params),
               "sweep": sweep_levels, "condition": sweep_condition(policy, sweep_levels, condition)}
    return args.client.evaluate(policy["id"], request)["id"]


def sweep_levels_of(args, job_id):
    """Waits for an evaluation job; returns its levels (exits when it did not complete)."""
    done = args.client.wait(job_id, timeout_s=args.timeout, poll_s=args.params["poll_s"])
    if done["state"] != "completed":
        sys.exit(f"{args.figure}: evaluation job {job_id} ended {done['state']}")
    return done["levels"]


def level_means(per_run_levels, key="mean"):
    """Per level, over runs: (value, mean of the runs' distance means, se across runs or None, n, the
    runs' distance means by run, None where a run has none)."""
    rows = []
    for index, level in enumerate(per_run_levels[0]):
        by_run = [levels[index]["distance_m"][key] for levels in per_run_levels]
        values = [v for v in by_run if v is not None]
        se = statistics.stdev(values) / math.sqrt(len(values)) if len(values) >= 2 else None
        rows.append((level["value"], statistics.fmean(values) if values else None, se, len(values), by_run))
    return rows


# ---- statistics of the sweeps (the experiments' own are the daemon's: summary.comparisons) --------

def _incomplete_beta(a, b, x):
    """The regularised incomplete beta function I_x(a, b), by its continued fraction (modified Lentz)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1.0) / (a + b + 2.0):
        return 1.0 - _incomplete_beta(b, a, 1.0 - x)
    tiny = 1e-300

    def guard(v):
        return v if abs(v) > tiny else tiny

    c, d = 1.0, 1.0 / guard(1.0 - (a + b) * x / (a + 1.0))
    fraction = d
    for m in range(1, 300):
        even = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
        d, c = 1.0 / guard(1.0 + even * d), guard(1.0 + even / c)
        fraction *= d * c
        odd = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
        d, c = 1.0 / guard(1.0 + odd * d), guard(1.0 + odd / c)
        fraction *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    return math.exp(log_front) * fraction / a


def student_t_p(t, df):
    """The two-sided p of Student's t with df degrees of freedom."""
    return _incomplete_beta(df / 2.0, 0.5, df / (df + t * t))


def paired_t_p(a, b):
    """Two-sided paired t-test of a - b over the pairs where both are present (the same run's best on the
    same seeds at two levels): its p, or None with fewer than 2 pairs or differences all equal."""
    d = [x - y for x, y in zip(a, b) if x is not None and y is not None]
    if len(d) < 2 or statistics.stdev(d) == 0:
        return None
    return student_t_p(statistics.fmean(d) / (statistics.stdev(d) / math.sqrt(len(d))), len(d) - 1)


def welch_difference(a, b):
    """Welch's comparison of the present values of a against those of b (independent samples): (the
    difference of their means a - b, its standard error, Welch's df; df None when the error is 0), or
    None with fewer than 2 values on a side."""
    a, b = [x for x in a if x is not None], [x for x in b if x is not None]
    if len(a) < 2 or len(b) < 2:
        return None
    va, vb = statistics.variance(a) / len(a), statistics.variance(b) / len(b)
    se = math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1)) if se > 0 else None
    return statistics.fmean(a) - statistics.fmean(b), se, df


def welch_p(a, b):
    """Two-sided Welch t-test of the present values of a against those of b (independent runs): its p,
    or None with fewer than 2 values on a side or no variance."""
    welch = welch_difference(a, b)
    if welch is None or welch[1] == 0:
        return None
    difference, se, df = welch
    return student_t_p(difference / se, df)


def holm(ps):
    """Holm's step-down adjustment of the family ps (None: no test, left out of the family and returned
    as None)."""
    present = sorted((p, i) for i, p in enumerate(ps) if p is not None)
    adjusted = [None] * len(ps)
    running = 0.0
    for rank, (p, i) in enumerate(present):
        running = max(running, min(1.0, (len(present) - rank) * p))
        adjusted[i] = running
    return adjusted


def sweep_runs(args, items, sweep_levels, condition=None):
    """Sweeps the best policy of every run (items: [(run, job_id, policy)]); returns their levels, by run."""
    jobs = [submit_sweep(args, policy, sweep_levels, condition) for _, _, policy in items]
    return [sweep_levels_of(args, job_id) for job_id in jobs]


def levels_table(value_header, series, reference=0):
    """series: [(label, level_means rows)], all over the same levels: one row per level with each
    series' mean ± SE over runs, the share it keeps of its mean at the reference level (the index of the
    level at zero added perturbation: the test's measure, see sweep_condition), and the paired t-test of
    the runs' means at the level against theirs at the reference (the same bests on the same seeds), raw
    and Holm-adjusted over every test of the table."""
    tests = [paired_t_p(rows[index][4], rows[reference][4]) if index != reference else None
             for _, rows in series for index in range(len(rows))]
    adjusted = holm(tests)
    header = f"| {value_header} |" + "".join(f" {label}: mean ± SE (m) | kept | p (paired t) | p Holm |"
                                             for label, _ in series)
    lines = [header, "|---|" + "---|---|---|---|" * len(series)]
    for index, row in enumerate(series[0][1]):
        cells = [f"| {row[0]} |"]
        for number, (_, rows) in enumerate(series):
            value, mean, se, n, _ = rows[index]
            base = rows[reference][1]
            kept = f"{100 * mean / base:.0f} %" if mean is not None and base and base > 0 else "-"
            at = number * len(rows) + index
            p = "reference | -" if index == reference else p_cell(tests[at], adjusted[at])
            cells.append(f" {fmt(mean)} ± {fmt(se)} (n={n}) | {kept} | {p} |")
        lines.append("".join(cells))
    return lines


def submit_describe(args, policy, condition=None):
    """Queues the evaluation behind describe(): start jitter TEST_DEFAULTS["start_jitter_m"] (the test's,
    the reference) and DESCRIBE_JITTER_M, on the policy's own condition unless one is given; returns the
    job's id."""
    return submit_sweep(args, policy, {"start_jitter_m": [TEST_DEFAULTS["start_jitter_m"], DESCRIBE_JITTER_M]},
                        condition)


def describe(args, policy, job_id):
    """How a best moves, from its submit_describe() job -> a dict for the movement table: its motion as
    means over the seeds at the test's jitter, its distance there (the reference) and at DESCRIBE_JITTER_M,
    and the share of the reference it keeps."""
    tested, jittered = sweep_levels_of(args, job_id)
    distance = tested["distance_m"]["mean"]
    kept = jittered["distance_m"]["mean"]
    airborne = tested["airborne_fraction_mean"]
    rotation = tested["rotation_rad_mean"]
    return {"policy_id": policy["id"], "fitness_m": policy.get("fitness_m"), "distance_m": distance,
            "rotation_rev": None if rotation is None else rotation / (2 * math.pi),
            "face_changes": tested["face_changes_mean"], "airborne_fraction": airborne,
            "gait": None if airborne is None else ("hopping" if airborne >= HOPPING_AIRBORNE_FRACTION else "rolling"),
            "jitter_distance_m": kept,
            "kept_fraction": kept / distance if distance and kept is not None and distance > 0 else None,
            "froude_number": tested.get("froude_number_mean"), "rotation_rate_rpm": tested.get("rotation_rate_rpm_mean"),
            "stretch_blocked_fraction": tested.get("stretch_blocked_fraction_mean"),
            "speed_capped_fraction": tested.get("speed_capped_fraction_mean"),
            "peak_tension_N_max": tested["peak_tension_N_max"],
            "peak_motor_speed_m_s_max": tested["peak_motor_speed_m_s_max"]}


# ---- the report ---------------------------------------------------------------------------------

def fmt(value, digits=2):
    if value is None:
        return "-"
    if isinstance(value, float):
        if abs(value) != 0 and (abs(value) < 10 ** -digits or abs(value) >= 1e6):
            return f"{value:.{digits}e}"
        return f"{value:.{digits}f}"
    return str(value)


def arm_table(result, test=False):
    """The statistics table: one row per arm, over the completed runs: their final (training) fitness, or
    with test=True their held-out test means (summary.test.arms, docs/experiments.md)."""
    summary = result["experiment"]["summary"]
    arms = (summary.get("test") or {}).get("arms") or [] if test else summary["arms"]
    measure = "test mean" if test else "mean"
    lines = [f"| arm | {'tested' if test else 'runs'} | n_eff | {measure} (m) | sd | 95 % CI | median [q1, q3] | min..max |",
             "|---|---|---|---|---|---|---|---|"]
    for arm in arms:
        low, high = arm["ci95_m"]
        lines.append(f"| {arm['arm']} | {arm['completed']}/{arm['runs']} | {fmt(arm.get('n_eff'))} | "
                     f"{fmt(arm['final_mean_m'])} | {fmt(arm['final_sd_m'])} | [{fmt(low)}, {fmt(high)}] | "
                     f"{fmt(arm['final_median_m'])} [{fmt(arm['final_q1_m'])}, {fmt(arm['final_q3_m'])}] | "
                     f"{fmt(arm['final_min_m'])}..{fmt(arm['final_max_m'])} |")
    return lines


def p_cell(p, holm, absent=None, method=None):
    """The two table cells of a p-value and its Holm-adjusted value; an absent p says why (absent) in the
    first and leaves the second empty ("-")."""
    if p is None:
        return f"- ({absent}) | -" if absent else "- | -"
    return f"{fmt(p, 4)}{' ' + method if method else ''} | {fmt(holm, 4)}"


def comparison_table(result, test=False):
    """Every pair of arms (summary.comparisons, or summary.test.comparisons with test=True): Welch,
    Mann-Whitney and Wilcoxon p raw and Holm-adjusted (or why absent), the effect sizes and the runs per
    arm for 80 % power at the observed effect."""
    summary = result["experiment"]["summary"]
    comparisons = (summary.get("test") or {}).get("comparisons") or [] if test else summary["comparisons"]
    lines = ["| a vs b | mean difference (m) | Welch t (df) | p (Welch) | p Holm (Welch) | Cohen's d | "
             "Mann-Whitney U | p (MW) | p Holm (MW) | A12 | Wilcoxon p | p Holm (Wilcoxon) | runs for 80 % power |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in comparisons:
        welch = p_cell(c["p_value"], c.get("p_value_holm"), c.get("welch_absent"))
        mw = p_cell(c["mann_whitney_p"], c.get("mann_whitney_p_holm"), c.get("mann_whitney_absent"),
                    c.get("mann_whitney_method"))
        wilcoxon = p_cell(c.get("wilcoxon_p"), c.get("wilcoxon_p_holm"), c.get("wilcoxon_absent"),
                          c.get("wilcoxon_method"))
        power = fmt(c.get("runs_for_80_power")) if c.get("runs_for_80_power") is not None else \
            f"- ({c.get('runs_for_80_power_absent') or '?'})"
        lines.append(f"| {c['a']} vs {c['b']} | {fmt(c['mean_difference_m'])} | {fmt(c['t'])} ({fmt(c['df'], 1)}) | "
                     f"{welch} | {fmt(c['effect_size'])} | {fmt(c['mann_whitney_u'], 1)} | {mw} | {fmt(c['a12'])} | "
                     f"{wilcoxon} | {power} |")
    return lines


def training_vs_test_table(result):
    """Per arm, over its runs with a test: the mean of their training fitness (best_fitness_m), the mean
    of their held-out test means with its 95 % CI (summary.test.arms), and test / training."""
    summary = result["experiment"]["summary"]
    test_arms = {arm["arm"]: arm for arm in (summary.get("test") or {}).get("arms") or []}
    lines = ["| arm | tested runs | training mean (m) | test mean (m) | test 95 % CI | test / training |",
             "|---|---|---|---|---|---|"]
    for arm in [a["arm"] for a in summary["arms"]]:
        runs = [job for job in result["experiment"]["jobs"]
                if job["arm"] == arm and job.get("test_mean_m") is not None and job.get("best_fitness_m") is not None]
        training = statistics.fmean(job["best_fitness_m"] for job in runs) if runs else None
        test = statistics.fmean(job["test_mean_m"] for job in runs) if runs else None
        low, high = (test_arms.get(arm) or {}).get("ci95_m") or [None, None]
        ratio = f"{test / training:.2f}" if training and test is not None else "-"
        lines.append(f"| {arm} | {len(runs)} | {fmt(training)} | {fmt(test)} | [{fmt(low)}, {fmt(high)}] | {ratio} |")
    return lines


def ratio_lines(result, pairs, test=False):
    """Lines 'a / b = r' of the arms' final means (their test means with test=True), for the pairs (a, b)."""
    summary = result["experiment"]["summary"]
    arms = (summary.get("test") or {}).get("arms") or [] if test else summary["arms"]
    means = {arm["arm"]: arm["final_mean_m"] for arm in arms}
    lines = []
    for a, b in pairs:
        if means.get(a) is not None and means.get(b):
            lines.append(f"- {a} / {b} = {means[a] / means[b]:.2f}")
    return lines


def movement_table(descriptions):
    """descriptions: [(label, describe(...))]."""
    lines = [f"| best of | policy | training fitness (m) | distance at jitter {TEST_DEFAULTS['start_jitter_m']} m | "
             f"rotation (rev) | face changes | airborne | gait | distance at jitter {DESCRIBE_JITTER_M} m | kept | "
             "peak tension (N) | peak motor speed (m/s) | Froude | rpm | stretch-blocked | at speed cap |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, d in descriptions:
        kept = "-" if d["kept_fraction"] is None else f"{100 * d['kept_fraction']:.0f} %"
        lines.append(f"| {label} | {d['policy_id']} | {fmt(d['fitness_m'])} | {fmt(d['distance_m'])} | "
                     f"{fmt(d['rotation_rev'])} | {fmt(d['face_changes'], 1)} | {fmt(d['airborne_fraction'])} | "
                     f"{d['gait'] or '-'} | {fmt(d['jitter_distance_m'])} | {kept} | "
                     f"{fmt(d['peak_tension_N_max'], 0)} | {fmt(d['peak_motor_speed_m_s_max'])} | "
                     f"{fmt(d.get('froude_number'), 3)} | {fmt(d.get('rotation_rate_rpm'))} | "
                     f"{fmt(d.get('stretch_blocked_fraction'))} | {fmt(d.get('speed_capped_fraction'))} |")
    return lines


def describe_bests(args, result, conditions=None):
    """Describes the best policy of every arm of the result; conditions: {arm: condition} to describe
    in (default: the policy's own)."""
    policies = best_policies(args, result)
    queued = []
    for arm in [a["arm"] for a in result["experiment"]["summary"]["arms"]]:
        if arm in policies:
            run, _, policy = best_of_arm(policies[arm])
            queued.append((f"{arm} (run {run})", policy, submit_describe(args, policy, (conditions or {}).get(arm))))
    return [(label, describe(args, policy, job_id)) for label, policy, job_id in queued], policies


def new_axes():
    """A figure and its axes, drawn off-screen (matplotlib's Agg backend)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(7, 4.5))


def save_plot(args, figure, axes, filename, title, xlabel, ylabel):
    """Labels the axes, saves the figure as args.out/filename (PNG) and returns filename."""
    import matplotlib.pyplot as plt

    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(os.path.join(args.out, filename), dpi=110)
    plt.close(figure)
    return filename


def plot_curves(args, result, filename, title):
    """The mean best-so-far with its SE band against evaluations, one line per arm."""
    figure, axes = new_axes()
    for arm in result["experiment"]["summary"]["arms"]:
        points = arm["curve"]["evaluations"]
        if not points:
            continue
        x = [p["evaluations"] for p in points]
        y = [p["mean_m"] for p in points]
        se = [p["se_m"] or 0.0 for p in points]
        line, = axes.plot(x, y, label=f"{arm['arm']} (n={arm['completed']})", drawstyle="steps-post")
        axes.fill_between(x, [a - b for a, b in zip(y, se)], [a + b for a, b in zip(y, se)], step="post",
                          alpha=0.2, color=line.get_color())
    return save_plot(args, figure, axes, filename, title, "evaluations (simulated episodes)",
                     "best distance so far (m), mean ± SE")


def plot_levels(args, series, filename, title, xlabel, log_x=False):
    """series: [(label, level_means rows)]: distance against the swept value, mean ± SE over runs."""
    figure, axes = new_axes()
    for label, rows in series:
        x = [row[0] for row in rows]
        y = [row[1] if row[1] is not None else math.nan for row in rows]
        err = [row[2] or 0.0 for row in rows]
        axes.errorbar(x, y, yerr=err, marker="o", capsize=3, label=label)
    if log_x:
        axes.set_xscale("symlog", linthresh=0.01)
    return save_plot(args, figure, axes, filename, title, xlabel, "distance (m), mean ± SE over runs")


def machine_lines(out=None):
    """The date, machine and commit lines of a report; a change under out (the script's own output
    directory, whose tracked CSVs and plots a re-run rewrites before the report) does not count as an
    uncommitted change."""
    try:
        uname = subprocess.run(["uname", "-a"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        uname = " ".join(platform.uname())
    try:
        commit = subprocess.run(["git", "-C", REPO, "rev-parse", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
        exclude = [f":(exclude){os.path.relpath(out, REPO)}"] if out and not os.path.relpath(out, REPO).startswith("..") else []
        dirty = subprocess.run(["git", "-C", REPO, "status", "--porcelain", "--untracked-files=no", "--", ".", *exclude],
                               capture_output=True, text=True, check=True).stdout.strip()
        commit += " (with uncommitted changes)" if dirty else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown (not a git checkout)"
    return [f"- date: {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
            f"- machine: `{uname}`, {os.cpu_count()} CPUs (nproc {len(os.sched_getaffinity(0))})",
            f"- commit: `{commit}`"]


def write_report(args, title, sections, results):
    """Writes report.md: the header (date, machine, commit, scale, daemon), the sections (lists of lines,
    in order), then each experiment's spec; and results.json with everything the report shows."""
    health = {}
    try:
        health = args.client.health()
    except Exception:  # noqa: BLE001  (the report must be written even when the daemon went away)
        pass
    lines = [f"# {title}", "", *machine_lines(args.out),
             f"- scale: `{args.scale}` ({json.dumps(args.params)})",
             f"- daemon: {args.client.url} (version {health.get('version', 'unknown')})",
             f"- wall time: {time.monotonic() - args.started:.0f} s",
             f"- script: `clients/experiments/{args.figure_script}`", ""]
    for section in sections:
        lines.extend(section)
        lines.append("")
    if results:
        lines.extend(["## The experiments as requested", ""])
    for result in results:
        lines.extend([f"### {result['name']} (experiment {result['experiment']['id']})", "", "```json",
                      json.dumps(result["request"], indent=1), "```", ""])
    write(args, "report.md", "\n".join(lines))
    log(args, f"wrote {os.path.join(args.out, 'report.md')}")


def statistics_section(result, heading):
    """The statistics of an experiment: first on the runs' held-out test means (summary.test), then training
    against test per arm, then on the training fitness (the top-level summary)."""
    test = result["experiment"]["summary"].get("test") or {}
    families = test.get("holm_family_sizes") or {}
    return [f"## {heading}: test fitness", "",
            f"Each run's reported best on {test_seeds(result)} held-out seeds training never used, under "
            f"{test_jitter(result)} m start jitter (docs/jobs.md, \"Test fitness\"); the mean over those "
            f"seeds is the run's test mean, and the arms are compared on them ({test.get('tested_runs', 0)} tested "
            f"runs):", "", *arm_table(result, test=True), "",
            "Between arms (two-sided; Holm's adjustment over the family of each test, of sizes "
            f"{json.dumps(families)}; an absent p names its reason):", "", *comparison_table(result, test=True), "",
            "### Training vs test", "", *training_vs_test_table(result), "",
            f"## {heading}: training fitness", "",
            "Final fitness (the reported best of each run, the best of many draws) over the completed runs:", "",
            *arm_table(result), "", "Between arms (two-sided):", "", *comparison_table(result)]


def test_seeds(result):
    """The test's seeds of the experiment's base spec (the daemon's default otherwise)."""
    return (result["request"]["base"].get("test") or {}).get("seeds", TEST_DEFAULTS["seeds"])


def test_jitter(result):
    """The test's start jitter of the experiment's base spec (the daemon's default otherwise)."""
    return (result["request"]["base"].get("test") or {}).get("start_jitter_m", TEST_DEFAULTS["start_jitter_m"])


def movement_section(args, descriptions):
    return ["## How each best moves", "",
            f"Each arm's best policy (of the highest training fitness) on {args.params['eval_seeds']} fresh seeds, "
            f"at start jitter {TEST_DEFAULTS['start_jitter_m']} m (the test's: the motion columns are means over "
            f"those seeds) and {DESCRIBE_JITTER_M} m, in its own condition; kept: the distance at "
            f"{DESCRIBE_JITTER_M} m over the one at {TEST_DEFAULTS['start_jitter_m']} m (not over the training "
            f"draw); gait: hopping when airborne at least {HOPPING_AIRBORNE_FRACTION:.0%} of the time, else "
            "rolling; Froude: v^2 / (g R) of the mean speed (1 is the fastest rolling on the ground, "
            "docs/model.md); stretch-blocked and at speed cap: the fractions of cable-steps the stretch limit "
            "blocked and, after the first second, the speed limit held back.", "", *movement_table(descriptions)]


def slug(text):
    return "".join(c if c.isalnum() else "_" for c in text.lower()).strip("_")


def write(args, filename, text):
    with open(os.path.join(args.out, filename), "w", encoding="utf-8") as stream:
        stream.write(text if text.endswith("\n") else text + "\n")


def log(args, message):
    sys.stderr.write(f"[{args.figure} {time.monotonic() - args.started:6.0f} s] {message}\n")
    sys.stderr.flush()


__all__ = ["ApiError", "read_csv"]
