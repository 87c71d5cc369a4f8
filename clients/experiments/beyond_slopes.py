#!/usr/bin/env python3
"""Beyond the paper (issue 22): uphill distance on slopes, for the flat-trained open-loop best and a
policy trained on the slope.

Training: two arms of open-loop policies (policy.kind sinusoid) on centralized evolution and the same
budget, both scored by the displacement uphill (objective.task {"kind": "heading", "heading_rad": 0}, the
slope's uphill direction slope_direction_rad 0): "flat" on flat ground, "10 deg" on a 10 degree slope
(docs/model.md, "Slopes"). Test: every run's best at slopes 0, 5, 10 and 15 degrees (a sweep of
condition.slope_deg) on fresh seeds (1000, ...) under the test's 0.05 m start jitter without its yaw turn
(condition.start_yaw_jitter_rad 0: the uphill heading the policies learnt stays uphill); the table gives the
uphill displacement per slope, mean over runs with the SE across runs, and Welch's p between the arms per
slope, Holm-adjusted over the four slopes.

Scales (common.py): quick 5 runs x 400 evaluations of 5 s + 20 s, 10 seeds per slope; paper 10 runs x
5000 evaluations of 60 s.
"""

import math
import statistics

import common

SLOPES_DEG = [0, 5, 10, 15]
TRAIN_SLOPE_DEG = 10
UPHILL = {"kind": "heading", "heading_rad": 0.0}

SCALES = {name: dict(scale) for name, scale in common.SCALES.items()}
for name in ("quick", "paper"):
    SCALES[name]["eval_seeds"] = 10


def main():
    args = common.parse_args("beyond/slopes", __doc__, scales=SCALES)
    p = args.params
    arms = [("flat", {"algorithm": common.centralized(p), "objective": {"task": UPHILL},
                      "condition": {"noise": 0, "slope_deg": 0, "start_yaw_jitter_rad": 0}}),
            (f"{TRAIN_SLOPE_DEG} deg", {"algorithm": common.centralized(p), "objective": {"task": UPHILL},
                                        "condition": {"noise": 0, "slope_deg": TRAIN_SLOPE_DEG,
                                                      "start_yaw_jitter_rad": 0}})]
    result = common.run_experiment(args, "slopes", common.base_spec(args), arms)
    curves = common.plot_curves(args, result, "beyond_slopes_training.png", "Training uphill")
    policies = common.best_policies(args, result)
    # Per arm, per run: the uphill displacement's mean at each slope.
    per_arm = {}
    for arm, _ in arms:
        jobs = []
        for _, _, policy in policies.get(arm, []):
            request = {"count": p["eval_seeds"], "seed": 1000, "episode": common.episode(p), "task": UPHILL,
                       "sweep": {"slope_deg": SLOPES_DEG},
                       "condition": {"noise": 0, "slope_deg": 0, "start_yaw_jitter_rad": 0,
                                     "start_jitter_m": common.TEST_DEFAULTS["start_jitter_m"]}}
            jobs.append(args.client.evaluate(policy["id"], request)["id"])
        for job_id in jobs:
            levels = common.sweep_levels_of(args, job_id)
            per_arm.setdefault(arm, []).append([level["fitness_m"]["mean"] for level in levels])
    rows, ps = [], []
    for i, slope in enumerate(SLOPES_DEG):
        cells = []
        values = {}
        for arm, _ in arms:
            runs = [run[i] for run in per_arm.get(arm, []) if run[i] is not None]
            values[arm] = runs
            mean = statistics.fmean(runs) if runs else None
            se = statistics.stdev(runs) / math.sqrt(len(runs)) if len(runs) > 1 else None
            cells.append(f"{common.fmt(mean)} ± {common.fmt(se)} (n={len(runs)})")
        ps.append(common.welch_p(*[values[arm] for arm, _ in arms]))
        rows.append((slope, cells))
    holm = common.holm(ps)
    table = ["| slope (deg) | " + " | ".join(f"{arm}: mean ± SE (m)" for arm, _ in arms) + " | p (Welch) | p Holm |",
             "|---|" + "---|" * len(arms) + "---|---|"]
    for (slope, cells), p_value, p_holm in zip(rows, ps, holm):
        table.append(f"| {slope} | " + " | ".join(cells) + f" | {common.fmt(p_value, 4)} | {common.fmt(p_holm, 4)} |")
    sections = [["## Uphill displacement per slope", "",
                 f"Each run's best on {p['eval_seeds']} fresh seeds per slope at "
                 f"{common.TEST_DEFAULTS['start_jitter_m']} m start jitter without a yaw turn; mean over runs, "
                 "SE across runs.", "",
                 *table],
                common.statistics_section(result, "Final fitness (uphill displacement, each arm on its own slope)"),
                ["## Training curves", "", f"![mean best-so-far against evaluations, SE band]({curves})"]]
    descriptions, _ = common.describe_bests(args, result, {arm: settings["condition"] for arm, settings in arms})
    sections.append(common.movement_section(args, descriptions))
    common.write_report(args, "Uphill on slopes: flat-trained against slope-trained", sections, [result])


if __name__ == "__main__":
    main()
