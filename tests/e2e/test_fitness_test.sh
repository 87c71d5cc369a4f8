#!/usr/bin/env bash
# Held-out test fitness (docs/jobs.md, "Test fitness"), through the real daemon with curl: a completed
# job's best carries its `test` block (T seeds, mean, sd, Student-t CI, perturbation) in GET /v1/jobs/{id}
# (best_test) and /best; its test episodes are counted apart (progress.test_evaluations) and change
# nothing of the training (the same history as with the test disabled); its distances are exactly those of
# an evaluation job on its episode_seeds under the test condition; POST /v1/policies/{id}/test returns the
# stored test, recomputes a subset identically, tests an imported policy once and refuses bad fields at
# and past their limits; a pause and a kill -9 during the test phase, then a resume, give the same numbers
# bit for bit; the CLI's status shows it and `tensegrity test` runs it.
source "$(dirname "$0")/common.sh"

# py EXPR: evaluates a Python expression over the JSON documents in $A and $B (a, b); prints the result.
py() { A=${A:-null} B=${B:-null} python3 -c "import json, os; a = json.loads(os.environ['A']); b = json.loads(os.environ['B']); print($1)"; }

# A small job: 2 generations of 4 random samples, 0.5 s settle + 1 s control, tested on 5 seeds.
cat >"$WORK/small.json" <<'JSON'
{"algorithm": {"name": "random", "samples": 4}, "episode": {"settle_s": 0.5, "duration_s": 1},
 "budget": {"generations": 2}, "seed": 3, "test": {"seeds": 5, "start_jitter_m": 0.05}}
JSON
sed 's/"seeds": 5, "start_jitter_m": 0.05/"seeds": 0/' "$WORK/small.json" >"$WORK/untested.json"

start_daemon

# ---- the test block of a completed job ---------------------------------------------------------------
submit "$WORK/small.json"
ID=$JOB_ID
wait_state "$ID" completed
JOB=$BODY
TEST=$(json /best_test <<<"$JOB")
[[ $(json /best_test/seeds <<<"$JOB") == 5 ]] || fail "best_test.seeds: $JOB"
[[ $(json --length /best_test/episode_seeds <<<"$JOB") == 5 ]] || fail "episode_seeds: $TEST"
[[ $(json --length /best_test/distances_m <<<"$JOB") == 5 ]] || fail "distances_m: $TEST"
[[ $(json /best_test/perturbation <<<"$JOB") == '{"start_jitter_m":0.05}' ]] || fail "perturbation: $TEST"
[[ $(json /progress/test_evaluations <<<"$JOB") == 5 ]] || fail "test_evaluations: $JOB"
[[ $(json /progress/evaluations <<<"$JOB") == 8 ]] || fail "the test was charged to the budget: $JOB"
# mean, sd and the t interval (t(0.975, 4) = 2.7764451051977987) from the distances.
A=$TEST py "abs(a['mean_m'] - sum(a['distances_m']) / 5) < 1e-12" | grep -qx True || fail "mean_m: $TEST"
A=$TEST py "abs(a['sd_m'] - (sum((x - a['mean_m'])**2 for x in a['distances_m']) / 4) ** 0.5) < 1e-12" |
  grep -qx True || fail "sd_m: $TEST"
A=$TEST py "abs(a['ci95_m'][1] - a['mean_m'] - 2.7764451051977987 * a['sd_m'] / 5 ** 0.5) < 1e-9 and abs(a['mean_m'] - a['ci95_m'][0] - (a['ci95_m'][1] - a['mean_m'])) < 1e-9" |
  grep -qx True || fail "ci95_m: $TEST"
req GET "/v1/jobs/$ID/best"
BEST=$BODY
POLICY=$(json /id <<<"$BEST")
[[ $(json /test <<<"$BEST") == "$TEST" ]] || fail "/best's test differs from best_test: $BEST"
# The job resource validates against the API document's Job (openapi_test checks the shapes generally).
grep -q '"best_test"' <(curl -s "$URL/v1/openapi.json") || fail "best_test not in the API document"

# The test changes nothing of the training: the same history and best as with the test disabled.
submit "$WORK/untested.json"
UNTESTED=$JOB_ID
wait_state "$UNTESTED" completed
[[ $(json /best_test <<<"$BODY") == null ]] || fail "seeds 0 still tested: $BODY"
[[ $(json /progress/test_evaluations <<<"$BODY") == 0 ]] || fail "seeds 0 counted test episodes: $BODY"
[[ "$(history_without_wall "$UNTESTED")" == "$(history_without_wall "$ID")" ]] || fail "the test changed the history"
[[ $(curl -s "$URL/v1/jobs/$UNTESTED/best" | json /genome) == "$(json /genome <<<"$BEST")" ]] ||
  fail "the test changed the best"

# ---- the same episodes as an evaluation job on those seeds under the test condition ------------------
SEEDS=$(json /best_test/episode_seeds <<<"$JOB")
CONDITION=$(A=$BEST py "json.dumps(dict(a['condition'], start_jitter_m=0.05))")
req POST "/v1/policies/$POLICY/evaluate" -d "{\"seeds\": $SEEDS, \"condition\": $CONDITION}"
expect_status 202 "evaluate on the test seeds"
EVAL=$(json /id <<<"$BODY")
wait_state "$EVAL" completed
A=$BODY B=$TEST py "[r['distance_m'] for r in a['results']] == b['distances_m'] and a['summary']['distance_mean_m'] == b['mean_m']" |
  grep -qx True || fail "the evaluation job's distances differ from the test's: $BODY vs $TEST"
echo "test block: mean $(json /mean_m <<<"$TEST") m on 5 seeds, equal to the evaluation job's"

# ---- POST /v1/policies/{id}/test ---------------------------------------------------------------------
req POST "/v1/policies/$POLICY/test"
expect_status 200 "test (stored)"
[[ $(json /stored <<<"$BODY") == true && $(json /test <<<"$BODY") == "$TEST" ]] || fail "stored test: $BODY"
# The first 3 seeds again, computed: the same distances as the stored test's first 3; not stored.
req POST "/v1/policies/$POLICY/test" -d '{"seeds": 3}'
expect_status 200 "test on 3 seeds"
[[ $(json /stored <<<"$BODY") == false ]] || fail "a test on other seeds replaced the stored one: $BODY"
A=$BODY B=$TEST py "a['test']['distances_m'] == b['distances_m'][:3] and a['test']['episode_seeds'] == b['episode_seeds'][:3]" |
  grep -qx True || fail "recomputed distances differ: $BODY vs $TEST"
[[ $(curl -s "$URL/v1/jobs/$ID" | json /best_test) == "$TEST" ]] || fail "the stored test changed"

# Bad fields are named, at and past the limits.
req POST "/v1/policies/$POLICY/test" -d '{"seeds": 101}'
expect_problem 422 seeds
req POST "/v1/policies/$POLICY/test" -d '{"seeds": 0}'
expect_problem 422 seeds
req POST "/v1/policies/$POLICY/test" -d '{"start_jitter_m": 5.5}'
expect_problem 422 start_jitter_m
req POST "/v1/policies/$POLICY/test" -d '{"bogus": 1}'
expect_problem 422 bogus
req POST "/v1/policies/$POLICY/test" -d '[1]'
expect_problem 422 body
req POST "/v1/policies/999999/test"
expect_status 404 "test of no policy"
req POST /v1/jobs -d '{"algorithm": {"name": "random"}, "test": {"seeds": 101}}'
expect_problem 422 test.seeds
req POST /v1/jobs -d '{"algorithm": {"name": "random"}, "test": {"start_jitter_m": -1}}'
expect_problem 422 test.start_jitter_m
req POST /v1/jobs -d '{"algorithm": {"name": "random"}, "episode": {"settle_s": 0.5, "duration_s": 0.5}, "budget": {"generations": 1}, "test": {"seeds": 100, "start_jitter_m": 5}}'
expect_status 201 "a test block at its limits"
[[ $(json /spec/test <<<"$BODY") == '{"seeds":100,"start_jitter_m":5.0}' ]] || fail "spec.test echo: $BODY"
req POST "/v1/jobs/$(json /id <<<"$BODY")/cancel"

# An imported copy (its exported test ignored) is tested once on seeds of base 0, then read.
req POST /v1/policies -d "$BEST"
expect_status 201 "import the best"
IMPORTED=$(json /id <<<"$BODY")
json /test <<<"$BODY" >/dev/null && fail "an import kept the exported test: $BODY"
req POST "/v1/policies/$IMPORTED/test" -d '{"seeds": 2}'
expect_status 200 "test an imported policy"
FIRST=$BODY
[[ $(json /stored <<<"$FIRST") == true ]] || fail "the imported policy's first test was not stored: $FIRST"
req POST "/v1/policies/$IMPORTED/test" -d '{"seeds": 2}'
[[ $(json /test <<<"$BODY") == "$(json /test <<<"$FIRST")" && $(json /stored <<<"$BODY") == true ]] ||
  fail "the imported policy's test changed: $BODY vs $FIRST"
[[ $(curl -s "$URL/v1/policies/$IMPORTED" | json /test) == "$(json /test <<<"$FIRST")" ]] || fail "GET policy lacks its test"

# The CLI's status shows the test beside the training fitness.
TENSEGRITY_URL=$URL TENSEGRITY_TOKEN=$TOKEN "$TENSEGRITY" status "$ID" >"$WORK/status.txt"
grep -q "^test_mean_m: .*95 % CI \[.*\] on 5 held-out seeds, start_jitter_m 0.05" "$WORK/status.txt" ||
  fail "tensegrity status: $(cat "$WORK/status.txt")"
# tensegrity test: the stored test, and a computed one on 2 seeds.
TENSEGRITY_URL=$URL TENSEGRITY_TOKEN=$TOKEN "$TENSEGRITY" test "$POLICY" >"$WORK/cli_test.json"
[[ $(json /test <"$WORK/cli_test.json") == "$TEST" ]] || fail "tensegrity test: $(cat "$WORK/cli_test.json")"
TENSEGRITY_URL=$URL TENSEGRITY_TOKEN=$TOKEN "$TENSEGRITY" test "$POLICY" --seeds 2 --start-jitter-m 0.05 >"$WORK/cli_test.json"
A=$(cat "$WORK/cli_test.json") B=$TEST py "a['test']['distances_m'] == b['distances_m'][:2] and not a['stored']" | grep -qx True ||
  fail "tensegrity test --seeds 2: $(cat "$WORK/cli_test.json")"
RC=0
TENSEGRITY_URL=$URL TENSEGRITY_TOKEN=$TOKEN "$TENSEGRITY" test "$POLICY" --seeds 101 >/dev/null 2>&1 || RC=$?
[[ $RC == 2 ]] || fail "tensegrity test --seeds 101 exited $RC, not 2"

# ---- interrupted during the test phase: the same numbers -------------------------------------------
# 100 test episodes of 1 + 3 s: a test phase of a few seconds, long enough to land a pause and a kill.
cat >"$WORK/long_test.json" <<'JSON'
{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 1, "duration_s": 3},
 "budget": {"generations": 1}, "seed": 8, "test": {"seeds": 100, "start_jitter_m": 0.05}}
JSON
submit "$WORK/long_test.json"
REF=$JOB_ID
wait_state "$REF" completed
REF_TEST=$(json /best_test <<<"$BODY")
[[ $(json /progress/test_evaluations <<<"$BODY") == 100 ]] || fail "reference test_evaluations: $BODY"

# A computed test whose client goes stops its episodes: 100 seeds of the reference's best, curl killed
# once some episodes ran; the episode counter stops well short of 100, and the stored test stays.
episodes() { curl -s "$URL/metrics" | sed -n 's/^tensegrity_evaluations_total{rank="0"} //p'; }
REF_POLICY=$(curl -s "$URL/v1/jobs/$REF/best" | json /id)
BEFORE=$(episodes)
curl -s -X POST -d '{"seeds": 100, "start_jitter_m": 0.2}' "$URL/v1/policies/$REF_POLICY/test" >/dev/null &
CURL=$!
START=$SECONDS
while (($(episodes) < BEFORE + 4)); do
  ((SECONDS - START < 30)) || fail "the requested test ran no episodes"
  sleep 0.02
done
kill -9 "$CURL"
wait "$CURL" 2>/dev/null || true
# Poll until the counter holds still for half a second (at most 10 s).
LAST=$(episodes) START=$SECONDS
while :; do
  sleep 0.5
  NOW=$(episodes)
  [[ $NOW == "$LAST" ]] && break
  ((SECONDS - START < 10)) || fail "the test episodes went on after the client left ($NOW)"
  LAST=$NOW
done
((LAST - BEFORE < 100)) || fail "a test whose client left ran all its $((LAST - BEFORE)) episodes"
[[ $(curl -s "$URL/v1/policies/$REF_POLICY" | json /test) == "$REF_TEST" ]] || fail "a cut test changed the stored one"
echo "a test whose client left stopped after $((LAST - BEFORE)) of 100 episodes"

# wait_test_phase ID: polls until the job has committed its last generation and is still running without
# a test: its test episodes are running.
wait_test_phase() {
  local id=$1 start=$SECONDS
  while ((SECONDS - start < 60)); do
    req GET "/v1/jobs/$id"
    if [[ $(json /state <<<"$BODY") == running && $(json /progress/generation <<<"$BODY") == 1 ]]; then
      [[ $(json /best_test <<<"$BODY") == null ]] || fail "job $id was tested before it completed: $BODY"
      return 0
    fi
    [[ $(json /state <<<"$BODY") == completed ]] && fail "job $id completed before its test phase was seen"
    sleep 0.02
  done
  fail "job $id never reached its test phase"
}

# retest_after LABEL ACTION: a job that ACTION (a function given the job id) interrupts during its test
# phase completes later with the reference's test, bit for bit, and counts only the test that ended.
retest_after() {
  local label=$1 action=$2
  submit "$WORK/long_test.json"
  local id=$JOB_ID
  wait_test_phase "$id"
  "$action" "$id"
  wait_state "$id" completed
  [[ $(json /best_test <<<"$BODY") == "$REF_TEST" ]] || fail "the test after $label differs: $(json /best_test <<<"$BODY")"
  [[ $(json /progress/test_evaluations <<<"$BODY") == 100 ]] || fail "the test cut by $label was counted: $BODY"
}
# A pause stops the test episodes promptly and stores nothing of them; then the job is resumed.
pause_test() {
  req POST "/v1/jobs/$1/pause"
  expect_status 200 "pause during the test"
  wait_state "$1" paused 5
  local start=$SECONDS
  while grep -q '"active_jobs":[1-9]' <(curl -s "$URL/healthz"); do
    ((SECONDS - start < 3)) || fail "the test episodes did not stop within 3 s of the pause"
    sleep 0.02
  done
  [[ $(curl -s "$URL/v1/jobs/$1" | json /best_test) == null ]] || fail "a paused test was stored"
  req POST "/v1/jobs/$1/resume"
}
# kill -9: nothing of the test is stored; the restarted daemon resumes the job.
kill_test() {
  kill9_daemon
  start_daemon
  [[ $(curl -s "$URL/v1/jobs/$1" | json /best_test) == null ]] || fail "a test cut by kill -9 was stored"
}
# SIGTERM: the daemon stops within 2 s (stop_daemon checks) and resumes the job at its next start.
term_test() {
  stop_daemon
  start_daemon
}
retest_after pause pause_test
retest_after "kill -9" kill_test
retest_after SIGTERM term_test
stop_daemon
echo "test phase paused, killed and stopped: the same 100-seed test (mean $(json /mean_m <<<"$REF_TEST") m)"
