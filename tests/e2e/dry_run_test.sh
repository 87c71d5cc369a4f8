#!/usr/bin/env bash
# Cost before running (issue 23, docs/jobs.md "Cost before running"): POST /v1/jobs?dry_run=true
# validates a spec as a submission does (the same 422s), creates nothing, and replies with the spec's
# defaults and its estimate, whose episodes are the closed form of the spec and what a real job of it
# then runs, and whose core time is within a factor of the core time that job takes on this daemon.
source "$(dirname "$0")/common.sh"

DAEMON_THREADS=2 start_daemon
# estimate SPEC: the dry run of SPEC (sets BODY).
estimate() {
  req POST "/v1/jobs?dry_run=true" -H 'Content-Type: application/json' -d "$1"
  expect_status 200 "dry run of $1"
  [[ "$(json /dry_run <<<"$BODY")" == true ]] || fail "no dry_run: $BODY"
}
e() { json "/estimate/$1" <<<"$BODY"; }

# The issue's spec: the defaults are filled in (100 generations of 65 s episodes) and costed.
estimate '{"algorithm": {"name": "centralized"}}'
P=$(json /spec/algorithm/population <<<"$BODY")
K=$(json /spec/algorithm/survivors <<<"$BODY")
G=$(json /spec/budget/generations <<<"$BODY")
T=$(json /spec/test/seeds <<<"$BODY")
[[ "$G" == 100 ]] || fail "default budget not shown: $BODY"
# A deterministic objective (no noise, no jitter): generation 1 evaluates the population, every later one
# the k mutated copies; the test adds its seeds; nothing is re-evaluated.
[[ "$(e training_episodes)" == $((P + (G - 1) * K)) ]] || fail "training episodes: $BODY"
[[ "$(e test_episodes)" == "$T" && "$(e reevaluation_episodes_max)" == 0 && "$(e exact)" == true ]] ||
  fail "test / re-evaluations: $BODY"
[[ "$(e episodes)" == $((P + (G - 1) * K + T)) ]] || fail "episodes: $BODY"
# (5 s settle + 60 s control) / 1 ms; the settle is shared (no start jitter), the test's is per seed.
[[ "$(e steps_per_episode)" == 65000 && "$(e settles_shared)" == true ]] || fail "steps: $BODY"
python3 - "$BODY" <<'EOF' || fail "physics steps or times: $BODY"
import json, sys
e = json.loads(sys.argv[1])["estimate"]
assert e["physics_steps"] == e["episodes"] * 65000, e
assert e["simulated_steps"] == e["episodes"] * 60000 + e["settles"] * 5000, e
assert e["settles"] == 1 + e["test_episodes"], e
assert e["core_seconds"] > 0 and e["wall_seconds"] >= e["core_seconds"] / e["slots"] * 0.99, e
assert e["slots"] == 2 and e["ranks"] == 1, e
EOF

# Nothing was created: the job list is empty and the first real job gets id 1.
req GET /v1/jobs
[[ "$(json --length /jobs <<<"$BODY")" == 0 ]] || fail "a dry run created a job: $BODY"

# A bad spec: the same 422 as a submission, naming the field; a bad dry_run is named too.
BAD='{"algorithm": {"name": "centralized", "population": 1}, "episode": {"dt_s": -1}}'
req POST "/v1/jobs?dry_run=true" -d "$BAD"
expect_problem 422 algorithm.population
DRY_ERRORS=$(json /errors <<<"$BODY")
req POST /v1/jobs -d "$BAD"
expect_problem 422 algorithm.population
[[ "$(json /errors <<<"$BODY")" == "$DRY_ERRORS" ]] || fail "dry run errors $DRY_ERRORS differ: $BODY"
req POST "/v1/jobs?dry_run=yes" -d '{"algorithm": {"name": "centralized"}}'
expect_problem 422 dry_run

# Noisy (start jitter): centralized evaluates its whole population every generation (the survivors
# again), repeats times each; a new best is re-evaluated at least once, at most once a generation.
NOISY='{"algorithm": {"name": "centralized", "population": 4, "survivors": 2, "reeval": 3},
  "objective": {"repeats": 2}, "condition": {"start_jitter_m": 0.02}, "budget": {"generations": 3},
  "episode": {"settle_s": 0.2, "duration_s": 0.5}, "test": {"seeds": 2}, "seed": 5}'
estimate "$NOISY"
[[ "$(e training_episodes)" == $((4 * 3 * 2)) && "$(e reevaluation_episodes_min)" == 3 &&
  "$(e reevaluation_episodes_max)" == $((3 * 3)) && "$(e test_episodes)" == 2 && "$(e exact)" == false ]] ||
  fail "noisy closed form: $BODY"
# Every episode settles on its own seed: training 24 + re-evaluations 9 + test 2.
[[ "$(e settles_shared)" == false && "$(e settles)" == $((24 + 9 + 2)) ]] || fail "noisy settles: $BODY"
NOISY_ESTIMATE=$BODY
submit <(echo "$NOISY")
[[ "$JOB_ID" == 1 ]] || fail "the dry runs consumed job ids: first job is $JOB_ID"
wait_state "$JOB_ID" completed
[[ "$(json /progress/evaluations <<<"$BODY")" == "$(json /estimate/training_episodes <<<"$NOISY_ESTIMATE")" &&
  "$(json /progress/test_evaluations <<<"$BODY")" == 2 ]] || fail "noisy job ran otherwise: $BODY"
R=$(json /progress/reevaluations <<<"$BODY")
((R >= 3 && R <= 9)) || fail "re-evaluations $R outside the estimate's [3, 9]"

# An evaluations budget cuts the last generation (closed form past the generations the estimate asks):
# 203 candidates of 1 episode, 10 in generation 1 and 5 in each later one: 1 + ceil(193 / 5) generations.
CUT='{"algorithm": {"name": "centralized"}, "budget": {"generations": 50, "evaluations": 203},
  "episode": {"settle_s": 0, "duration_s": 0.02, "ramp_s": 0}, "test": {"seeds": 0}}'
estimate "$CUT"
[[ "$(e training_episodes)" == 203 && "$(e generations)" == $((1 + (193 + 4) / 5)) ]] ||
  fail "evaluations budget: $BODY"
submit <(echo "$CUT")
wait_state "$JOB_ID" completed
[[ "$(json /progress/evaluations <<<"$BODY")" == 203 && "$(json /progress/generation <<<"$BODY")" == 40 ]] ||
  fail "the cut job ran otherwise: $BODY"

# Core time: a tiny deterministic job's estimate against the daemon's CPU time while it runs (user +
# system, /proc/PID/stat), within a factor of 3 either way.
TINY='{"algorithm": {"name": "centralized", "population": 6, "survivors": 3},
  "budget": {"generations": 8}, "episode": {"settle_s": 1, "duration_s": 4}, "test": {"seeds": 3}, "seed": 9}'
estimate "$TINY"
[[ "$(e episodes)" == $((6 + 7 * 3 + 3)) ]] || fail "tiny closed form: $BODY"
CORE_ESTIMATE=$(e core_seconds)
cpu_ticks() { awk '{print $14 + $15}' "/proc/$DAEMON_PID/stat"; }
BEFORE=$(cpu_ticks)
submit <(echo "$TINY")
wait_state "$JOB_ID" completed
AFTER=$(cpu_ticks)
[[ "$(json /progress/evaluations <<<"$BODY")" == $((6 + 7 * 3)) && "$(json /progress/generation <<<"$BODY")" == 8 &&
  "$(json /progress/test_evaluations <<<"$BODY")" == 3 ]] || fail "tiny job ran otherwise: $BODY"
python3 - "$CORE_ESTIMATE" "$BEFORE" "$AFTER" "$(getconf CLK_TCK)" <<'EOF' || fail "core time off"
import sys
estimate, before, after, tick = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
measured = (after - before) / tick
ratio = estimate / measured
print(f"dry_run: core_seconds estimated {estimate:.3f} s, measured {measured:.3f} s, ratio {ratio:.2f}")
assert 1 / 3 <= ratio <= 3, ratio
EOF

# The CLI: the human estimate, and --json the reply.
echo '{"algorithm": {"name": "centralized"}}' >"$WORK/default.json"
OUT=$("$TENSEGRITY" submit --url "$URL" --spec "$WORK/default.json" --dry-run) || fail "submit --dry-run failed"
grep -q "^generations    100$" <<<"$OUT" || fail "CLI estimate: $OUT"
grep -q "^episodes       $((P + (G - 1) * K + T)) " <<<"$OUT" || fail "CLI episodes: $OUT"
grep -q "^core time " <<<"$OUT" && grep -q "^wall time .* on 2 evaluation slots" <<<"$OUT" || fail "CLI times: $OUT"
OUT=$("$TENSEGRITY" submit --url "$URL" --spec "$WORK/default.json" --dry-run --json) || fail "--json failed"
[[ "$(json /spec/budget/generations <<<"$OUT")" == 100 ]] || fail "CLI --json: $OUT"
echo "$BAD" >"$WORK/bad.json"
set +e
"$TENSEGRITY" submit --url "$URL" --spec "$WORK/bad.json" --dry-run 2>"$WORK/cli.err"
CODE=$?
set -e
((CODE != 0)) && grep -q "algorithm.population" "$WORK/cli.err" || fail "CLI bad spec: exit $CODE, $(cat "$WORK/cli.err")"
req GET /v1/jobs
[[ "$(json --length /jobs <<<"$BODY")" == 3 ]] || fail "the CLI's dry runs created jobs: $BODY"
stop_daemon
echo "dry_run: ok"
