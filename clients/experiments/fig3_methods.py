#!/usr/bin/env python3
"""Figure 3 of the paper: hand-coded vs centralized vs CCEA at equal evaluations, plus CMA-ES and NLopt.

One experiment of five arms on the same budget of evaluations (simulated episodes), every arm on the
same seeds, nominal condition:
- handcoded: the paper's hand-coded controller, a grid search over (omega, wave direction); under the
  nominal condition its grid and its episodes do not depend on the seed, so its runs are equal (sd 0);
- centralized: n = 10 whole genomes, the k = 5 worst replaced each generation (paper scale);
- ccea: one population of n = 10 per cable, k = 5, s teams per generation, historical fitness;
- cmaes: CMA-ES (beyond the paper), Hansen's default population at paper scale;
- nlopt: NLOPT_METHOD below (beyond the paper).

The paper reads Figure 3 against generations; here every curve is against evaluations (the summary's
curve.evaluations), because the arms spend different numbers of episodes per generation (docs/experiments.md).
The paper's claim: CCEA about 2x centralized and about 5x hand-coded.

NLopt method: GN_CRS2_LM, the daemon's default and the only global NLopt method of the list with a
population that fits the budget. It is chosen a priori, not by a screen: nobody has yet run the eight
methods against each other. To check, run `--nlopt LN_SBPLX` (etc.) at quick scale and compare.

Scales (common.py): paper 5000 evaluations x 10 runs of 60 s episodes; quick 100 evaluations x 3 runs of
1 s + 3 s episodes, CCEA s = 10 (about 1500 episodes, about 15 minutes on 2 cores), hand-coded grid 10 x 4.
"""

import sys

import common

NLOPT_METHOD = "GN_CRS2_LM"


def main():
    nlopt_method = NLOPT_METHOD
    if "--nlopt" in sys.argv:  # an extra option of this script only
        at = sys.argv.index("--nlopt")
        nlopt_method = sys.argv[at + 1]
        del sys.argv[at:at + 2]
    args = common.parse_args("fig3", __doc__)
    p = args.params
    arms = [("handcoded", {"algorithm": common.handcoded(p)}),
            ("centralized", {"algorithm": common.centralized(p)}),
            ("ccea", {"algorithm": common.ccea(p)}),
            ("cmaes", {"algorithm": common.cmaes(p)}),
            (f"nlopt {nlopt_method}", {"algorithm": common.nlopt(p, nlopt_method)})]
    result = common.run_experiment(args, "methods", common.base_spec(args), arms)
    plot = common.plot_curves(args, result, "fig3_methods.png",
                              "Figure 3: methods at equal evaluations (nominal)")
    descriptions, _ = common.describe_bests(args, result)
    ratios = common.ratio_lines(result, [("ccea", "centralized"), ("ccea", "handcoded"),
                                         ("ccea", "cmaes"), ("ccea", f"nlopt {nlopt_method}")])
    common.write_report(args, "Figure 3: hand-coded vs centralized vs CCEA (and CMA-ES, NLopt)", [
        common.statistics_section(result, "Final fitness at equal evaluations"),
        ["## Ratios of the means", "", "The paper: CCEA about 2x centralized and about 5x hand-coded.", "",
         *ratios],
        ["## Learning curves", "", f"![mean best-so-far against evaluations, SE band]({plot})"],
        common.movement_section(args, descriptions),
    ], [result])


if __name__ == "__main__":
    main()
