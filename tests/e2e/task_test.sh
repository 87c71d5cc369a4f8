#!/usr/bin/env bash
# Tasks beyond distance (docs/evaluation.md, "Tasks"), through the real daemon with curl: a job whose
# objective.task is a heading echoes its task, scores every candidate by its displacement along the
# heading, and stores a best that re-evaluates bit for bit to its fitness (`tensegrity eval` on its
# evaluation_seed, and the daemon's own evaluation job, whose task defaults to the policy's); its held-out
# test and the evaluation job's summaries follow the task, the distance stays the distance; a task whose
# goal is drawn per episode makes the objective noisy (the best is re-evaluated); refused values are 422s
# naming the field; the API document has the block.
source "$(dirname "$0")/common.sh"

# py EXPR: evaluates a Python expression over the JSON documents in $A and $B (a, b); prints the result.
py() { A=${A:-null} B=${B:-null} python3 -c "import json, os; a = json.loads(os.environ['A']); b = json.loads(os.environ['B']); print($1)"; }

# 2 generations of 4 random samples, 0.5 s settle + 2 s control, toward heading 2 rad, tested on 3 seeds.
cat >"$WORK/heading.json" <<'JSON'
{"algorithm": {"name": "random", "samples": 4}, "episode": {"settle_s": 0.5, "duration_s": 2},
 "budget": {"generations": 2}, "seed": 5, "test": {"seeds": 3, "start_jitter_m": 0.05},
 "objective": {"task": {"kind": "heading", "heading_rad": 2.0}}}
JSON

start_daemon

# ---- a heading job -----------------------------------------------------------------------------------
submit "$WORK/heading.json"
ID=$JOB_ID
wait_state "$ID" completed
JOB=$BODY
[[ $(json /spec/objective/task/kind <<<"$JOB") == heading ]] || fail "the task is not echoed: $JOB"
[[ $(json /spec/objective/task/goal_headings <<<"$JOB") == 1 ]] || fail "goal_headings default: $JOB"
TENSEGRITY_URL=$URL "$TENSEGRITY" status "$ID" | grep -q '^task: .*"heading"' || fail "tensegrity status does not show the task"
req GET "/v1/jobs/$ID/best"
BEST=$BODY
echo "$BEST" >"$WORK/best.json"
FITNESS=$(json /fitness_m <<<"$BEST")
SEED=$(json /evaluation_seed <<<"$BEST") || fail "a fixed heading is not noisy: the best has an evaluation_seed: $BEST"
[[ $(json /task/kind <<<"$BEST") == heading ]] || fail "the best does not carry its task: $BEST"
# The history's best is the task's fitness.
req GET "/v1/jobs/$ID/history"
A=$BODY B=$BEST py "a['history'][-1]['best_so_far_m'] == b['fitness_m']" | grep -qx True ||
  fail "best_so_far_m is not the best's fitness: $BODY"

# tensegrity eval on the recorded seed: the same fitness, bit for bit, as the heading displacement.
"$TENSEGRITY" eval --policy "$WORK/best.json" --seed "$SEED" >"$WORK/eval.json" || fail "tensegrity eval failed"
[[ $(json /fitness_m <"$WORK/eval.json") == "$FITNESS" ]] ||
  fail "eval gives fitness $(json /fitness_m <"$WORK/eval.json"), the job reported $FITNESS"
[[ $(json /heading_displacement_m <"$WORK/eval.json") == "$FITNESS" ]] || fail "fitness is not the heading displacement"
A=$(cat "$WORK/eval.json") py "a['goal_heading_rad'] == 2.0 and a['task']['kind'] == 'heading'" | grep -qx True ||
  fail "goal heading: $(cat "$WORK/eval.json")"
A=$(cat "$WORK/eval.json") py "a['distance_m'] >= abs(a['heading_displacement_m']) - 1e-9" | grep -qx True ||
  fail "a displacement along a heading longer than the distance: $(cat "$WORK/eval.json")"
# With the distance task instead, eval reports the distance as the fitness.
"$TENSEGRITY" eval --policy "$WORK/best.json" --seed "$SEED" --task '{"kind": "distance"}' >"$WORK/eval_d.json" ||
  fail "tensegrity eval --task failed"
[[ $(json /fitness_m <"$WORK/eval_d.json") == "$(json /distance_m <"$WORK/eval.json")" ]] || fail "eval --task distance"
"$TENSEGRITY" eval --policy "$WORK/best.json" --task '{"kind": "west"}' >/dev/null 2>"$WORK/eval_bad.err" &&
  fail "eval accepted a bad task"
grep -q "task.kind" "$WORK/eval_bad.err" || fail "eval's error does not name task.kind: $(cat "$WORK/eval_bad.err")"

# The daemon's evaluation job of the best on that seed: its task is the policy's, its fitness the job's.
POLICY=$(json /id <<<"$BEST")
req POST "/v1/policies/$POLICY/evaluate" -d "{\"seeds\": [$SEED]}"
expect_status 202 "evaluation job of the best"
EVAL=$(json /id <<<"$BODY")
wait_state "$EVAL" completed 60
[[ $(json /spec/task/kind <<<"$BODY") == heading ]] || fail "the evaluation did not take the policy's task: $BODY"
[[ $(json /levels/0/fitness_m/mean <<<"$BODY") == "$FITNESS" ]] ||
  fail "the daemon's evaluation gives fitness $(json /levels/0/fitness_m/mean <<<"$BODY"), the job reported $FITNESS"
[[ $(json /results/0/fitness_m <<<"$BODY") == "$FITNESS" ]] || fail "the result row's fitness: $BODY"
[[ $(json /summary/fitness_mean_m <<<"$BODY") == "$FITNESS" ]] || fail "the summary's fitness: $BODY"
[[ $(json /levels/0/distance_m/mean <<<"$BODY") == "$(json /distance_m <"$WORK/eval.json")" ]] ||
  fail "the distance is not the distance: $BODY"
curl -s "$URL/v1/jobs/$EVAL?format=csv" | head -n 1 | grep -q ",heading_displacement_m,target_progress_m,fitness_m," ||
  fail "the CSV lacks the goal's columns"
# The same seed under the distance task: the fitness is the distance.
req POST "/v1/policies/$POLICY/evaluate" -d "{\"seeds\": [$SEED], \"task\": {\"kind\": \"distance\"}}"
expect_status 202 "evaluation job under the distance task"
wait_state "$(json /id <<<"$BODY")" completed 60
[[ $(json /levels/0/fitness_m/mean <<<"$BODY") == "$(json /levels/0/distance_m/mean <<<"$BODY")" ]] ||
  fail "under distance the fitness is not the distance: $BODY"

# The held-out test follows the task: its mean is the fitnesses', its distances stay distances.
TEST=$(json /best_test <<<"$JOB")
[[ $(json /best_test/task/kind <<<"$JOB") == heading ]] || fail "the test does not name its task: $TEST"
A=$TEST py "abs(a['mean_m'] - sum(a['fitnesses_m']) / 3) < 1e-12 and len(a['distances_m']) == 3" | grep -qx True ||
  fail "the test's mean is not its fitnesses': $TEST"
echo "heading job: best $FITNESS m along 2 rad, reproduced by eval and by an evaluation job"

# ---- a goal drawn per episode: the objective is noisy ------------------------------------------------
sed 's/"heading_rad": 2.0}/"goal_headings": 4}/; s/"samples": 4}/"samples": 4, "reeval": 2}/' "$WORK/heading.json" >"$WORK/drawn.json"
grep -q '"goal_headings": 4' "$WORK/drawn.json" || fail "cannot make the drawn spec"
submit "$WORK/drawn.json"
wait_state "$JOB_ID" completed
req GET "/v1/jobs/$JOB_ID/best"
json /reevaluation/seeds <<<"$BODY" >/dev/null || fail "a drawn goal did not make the objective noisy: $BODY"
echo "drawn goal: the best is re-evaluated ($(json /reevaluation/seeds <<<"$BODY") seeds)"

# ---- refused values name the field -------------------------------------------------------------------
req POST /v1/jobs -d '{"algorithm": {"name": "random"}, "objective": {"task": {"goal_headings": 0}}}'
expect_problem 422 objective.task.goal_headings
req POST /v1/jobs -d '{"algorithm": {"name": "random"}, "objective": {"task": {"kind": "north"}}}'
expect_problem 422 objective.task.kind
req POST /v1/jobs -d '{"algorithm": {"name": "random"}, "objective": {"task": {"target_distance_m": 0}}}'
expect_problem 422 objective.task.target_distance_m
req POST "/v1/policies/$POLICY/evaluate" -d '{"task": {"heading_jitter_rad": 4}}'
expect_problem 422 task.heading_jitter_rad

# ---- the API document --------------------------------------------------------------------------------
curl -s "$URL/v1/openapi.json" >"$WORK/openapi.json"
python3 - "$WORK/openapi.json" <<'PY' || fail "the API document lacks the task block, the Task or the goal's figures"
import json, sys
schemas = json.load(open(sys.argv[1]))["components"]["schemas"]
task = schemas["JobSpec"]["properties"]["objective"]["properties"]["task"]
assert "goal_headings" in task["properties"], task
assert task["properties"]["kind"]["enum"] == ["distance", "heading", "target"], task
assert "Task" in schemas and "task" in schemas["EvaluationRequest"]["properties"]
for key in ("goal_heading_rad", "heading_displacement_m", "target_progress_m"):
    assert key in schemas["EvaluationResult"]["properties"], key
PY
echo "task: OK"
