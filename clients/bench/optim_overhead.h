// The optimiser-overhead benchmark of issue 3: the cost of ask + tell + save per generation against the
// evaluation time of that generation, for every algorithm at the paper's sizes. Called by
// `tensegrity bench`; it prints nothing itself.
#pragma once

#include <nlohmann/json.hpp>

namespace tensegrity::bench {

// Runs every algorithm (random; centralized n = 10, k = 5, with and without crossover; ccea n = 10,
// k = 5 with s = 50 under each fitness and with s = 1000; wave_grid; cmaes; nlopt with each listed
// algorithm, s = 50; not handcoded, which evaluates one candidate and has no search to time) on a
// trivial objective over the 96-gene box (2 genes for wave_grid) for
// `generations` generations, timing Ask(), Tell() and Save().dump() (a checkpoint) per generation. The
// objective is not timed; instead the evaluation time of a generation is modelled as
// evaluations_per_generation x seconds_per_evaluation (the caller measures one evaluation of the real
// simulator). Returns
//   {"seconds_per_evaluation", "generations",
//    "algorithms": [{"label", "algorithm" (the config echo), "dimension", "evaluations_per_generation",
//                    "ask_s", "tell_s", "save_s", "overhead_s", "evaluation_s", "ratio", "negligible"}]}
// with per-generation means in seconds, ratio = overhead_s / evaluation_s and negligible = ratio < 0.01
// (the target). For nlopt, ask and tell include NLopt's own work between points, and save_s grows
// with the run (its state is every recorded evaluation), so it is reported for the last generation timed.
// Preconditions: seconds_per_evaluation > 0, generations >= 1.
nlohmann::json MeasureOptimizerOverhead(double seconds_per_evaluation, int generations = 10);

}  // namespace tensegrity::bench
