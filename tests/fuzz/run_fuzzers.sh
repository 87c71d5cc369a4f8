#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz with clang (a CMake build of their own in BUILD_DIR, apart
# from the main g++ build) and runs each for a fixed number of executions from its committed corpus
# (tests/fuzz/corpus/<harness>/) with a fixed seed. Exit 0: no finding; 1: a crash, leak, timeout or
# failed property (the input is saved under BUILD_DIR/artifacts/); 77: skipped, clang cannot build
# fuzzers here. Registered in CTest as fuzz_decoders (label fuzz).
#   usage: run_fuzzers.sh BUILD_DIR [HARNESS...]     env: FUZZ_RUNS (50000), FUZZ_JOBS (2)
set -euo pipefail

SRC=$(cd "$(dirname "$0")" && pwd)
BUILD=${1:?usage: run_fuzzers.sh BUILD_DIR [HARNESS...]}
shift
HARNESSES=("$@")
((${#HARNESSES[@]})) || HARNESSES=(job_spec policy condition optim_load experiment_request evaluation_request task_message)
RUNS=${FUZZ_RUNS:-50000}
mkdir -p "$BUILD"
BUILD=$(cd "$BUILD" && pwd)

# Skip (not fail) only when this machine's clang cannot link a -fsanitize=fuzzer program.
CXX_FUZZ=${FUZZ_CXX:-clang++}
CC_FUZZ=${FUZZ_CC:-clang}
if ! command -v "$CXX_FUZZ" >/dev/null 2>&1; then
  echo "SKIP: $CXX_FUZZ not found (install clang and libclang-rt-14-dev: .ci/install-deps)"
  exit 77
fi
printf 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }\n' \
  >"$BUILD/probe.cc"
if ! "$CXX_FUZZ" -fsanitize=fuzzer,address,undefined "$BUILD/probe.cc" -o "$BUILD/probe" 2>"$BUILD/probe.err"; then
  echo "SKIP: $CXX_FUZZ cannot build -fsanitize=fuzzer programs: $(head -n 3 "$BUILD/probe.err")"
  echo "      (Debian 12: the fuzzer runtime is in libclang-rt-14-dev)"
  exit 77
fi

# Configure once, then build only the harnesses asked for.
start=$SECONDS
if [[ ! -f "$BUILD/build.ninja" ]]; then
  CC=$CC_FUZZ CXX=$CXX_FUZZ cmake -S "$SRC" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE= >"$BUILD/configure.log" 2>&1 ||
    { cat "$BUILD/configure.log"; exit 1; }
fi
targets=()
for h in "${HARNESSES[@]}"; do targets+=("${h}_fuzzer"); done
cmake --build "$BUILD" -j "${FUZZ_JOBS:-2}" --target "${targets[@]}"
echo "fuzz: built ${#targets[@]} harnesses in $((SECONDS - start)) s"

# Each harness: a fresh scratch corpus (new inputs go there, the committed one stays as it is) read
# after the committed one, a fixed seed and count, so that a run is repeatable.
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
mkdir -p "$BUILD/artifacts"
status=0
for h in "${HARNESSES[@]}"; do
  scratch="$BUILD/scratch/$h"
  rm -rf "$scratch"
  mkdir -p "$scratch"
  start=$SECONDS
  if "$BUILD/${h}_fuzzer" -runs="$RUNS" -seed=1 -max_len=8192 -timeout=20 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/$h-" "$scratch" "$SRC/corpus/$h" \
      >"$BUILD/$h.log" 2>&1; then
    echo "fuzz: $h: $RUNS runs, no finding ($((SECONDS - start)) s; $(grep -E '^#[0-9]+.*DONE' "$BUILD/$h.log" | tail -n 1))"
  else
    status=1
    echo "FAIL: $h: a finding; input saved under $BUILD/artifacts/$h-*; log:"
    tail -n 40 "$BUILD/$h.log"
  fi
done
exit "$status"
