#!/usr/bin/env python3
"""Beyond the paper (issue 22): one closed-loop policy that steers, against open-loop specialists.

Training, at equal episodes in all: 8 open-loop specialists (policy.kind sinusoid), each trained for one
goal heading h = 45 k degrees (objective.task {"kind": "heading", "heading_rad": h}: fitness is the
displacement of the centre of mass along h), and one generalist, a feedback policy (policy.kind feedback,
docs/model.md "Controllers") trained with its goal heading drawn per episode from the 8 (objective.task
{"kind": "heading", "goal_headings": 8}) on 8 times a specialist's budget. Every arm uses centralized
evolution.

Test: each run's best on fresh seeds (1000, 1001, ...; training never used them) under the test's 0.05 m
start jitter without its yaw turn (condition.start_yaw_jitter_rad 0: a turned start would turn an open-loop
specialist's heading at random), from each of the 8 closed base faces (condition.start_face 0..7): a specialist toward its own
heading, the generalist toward every heading. The report gives the displacement along the goal per
heading (mean over runs, faces and seeds, with a 95 % CI over the runs x faces cell means) and the
generalist's share of the specialists' mean (the issue's target: at least half, with one policy), with a
Welch test on the cell means. The cells are not independent of the run (one best per run), so the CIs are
indicative; the run count is printed.

Scales: quick 2 runs per arm, 5 s + 20 s episodes, 400 evaluations a specialist (3200 the generalist),
10 seeds per test cell (about 45 minutes on 2 cores); paper 5 runs, 60 s episodes, 2000 evaluations a
specialist, 10 seeds.
"""

import math
import statistics

import common

HEADINGS = 8
FACES = 8
# The jobs' condition: their own held-out test (the job's test block) keeps the trained heading too.
NO_YAW = {"start_yaw_jitter_rad": 0}

SCALES = {name: dict(scale) for name, scale in common.SCALES.items()}
SCALES["quick"].update(runs=2, evaluations=400, test_seeds=10)
SCALES["paper"].update(runs=5, evaluations=2000, test_seeds=10)
SCALES["smoke"].update(runs=2, evaluations=8, test_seeds=2)


def heading_rad(k):
    return 2 * math.pi * k / HEADINGS


def ci95(values):
    """The mean and the half-width of its 95 % CI (Student t) over values."""
    n = len(values)
    mean = statistics.fmean(values)
    if n < 2:
        return mean, None
    # Student's t quantile by bisection on the t distribution's p (common.student_t_p is two-sided).
    lo, hi = 0.0, 100.0
    for _ in range(100):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if common.student_t_p(mid, n - 1) > 0.05 else (lo, mid)
    return mean, hi * statistics.stdev(values) / math.sqrt(n)


def test_cells(args, policy, heading_indices):
    """{(heading k, face f): mean displacement along the goal over the test seeds} of one best."""
    p = args.params
    jobs = {}
    for k in heading_indices:
        for face in range(FACES):
            condition = dict(policy.get("condition") or {}, start_face=face, start_yaw_jitter_rad=0,
                             start_jitter_m=common.TEST_DEFAULTS["start_jitter_m"])
            request = {"count": p["test_seeds"], "seed": 1000, "episode": common.episode(p), "condition": condition,
                       "task": {"kind": "heading", "heading_rad": heading_rad(k)}}
            jobs[(k, face)] = args.client.evaluate(policy["id"], request)["id"]
    cells = {}
    for key, job_id in jobs.items():
        done = args.client.wait(job_id, timeout_s=args.timeout, poll_s=p["poll_s"])
        if done["state"] != "completed":
            common.log(args, f"evaluation job {job_id} ended {done['state']}")
            continue
        cells[key] = done["levels"][0]["fitness_m"]["mean"]
    return cells


def main():
    args = common.parse_args("beyond/steering", __doc__, scales=SCALES)
    p = args.params
    specialist_budget = {"evaluations": p["evaluations"]}
    arms = [(f"open loop {45 * k} deg", {"algorithm": common.centralized(p), "policy": {"kind": "sinusoid"},
                                         "objective": {"task": {"kind": "heading", "heading_rad": heading_rad(k)}},
                                         "condition": NO_YAW, "budget": specialist_budget})
            for k in range(HEADINGS)]
    arms.append(("feedback, 8 headings", {"algorithm": common.centralized(p), "policy": {"kind": "feedback"},
                                           "objective": {"task": {"kind": "heading", "goal_headings": HEADINGS}},
                                           "condition": NO_YAW,
                                           "budget": {"evaluations": HEADINGS * p["evaluations"]}}))
    result = common.run_experiment(args, "steering", common.base_spec(args), arms)
    policies = common.best_policies(args, result)

    # The test cells: (arm, run) -> {(k, face): mean}.
    specialist, generalist = {}, {}
    for arm, _ in arms:
        for run, _, policy in policies.get(arm, []):
            if arm.startswith("open loop"):
                k = int(arm.split()[2]) // 45
                for key, value in test_cells(args, policy, [k]).items():
                    specialist.setdefault(key[0], []).append(value)
            else:
                for key, value in test_cells(args, policy, range(HEADINGS)).items():
                    generalist.setdefault(key[0], []).append(value)

    lines = ["| heading (deg) | specialists: mean (m) | 95 % CI | cells | generalist: mean (m) | 95 % CI | cells | generalist / specialists |",
             "|---|---|---|---|---|---|---|---|"]
    for k in range(HEADINGS):
        s_mean, s_half = ci95(specialist[k]) if specialist.get(k) else (None, None)
        g_mean, g_half = ci95(generalist[k]) if generalist.get(k) else (None, None)
        ratio = g_mean / s_mean if s_mean and g_mean is not None and s_mean > 0 else None
        lines.append(f"| {45 * k} | {common.fmt(s_mean)} | ±{common.fmt(s_half)} | {len(specialist.get(k, []))} "
                     f"| {common.fmt(g_mean)} | ±{common.fmt(g_half)} | {len(generalist.get(k, []))} | {common.fmt(ratio)} |")
    all_s = [v for values in specialist.values() for v in values]
    all_g = [v for values in generalist.values() for v in values]
    overall = []
    if all_s and all_g:
        s_mean, s_half = ci95(all_s)
        g_mean, g_half = ci95(all_g)
        p_value = common.welch_p(all_g, all_s) if len(all_s) > 1 and len(all_g) > 1 else None
        share = g_mean / s_mean if s_mean > 0 else None
        overall = [f"Over every heading and face: the specialists {common.fmt(s_mean)} ± {common.fmt(s_half)} m "
                   f"({len(all_s)} cells), the generalist {common.fmt(g_mean)} ± {common.fmt(g_half)} m "
                   f"({len(all_g)} cells): the one policy makes {common.fmt(share)} of the specialists' mean "
                   f"(target: at least 0.5); Welch p = {common.fmt(p_value, 4)}."]
    sections = [["## Displacement along the goal, per heading", "",
                 f"Each cell is one run's best from one base face toward one heading, the mean over "
                 f"{p['test_seeds']} fresh seeds at {common.TEST_DEFAULTS['start_jitter_m']} m start jitter without a yaw turn; "
                 f"{p['runs']} runs per arm, {FACES} faces.", "", *lines, "", *overall],
                common.statistics_section(result, "Training (each arm's own task; not comparable across arms)")]
    common.write_report(args, "One closed-loop policy that steers, against open-loop specialists", sections, [result])


if __name__ == "__main__":
    main()
