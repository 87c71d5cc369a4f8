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
# Centralized and CMA-ES draw from their own seed domains: run r of one shares no random stream with run
# r of the other, so there is no signed-rank test, and why; one comparison: Holm leaves each p alone.
jq -e '.summary.comparisons[0] | .pairs == 0 and .wilcoxon_p == null and .wilcoxon_w == null
    and .wilcoxon_absent == "algorithm_differs" and .welch_absent == null
    and .p_value_holm == .p_value and .mann_whitney_p_holm == .mann_whitney_p' <<<"$EXP" >/dev/null &&
  jq -e '.summary.holm_family_sizes == {"welch": 1, "mann_whitney": 1, "wilcoxon": 0}
    and (.summary.arms | all(.n_eff == 3))' <<<"$EXP" >/dev/null ||
  fail "pairing of two algorithms: $(jq -c '.summary | {comparisons, holm_family_sizes}' <<<"$EXP")"

# ---- the statistics a reviewer accepts (docs/experiments.md, "Which tests are run") --------------------
# A deterministic arm (the wave_grid grid search: every run ends on the same best, whatever its seed)
# and three arms of one algorithm that differ only in the condition, so that their run r shares its
# random streams (the same algorithm block and seed): real pairs.
STATS='{"name": "stats", "runs": 3,
  "base": {"episode": {"settle_s": 0.2, "duration_s": 0.5}, "budget": {"evaluations": 4}, "seed": 5,
           "algorithm": {"name": "random", "samples": 2}},
  "arms": [{"name": "grid", "set": {"algorithm": {"name": "wave_grid", "grid": [2, 2], "samples": 4}}},
           {"name": "nominal"},
           {"name": "jitter", "set": {"condition.start_jitter_m": 0.05}},
           {"name": "noise", "set": {"condition.noise": 0.1}}]}'
req POST /v1/experiments -d "$STATS"
expect_status 201 "create the statistics experiment"
S=$(jq -r .id <<<"$BODY")
wait_experiment "$S"
req GET "/v1/experiments/$S"
EXP=$BODY
# The grid arm: 3 completed runs, all identical, so one observation; the others vary.
jq -e '.summary.arms[0] | .completed == 3 and .n_eff == 1 and .final_sd_m == 0' <<<"$EXP" >/dev/null &&
  jq -e '.summary.arms[1:] | all(.completed == 3 and .n_eff == 3 and .final_sd_m > 0)' <<<"$EXP" >/dev/null ||
  fail "n_eff: $(jq -c '[.summary.arms[] | {arm, completed, n_eff, final_sd_m}]' <<<"$EXP")"
# Its three comparisons are not tested (nor paired: its algorithm differs); the other three are, with
# real pairs.
jq -e '[.summary.comparisons[] | select(.a == "grid")] | length == 3 and all(
    .p_value == null and .p_value_holm == null and .welch_absent == "identical_runs"
    and .mann_whitney_p == null and .mann_whitney_absent == "identical_runs"
    and .wilcoxon_p == null and .wilcoxon_absent == "algorithm_differs" and .pairs == 0
    and .runs_for_80_power == null and .runs_for_80_power_absent == "identical_runs"
    and .mean_difference_m != null)' <<<"$EXP" >/dev/null ||
  fail "comparisons with the identical arm: $(jq -c '.summary.comparisons[:3]' <<<"$EXP")"
jq -e '[.summary.comparisons[] | select(.a != "grid")] | length == 3 and all(
    .pairs == 3 and .wilcoxon_p != null and .wilcoxon_absent == null and .wilcoxon_method == "exact"
    and .welch_absent == null and .mann_whitney_absent == null
    and ((.runs_for_80_power != null and .runs_for_80_power >= 2 and .runs_for_80_power <= 1000
          and .runs_for_80_power_absent == null)
         or (.runs_for_80_power == null and .runs_for_80_power_absent == "beyond_cap")))' <<<"$EXP" >/dev/null ||
  fail "comparisons of the paired arms: $(jq -c '.summary.comparisons[3:]' <<<"$EXP")"
# Holm's step-down, recomputed here over each family (the p-values that exist, m = 3 each); the CSV
# table of the comparisons: the JSON's keys as columns, one row per pair, the same values.
printf '%s' "$EXP" >"$WORK/stats.json"
curl -s "$URL/v1/experiments/$S?format=csv&table=comparisons" >"$WORK/comparisons.csv"
python3 - "$WORK/stats.json" "$WORK/comparisons.csv" <<'PY' || fail "Holm or the comparisons CSV: $(cat "$WORK/comparisons.csv")"
import csv, json, sys
summary = json.load(open(sys.argv[1]))["summary"]
comparisons = summary["comparisons"]
assert summary["holm_family_sizes"] == {"welch": 3, "mann_whitney": 3, "wilcoxon": 3}, summary["holm_family_sizes"]
for key in ("p_value", "mann_whitney_p", "wilcoxon_p"):
    family = sorted((c[key], i) for i, c in enumerate(comparisons) if c[key] is not None)
    running = 0.0
    for rank, (p, i) in enumerate(family):
        running = max(running, min(1.0, (len(family) - rank) * p))  # (m - j + 1) p_(j), j = rank + 1
        assert abs(comparisons[i][key + "_holm"] - running) < 1e-12, (key, i, comparisons[i], running)
    for c in comparisons:
        assert (c[key] is None) == (c[key + "_holm"] is None), (key, c)
rows = list(csv.DictReader(open(sys.argv[2])))
assert len(rows) == len(comparisons) == 6, (len(rows), len(comparisons))
assert set(rows[0]) == set(comparisons[0]), set(rows[0]) ^ set(comparisons[0])
for row, c in zip(rows, comparisons):
    for key, value in c.items():
        text = row[key]
        if value is None:
            assert text == "", (key, text)
        elif isinstance(value, str):
            assert text == value, (key, text, value)
        else:
            assert float(text) == value, (key, text, value)
PY
cli experiment export "$S" --table comparisons
[[ $RC == 0 ]] && cmp -s "$WORK/comparisons.csv" "$WORK/out" || fail "experiment export --table comparisons: $RC $ERR"
# The CLI's table: n_eff, and the reasons where a p is absent.
cli experiment status "$S"
[[ $RC == 0 ]] && grep -q "^grid  *3/3  *1 " <<<"$OUT" && grep -q "^grid  *nominal .*identical_runs.*algorithm_differs" <<<"$OUT" ||
  fail "experiment status: $RC $OUT $ERR"
grep -q "p_welch_holm" <<<"$OUT" || fail "no Holm column: $OUT"
grep -q "^Held-out test fitness" <<<"$OUT" && grep -q "^Training fitness" <<<"$OUT" ||
  fail "experiment status without the test and training tables: $OUT"
# The held-out test: every completed run has its best's test mean (the jobs' own), and summary.test has
# the same statistics on those means (the grid arm's runs are one policy tested on each run's own seeds,
# so they differ there); its comparisons export as the table test_comparisons.
printf '%s' "$EXP" >"$WORK/stats.json"
curl -s "$URL/v1/experiments/$S?format=csv&table=test_comparisons" >"$WORK/test_comparisons.csv"
for job in $(jq -r '.jobs[].job_id' <<<"$EXP"); do
  curl -s "$URL/v1/jobs/$job/best" | jq -c '{job: "'"$job"'", test: .test.mean_m}'
done >"$WORK/tests.jsonl"
python3 - "$WORK/stats.json" "$WORK/tests.jsonl" "$WORK/test_comparisons.csv" <<'PY' || fail "summary.test: $(jq -c .summary.test <<<"$EXP")"
import csv, json, statistics, sys
experiment = json.load(open(sys.argv[1]))
tests = {row["job"]: row["test"] for row in map(json.loads, open(sys.argv[2]))}
test = experiment["summary"]["test"]
assert test["tested_runs"] == 12, test["tested_runs"]
for run in experiment["jobs"]:
    assert run["test_mean_m"] == tests[run["job_id"]] and run["test_mean_m"] is not None, run
for a, arm in enumerate(test["arms"]):
    means = [r["test_mean_m"] for r in experiment["jobs"] if r["arm_index"] == a]
    assert arm["completed"] == 3 and arm["n_eff"] == 3, arm
    assert abs(arm["final_mean_m"] - statistics.fmean(means)) < 1e-12, (arm, means)
    assert "curve" not in arm
assert len(test["comparisons"]) == 6 and test["holm_family_sizes"]["welch"] == 6, test
rows = list(csv.DictReader(open(sys.argv[3])))
assert [(r["a"], r["b"]) for r in rows] == [(c["a"], c["b"]) for c in test["comparisons"]]
for row, c in zip(rows, test["comparisons"]):
    assert (row["p_value"] == "") == (c["p_value"] is None) and (c["p_value"] is None or float(row["p_value"]) == c["p_value"]), (row, c)
PY

# ---- CSV -----------------------------------------------------------------------------------------------
curl -s "$URL/v1/experiments/$A?format=csv" >"$WORK/curves.csv"
[[ $(head -n 1 "$WORK/curves.csv") == "arm,arm_index,run,job_id,state,generation,evaluations,best_so_far_m,best_m,mean_m" ]] ||
  fail "curves header: $(head -n 1 "$WORK/curves.csv")"
rows=0
for job in "${A_JOBS[@]}"; do rows=$((rows + $(curl -s "$URL/v1/jobs/$job/history" | jq '.history | length'))); done
[[ $(($(wc -l <"$WORK/curves.csv") - 1)) == "$rows" ]] || fail "curves rows: $(wc -l <"$WORK/curves.csv") for $rows history rows"
curl -s "$URL/v1/experiments/$A?format=csv&table=runs" >"$WORK/runs.csv"
[[ $(head -n 1 "$WORK/runs.csv") == "arm,arm_index,run,job_id,seed,state,generation,evaluations,best_fitness_m,test_mean_m,generations,final_fitness_m" ]] ||
  fail "runs header: $(head -n 1 "$WORK/runs.csv")"
# Each run's held-out test mean, as jobs[].test_mean_m has it (17 significant digits: the same double).
want=$(curl -s "$URL/v1/experiments/$A" | jq -r '.jobs[] | "\(.job_id) \(.test_mean_m)"' | sort)
got=$(tail -n +2 "$WORK/runs.csv" | awk -F, '{ printf "%s %.17g\n", $4, $10 }' | sort)
[[ -n "$want" && "$(awk '{ printf "%s %.17g\n", $1, $2 }' <<<"$want")" == "$got" ]] ||
  fail "runs' test means: CSV $got, API $want"
[[ $(wc -l <"$WORK/runs.csv") == 7 ]] || fail "runs rows: $(cat "$WORK/runs.csv")"
[[ $(grep -c ',completed,' "$WORK/runs.csv") == 6 ]] || fail "runs states: $(cat "$WORK/runs.csv")"
curl -s "$URL/v1/experiments/$A?format=csv&table=comparisons" >"$WORK/comparisons.csv"
[[ $(head -n 1 "$WORK/comparisons.csv") == a,b,n_a,n_b,mean_difference_m,effect_size,t,df,p_value,p_value_holm,* &&
   $(wc -l <"$WORK/comparisons.csv") == 2 ]] || fail "comparisons table: $(cat "$WORK/comparisons.csv")"
req GET "/v1/experiments/$A?format=csv&table=nope"
expect_problem 422 table
cli experiment export "$A" --table runs --output-file "$WORK/cli_runs.csv"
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
