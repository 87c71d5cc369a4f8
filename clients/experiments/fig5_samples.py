#!/usr/bin/env python3
"""Figure 5 of the paper: the CCEA's samples (teams per generation) s = 10, 50, 100, 1000.

One experiment of four CCEA arms (historical fitness) differing only in algorithm.samples, at equal
evaluations: more samples per generation give each member more teams (a better estimate of its
fitness) but fewer generations for the same budget.

At paper scale the budget is 5000 evaluations: s = 1000 makes 5 generations. At quick scale (400
evaluations, 5 runs of 5 s + 20 s episodes: 8000 episodes, about 9 minutes on 2 cores) s = 100 makes 4
generations and s = 1000 only part of its first one (the budget truncates it: docs/algorithms.md), so the
quick figure shows the early cost of large s; the paper scale is needed for the paper's comparison.
"""

import common

SAMPLES = [10, 50, 100, 1000]


def main():
    args = common.parse_args("fig5", __doc__)
    p = args.params
    arms = [(f"s={s}", {"algorithm": common.ccea(p, samples=s)}) for s in SAMPLES]
    result = common.run_experiment(args, "samples", common.base_spec(args), arms)
    plot = common.plot_curves(args, result, "fig5_samples.png", "Figure 5: CCEA samples per generation")
    descriptions, _ = common.describe_bests(args, result)
    common.write_report(args, "Figure 5: CCEA samples 10, 50, 100, 1000", [
        common.statistics_section(result, "Final fitness at equal evaluations"),
        ["## Learning curves", "", f"![mean best-so-far against evaluations, SE band]({plot})"],
        common.movement_section(args, descriptions),
    ], [result])


if __name__ == "__main__":
    main()
