#!/usr/bin/env bash
# Job life cycle through the API: pause, resume, cancel, extend, delete and their 409s in the wrong
# states; policy import (only cables, only genome), evaluation jobs (202 + Location) and trajectories.
source "$(dirname "$0")/common.sh"

cat >"$WORK/long.json" <<'EOF'
{"algorithm": {"name": "random", "samples": 4}, "episode": {"settle_s": 1, "duration_s": 2},
 "budget": {"generations": 1000}, "seed": 2}
EOF
cat >"$WORK/short.json" <<'EOF'
{"algorithm": {"name": "random", "samples": 4}, "episode": {"settle_s": 1, "duration_s": 2},
 "budget": {"generations": 2}, "seed": 3}
EOF

start_daemon --concurrent-jobs 1

# Pause a running job; a second pause is a 409; progress stands still while paused.
submit "$WORK/long.json"
LONG=$JOB_ID
wait_generation "$LONG" 1
req DELETE "/v1/jobs/$LONG"
expect_problem 409
req POST "/v1/jobs/$LONG/pause"
expect_status 200 pause
[[ "$(json /state <<<"$BODY")" == paused ]] || fail "pause: $BODY"
req POST "/v1/jobs/$LONG/pause"
expect_problem 409
req POST "/v1/jobs/$LONG/resume" -d ''
expect_status 200 resume
[[ "$(json /state <<<"$BODY")" == queued ]] || fail "resume: $BODY"
req POST "/v1/jobs/$LONG/resume"
expect_problem 409
wait_state "$LONG" running
req POST "/v1/jobs/$LONG/pause"
expect_status 200 "second pause"
# The runner leaves the job; its generation count then stays put.
for ((i = 0; i < 200; i++)); do
  curl -s "$URL/healthz" | grep -q '"active_jobs":0' && break
  sleep 0.02
done
BEFORE=$(curl -s "$URL/v1/jobs/$LONG" | json /progress/generation)
AFTER=$(curl -s "$URL/v1/jobs/$LONG" | json /progress/generation)
[[ "$BEFORE" == "$AFTER" ]] || fail "paused job progressed"

# Extend a paused job, then cancel it; cancelled jobs cannot be resumed, paused, cancelled or extended.
req POST "/v1/jobs/$LONG/extend" -d '{"generations": 5}'
expect_status 200 "extend paused"
[[ "$(json /spec/budget/generations <<<"$BODY")" == 1005 ]] || fail "extend paused: $BODY"
req POST "/v1/jobs/$LONG/extend" -d '{"generations": 0}'
expect_problem 422 generations
req POST "/v1/jobs/$LONG/extend" -d '{"generation": 5}'
expect_problem 422 generation
req POST "/v1/jobs/$LONG/cancel"
expect_status 200 cancel
[[ "$(json /state <<<"$BODY")" == cancelled ]] || fail "cancel: $BODY"
for verb in cancel pause resume; do
  req POST "/v1/jobs/$LONG/$verb"
  expect_problem 409
done
req POST "/v1/jobs/$LONG/extend" -d '{"generations": 5}'
expect_problem 409

# Cancel a queued job (one slot: the short job waits behind a running one).
submit "$WORK/long.json"
BLOCKER=$JOB_ID
wait_state "$BLOCKER" running
submit "$WORK/short.json"
QUEUED=$JOB_ID
req POST "/v1/jobs/$QUEUED/cancel"
expect_status 200 "cancel queued"
req POST "/v1/jobs/$BLOCKER/cancel"
expect_status 200 "cancel blocker"

# Extend a completed job: it is queued again and runs the extra generations.
submit "$WORK/short.json"
SHORT=$JOB_ID
wait_state "$SHORT" completed
req POST "/v1/jobs/$SHORT/extend" -d '{"generations": 2}'
expect_status 200 "extend completed"
[[ "$(json /state <<<"$BODY")" == queued ]] || fail "extend completed -> queued: $BODY"
wait_state "$SHORT" completed
[[ "$(json /progress/generation <<<"$BODY")" == 4 ]] || fail "extended job ran to $(json /progress/generation <<<"$BODY")"
# The first two generations are those of the unextended run (same seeds).
[[ "$(curl -s "$URL/v1/jobs/$SHORT/history" | json --length /history)" == 4 ]] || fail "extended history"

# Extend an NLopt job whose evaluations budget cut its last generation short (7 = 5 + 2): the extension
# goes on with generation 3, never a second generation 2.
cat >"$WORK/nlopt.json" <<'EOF'
{"algorithm": {"name": "nlopt", "nlopt_algorithm": "LN_SBPLX", "samples": 5},
 "episode": {"settle_s": 0.1, "duration_s": 0.2, "dt_s": 0.01}, "budget": {"evaluations": 7}, "seed": 4}
EOF
submit "$WORK/nlopt.json"
CUT=$JOB_ID
wait_state "$CUT" completed
req POST "/v1/jobs/$CUT/extend" -d '{"evaluations": 6}'
expect_status 200 "extend nlopt after a cut"
wait_state "$CUT" completed
[[ "$(json /progress/evaluations <<<"$BODY")" == 13 ]] || fail "nlopt extended to $(json /progress/evaluations <<<"$BODY")"
[[ "$(curl -s "$URL/v1/jobs/$CUT/history" | json /history/2/generation)" == 3 ]] || fail "nlopt extended history"

# Delete: not-running jobs go; a second delete is 404 and so is every read.
req DELETE "/v1/jobs/$LONG"
expect_status 200 delete
req DELETE "/v1/jobs/$LONG"
expect_problem 404
req GET "/v1/jobs/$LONG"
expect_problem 404
req GET "/v1/jobs/$LONG/history"
expect_problem 404

# Evaluation job of the best policy: 202 + Location; deterministic condition, so every seed gives the
# stored fitness.
req GET "/v1/jobs/$SHORT/best"
POLICY=$(json /id <<<"$BODY")
FITNESS=$(json /fitness_m <<<"$BODY")
echo "$BODY" >"$WORK/best.json"
curl -s -D "$WORK/headers" -o "$WORK/eval.json" -d '{"seeds": [1, 2, 3]}' "$URL/v1/policies/$POLICY/evaluate"
grep -q '^HTTP/1.1 202' "$WORK/headers" || fail "evaluate: $(cat "$WORK/headers")"
LOCATION=$(sed -n 's/^Location: \(.*\)\r$/\1/p' "$WORK/headers")
EVAL_ID=$(json /id <"$WORK/eval.json")
[[ "$LOCATION" == "/v1/jobs/$EVAL_ID" ]] || fail "Location $LOCATION"
wait_state "$EVAL_ID" completed
for i in 0 1 2; do
  [[ "$(json "/results/$i/distance_m" <<<"$BODY")" == "$FITNESS" ]] || fail "evaluation $i: $BODY"
done
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [-1], "episode": {"dt_s": -1}}'
expect_problem 422 "seeds\[0\]"
grep -q '"field":"episode.dt_s"' <<<"$BODY" || fail "evaluate names episode.dt_s: $BODY"

# Import: only the genome (the cables are derived), only the cables (kept exactly as given: a genome
# derived from them is kept only when it gives them back bit for bit, since evaluation prefers it).
GENOME=$(json /genome <"$WORK/best.json")
CABLES=$(json /cables <"$WORK/best.json")
req POST /v1/policies -d "{\"genome\": $GENOME}"
expect_status 201 "import genome"
[[ "$(json --length /cables <<<"$BODY")" == 24 ]] || fail "import genome derives cables: $BODY"
IMPORTED=$(json /id <<<"$BODY")
req POST /v1/policies -d "{\"cables\": $CABLES, \"episode\": {\"settle_s\": 1, \"duration_s\": 2}}"
expect_status 201 "import cables"
[[ "$(json /cables <<<"$BODY")" == "$CABLES" ]] || fail "import cables keeps them exactly: $BODY"
if json /genome <<<"$BODY" >/dev/null 2>&1; then
  [[ "$(json --length /genome <<<"$BODY")" == 96 ]] || fail "import cables derives a 96-gene genome: $BODY"
fi
CABLES_ID=$(json /id <<<"$BODY")
req POST /v1/policies -d '{"genome": [0.5]}'
expect_problem 422
req GET "/v1/policies/$IMPORTED"
expect_status 200 "get imported"

# Trajectory of the imported policy: frames from the drop to the end of control at 10 fps.
req GET "/v1/policies/$CABLES_ID/trajectory?fps=10"
expect_status 200 trajectory
FRAMES=$(json --length /frames <<<"$BODY")
# (1 s settle + 2 s control) x 10 fps = 30 frames, give or take the two ends.
((FRAMES >= 29 && FRAMES <= 31)) || fail "trajectory frames: $FRAMES"
[[ "$(json --length /frames/0/nodes <<<"$BODY")" == 12 ]] || fail "trajectory nodes"
req GET "/v1/policies/$CABLES_ID/trajectory?fps=0"
expect_problem 422 fps

stop_daemon
check_integrity
echo "PASS lifecycle"
