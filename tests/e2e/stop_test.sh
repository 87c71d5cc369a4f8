#!/usr/bin/env bash
# Stopping mid-episode (DESIGN.md §10, issue 7): a stop token reaches the simulation loop, so SIGTERM
# while a trajectory or an evaluation runs stops the daemon within 2 s, cancelling an evaluation job frees
# both pool threads at once, and DELETE of a job just cancelled succeeds (no 409 "running") within 1 s.
# Prints the measured latencies.
source "$(dirname "$0")/common.sh"

now() { date +%s.%N; }
# elapsed_ms START: milliseconds since START (a `now` value).
elapsed_ms() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%d", (b - a) * 1000 }'; }

# An episode of 1 + 1000 s (about 11 s of CPU): long enough to be caught in the middle.
LONG_EPISODE='{"settle_s": 1, "duration_s": 1000}'
ENCODED_EPISODE='%7B%22settle_s%22%3A1%2C%22duration_s%22%3A1000%7D'

# sigterm_within MS WHAT: SIGTERM now; the daemon must have exited within MS milliseconds.
sigterm_within() {
  local limit=$1 what=$2 start i
  start=$(now)
  kill -TERM "$DAEMON_PID"
  for ((i = 0; i < 400; i++)); do
    kill -0 "$DAEMON_PID" 2>/dev/null || break
    sleep 0.01
  done
  local ms
  ms=$(elapsed_ms "$start")
  kill -0 "$DAEMON_PID" 2>/dev/null && fail "$what: tensegrityd still running ${ms} ms after SIGTERM"
  wait "$DAEMON_PID" 2>/dev/null || true
  echo "$what: stopped ${ms} ms after SIGTERM"
  ((ms < limit)) || fail "$what: SIGTERM took ${ms} ms (limit ${limit} ms)"
}

# wait_idle TIMEOUT_S: until /healthz shows no active job; sets IDLE_MS.
wait_idle() {
  local start i
  start=$(now)
  for ((i = 0; i < $1 * 100; i++)); do
    curl -s "$URL/healthz" | grep -q '"active_jobs":0' && { IDLE_MS=$(elapsed_ms "$start"); return 0; }
    sleep 0.01
  done
  fail "the runner still works $1 s later"
}

# idle_after ID VERB WHAT: POST /v1/jobs/ID/VERB; the runner must be idle within 1 s of it.
idle_after() {
  req POST "/v1/jobs/$1/$2"
  expect_status 200 "$3"
  wait_idle 10
  echo "$3: runner idle ${IDLE_MS} ms after the request"
  ((IDLE_MS < 1000)) || fail "$3 took ${IDLE_MS} ms to free the runner"
}

start_daemon
req POST /v1/policies -d @../fixtures/handcoded_policy.json
expect_status 201 "import policy"
POLICY=$(json /id <<<"$BODY")

# 1. SIGTERM while a trajectory is being simulated (it runs on the evaluation pool with the shutdown
#    token; it used to run to its end on the HTTP thread: 38 s).
curl -s -o "$WORK/trajectory.json" "$URL/v1/policies/$POLICY/trajectory?fps=1&episode=$ENCODED_EPISODE" &
CURL_PID=$!
sleep 0.5
kill -0 "$CURL_PID" 2>/dev/null || fail "the trajectory request ended before SIGTERM"
sigterm_within 2000 "trajectory"
wait "$CURL_PID" || true

# 2. SIGTERM while an evaluation job runs on both pool threads.
start_daemon
req POST "/v1/policies/$POLICY/evaluate" -d "{\"seeds\": [1, 2], \"episode\": $LONG_EPISODE}"
expect_status 202 "evaluate"
EVAL=$(json /id <<<"$BODY")
wait_state "$EVAL" running
sleep 0.5
sigterm_within 2000 "evaluation job"
check_integrity

# 3. Cancel the evaluation job (resumed at start-up): both pool threads are free within 1 s, and a
#    1-generation job then runs at once.
start_daemon
wait_state "$EVAL" running
sleep 0.5
START=$(now)
idle_after "$EVAL" cancel "cancel of a running evaluation job"
req GET "/v1/jobs/$EVAL"
[[ "$(json --length /results <<<"$BODY")" == 0 ]] || fail "a stopped evaluation was stored: $BODY"
START=$(now)
req POST /v1/jobs -d '{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 1, "duration_s": 1},
  "budget": {"generations": 1}}'
expect_status 201 "submit after cancel"
NEXT=$(json /id <<<"$BODY")
wait_state "$NEXT" completed 30
NEXT_MS=$(elapsed_ms "$START")
echo "1-generation job after the cancel: completed in ${NEXT_MS} ms"
((NEXT_MS < 10000)) || fail "the next job waited ${NEXT_MS} ms for the pool"

# start_long_job: submits an optimisation job of long episodes and waits until it is mid-episode; sets
# JOB_ID and START (the time after the wait).
start_long_job() {
  req POST /v1/jobs -d "{\"algorithm\": {\"name\": \"random\", \"samples\": 2}, \"episode\": $LONG_EPISODE,
    \"budget\": {\"generations\": 5}}"
  expect_status 201 "submit long"
  JOB_ID=$(json /id <<<"$BODY")
  wait_state "$JOB_ID" running
  sleep 0.5
  START=$(now)
}

# 4. DELETE at once after cancelling a running optimisation job: never 409 for a job shown cancelled.
start_long_job
LONG=$JOB_ID
req POST "/v1/jobs/$LONG/cancel"
expect_status 200 "cancel long"
req DELETE "/v1/jobs/$LONG"
expect_status 200 "delete just-cancelled job"
DELETE_MS=$(elapsed_ms "$START")
echo "cancel + delete of a running job: ${DELETE_MS} ms"
((DELETE_MS < 1000)) || fail "cancel + delete took ${DELETE_MS} ms"
req GET "/v1/jobs/$LONG"
expect_problem 404

# 5. Pause mid-episode: the runner leaves within 1 s, and a resumed job is not corrupted.
start_long_job
PAUSED=$JOB_ID
idle_after "$PAUSED" pause "pause of a running optimisation job"
req GET "/v1/jobs/$PAUSED"
[[ "$(json /progress/generation <<<"$BODY")" == 0 ]] || fail "a stopped generation was committed: $BODY"
stop_daemon
echo "stop: ok"
