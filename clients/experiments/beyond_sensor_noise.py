#!/usr/bin/env python3
"""Beyond the paper (issue 22): what the steering policy keeps under sensor noise, and how it moves.

Takes the feedback arm of a steering experiment that has run (beyond_steering.py; --experiment ID, default
the latest experiment whose name starts with "beyond/steering (SCALE)") and tests every completed run's
best, from its training face, toward 4 headings (0, 90, 180 and 270 degrees: objective.task heading), on
fresh seeds (1000, ...) under the test's 0.05 m start jitter without its yaw turn, at 4 sensor-noise
levels (condition.sensors): none, then the orientation, rate and contact channels that the feedback map
reads at 1x, 2x and 4x of (0.05 rad, 0.1 rad/s, 5 % missed contacts). The report gives, per level, the
displacement along the goal (mean over runs x headings x seeds, 95 % CI over the runs x headings cell
means; the cells share a run, so the CI is indicative), the share of the noiseless mean it keeps, and
how it moves (rotation, face changes, airborne fraction: rolling or hopping).

Scales: quick and paper 10 seeds per cell; smoke 2.
"""

import math

import common
from beyond_steering import ci95

HEADINGS_DEG = [0, 90, 180, 270]
BASE_NOISE = {"orientation_noise_rad": 0.05, "rate_noise_rad_s": 0.1, "contact_miss_probability": 0.05}
LEVELS = [0, 1, 2, 4]
ARM = "feedback, 8 headings"

SCALES = {name: dict(scale) for name, scale in common.SCALES.items()}
SCALES["quick"].update(test_seeds=10)
SCALES["paper"].update(test_seeds=10)
SCALES["smoke"].update(test_seeds=2)


def sensors(level):
    return {key: value * level for key, value in BASE_NOISE.items()}


def find_experiment(args):
    if args.experiment:
        return args.client.experiment(args.experiment)
    prefix = f"beyond/steering ({args.scale})"
    found = [e for e in args.client.iter_experiments() if (e.get("name") or "").startswith(prefix)]
    if not found:
        raise SystemExit(f"{args.figure}: no experiment named {prefix!r} on the daemon: run beyond_steering.py "
                         "first, or give --experiment ID")
    return args.client.experiment(max(found, key=lambda e: int(e["id"]))["id"])


def main():
    args = common.parse_args("beyond/sensor_noise", __doc__, scales=SCALES,
                             options=lambda parser: parser.add_argument(
                                 "--experiment", help="the steering experiment's id (default: the latest)"))
    p = args.params
    experiment = find_experiment(args)
    runs = [job for job in experiment["jobs"] if job["arm"] == ARM and job["state"] == "completed"]
    if not runs:
        raise SystemExit(f"{args.figure}: experiment {experiment['id']} has no completed run of {ARM!r}")
    policies = [(job["run"], args.client.best(job["job_id"])) for job in runs]
    jobs = {}
    for run, policy in policies:
        for level in LEVELS:
            for heading in HEADINGS_DEG:
                condition = dict(policy.get("condition") or {}, start_yaw_jitter_rad=0,
                                 start_jitter_m=common.TEST_DEFAULTS["start_jitter_m"],
                                 sensors=dict((policy.get("condition") or {}).get("sensors") or {}, **sensors(level)))
                request = {"count": p["test_seeds"], "seed": 1000, "episode": common.episode(p),
                           "condition": condition,
                           "task": {"kind": "heading", "heading_rad": math.radians(heading)}}
                jobs[(run, level, heading)] = args.client.evaluate(policy["id"], request)["id"]
    cells = {}
    for key, job_id in jobs.items():
        cells[key] = common.sweep_levels_of(args, job_id)[0]
    lines = ["| sensor noise | orientation (rad) | rate (rad/s) | missed contacts | along the goal: mean (m) | 95 % CI "
             "| cells | kept | rotation (rev) | face changes | airborne | gait |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    noiseless = None
    for level in LEVELS:
        level_cells = [cell for (run, lv, heading), cell in cells.items() if lv == level]
        means = [cell["fitness_m"]["mean"] for cell in level_cells if cell["fitness_m"]["mean"] is not None]
        mean, half = ci95(means) if means else (None, None)
        if level == 0:
            noiseless = mean
        kept = f"{100 * mean / noiseless:.0f} %" if mean is not None and noiseless and noiseless > 0 else "-"

        def average(key):
            values = [cell[key] for cell in level_cells if cell.get(key) is not None]
            return sum(values) / len(values) if values else None
        airborne = average("airborne_fraction_mean")
        rotation = average("rotation_rad_mean")
        gait = "-" if airborne is None else ("hopping" if airborne >= common.HOPPING_AIRBORNE_FRACTION else "rolling")
        noise = sensors(level)
        lines.append(f"| {level}x | {noise['orientation_noise_rad']:g} | {noise['rate_noise_rad_s']:g} | "
                     f"{100 * noise['contact_miss_probability']:g} % | {common.fmt(mean)} | ±{common.fmt(half)} | "
                     f"{len(means)} | {kept} | {common.fmt(None if rotation is None else rotation / (2 * math.pi))} | "
                     f"{common.fmt(average('face_changes_mean'), 1)} | {common.fmt(airborne)} | {gait} |")
    sections = [["## Along the goal under sensor noise", "",
                 f"The feedback arm of experiment {experiment['id']} ({experiment.get('name')}): {len(policies)} "
                 f"runs' bests, each toward {len(HEADINGS_DEG)} headings ({', '.join(map(str, HEADINGS_DEG))} deg) "
                 f"from its training face, on {p['test_seeds']} fresh seeds a cell at "
                 f"{common.TEST_DEFAULTS['start_jitter_m']} m start jitter without a yaw turn. Each cell is the mean "
                 "over its seeds; the motion columns are means over the cells; kept: the mean over the noiseless "
                 f"one; gait: hopping when airborne at least {common.HOPPING_AIRBORNE_FRACTION:.0%} of the time.",
                 "", *lines]]
    common.write_report(args, "The steering policy under sensor noise", sections, [])


if __name__ == "__main__":
    main()
