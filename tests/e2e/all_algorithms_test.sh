#!/usr/bin/env bash
# Every algorithm through the real daemon (DESIGN.md §8): random; centralized with and without
# crossover; ccea with each fitness; handcoded; nlopt with each of its 8 algorithms; cmaes. Each job runs
# to completion on a tiny episode and budget; its progress never passes an evaluations budget; and its
# best policy, re-evaluated by `tensegrity eval` on the seed the job recorded (same robot, condition and
# episode, taken from the policy), gives exactly the distance the job reported (both printed in the
# shortest round-trip form).
source "$(dirname "$0")/common.sh"

EPISODE='"episode": {"settle_s": 0.5, "duration_s": 1}'
CASES=()

# add_case LABEL ALGORITHM_JSON BUDGET_JSON: writes $WORK/LABEL.json.
add_case() {
  local label=$1 algorithm=$2 budget=$3
  printf '{"name": "%s", "algorithm": %s, %s, "budget": %s, "seed": 3}\n' \
    "$label" "$algorithm" "$EPISODE" "$budget" >"$WORK/$label.json"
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
add_case handcoded '{"name": "handcoded", "grid": [4, 2], "samples": 4}' '{"generations": 5}'
for name in GN_CRS2_LM GN_ISRES GN_ESCH LN_SBPLX LN_NELDERMEAD LN_BOBYQA LN_COBYLA GN_DIRECT_L; do
  add_case "nlopt_$name" "{\"name\": \"nlopt\", \"nlopt_algorithm\": \"$name\", \"samples\": 5}" '{"generations": 3}'
done
add_case cmaes '{"name": "cmaes", "population": 6}' '{"generations": 3}'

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
  echo "$label: $rows generations, $evaluations evaluations, best $fitness m reproduced"
done

# Centralized under nominal conditions evaluates only its new copies: 6, then 3 per generation.
history=$(curl -s "$URL/v1/jobs/${IDS[centralized]}/history")
for g in 0 1 2 3 4; do
  want=$((g == 4 ? 17 : 6 + 3 * g))
  [[ "$(json "/history/$g/evaluations" <<<"$history")" == "$want" ]] ||
    fail "centralized generation $((g + 1)): expected $want evaluations: $history"
done
# Under noise: survivors are re-evaluated (6 evaluations in every generation), and the best is reported
# by the mean of its `reeval` re-evaluations, counted apart from the evaluations.
printf '{"name": "noisy", "algorithm": {"name": "centralized", "population": 6, "survivors": 3, "reeval": 2}, %s, "condition": {"noise": 0.1}, "budget": {"generations": 3}, "seed": 4}\n' \
  "$EPISODE" >"$WORK/noisy.json"
submit "$WORK/noisy.json"
wait_state "$JOB_ID" completed 120
[[ "$(json /progress/evaluations <<<"$BODY")" == 18 ]] || fail "noisy centralized evaluations: $BODY"
best=$(curl -s "$URL/v1/jobs/$JOB_ID/best")
[[ "$(json /reevaluation/seeds <<<"$best")" == 2 ]] || fail "noisy best without its re-evaluation: $best"
[[ "$(json /reevaluation/mean_m <<<"$best")" == "$(json /fitness_m <<<"$best")" ]] ||
  fail "noisy best not reported by its re-evaluated mean: $best"
[[ "$(json /progress/best_fitness_m <<<"$BODY")" == "$(json /fitness_m <<<"$best")" ]] ||
  fail "noisy progress best is not the re-evaluated mean"
stop_daemon
check_integrity
echo "PASS all_algorithms"
