#!/usr/bin/env bash
# Experiments end to end (docs/experiments.md), real daemon, real curl, the CLI: create the tiny example
# experiment (2 arms x 3 runs), validation errors naming the request field (422), 404, DELETE 409 while a
# job runs, pause/resume of all its jobs, kill -9 mid-experiment and restart; then every job's history
# equals that of its spec run as a standalone job (bit-identical best_so_far_m), the summary equals that
# of the same experiment run without a kill, its statistics agree with the jobs' own best fitness
# (computed here with jq), and the CSV tables have their columns and rows.
source "$(dirname "$0")/common.sh"
EXAMPLE="$(dirname "$0")/../../clients/examples/experiment_quick.json"

cli() {
  RC=0
  "$TENSEGRITY" "$@" --url "$URL" >"$WORK/out" 2>"$WORK/err" || RC=$?
  OUT=$(cat "$WORK/out")
  ERR=$(cat "$WORK/err")
}

# wait_experiment ID: polls until every job of the experiment has ended; fails unless all completed.
wait_experiment() {
  local id=$1 start=$SECONDS state=""
  while ((SECONDS - start < 240)); do
    req GET "/v1/experiments/$id"
    state=$(jq -r .state <<<"$BODY")
    [[ $state == completed ]] && return 0
    [[ $state == failed || $state == cancelled ]] && fail "experiment $id ended $state: $BODY"
    kill -0 "$DAEMON_PID" 2>/dev/null || fail "tensegrityd died while experiment $id was $state"
    sleep 0.2
  done
  fail "experiment $id did not complete (state $state)"
}

start_daemon

# ---- validation: 422 naming the request field, 404 ---------------------------------------------------
bad() {
  local body=$1 field=$2
  req POST /v1/experiments -d "$body"
  expect_problem 422 "$field"
}
base='{"episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 2}, "algorithm": {"name": "random", "samples": 2}}'
bad "{\"base\": $base, \"vary\": {\"algorithm.name\": [\"random\", \"nosuch\"]}}" 'vary.algorithm.name\[1\]'
bad "{\"base\": $base, \"arms\": [{\"name\": \"a\"}, {\"name\": \"b\", \"set\": {\"condition.noise\": -1}}]}" 'arms\[1\].set.condition.noise'
bad "{\"base\": {\"algorithm\": {\"name\": \"random\", \"samples\": 0}}, \"vary\": {\"seed\": [1, 2]}}" 'base.algorithm.samples'
bad "{\"base\": $base}" vary
bad "{\"base\": $base, \"vary\": {\"seed\": [1]}, \"runs\": 0}" runs
bad "{\"base\": $base, \"vary\": {\"seed\": [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]}, \"runs\": 100}" runs
req POST /v1/experiments -d 'not json'
expect_problem 400
req GET /v1/experiments/999
expect_problem 404
req GET /v1/experiments/abc
expect_problem 404
req DELETE /v1/experiments/999
expect_problem 404
[[ $(curl -s "$URL/v1/jobs" | jq '.jobs | length') == 0 ]] || fail "a refused experiment created jobs"

# ---- create (curl), 201 + Location; the CLI sees it ----------------------------------------------------
req POST /v1/experiments -d @"$EXAMPLE" -D "$WORK/headers"
expect_status 201 "create"
A=$(jq -r .id <<<"$BODY")
grep -qi "^Location: /v1/experiments/$A" "$WORK/headers" || fail "no Location: $(cat "$WORK/headers")"
[[ $(jq '.jobs | length' <<<"$BODY") == 6 && $(jq '.arms | length' <<<"$BODY") == 2 ]] || fail "create: $BODY"
[[ $(jq -r '[.jobs[].seed] | map(tostring) | join(",")' <<<"$BODY") == "1,2,3,1,2,3" ]] || fail "seeds: $BODY"
mapfile -t A_JOBS < <(jq -r '.jobs[].job_id' <<<"$BODY")
cli experiments
[[ $RC == 0 ]] && grep -q "quick: centralized vs cmaes" <<<"$OUT" || fail "experiments: $RC $OUT $ERR"

# DELETE while a job runs: 409.
start=$SECONDS
until [[ $(curl -s "$URL/v1/experiments/$A" | jq -r .state) == running ]]; do
  ((SECONDS - start < 60)) || fail "experiment $A never ran"
  sleep 0.05
done
req DELETE "/v1/experiments/$A"
expect_problem 409

# Pause every job, then resume them (bit-identical continuation, like any job).
req POST "/v1/experiments/$A/pause"
expect_status 200 "pause"
jq -e '[.jobs[].state] | all(. == "paused" or . == "completed")' <<<"$BODY" >/dev/null || fail "pause: $BODY"
req POST "/v1/experiments/$A/resume"
expect_status 200 "resume"
jq -e '[.jobs[].state] | all(. != "paused")' <<<"$BODY" >/dev/null || fail "resume: $BODY"

# ---- kill -9 mid-experiment, restart -------------------------------------------------------------------
start=$SECONDS
until (($(curl -s "$URL/v1/experiments/$A" | jq '[.jobs[].generation] | add') >= 2)); do
  ((SECONDS - start < 60)) || fail "experiment $A committed nothing"
  sleep 0.02
done
req GET "/v1/experiments/$A"
[[ $(jq -r .state <<<"$BODY") != completed ]] || fail "experiment finished before the kill; make it longer"
kill9_daemon
start_daemon
req GET "/v1/experiments/$A"
expect_status 200 "after restart"

# The uninterrupted reference: the same request again, and each of A's job specs as a standalone job.
req POST /v1/experiments -d @"$EXAMPLE"
expect_status 201 "create B"
B=$(jq -r .id <<<"$BODY")
STANDALONE=()
for job in "${A_JOBS[@]}"; do
  curl -s "$URL/v1/jobs/$job" | jq .spec >"$WORK/spec.json"
  submit "$WORK/spec.json"
  STANDALONE+=("$JOB_ID")
done

# The CLI waits with a progress bar over all of A's jobs, then prints the tables.
cli experiment wait "$A"
[[ $RC == 0 ]] || fail "experiment wait: $RC $OUT $ERR"
grep -q "jobs 6/6 completed" <<<"$ERR" || fail "experiment wait progress: $ERR"
grep -q "^centralized  *3/3" <<<"$OUT" && grep -q "^cmaes  *3/3" <<<"$OUT" || fail "experiment wait tables: $OUT"
grep -q "^centralized  *cmaes " <<<"$OUT" || fail "no comparison row: $OUT"
wait_experiment "$B"
for job in "${STANDALONE[@]}"; do wait_state "$job" completed; done

# Every job of A ends as its spec run alone (history bit for bit, wall_s aside).
for i in "${!A_JOBS[@]}"; do
  [[ "$(history_without_wall "${A_JOBS[$i]}")" == "$(history_without_wall "${STANDALONE[$i]}")" ]] ||
    fail "job ${A_JOBS[$i]} differs from standalone ${STANDALONE[$i]}"
done
SUMMARY_A=$(curl -s "$URL/v1/experiments/$A" | jq -S .summary)
SUMMARY_B=$(curl -s "$URL/v1/experiments/$B" | jq -S .summary)
[[ "$SUMMARY_A" == "$SUMMARY_B" ]] || fail "summary after kill -9 differs:"$'\n'"$SUMMARY_A"$'\n'"without:"$'\n'"$SUMMARY_B"

# ---- the summary against the jobs' own figures ---------------------------------------------------------
req GET "/v1/experiments/$A"
EXP=$BODY
[[ $(jq '.summary.completed_runs' <<<"$EXP") == 6 && $(jq '.summary.arms | length' <<<"$EXP") == 2 ]] ||
  fail "summary shape: $EXP"
[[ $(jq '.summary.comparisons | length' <<<"$EXP") == 1 ]] || fail "comparisons: $EXP"
for arm in 0 1; do
  bests=$(for job in $(jq -r ".jobs[] | select(.arm_index == $arm) | .job_id" <<<"$EXP"); do
    curl -s "$URL/v1/jobs/$job" | jq .progress.best_fitness_m
  done | jq -s .)
  jq -e --argjson b "$bests" --argjson a "$arm" '
    .summary.arms[$a] as $s
    | ($b | add / length) as $mean
    | ($b | map(. - $mean | . * .) | add / (length - 1) | sqrt) as $sd
    | ($b | sort) as $sorted
    | $s.runs == 3 and $s.completed == 3
      and (($s.final_mean_m - $mean) | fabs) < 1e-9
      and (($s.final_sd_m - $sd) | fabs) < 1e-9
      and $s.final_median_m == $sorted[1] and $s.final_min_m == $sorted[0] and $s.final_max_m == $sorted[2]
      and $s.ci95_m[0] < $mean and $s.ci95_m[1] > $mean
      and ((($s.curve.evaluations | last | .mean_m) - $mean) | fabs) < 1e-9
      and ($s.curve.evaluations | length) > 0 and ($s.curve.generations | length) > 0
      and ($s.curve.evaluations | all(.n == 3))' <<<"$EXP" >/dev/null ||
    fail "arm $arm statistics disagree with its jobs' best fitness $bests: $(jq ".summary.arms[$arm]" <<<"$EXP")"
done
# Welch's t of the two arms, recomputed.
jq -e '
  def mean: add / length;
  def var: mean as $m | map(. - $m | . * .) | add / (length - 1);
  [.jobs[] | select(.arm_index == 0) | .best_fitness_m] as $a
  | [.jobs[] | select(.arm_index == 1) | .best_fitness_m] as $b
  | ((($a | mean) - ($b | mean)) / ((($a | var) / 3 + ($b | var) / 3) | sqrt)) as $t
  | .summary.comparisons[0] | ((.t - $t) | fabs) < 1e-9 and .p_value > 0 and .p_value <= 1
    and .mann_whitney_method == "exact" and .mann_whitney_p > 0' <<<"$EXP" >/dev/null ||
  fail "comparison: $(jq .summary.comparisons <<<"$EXP")"

# ---- CSV -----------------------------------------------------------------------------------------------
curl -s "$URL/v1/experiments/$A?format=csv" >"$WORK/curves.csv"
[[ $(head -n 1 "$WORK/curves.csv") == "arm,arm_index,run,job_id,state,generation,evaluations,best_so_far_m,best_m,mean_m" ]] ||
  fail "curves header: $(head -n 1 "$WORK/curves.csv")"
rows=0
for job in "${A_JOBS[@]}"; do rows=$((rows + $(curl -s "$URL/v1/jobs/$job/history" | jq '.history | length'))); done
[[ $(($(wc -l <"$WORK/curves.csv") - 1)) == "$rows" ]] || fail "curves rows: $(wc -l <"$WORK/curves.csv") for $rows history rows"
curl -s "$URL/v1/experiments/$A?format=csv&table=runs" >"$WORK/runs.csv"
[[ $(head -n 1 "$WORK/runs.csv") == "arm,arm_index,run,job_id,seed,state,generations,evaluations,final_fitness_m" ]] ||
  fail "runs header: $(head -n 1 "$WORK/runs.csv")"
[[ $(wc -l <"$WORK/runs.csv") == 7 ]] || fail "runs rows: $(cat "$WORK/runs.csv")"
[[ $(grep -c ',completed,' "$WORK/runs.csv") == 6 ]] || fail "runs states: $(cat "$WORK/runs.csv")"
req GET "/v1/experiments/$A?format=csv&table=nope"
expect_problem 422 table
cli experiment export "$A" --table runs -o "$WORK/cli_runs.csv"
[[ $RC == 0 ]] && cmp -s "$WORK/runs.csv" "$WORK/cli_runs.csv" || fail "experiment export: $RC $ERR"
cli experiment status "$A" --json
[[ $RC == 0 && $(jq -S .summary <<<"$OUT") == "$SUMMARY_A" ]] || fail "experiment status --json: $RC $ERR"
cli experiment status 999
[[ $RC == 1 ]] || fail "experiment status of an unknown id: exit $RC"

# ---- delete --------------------------------------------------------------------------------------------
req DELETE "/v1/experiments/$B"
expect_status 200 "delete"
req GET "/v1/experiments/$B"
expect_problem 404
req GET "/v1/jobs/$(curl -s "$URL/v1/experiments/$A" | jq -r '.jobs[0].job_id')"
expect_status 200 "A's jobs stay"
stop_daemon
check_integrity
echo "PASS experiment"
