// `tensegrity bench`: performance figures of DESIGN.md §15, printed as JSON (not run by CTest).
#pragma once

namespace bench {

// What `tensegrity bench` measures, for its --help: one line per figure.
inline constexpr const char* kBenchDescription =
    "Measures, on a random policy over the default robot and episode (5 s settle + 60 s control at 1 ms):\n"
    "  evaluation           seconds per simulated episode, against a bare Bullet loop of the same\n"
    "                       world (target: at most 1.15 times the bare loop), and microseconds per step\n"
    "  obstacles            a rolling hand-coded gait in the default obstacle field (one layout) against\n"
    "                       open ground (target: at most 1.15 times), and through Bullet's own compound\n"
    "                       algorithm (the before figure; bit-identical results)\n"
    "  terrain              the same gait on the default terrain (one draw) against open ground, and\n"
    "                       through Bullet's own convex-concave algorithm (the before figure)\n"
    "  settled_state_reuse  the saving of reusing the cached settled state (the first 5 s)\n"
    "  batch_of_8           8 evaluations on 1 and on --threads workers of the evaluator, their speedup\n"
    "                       (target: at least 1.8 on 2 threads) and that of bare Bullet threads\n"
    "  optimizer_overhead   ask + tell + checkpoint time per generation of every algorithm, against the\n"
    "                       evaluation time of that generation (negligible below 1 %)\n"
    "Prints one JSON object to stdout, progress to stderr. Takes minutes (--quick: seconds). The daemon's\n"
    "latency figures are clients/bench/server_bench.sh.";

struct BenchOptions {
  bool quick = false;  // 10 s episodes and single runs: a smoke run, not figures
  int threads = 2;     // workers of the batch benchmark
};

// Runs every benchmark and prints one JSON object of figures and ratios to stdout, progress to stderr.
// Returns a process exit code.
int RunBench(const BenchOptions& options);

}  // namespace bench
