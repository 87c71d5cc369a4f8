// `tensegrity bench`: performance figures of DESIGN.md §15, printed as JSON (not run by CTest).
#pragma once

namespace bench {

// Runs every benchmark and prints one JSON object of figures and ratios to stdout, progress to stderr.
// Flags: --quick (short episodes, for a smoke run), --threads N (default 2). Returns a process exit code.
int RunBench(int argc, char** argv);

}  // namespace bench
