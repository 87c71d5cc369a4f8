#!/usr/bin/env bash
# Robustness evaluation and replay data (issue 9), on the real daemon with curl, jq and the CLI: a sweep
# over 3 noise levels and 2 broken cables on 2 seeds (short episodes) gives per level a summary that
# agrees with its per-seed rows; its noise-0 level equals a plain evaluation of the same seeds bit for
# bit, `count` gives the same seeds, and the results are the same with 1 and 2 evaluation threads; the
# CSV has one row per level and seed. The trajectory has the §12 keys, fps x time + 1 frames, and its
# CSV the documented columns; bad query fields are 422s naming them. A sweep killed with -9 completes
# after a restart with the results of an uninterrupted run.
source "$(dirname "$0")/common.sh"

EPISODE='{"settle_s": 1, "duration_s": 3}'
BASE='{"start_jitter_m": 0.05}'  # seeds then differ, so that the comparisons below mean something
SWEEP_REQUEST='{"seeds": [1, 2], "episode": '$EPISODE', "condition": '$BASE',
                "sweep": {"noise": [0, 0.1, 0.5], "broken_cable": [3, 7]}}'

# evaluate BODY: an evaluation job of $POLICY, run to completion; sets EVAL_ID and BODY (the job).
evaluate() {
  req POST "/v1/policies/$POLICY/evaluate" -d "$1"
  expect_status 202 "evaluate $1"
  EVAL_ID=$(json /id <<<"$BODY")
  wait_state "$EVAL_ID" completed
}

# cli ARGS...: runs the CLI against the daemon; sets OUT, ERR and RC.
cli() {
  RC=0
  "$TENSEGRITY" "$@" --url "$URL" >"$WORK/out" 2>"$WORK/err" || RC=$?
  OUT=$(cat "$WORK/out")
  ERR=$(cat "$WORK/err")
}

start_daemon
req POST /v1/policies -d @"$(dirname "$0")/../fixtures/handcoded_policy.json"
expect_status 201 "import the hand-coded policy"
POLICY=$(json /id <<<"$BODY")

# ---- the sweep and its summaries -------------------------------------------------------------------
evaluate "$SWEEP_REQUEST"
SWEEP_ID=$EVAL_ID
SWEEP=$BODY
jq -e '(.levels | length) == 5 and (.results | length) == 10' <<<"$SWEEP" >/dev/null ||
  fail "sweep: 5 levels x 2 seeds expected: $SWEEP"
jq -e '[.levels[] | .field] == ["noise", "noise", "noise", "broken_cable", "broken_cable"] and
       [.levels[] | .value] == [0, 0.1, 0.5, 3, 7] and
       .levels[1].condition.noise == 0.1 and .levels[1].condition.broken_cables == [] and
       .levels[3].condition.broken_cables == [3] and .levels[4].condition.broken_cables == [7] and
       .levels[4].condition.noise == 0 and (.levels | all(.condition.start_jitter_m == 0.05))' \
  <<<"$SWEEP" >/dev/null || fail "sweep levels are not the base condition with one field changed: $(jq -c .levels <<<"$SWEEP")"
# Each level's summary, recomputed from its per-seed rows.
jq -e 'def abs: if . < 0 then -. else . end;
  . as $job | all(range(0; 5); . as $k |
    [$job.results[] | select(.level == $k)] as $rows | $job.levels[$k] as $level |
    ($rows | length) == 2 and $level.runs == 2 and $level.seeds == 2 and ($rows | map(.seed)) == [1, 2] and
    ($rows | all(.condition == $level.condition)) and
    ((($rows | map(.distance_m) | add / length) - $level.distance_m.mean) | abs) <= 1e-12 * (1 + ($level.distance_m.mean | abs)) and
    $level.distance_m.n == 2 and $level.distance_m.min == ($rows | map(.distance_m) | min) and
    $level.distance_m.max == ($rows | map(.distance_m) | max) and
    $level.distance_m.ci95_low <= $level.distance_m.mean and $level.distance_m.mean <= $level.distance_m.ci95_high and
    ((($rows | map(.rotation_rad) | add / length) - $level.rotation_rad_mean) | abs) <= 1e-12 * (1 + ($level.rotation_rad_mean | abs)) and
    $level.peak_tension_N_max == ($rows | map(.peak_tension_N) | max) and
    $level.peak_motor_speed_m_s_max == ($rows | map(.peak_motor_speed_m_s) | max))' \
  <<<"$SWEEP" >/dev/null || fail "per-level summaries disagree with the per-seed rows: $(jq -c .levels <<<"$SWEEP")"
jq -e '.results[0].distance_m != .results[1].distance_m' <<<"$SWEEP" >/dev/null ||
  fail "the two seeds gave the same distance under start jitter"

# The noise-0 level is a plain evaluation of the same seeds, bit for bit; count 2 from seed 1 is seeds 1, 2.
evaluate '{"seeds": [1, 2], "episode": '"$EPISODE"', "condition": '"$BASE"'}'
PLAIN=$BODY
jq -e '(.levels | length) == 1 and .levels[0].field == null and .levels[0].runs == 2' <<<"$PLAIN" >/dev/null ||
  fail "plain evaluation levels: $(jq -c .levels <<<"$PLAIN")"
LEVEL0=$(jq -c '[.results[] | select(.level == 0)]' <<<"$SWEEP")
[[ "$(jq -c .results <<<"$PLAIN")" == "$LEVEL0" ]] ||
  fail "noise 0 level differs from the plain evaluation:"$'\n'"$(jq -c .results <<<"$PLAIN")"$'\n'"$LEVEL0"
[[ "$(json /results/0/distance_m <<<"$PLAIN")" == "$(json /results/0/distance_m <<<"$SWEEP")" ]] ||
  fail "noise 0 distance is not bit-identical"
cli evaluate "$POLICY" --count 2 --seed 1 --condition "$BASE" --episode "$EPISODE" --wait --json
((RC == 0)) || fail "evaluate --count --wait: rc $RC: $ERR"
[[ "$(jq -c .results <<<"$OUT")" == "$(jq -c .results <<<"$PLAIN")" ]] || fail "count 2 from seed 1 differs from seeds [1, 2]"
[[ "$(jq -c .spec.seeds <<<"$OUT")" == "[1,2]" ]] || fail "count seeds: $(jq -c .spec <<<"$OUT")"

# The CSV: a header, then one row per level and seed, with the JSON's numbers.
curl -sf "$URL/v1/jobs/$SWEEP_ID?format=csv" >"$WORK/sweep.csv" || fail "GET ?format=csv"
HEADER="level,field,value,seed,distance_m,path_length_m,rotation_rad,face_changes,rod_axial_spin_rad_s,airborne_fraction,energy_J,peak_tension_N,peak_motor_speed_m_s,stretch_blocked_fraction,speed_capped_fraction,acceleration_capped_fraction,froude_number,rotation_rate_rpm,obstacles_touched,noise_rest_length_dev_rel,goal_heading_rad,heading_displacement_m,target_progress_m,fitness_m,stable"
[[ "$(head -n 1 "$WORK/sweep.csv")" == "$HEADER" ]] || fail "CSV header: $(head -n 1 "$WORK/sweep.csv")"
(($(wc -l <"$WORK/sweep.csv") == 11)) || fail "CSV rows: $(cat "$WORK/sweep.csv")"
[[ "$(sed -n 2p "$WORK/sweep.csv" | cut -d, -f1-4)" == "0,noise,0,1" ]] || fail "CSV row 1: $(sed -n 2p "$WORK/sweep.csv")"
[[ "$(sed -n 11p "$WORK/sweep.csv" | cut -d, -f1-4)" == "4,broken_cable,7,2" ]] || fail "CSV row 10: $(sed -n 11p "$WORK/sweep.csv")"
for row in 0 5 9; do
  csv_distance=$(sed -n "$((row + 2))p" "$WORK/sweep.csv" | cut -d, -f5)
  jq -e --argjson d "$csv_distance" ".results[$row].distance_m == \$d" <<<"$SWEEP" >/dev/null ||
    fail "CSV distance of row $row ($csv_distance) is not the JSON's"
done
req GET "/v1/jobs/$SWEEP_ID?format=xml"
expect_problem 422 format

# The CLI: a table per level, and its errors.
cli evaluate "$POLICY" --seeds 1,2 --condition "$BASE" --episode "$EPISODE" --sweep noise=0,0.1,0.5 \
  --sweep broken_cable=3,7 --wait
((RC == 0)) || fail "evaluate --sweep --wait: rc $RC: $ERR"
grep -q 'mean_m' <<<"$OUT" && grep -q 'noise=0.1 ' <<<"$OUT" && grep -q 'broken_cable=7 ' <<<"$OUT" ||
  fail "evaluate --wait table: $OUT"
cli evaluate "$POLICY" --sweep noise=0,-1 --episode "$EPISODE"
((RC == 1)) || fail "evaluate with a bad sweep level: rc $RC"
grep -q 'sweep.noise\[1\]' <<<"$ERR" || fail "bad sweep level not named: $ERR"
cli evaluate "$POLICY" --sweep noise
((RC == 2)) || fail "evaluate --sweep without values: rc $RC"
cli evaluate "$POLICY" --seeds 1 --count 2
((RC == 2)) || fail "evaluate --seeds with --count: rc $RC"
req POST "/v1/policies/$POLICY/evaluate" -d '{"count": 1000, "sweep": {"broken_cable": "each"}}'
expect_problem 422 sweep

# ---- the motor's acceleration limit (condition.max_acceleration_m_s2) ------------------------------
# From rest, a motor limited to a reaches at most a t in time t: in a 1 s episode at a = 2 m/s^2 no rest
# length moves faster than 2 m/s, where the unlimited motor runs the fixture at about its 5 m/s cap (both
# without the control ramp, so that the motors start from the settle rest length at once).
evaluate '{"seeds": [1], "episode": {"settle_s": 1, "duration_s": 1, "ramp_s": 0}, "condition": {"max_acceleration_m_s2": 2}}'
jq -e '.results[0].condition.max_acceleration_m_s2 == 2 and .results[0].peak_motor_speed_m_s <= 2 * (1 + 1e-9) and
       .results[0].peak_motor_speed_m_s > 1' <<<"$BODY" >/dev/null ||
  fail "acceleration-limited evaluation: $(jq -c '.results[0] | {condition, peak_motor_speed_m_s}' <<<"$BODY")"
evaluate '{"seeds": [1], "episode": {"settle_s": 1, "duration_s": 1, "ramp_s": 0}}'
jq -e '.results[0].condition.max_acceleration_m_s2 == null and .results[0].peak_motor_speed_m_s > 4' <<<"$BODY" >/dev/null ||
  fail "unlimited evaluation: $(jq -c '.results[0] | {condition, peak_motor_speed_m_s}' <<<"$BODY")"
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1], "condition": {"max_acceleration_m_s2": 0}}'
expect_problem 422 condition.max_acceleration_m_s2
echo "ok: the acceleration limit bounds the motor's speed through the daemon"

# ---- a ground slope (condition.slope_deg) --------------------------------------------------------------
# The stored policy (the fixture) on a 25-degree slope rising toward +x: it ends far downhill (the ball
# tips off any face past about 20 degrees); on one of 0 degrees it gives the flat ground's numbers. A
# slope past 60 degrees is refused, naming the field; the CLI evaluates on a slope locally.
evaluate '{"seeds": [1], "episode": {"settle_s": 1, "duration_s": 6}, "condition": {"slope_deg": 25}}'
jq -e '.results[0].condition.slope_deg == 25 and .results[0].final_com_m[0] < -5' <<<"$BODY" >/dev/null ||
  fail "25-degree slope: $(jq -c '.results[0] | {condition, final_com_m, distance_m}' <<<"$BODY")"
evaluate '{"seeds": [1], "episode": {"settle_s": 1, "duration_s": 2}, "condition": {"slope_deg": 0, "slope_direction_rad": 1}}'
FLAT_SLOPE=$(jq -c '.results[0].distance_m' <<<"$BODY")
evaluate '{"seeds": [1], "episode": {"settle_s": 1, "duration_s": 2}}'
[[ $(jq -c '.results[0].distance_m' <<<"$BODY") == "$FLAT_SLOPE" ]] || fail "a 0-degree slope is not the flat ground"
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1], "condition": {"slope_deg": 61}}'
expect_problem 422 condition.slope_deg
# Swept: one level per slope, after the other fields' levels.
evaluate '{"seeds": [1], "episode": {"settle_s": 1, "duration_s": 6}, "sweep": {"noise": [0], "slope_deg": [0, 25]}}'
jq -e '(.levels | length) == 3 and .levels[1].field == "slope_deg" and .levels[2].value == 25 and
       .levels[2].condition.slope_deg == 25 and .levels[0].field == "noise" and
       ([.results[] | select(.level == 2)][0].final_com_m[0] < -5)' <<<"$BODY" >/dev/null ||
  fail "slope sweep: $(jq -c '[.levels[] | {field, value}]' <<<"$BODY")"
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1], "sweep": {"slope_deg": [70]}}'
expect_problem 422 'sweep.slope_deg\[0\]'
req GET "/v1/policies/$POLICY"
echo "$BODY" >"$WORK/slope_policy.json"
"$TENSEGRITY" eval --policy "$WORK/slope_policy.json" --condition '{"slope_deg": 25}' \
  --episode '{"settle_s": 1, "duration_s": 6}' >"$WORK/slope_eval.json" || fail "tensegrity eval on a slope"
jq -e '.final_com_m[0] < -5' "$WORK/slope_eval.json" >/dev/null || fail "CLI eval on a slope: $(cat "$WORK/slope_eval.json")"
echo "ok: a ground slope through the daemon and the CLI"

# ---- the trajectory ------------------------------------------------------------------------------
EPISODE_Q=$(jq -rn --arg e "$EPISODE" '$e | @uri')
req GET "/v1/policies/$POLICY/trajectory?fps=10&episode=$EPISODE_Q&condition=obstacles"
expect_status 200 trajectory
echo "$BODY" >"$WORK/trajectory.json"
jq -e '(keys == ["fps", "frames", "layout", "obstacles", "terrain"]) and .terrain == null and
       (.layout | keys == ["cables", "payload_cables", "payload_radius_m", "rod_radius_m", "rods"]) and
       (.layout.rods | length) == 6 and (.layout.cables | length) == 24 and (.layout.payload_cables | length) == 8 and
       (.obstacles | length) > 0 and (.obstacles[0] | keys == ["center_m", "radius_m"]) and
       (.frames | length) == 41 and .frames[0].t_s == 0 and
       (.frames[-1].t_s - 4 | if . < 0 then -. else . end) < 1e-6 and
       (.frames | all((keys == ["nodes", "payload", "rest_lengths_m", "sensors", "t_s", "tensions_N"]) and
                      (.nodes | length) == 12 and (.payload | length) == 3 and
                      (.rest_lengths_m | length) == 24 and (.tensions_N | length) == 24))' \
  "$WORK/trajectory.json" >/dev/null ||
  fail "trajectory keys or frame count (fps 10 x 4 s + 1 = 41): $(jq -c '{fps, n: (.frames | length), first: .frames[0].t_s, last: .frames[-1].t_s, layout: (.layout | keys)}' "$WORK/trajectory.json")"
curl -sf "$URL/v1/policies/$POLICY/trajectory?fps=10&episode=$EPISODE_Q&condition=obstacles&format=csv" \
  >"$WORK/trajectory.csv" || fail "trajectory CSV"
(($(wc -l <"$WORK/trajectory.csv") == 42)) || fail "trajectory CSV rows: $(wc -l <"$WORK/trajectory.csv")"
COLUMNS_CSV=$(head -n 1 "$WORK/trajectory.csv")
# t_s, 12 nodes x 3, the payload, rest lengths and tensions; then the sensor reading: its time, 12 contacts,
# 24 lengths, 24 tensions, 9 orientation entries, 3 rates, 3 specific forces and the base face.
(($(tr ',' '\n' <<<"$COLUMNS_CSV" | wc -l) == 1 + 36 + 3 + 24 + 24 + 1 + 12 + 24 + 24 + 9 + 3 + 3 + 1)) ||
  fail "trajectory CSV columns: $COLUMNS_CSV"
[[ "$COLUMNS_CSV" == t_s,node0_x_m,node0_y_m,node0_z_m,node1_x_m,*,node11_z_m,payload_x_m,payload_y_m,payload_z_m,rest_length0_m,*,rest_length23_m,tension0_N,*,tension23_N,sensed_t_s,contact0,*,contact11,sensed_length0_m,*,sensed_tension23_N,orientation00,*,orientation22,rate_x_rad_s,rate_y_rad_s,rate_z_rad_s,specific_force_x_m_s2,specific_force_y_m_s2,specific_force_z_m_s2,base_face ]] ||
  fail "trajectory CSV header: $COLUMNS_CSV"
csv_x=$(sed -n 42p "$WORK/trajectory.csv" | cut -d, -f2)
jq -e --argjson x "$csv_x" '.frames[-1].nodes[0][0] == $x' "$WORK/trajectory.json" >/dev/null ||
  fail "trajectory CSV node0_x_m of the last frame ($csv_x) is not the JSON's"
cli trajectory --id "$POLICY" --fps 10 --episode "$EPISODE" --condition obstacles --csv
((RC == 0)) || fail "trajectory --id --csv: rc $RC: $ERR"
[[ "$OUT" == "$(cat "$WORK/trajectory.csv")" ]] || fail "CLI trajectory CSV differs from the daemon's"
for bad in "fps=0:fps" "condition=%7B%22noise%22%3A-1%7D:condition.noise" \
  "episode=%7B%22dt_s%22%3A1%7D:episode.dt_s" "format=xml:format" "condition=windy:condition"; do
  req GET "/v1/policies/$POLICY/trajectory?${bad%%:*}"
  expect_problem 422 "${bad##*:}"
done

# ---- the same results with one evaluation thread ---------------------------------------------------
stop_daemon
DAEMON_THREADS=1 start_daemon
evaluate "$SWEEP_REQUEST"
[[ "$(jq -c '{results, levels}' <<<"$BODY")" == "$(jq -c '{results, levels}' <<<"$SWEEP")" ]] ||
  fail "the sweep differs between --threads 1 and --threads 2"

# ---- kill -9 during a sweep: it completes after a restart with the same results --------------------
LONG_REQUEST='{"count": 4, "seed": 10, "episode": {"settle_s": 1, "duration_s": 10},
               "sweep": {"noise": [0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0]}}'
evaluate "$LONG_REQUEST"
REFERENCE=$(jq -c '{results, levels}' <<<"$BODY")
stop_daemon
start_daemon
req POST "/v1/policies/$POLICY/evaluate" -d "$LONG_REQUEST"
expect_status 202 "the sweep to kill"
KILL_ID=$(json /id <<<"$BODY")
done_before=0
for ((i = 0; i < 2000; i++)); do
  done_before=$(curl -s "$URL/v1/jobs/$KILL_ID" | jq '.results | length')
  ((done_before >= 2)) && break
  sleep 0.02
done
((done_before >= 2 && done_before < 32)) || fail "no kill point: $done_before of 32 episodes done"
kill9_daemon
start_daemon
req GET "/v1/jobs/$KILL_ID"
(($(jq '.results | length' <<<"$BODY") >= done_before)) || fail "results lost by kill -9: $BODY"
wait_state "$KILL_ID" completed
[[ "$(jq -c '{results, levels}' <<<"$BODY")" == "$REFERENCE" ]] || fail "the sweep resumed after kill -9 differs"

# ---- robot presets (docs/model.md, "Robot presets") --------------------------------------------------
# A job on the superball preset with one field overridden stores the preset's name and every resolved
# value with the job and its best; after a restart, evaluating the best on its test's seeds and condition
# gives the stored test's distances bit for bit.
PRESET_SPEC='{"algorithm": {"name": "random", "samples": 2}, "budget": {"generations": 1}, "seed": 3,
              "robot": {"preset": "superball", "stiffness_N_per_m": 700},
              "condition": {"max_speed_m_s": 0.26}, "episode": {"settle_s": 1, "duration_s": 2},
              "test": {"seeds": 3}}'
req POST /v1/jobs -d "$PRESET_SPEC"
expect_status 201 "a superball job"
PRESET_JOB=$(json /id <<<"$BODY")
wait_state "$PRESET_JOB" completed
jq -e '.spec.robot | .preset == "superball" and .rod_length_m == 1.684 and .rod_mass_kg == 3.5 and
       .stiffness_N_per_m == 700 and .damping_N_s_per_m == 200 and .rod_inertia == "solid_cylinder"' \
  <<<"$BODY" >/dev/null || fail "the superball job's stored robot: $(jq -c .spec.robot <<<"$BODY")"
JOB_ROBOT=$(jq -c .spec.robot <<<"$BODY")
req GET "/v1/jobs/$PRESET_JOB/best"
expect_status 200 "the superball job's best"
[[ "$(jq -c .robot <<<"$BODY")" == "$JOB_ROBOT" ]] || fail "the best's robot is not the job's: $BODY"
PRESET_POLICY=$(json /id <<<"$BODY")
PRESET_TEST=$(jq -c .test <<<"$BODY")
# (python3, not jq: the test's 64-bit seeds are beyond the doubles jq 1.6 keeps them in)
TEST_REQUEST=$(python3 -c 'import json, sys; p = json.load(sys.stdin); t = p["test"]
print(json.dumps({"seeds": t["episode_seeds"], "condition": dict(p["condition"], start_jitter_m=t["perturbation"]["start_jitter_m"])}))' <<<"$BODY")
stop_daemon
start_daemon
req POST "/v1/policies/$PRESET_POLICY/evaluate" -d "$TEST_REQUEST"
expect_status 202 "re-evaluate the superball best"
wait_state "$(json /id <<<"$BODY")" completed
[[ "$(jq -c '[.results[].distance_m]' <<<"$BODY")" == "$(jq -c .distances_m <<<"$PRESET_TEST")" ]] ||
  fail "the superball best re-evaluated after a restart differs from its test: $(jq -c '[.results[].distance_m]' <<<"$BODY") vs $PRESET_TEST"
jq -e '.results | all(.froude_number >= 0 and .rotation_rate_rpm >= 0)' <<<"$BODY" >/dev/null ||
  fail "evaluations carry no Froude number or rotation rate: $BODY"
# An unknown preset is a 422 naming the field.
req POST /v1/jobs -d '{"algorithm": {"name": "random"}, "robot": {"preset": "tensegrity9000"}}'
expect_problem 422 robot.preset
echo "ok: a preset job stores its resolved robot and re-evaluates bit for bit after a restart"
stop_daemon
echo "e2e_robustness: ok (killed at $done_before of 32 episodes)"
