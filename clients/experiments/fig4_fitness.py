#!/usr/bin/env python3
"""Figure 4 of the paper: the CCEA's fitness assignment, average vs leniency vs historical.

One experiment of three CCEA arms, differing only in algorithm.fitness: average (a member's mean score
this generation), leniency (its max this generation) and historical (the mean of every score since it was
created; the paper's Algorithm 1). Same budget, seeds and condition (nominal) for all.
The paper's claim: historical average is the best and the most consistent (smallest spread).

Scales (common.py): paper n = 10, k = 5, s = 50, 5000 evaluations x 10 runs of 60 s episodes; quick s = 10,
400 evaluations x 5 runs of 5 s + 20 s episodes (6000 episodes, about 7 minutes on 2 cores).
"""

import common


def main():
    args = common.parse_args("fig4", __doc__)
    p = args.params
    arms = [(fitness, {"algorithm": common.ccea(p, fitness=fitness)})
            for fitness in ("average", "leniency", "historical")]
    result = common.run_experiment(args, "fitness", common.base_spec(args), arms)
    plot = common.plot_curves(args, result, "fig4_fitness.png", "Figure 4: CCEA fitness assignment")
    descriptions, _ = common.describe_bests(args, result)
    common.write_report(args, "Figure 4: CCEA average vs leniency vs historical", [
        common.statistics_section(result, "Final fitness"),
        ["## Consistency", "", "The paper: historical is best and most consistent; compare the sd and the "
         "interquartile range of the arms above."],
        ["## Learning curves", "", f"![mean best-so-far against evaluations, SE band]({plot})"],
        common.movement_section(args, descriptions),
    ], [result])


if __name__ == "__main__":
    main()
