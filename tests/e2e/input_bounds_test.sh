#!/usr/bin/env bash
# Issue 18, findings 1 and 10, through the real daemon and CLI:
# - JSON nested deeper than 64 levels (base::ParseJson) is refused while parsing: the 60,000-deep bodies
#   that killed the daemon with SIGSEGV (POST /v1/jobs through algorithm and algorithm.samples, POST
#   /v1/experiments through base.algorithm and vary) get a 400 naming the bound and the daemon stays up;
#   64 levels still parse (the routes answer their own 422); a JSON query value nested too deep is a 400;
#   a stored spec nested past the bound reads as corrupt, not as a crash; the CLI refuses its files and
#   flags nested too deep with exit 2.
# - Validation: a cross-field bound is judged on the values given (survivors 5000 of 10000 is no error),
#   a wave_grid budget beyond its grid is refused at submit (422 naming budget.generations and the grid),
#   an empty budget is the grid's, and an extension that cannot run is refused (422, or 409 when the job
#   ended by itself) instead of a silent 200.
source "$(dirname "$0")/common.sh"

# nested DEPTH [INNER]: a JSON document DEPTH levels of {"a": ...} deep around INNER (default 1).
nested() {
  python3 -c 'import sys; d = int(sys.argv[1]); print("{\"a\":" * d + sys.argv[2] + "}" * d)' "$1" "${2:-1}"
}
alive() { kill -0 "$DAEMON_PID" 2>/dev/null && curl -sf "$URL/healthz" >/dev/null; }
# expect_depth_refusal WHAT: the last reply is the 400 naming the depth bound, and the daemon lives.
expect_depth_refusal() {
  expect_problem 400
  grep -q 'nests deeper than 64 levels of objects and arrays' <<<"$BODY" || fail "$1: no depth in the 400: $BODY"
  alive || fail "$1: the daemon died"
}

start_daemon

# ---- finding 1: the bodies of the issue -----------------------------------------------------------------
python3 -c 'print("{\"name\":\"x\",\"algorithm\":"+"{\"a\":"*60000+"1"+"}"*60000+"}")' >"$WORK/d.json"
req POST /v1/jobs --data-binary @"$WORK/d.json"
expect_depth_refusal "POST /v1/jobs, algorithm nested 60000 deep"
echo "{\"algorithm\": {\"name\": \"random\", \"samples\": $(nested 60000)}}" >"$WORK/samples.json"
req POST /v1/jobs --data-binary @"$WORK/samples.json"
expect_depth_refusal "POST /v1/jobs, algorithm.samples nested 60000 deep"
echo "{\"base\": {\"algorithm\": $(nested 60000)}, \"arms\": [{\"name\": \"a\", \"set\": {}}]}" >"$WORK/base.json"
req POST /v1/experiments --data-binary @"$WORK/base.json"
expect_depth_refusal "POST /v1/experiments, base.algorithm nested 60000 deep"
echo "{\"base\": {\"algorithm\": {\"name\": \"random\"}}, \"vary\": {\"algorithm.samples\": [$(nested 60000)]}}" \
  >"$WORK/vary.json"
req POST /v1/experiments --data-binary @"$WORK/vary.json"
expect_depth_refusal "POST /v1/experiments, vary nested 60000 deep"
echo "60000 levels: 400 naming the bound on /v1/jobs (algorithm, algorithm.samples) and /v1/experiments (base, vary)"

# At and past the edge: 64 levels parse (the spec reader names the field), 65 do not.
req POST /v1/jobs -d "{\"algorithm\": {\"name\": \"random\", \"samples\": $(nested 62)}}"
expect_problem 422 algorithm.samples
req POST /v1/jobs -d "{\"algorithm\": {\"name\": \"random\", \"samples\": $(nested 63)}}"
expect_depth_refusal "a body of depth 65"
for route in /v1/policies /v1/policies/1/evaluate /v1/jobs/1/extend /v1/backup; do
  req POST "$route" -d "$(nested 65)"
  expect_depth_refusal "POST $route, depth 65"
done
echo "edge: depth 64 reads (422 on algorithm.samples), depth 65 is the 400 on every JSON route"

# A JSON query value nested too deep: a 400 naming the parameter and the bound, never a deep document.
req POST /v1/policies -d @../fixtures/handcoded_policy.json
expect_status 201 "import a policy"
POLICY=$(json /id <<<"$BODY")
# (100 levels: a much deeper one makes the request target longer than 8 KiB, a 414.)
req GET "/v1/policies/$POLICY/trajectory" -G --data-urlencode "condition=$(nested 100)"
expect_problem 400
grep -q 'condition nests deeper than 64' <<<"$BODY" || fail "trajectory with a condition nested 100 deep: $BODY"
QUERY_STATUS=$STATUS
alive || fail "the daemon died on a nested query value"

# A stored spec nested past the bound (written behind the daemon's back; SQLite's json_valid accepts 900
# levels): the store calls it corrupt, the daemon answers and stays up.
req POST /v1/jobs -d '{"algorithm": {"name": "random", "samples": 1}, "budget": {"generations": 1},
  "episode": {"settle_s": 0.1, "duration_s": 0.1}}'
expect_status 201 "a tiny job"
TINY=$(json /id <<<"$BODY")
wait_state "$TINY" completed
stop_daemon
sqlite3 "$DB" "UPDATE jobs SET spec = '$(nested 900)' WHERE id = $TINY"
start_daemon
req GET "/v1/jobs/$TINY"
[[ $STATUS == 5* ]] || fail "a stored spec nested 900 deep: expected a 5xx (corrupt), got $STATUS $BODY"
alive || fail "the daemon died reading a nested stored spec"
req GET /v1/jobs
alive || fail "the daemon died listing jobs with a nested stored spec"
sqlite3 "$DB" "DELETE FROM jobs WHERE id = $TINY"
echo "query value nested 100 deep: $QUERY_STATUS; stored spec nested 900 deep: corrupt (5xx), daemon up"

# The CLI: files and flags nested too deep are usage errors (exit 2) naming the bound.
export TENSEGRITY_URL=$URL
nested 100000 >"$WORK/deep.json"
for args in "submit --spec $WORK/deep.json" "eval --policy $WORK/deep.json" "experiment create --spec $WORK/deep.json"; do
  rc=0
  # shellcheck disable=SC2086
  "$TENSEGRITY" $args >"$WORK/cli.out" 2>"$WORK/cli.err" || rc=$?
  ((rc == 2)) || fail "tensegrity $args: exit $rc, expected 2: $(cat "$WORK/cli.err")"
  grep -q "nests deeper than 64 levels" "$WORK/cli.err" || fail "tensegrity $args: $(cat "$WORK/cli.err")"
done
rc=0
"$TENSEGRITY" eval --policy ../fixtures/handcoded_policy.json --condition "$(nested 100)" >/dev/null 2>"$WORK/cli.err" ||
  rc=$?
((rc == 2)) && grep -q "^tensegrity: --condition nests deeper than 64 levels" "$WORK/cli.err" ||
  fail "tensegrity eval --condition nested 100 deep: exit $rc: $(cat "$WORK/cli.err")"
echo "CLI: --spec, --policy and --condition nested too deep exit 2 naming the bound"

# ---- finding 10: validation ------------------------------------------------------------------------------
req POST /v1/jobs -d '{"algorithm": {"name": "centralized", "population": 10000, "survivors": 5000, "mutation_rate": 2}}'
expect_problem 422 algorithm.mutation_rate
[[ $(json --length /errors <<<"$BODY") == 1 ]] || fail "a false error besides mutation_rate: $BODY"
echo "population 10000, survivors 5000, mutation_rate 2: one error, on mutation_rate"

GRID='"algorithm": {"name": "wave_grid", "grid": [1, 1]}, "episode": {"settle_s": 0.1, "duration_s": 0.2}'
req POST /v1/jobs -d "{$GRID, \"budget\": {\"generations\": 3}}"
expect_problem 422 budget.generations
grep -q 'the grid \[1, 1\] has 1 point' <<<"$BODY" || fail "the 422 does not give the grid's size: $BODY"
req POST /v1/jobs -d "{$GRID, \"budget\": {\"evaluations\": 2}}"
expect_problem 422 budget.evaluations
# An empty budget is the grid's: 1 generation.
req POST /v1/jobs -d "{$GRID}"
expect_status 201 "a grid job without a budget"
[[ $(json /spec/budget/generations <<<"$BODY") == 1 ]] || fail "the default budget of a 1-point grid: $BODY"
GRID_JOB=$(json /id <<<"$BODY")
wait_state "$GRID_JOB" completed
# Its extension: the grid is walked, nothing could run.
req POST "/v1/jobs/$GRID_JOB/extend" -d '{"generations": 1}'
expect_problem 422 generations
grep -q 'the grid \[1, 1\] has 1 point' <<<"$BODY" || fail "the extend 422 does not give the grid: $BODY"
[[ $(curl -s "$URL/v1/jobs/$GRID_JOB" | "$JSON" /state) == completed ]] || fail "the refused extend changed the job"

# A job stored before the rule, with a budget beyond its grid (queued again behind the daemon's back):
# it ends by itself, says so, and extending it is a 409.
stop_daemon
sqlite3 "$DB" "UPDATE jobs SET spec = json_set(spec, '$.budget.generations', 3), state = 'queued' WHERE id = $GRID_JOB"
start_daemon
wait_state "$GRID_JOB" completed
curl -s "$URL/v1/jobs/$GRID_JOB/events" | grep -q 'running -> completed: its algorithm has nothing more to ask' ||
  fail "the completion of a walked grid does not say why: $(curl -s "$URL/v1/jobs/$GRID_JOB/events")"
req POST "/v1/jobs/$GRID_JOB/extend" -d '{"generations": 1}'
expect_problem 409
grep -q 'nothing more to ask (the grid \[1, 1\] has 1 point, all asked)' <<<"$BODY" || fail "the 409: $BODY"

# The other limit binds: 3 evaluations of 1-evaluation candidates spent, extending generations alone.
req POST /v1/jobs -d '{"algorithm": {"name": "random", "samples": 3}, "budget": {"generations": 5, "evaluations": 3},
  "episode": {"settle_s": 0.1, "duration_s": 0.2}}'
expect_status 201 "a random job"
RANDOM_JOB=$(json /id <<<"$BODY")
wait_state "$RANDOM_JOB" completed
req POST "/v1/jobs/$RANDOM_JOB/extend" -d '{"generations": 1}'
expect_problem 422 evaluations
req POST "/v1/jobs/$RANDOM_JOB/extend" -d '{"evaluations": 3}'
expect_status 200 "an extension that runs"
wait_state "$RANDOM_JOB" completed
[[ $(curl -s "$URL/v1/jobs/$RANDOM_JOB" | "$JSON" /progress/evaluations) == 6 ]] || fail "the extension did not run"
echo "grid [1, 1]: 3 generations refused at submit (422 budget.generations with the grid), the empty budget is 1"
echo "generation, its extension 422 (409 for a job stored before the rule); a binding other limit is a 422"

stop_daemon
check_integrity
echo "PASS input_bounds"
