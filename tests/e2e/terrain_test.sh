#!/usr/bin/env bash
# Rough terrain (condition.terrain, docs/model.md "Terrain") on the real daemon with curl, jq and the CLI:
# a job trained on terrain without a layout_seed is stochastic (its best is re-evaluated) and completes;
# an evaluation sweeps the terrain's RMS height, one level per amplitude over the base condition; the
# trajectory carries the terrain's waves, from which the drop's lowest cap is drop_height_m above the
# terrain under it; bad terrain fields are 422s naming them.
source "$(dirname "$0")/common.sh"

EPISODE='{"settle_s": 1, "duration_s": 2}'
TERRAIN='{"amplitude_m": 0.3, "wavelength_m": 6, "extent_m": 40}'

evaluate() {
  req POST "/v1/policies/$POLICY/evaluate" -d "$1"
  expect_status 202 "evaluate $1"
  EVAL_ID=$(json /id <<<"$BODY")
  wait_state "$EVAL_ID" completed
}

start_daemon
req POST /v1/policies -d @"$(dirname "$0")/../fixtures/handcoded_policy.json"
expect_status 201 "import the hand-coded policy"
POLICY=$(json /id <<<"$BODY")

# ---- a job on terrain ----------------------------------------------------------------------------------
printf '{"name": "terrain", "algorithm": {"name": "centralized", "population": 4, "survivors": 2, "reeval": 2}, "episode": {"settle_s": 0.5, "duration_s": 1}, "condition": {"terrain": %s}, "budget": {"generations": 2}, "seed": 3}\n' \
  "$TERRAIN" >"$WORK/terrain_job.json"
submit "$WORK/terrain_job.json"
wait_state "$JOB_ID" completed 180
req GET "/v1/jobs/$JOB_ID"
jq -e '.spec.condition.terrain.amplitude_m == 0.3 and .spec.condition.terrain.layout_seed == null' <<<"$BODY" >/dev/null ||
  fail "the job's spec lost its terrain: $(jq -c .spec.condition <<<"$BODY")"
best=$(curl -sf "$URL/v1/jobs/$JOB_ID/best") || fail "GET best"
jq -e '.condition.terrain.wavelength_m == 6 and .reevaluation.seeds == 2' <<<"$best" >/dev/null ||
  fail "terrain drawn from each seed is stochastic: the best should be re-evaluated on 2 seeds: $best"
echo "ok: a job on terrain completes, its best re-evaluated"

# ---- a sweep over the terrain's RMS height --------------------------------------------------------------
evaluate '{"seeds": [1, 2], "episode": '"$EPISODE"', "condition": {"terrain": '"$TERRAIN"'}, "sweep": {"terrain": [0.1, 0.4]}}'
SWEEP=$BODY
jq -e '(.levels | length) == 2 and (.results | length) == 4 and
       [.levels[] | .field] == ["terrain", "terrain"] and [.levels[] | .value] == [0.1, 0.4] and
       .levels[0].condition.terrain.amplitude_m == 0.1 and .levels[1].condition.terrain.amplitude_m == 0.4 and
       (.levels | all(.condition.terrain.wavelength_m == 6 and .condition.terrain.extent_m == 40)) and
       (.results | all(.stable))' <<<"$SWEEP" >/dev/null ||
  fail "terrain sweep levels: $(jq -c '{levels, results: [.results[] | {level, seed, distance_m, stable}]}' <<<"$SWEEP")"
# Each seed draws its own terrain: the two seeds of a level differ.
jq -e '[.results[] | select(.level == 1) | .distance_m] | .[0] != .[1]' <<<"$SWEEP" >/dev/null ||
  fail "two seeds on terrain drawn from each seed gave the same distance"
# Over a flat base condition the sweep takes the default terrain; the CLI sweeps it too.
evaluate '{"seeds": [1], "episode": '"$EPISODE"', "sweep": {"terrain": [0.2]}}'
jq -e '.levels[0].condition.terrain.wavelength_m == 8 and .levels[0].condition.terrain.amplitude_m == 0.2' <<<"$BODY" >/dev/null ||
  fail "terrain sweep over flat ground: $(jq -c .levels <<<"$BODY")"
"$TENSEGRITY" evaluate "$POLICY" --seeds 1 --episode "$EPISODE" --sweep terrain=0.1,0.2 --wait --url "$URL" >"$WORK/cli_sweep" 2>"$WORK/cli_err" ||
  fail "tensegrity evaluate --sweep terrain: $(cat "$WORK/cli_err")"
grep -q 'terrain=0.2 ' "$WORK/cli_sweep" || fail "CLI sweep table: $(cat "$WORK/cli_sweep")"
echo "ok: an evaluation sweeps the terrain's RMS height"

# ---- the trajectory carries the terrain ---------------------------------------------------------------
CONDITION_Q=$(jq -rn --arg c '{"terrain": {"amplitude_m": 0.3, "layout_seed": 5, "extent_m": 40}}' '$c | @uri')
EPISODE_Q=$(jq -rn --arg e "$EPISODE" '$e | @uri')
req GET "/v1/policies/$POLICY/trajectory?fps=10&episode=$EPISODE_Q&condition=$CONDITION_Q"
expect_status 200 "trajectory on terrain"
echo "$BODY" >"$WORK/trajectory.json"
jq -e '(keys == ["fps", "frames", "layout", "obstacles", "terrain"]) and
       (.terrain | keys == ["cell_m", "extent_m", "peak_m", "samples_per_side", "waves"]) and
       (.terrain.waves | length) == 16 and .terrain.cell_m == 1 and .terrain.extent_m >= 40' \
  "$WORK/trajectory.json" >/dev/null || fail "trajectory terrain: $(jq -c .terrain "$WORK/trajectory.json")"
# The drop: min over nodes of z - rod_radius - h(x, y) is the robot's drop height (0.02 m), h from the
# trajectory's waves (jq's cos is the C library's, as the daemon's).
jq -e 'def abs: if . < 0 then -. else . end;
  .terrain as $t | .layout.rod_radius_m as $r |
  def h($x; $y): $t.peak_m * ([$t.waves[] | (.k_rad_per_m[0] * $x + .k_rad_per_m[1] * $y + .phase_rad) | cos] | add);
  ([.frames[0].nodes[] | .[2] - $r - h(.[0]; .[1])] | min) - 0.02 | abs < 1e-9' "$WORK/trajectory.json" >/dev/null ||
  fail "the drop is not drop_height_m above the terrain"
# Without terrain the key is null.
req GET "/v1/policies/$POLICY/trajectory?fps=10&episode=$EPISODE_Q"
jq -e '.terrain == null' <<<"$BODY" >/dev/null || fail "flat trajectory terrain: $(jq -c .terrain <<<"$BODY")"
echo "ok: the trajectory carries the terrain; the drop is drop_height_m above it"

# ---- bad input ----------------------------------------------------------------------------------------
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1], "condition": {"terrain": {"amplitude_m": -1}}}'
expect_problem 422 condition.terrain.amplitude_m
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1], "condition": {"terrain": {"wavelength_m": 1, "extent_m": 5000}}}'
expect_problem 422 condition.terrain.extent_m
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1], "sweep": {"terrain": [0.1, 9]}}'
expect_problem 422
grep -q 'terrain' <<<"$BODY" || fail "bad terrain sweep level not named: $BODY"
req POST /v1/jobs -d '{"condition": "terrain", "budget": {"generations": 1}, "episode": {"settle_s": 0.1, "duration_s": 0.1}, "algorithm": {"name": "centralized", "population": 2, "survivors": 1}}'
expect_status 201 "a job with the terrain shorthand"
echo "ok: bad terrain fields are 422s naming them"
stop_daemon
echo "PASS: terrain through the daemon"
