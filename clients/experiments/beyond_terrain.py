#!/usr/bin/env python3
"""Beyond the paper (issue 22): open loop against feedback on rough terrain.

Training: one experiment of two arms on the same algorithm (centralized evolution) and the same budget of
episodes, both on rough terrain drawn afresh from every episode's seed (condition.terrain without a
layout_seed: RMS height 0.2 m, wavelength 8 m, docs/model.md "Terrain"): "open loop" searches the paper's
sinusoids (policy.kind sinusoid, 96 genes), "feedback" the closed-loop map from the sensed orientation,
contacts and roll rate to every cable's target (policy.kind feedback, 9 gains shared by all cables,
docs/model.md "Controllers"). Test: each run's best on the job's held-out seeds (default 10, under 0.05 m
start jitter), every one a fresh height field training never saw; the arms are compared on those test
means (Welch and Mann-Whitney, Holm-adjusted), not on the training draws. The question: does feedback help
on terrain, and by how much? The movement section says whether each best rolls or hops, and what it keeps
under more start jitter.

Scales (common.py): paper 10 runs x 5000 evaluations of 5 s + 60 s; quick 5 runs x 400 evaluations of
5 s + 20 s (4000 training episodes on terrain, plus the tests: about 10 minutes on 2 cores).
"""

import common

TERRAIN = {"amplitude_m": 0.2, "wavelength_m": 8.0}


def main():
    args = common.parse_args("beyond/terrain", __doc__)
    p = args.params
    condition = {"noise": 0, "terrain": TERRAIN}
    arms = [("open loop", {"algorithm": common.centralized(p), "policy": {"kind": "sinusoid"}}),
            ("feedback", {"algorithm": common.centralized(p), "policy": {"kind": "feedback"}})]
    result = common.run_experiment(args, "terrain", common.base_spec(args, condition=condition), arms)
    curves = common.plot_curves(args, result, "beyond_terrain_training.png", "Training on rough terrain")
    sections = [common.statistics_section(result, "Final fitness on fresh height fields"),
                ["## Training curves", "", f"![mean best-so-far against evaluations, SE band]({curves})"]]
    descriptions, _ = common.describe_bests(args, result, {arm: condition for arm, _ in arms})
    sections.append(common.movement_section(args, descriptions))
    common.write_report(args, "Open loop against feedback on rough terrain", sections, [result])


if __name__ == "__main__":
    main()
