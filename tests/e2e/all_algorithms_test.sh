#!/usr/bin/env bash
# Every algorithm through the real daemon (DESIGN.md §8): random; centralized with and without
# crossover; ccea with each fitness; handcoded (the hand-set controller) and wave_grid (the grid search
# over its omega and wave direction); nlopt with each of its 8 algorithms; cmaes; and every algorithm
# that searches a genome over the other controller families (cpg, feedback). Each job runs
# to completion on a tiny episode and budget; its progress never passes an evaluations budget; and its
# best policy, re-evaluated by `tensegrity eval` on the seed the job recorded (same robot, condition and
# episode, taken from the policy) and by the daemon's own evaluation job, gives exactly the distance the
# job reported (both printed in the shortest round-trip form).
source "$(dirname "$0")/common.sh"

EPISODE='"episode": {"settle_s": 0.5, "duration_s": 1}'
CASES=()

# add_case LABEL ALGORITHM_JSON BUDGET_JSON [POLICY_KIND]: writes $WORK/LABEL.json.
add_case() {
  local label=$1 algorithm=$2 budget=$3 kind=${4:-sinusoid}
  printf '{"name": "%s", "algorithm": %s, %s, "budget": %s, "policy": {"kind": "%s"}, "seed": 3}\n' \
    "$label" "$algorithm" "$EPISODE" "$budget" "$kind" >"$WORK/$label.json"
  CASES+=("$label")
}

add_case random '{"name": "random", "samples": 8}' '{"generations": 3}'
# 6 + 3 + 3 + 3 = 15 evaluations in 4 generations; the 5th is cut to the 2 candidates that fit.
add_case centralized '{"name": "centralized", "population": 6, "survivors": 3}' '{"evaluations": 17}'
add_case centralized_crossover '{"name": "centralized", "population": 6, "survivors": 3, "crossover": true}' \
  '{"generations": 3}'
for fitness in average leniency historical; do
  add_case "ccea_$fitness" "{\"name\": \"ccea\", \"population\": 4, \"survivors\": 2, \"samples\": 6, \"fitness\": \"$fitness\"}" \
    '{"generations": 3}'
done
# The hand-set controller, evaluated as given: 1 candidate in 1 generation.
add_case handcoded '{"name": "handcoded"}' '{"generations": 1}'
# The 8 points of its grid, 4 a generation: 2 generations (a larger budget is refused: docs/algorithms.md).
add_case wave_grid '{"name": "wave_grid", "grid": [4, 2], "samples": 4}' '{"generations": 2}'
for name in GN_CRS2_LM GN_ISRES GN_ESCH LN_SBPLX LN_NELDERMEAD LN_BOBYQA LN_COBYLA GN_DIRECT_L; do
  add_case "nlopt_$name" "{\"name\": \"nlopt\", \"nlopt_algorithm\": \"$name\", \"samples\": 5}" '{"generations": 3}'
done
add_case cmaes '{"name": "cmaes", "population": 6}' '{"generations": 3}'
# The other families under every algorithm that searches a genome (the hand-coded ones search the
# sinusoid's wave only). CCEA gives a cpg's cables an agent each (7 genes) and a feedback map's 9 shared
# genes an agent each.
for kind in cpg feedback; do
  add_case "random_$kind" '{"name": "random", "samples": 4}' '{"generations": 2}' "$kind"
  add_case "centralized_$kind" '{"name": "centralized", "population": 4, "survivors": 2}' '{"generations": 2}' "$kind"
  add_case "nlopt_$kind" '{"name": "nlopt", "nlopt_algorithm": "LN_SBPLX", "samples": 4}' '{"generations": 2}' "$kind"
  add_case "cmaes_$kind" '{"name": "cmaes", "population": 4}' '{"generations": 2}' "$kind"
done
add_case ccea_cpg '{"name": "ccea", "population": 4, "survivors": 2, "samples": 6, "genes_per_agent": 7}' \
  '{"generations": 2}' cpg
add_case ccea_feedback '{"name": "ccea", "population": 4, "survivors": 2, "samples": 6, "agents": 9, "genes_per_agent": 1}' \
  '{"generations": 2}' feedback

start_daemon --concurrent-jobs 2
declare -A IDS
for label in "${CASES[@]}"; do
  submit "$WORK/$label.json"
  IDS[$label]=$JOB_ID
done

for label in "${CASES[@]}"; do
  id=${IDS[$label]}
  wait_state "$id" completed 120
  job=$BODY

  # Counting: progress equals the last history row, and an evaluations budget is never passed.
  evaluations=$(json /progress/evaluations <<<"$job")
  history=$(curl -s "$URL/v1/jobs/$id/history")
  rows=$(json --length /history <<<"$history")
  ((rows >= 1)) || fail "$label: no history"
  last=$(json "/history/$((rows - 1))/evaluations" <<<"$history")
  [[ "$last" == "$evaluations" ]] || fail "$label: progress evaluations $evaluations, last row $last"
  if budget=$(json /spec/budget/evaluations <<<"$job" 2>/dev/null); then
    ((evaluations <= budget)) || fail "$label: $evaluations evaluations overshoot the budget of $budget"
    ((evaluations == budget)) || fail "$label: $evaluations evaluations, budget $budget not spent"
  fi

  # The best, re-evaluated locally on its recorded seed.
  curl -s "$URL/v1/jobs/$id/best" >"$WORK/$label.best.json"
  fitness=$(json /fitness_m <"$WORK/$label.best.json") || fail "$label: best without fitness_m"
  seed=$(json /evaluation_seed <"$WORK/$label.best.json") || fail "$label: best without evaluation_seed"
  "$TENSEGRITY" eval --policy "$WORK/$label.best.json" --seed "$seed" >"$WORK/$label.eval.json" ||
    fail "$label: tensegrity eval failed"
  distance=$(json /distance_m <"$WORK/$label.eval.json")
  [[ "$distance" == "$fitness" ]] || fail "$label: eval gives $distance m, the job reported $fitness m"

  # The daemon's own evaluation job of the best, on that seed, runs the same policy: the same distance
  # (a hand-coded best was once evaluated from a genome re-derived from its cables, another policy).
  req POST "/v1/policies/$(json /id <"$WORK/$label.best.json")/evaluate" -d "{\"seeds\": [$seed]}"
  expect_status 202 "$label: evaluation job of the best"
  wait_state "$(json /id <<<"$BODY")" completed 60
  [[ "$(json /levels/0/distance_m/mean <<<"$BODY")" == "$fitness" ]] ||
    fail "$label: the daemon's evaluation gives $(json /levels/0/distance_m/mean <<<"$BODY") m, the job reported $fitness m"

  # Export -> import: the best as served imports unchanged (its informational keys kept), and the
  # imported policy, as GET /v1/policies/{id} serves it, reproduces the distance too.
  req POST /v1/policies -d @"$WORK/$label.best.json"
  expect_status 201 "$label: import of the job's best"
  curl -s "$URL/v1/policies/$(json /id <<<"$BODY")" >"$WORK/$label.imported.json"
  [[ "$(json /evaluation_seed <"$WORK/$label.imported.json")" == "$seed" ]] ||
    fail "$label: the imported best lost its evaluation_seed"
  "$TENSEGRITY" eval --policy "$WORK/$label.imported.json" --seed "$seed" >"$WORK/$label.eval2.json" ||
    fail "$label: tensegrity eval of the imported best failed"
  [[ "$(json /distance_m <"$WORK/$label.eval2.json")" == "$fitness" ]] ||
    fail "$label: the imported best gives $(json /distance_m <"$WORK/$label.eval2.json") m, not $fitness m"
  echo "$label: $rows generations, $evaluations evaluations, best $fitness m reproduced"
done

# The hand-set controller: one episode of its hand-set policy (omega 4 rad/s on every cable; reduced
# genome 4 / (4 pi) = 1 / pi, direction 0), and no search.
hand_set=$(cat "$WORK/handcoded.best.json")
[[ "$(json /progress/evaluations <<<"$(curl -s "$URL/v1/jobs/${IDS[handcoded]}")")" == 1 ]] ||
  fail "the hand-set controller was evaluated more than once"
for cable in 0 11 23; do
  [[ "$(json "/cables/$cable/omega_rad_s" <<<"$hand_set")" == 4.0 ]] || fail "hand-set cable $cable: $hand_set"
done
python3 -c 'import json, math, sys; g = json.load(sys.stdin)["reduced_genome"]; sys.exit(abs(g[0] - 1 / math.pi) > 1e-15 or g[1] != 0)' \
  <<<"$hand_set" || fail "the hand-set best's reduced genome: $hand_set"
# The grid search's keys under the old name are refused, naming the algorithm that has them now.
for key in '"grid": [6, 6]' '"samples": 4'; do
  req POST /v1/jobs -d "{\"algorithm\": {\"name\": \"handcoded\", $key}}"
  field=algorithm.$(cut -d'"' -f2 <<<"$key")
  expect_problem 422 "$field"
  grep -q 'handcoded is now the paper.s hand-set controller, evaluated as given; the grid search over its omega and wave direction is \\"wave_grid\\"' \
    <<<"$BODY" || fail "the 422 on $field does not name wave_grid: $BODY"
done
# A budget beyond its one candidate is refused at submit.
req POST /v1/jobs -d '{"algorithm": {"name": "handcoded"}, "budget": {"generations": 2}}'
expect_problem 422 budget.generations
grep -q 'the hand-set controller is 1 candidate' <<<"$BODY" || fail "the budget 422: $BODY"
# The CLI refuses the same spec with exit 2 (an invalid file), naming the field and wave_grid.
echo '{"algorithm": {"name": "handcoded", "grid": [6, 6]}}' >"$WORK/old_handcoded.json"
status=0
"$TENSEGRITY" optimize --spec "$WORK/old_handcoded.json" >/dev/null 2>"$WORK/old_handcoded.err" || status=$?
((status == 2)) || fail "tensegrity optimize of a handcoded grid exits $status, not 2: $(cat "$WORK/old_handcoded.err")"
grep -q 'algorithm.grid' "$WORK/old_handcoded.err" && grep -q 'wave_grid' "$WORK/old_handcoded.err" ||
  fail "the CLI's message: $(cat "$WORK/old_handcoded.err")"
echo "handcoded: one episode of the hand-set policy; the old grid keys refused naming wave_grid (422, exit 2)"

# Centralized under nominal conditions evaluates only its new copies: 6, then 3 per generation.
history=$(curl -s "$URL/v1/jobs/${IDS[centralized]}/history")
for g in 0 1 2 3 4; do
  want=$((g == 4 ? 17 : 6 + 3 * g))
  [[ "$(json "/history/$g/evaluations" <<<"$history")" == "$want" ]] ||
    fail "centralized generation $((g + 1)): expected $want evaluations: $history"
done
# Under noise: survivors are re-evaluated (6 evaluations in every generation), and the best is reported
# by the mean of its `reeval` re-evaluations, counted apart from the evaluations.
# run_noisy LABEL ALGORITHM_JSON BUDGET_JSON SEED [EXTRA]: runs a job under noise 0.1 to completion (sets JOB_ID
# and BODY, the completed job); EXTRA, if given, is added to the spec's top level (", key: value").
run_noisy() {
  printf '{"name": "%s", "algorithm": %s, %s, "condition": {"noise": 0.1}, "budget": %s, "seed": %s%s}\n' \
    "$1" "$2" "$EPISODE" "$3" "$4" "${5:-}" >"$WORK/$1.json"
  submit "$WORK/$1.json"
  wait_state "$JOB_ID" completed 120
}
run_noisy noisy '{"name": "centralized", "population": 6, "survivors": 3, "reeval": 2}' '{"generations": 3}' 4
[[ "$(json /progress/evaluations <<<"$BODY")" == 18 ]] || fail "noisy centralized evaluations: $BODY"
best=$(curl -s "$URL/v1/jobs/$JOB_ID/best")
[[ "$(json /reevaluation/seeds <<<"$best")" == 2 ]] || fail "noisy best without its re-evaluation: $best"
[[ "$(json /reevaluation/mean_m <<<"$best")" == "$(json /fitness_m <<<"$best")" ]] ||
  fail "noisy best not reported by its re-evaluated mean: $best"
[[ "$(json /progress/best_fitness_m <<<"$BODY")" == "$(json /fitness_m <<<"$best")" ]] ||
  fail "noisy progress best is not the re-evaluated mean"
# check_reevaluations ID JOB: re-evaluation episodes in every history row (generation 1 always has a new
# best, so 2 at least), cumulative, whole re-evaluations of `reeval` 2, and the progress's equal to the
# last row's; `evaluations` in the rows is as without them (checked by the callers).
check_reevaluations() {
  local id=$1 job=$2 history rows previous=0 r g
  history=$(curl -s "$URL/v1/jobs/$id/history")
  rows=$(json --length /history <<<"$history")
  for ((g = 0; g < rows; g++)); do
    r=$(json "/history/$g/reevaluations" <<<"$history") || fail "history row $((g + 1)) without reevaluations"
    ((r >= 2 && r >= previous && r % 2 == 0)) || fail "job $id row $((g + 1)): reevaluations $r: $history"
    previous=$r
  done
  [[ "$(json /progress/reevaluations <<<"$job")" == "$previous" ]] ||
    fail "job $id: progress reevaluations is not the last row's: $job"
  curl -s "$URL/v1/jobs/$id/history?format=csv" | head -n 2 | tail -n 1 | cut -d, -f3 | grep -qx '[1-9][0-9]*' ||
    fail "job $id: CSV history without reevaluations"
  echo "job $id: $previous re-evaluation episodes in $rows generations, apart from the evaluations"
}
check_reevaluations "$JOB_ID" "$BODY"
# The hand-set controller's best is re-evaluated under noise as every algorithm's.
run_noisy noisy_handcoded '{"name": "handcoded", "reeval": 2}' '{"generations": 1}' 4
[[ "$(json /progress/evaluations <<<"$BODY")" == 1 ]] || fail "noisy handcoded evaluations: $BODY"
hand_set=$(curl -s "$URL/v1/jobs/$JOB_ID/best")
[[ "$(json /reevaluation/seeds <<<"$hand_set")" == 2 ]] || fail "noisy hand-set best without its re-evaluation: $hand_set"
check_reevaluations "$JOB_ID" "$BODY"
# Obstacles without a layout_seed lay a new field out from each evaluation's seed, so they are stochastic
# (declared with the condition's fields, sim/field_effect.h) and the best is re-evaluated like a noisy one;
# a fixed layout is deterministic and its best has no re-evaluation.
for layout in null 7; do
  printf '{"name": "obstacles-%s", "algorithm": %s, %s, "condition": {"obstacles": {"layout_seed": %s}}, "budget": %s, "seed": 4}\n' \
    "$layout" '{"name": "centralized", "population": 6, "survivors": 3, "reeval": 2}' "$EPISODE" "$layout" \
    '{"generations": 2}' >"$WORK/obstacles-$layout.json"
  submit "$WORK/obstacles-$layout.json"
  wait_state "$JOB_ID" completed 120
  obstacle_best=$(curl -s "$URL/v1/jobs/$JOB_ID/best")
  if [[ $layout == null ]]; then
    [[ "$(json /reevaluation/seeds <<<"$obstacle_best")" == 2 ]] ||
      fail "obstacles without a layout_seed: the best was not re-evaluated: $obstacle_best"
  else
    ! json /reevaluation/seeds <<<"$obstacle_best" >/dev/null 2>&1 ||
      fail "obstacles with a fixed layout: the best was re-evaluated: $obstacle_best"
  fi
done
# The exported noisy best (with its reevaluation block) imports unchanged and evaluates locally.
req POST /v1/policies -d "$best"
expect_status 201 "import of the noisy best"
[[ "$(json /reevaluation/seeds <<<"$BODY")" == 2 ]] || fail "the imported noisy best lost its reevaluation: $BODY"
echo "$best" >"$WORK/noisy.best.json"
# An informational key of the wrong type is refused, naming it.
bad=$(sed 's/"evaluation_seed":[0-9]*/"evaluation_seed":-1/' "$WORK/random.best.json")
grep -q '"evaluation_seed":-1' <<<"$bad" || fail "cannot make a bad evaluation_seed from: $bad"
req POST /v1/policies -d "$bad"
expect_problem 422 evaluation_seed
"$TENSEGRITY" eval --policy "$WORK/noisy.best.json" >/dev/null || fail "tensegrity eval of the noisy best failed"

# Under noise with the objective's repeats 2 (on common random numbers) and an evaluations budget of 30:
# 12 episodes per generation (6 candidates x 2), the third generation cut to 3 candidates (6 episodes), so
# `evaluations` is exactly the budget's 30 episodes; re-evaluations are counted apart and not charged to it.
run_noisy noisy_budget '{"name": "centralized", "population": 6, "survivors": 3, "reeval": 2}' \
  '{"evaluations": 30}' 5 ', "objective": {"repeats": 2, "common_random_numbers": true}' 
[[ "$(json /progress/evaluations <<<"$BODY")" == 30 ]] || fail "noisy budget job evaluations: $BODY"
history=$(curl -s "$URL/v1/jobs/$JOB_ID/history")
for g in 0 1 2; do
  [[ "$(json "/history/$g/evaluations" <<<"$history")" == "$((g == 2 ? 30 : 12 * (g + 1)))" ]] ||
    fail "noisy budget generation $((g + 1)) evaluations: $history"
done
check_reevaluations "$JOB_ID" "$BODY"
[[ "$(json /spec/objective/repeats <<<"$BODY")" == 2 && "$(json /spec/objective/common_random_numbers <<<"$BODY")" == true ]] ||
  fail "the objective is not echoed: $BODY"
# repeats in the algorithm block (where it was) is refused, naming it and where it went.
req POST /v1/jobs -d '{"algorithm": {"name": "random", "repeats": 2}}'
expect_problem 422 algorithm.repeats
grep -q 'objective' <<<"$BODY" || fail "the refusal does not say where repeats went: $BODY"
stop_daemon
check_integrity
echo "PASS all_algorithms"
