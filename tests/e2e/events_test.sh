#!/usr/bin/env bash
# GET /v1/events (docs/dashboard.md): a stream read with curl -N sees a tiny job's state changes and
# generation commits as server-sent events; the 17th stream at once is a 503 problem; with a token the
# stream takes ?access_token= (and no other route does); SIGTERM stops the daemon within 2 s with
# streams open.
source "$(dirname "$0")/common.sh"

TINY='{"name": "sse", "algorithm": {"name": "centralized", "population": 4, "survivors": 2},
       "budget": {"generations": 3}, "episode": {"settle_s": 0.1, "duration_s": 0.5}, "seed": 5}'

start_daemon
curl -sN "$URL/v1/events" >"$WORK/events" 2>/dev/null &
STREAM=$!
for ((i = 0; i < 600; i++)); do grep -q 'tensegrityd events' "$WORK/events" && break; sleep 0.05; done
grep -q '^retry: ' "$WORK/events" || fail "no stream preamble: $(cat "$WORK/events")"
req POST /v1/jobs -d "$TINY"
expect_status 201 "submit"
JOB_ID=$(json /id <<<"$BODY")
wait_state "$JOB_ID" completed
for ((i = 0; i < 100; i++)); do grep -q '"state":"completed"' "$WORK/events" && break; sleep 0.05; done
kill "$STREAM" 2>/dev/null || true
wait "$STREAM" 2>/dev/null || true

# Each event: an event line, then one data line with the job (id, state, progress).
generations=$(grep -c '^event: generation$' "$WORK/events" || true)
((generations == 3)) || fail "expected 3 generation events, got $generations: $(cat "$WORK/events")"
job_events=$(grep -A1 '^event: job$' "$WORK/events" | grep '^data: ' | grep "\"id\":\"$JOB_ID\"" || true)
for state in queued running completed; do
  grep -q "\"state\":\"$state\"" <<<"$job_events" || fail "no job event with state $state: $(cat "$WORK/events")"
done
last_generation=$(grep -A1 '^event: generation$' "$WORK/events" | grep '^data: ' | tail -n1 | sed 's/^data: //' |
  json /progress/generation)
[[ "$last_generation" == 3 ]] || fail "the last generation event has generation $last_generation"
echo "events: $generations generation events and the job's queued, running, completed"

# The daemon notices a gone reader when a write to it fails: a second job's events free the place of the
# stream closed above.
req POST /v1/jobs -d "$TINY"
expect_status 201 "a second job"
wait_state "$(json /id <<<"$BODY")" completed

# The cap: 16 streams at once, the 17th is a 503 problem (and streams that end free their place).
PIDS=()
for ((i = 0; i < 16; i++)); do
  curl -sN "$URL/v1/events" >"$WORK/stream.$i" 2>/dev/null &
  PIDS+=($!)
done
for ((i = 0; i < 16; i++)); do
  for ((j = 0; j < 600; j++)); do grep -q 'tensegrityd events' "$WORK/stream.$i" && break; sleep 0.05; done
  grep -q 'tensegrityd events' "$WORK/stream.$i" || fail "stream $i did not start within 30 s"
done
req GET /v1/events --max-time 5
expect_problem 503
req GET /healthz
expect_status 200 "health with 16 streams open"
kill "${PIDS[0]}"
wait "${PIDS[0]}" 2>/dev/null || true
# The daemon notices a gone reader when a write to it fails: the next events (or the 15-s heartbeat).
req POST /v1/jobs -d "$TINY"
expect_status 201 "a second job"
ok=0
for ((j = 0; j < 200; j++)); do
  code=$(curl -s -o /dev/null -w '%{http_code}' --max-time 1 "$URL/v1/events" || true)
  [[ "$code" == 200 ]] && { ok=1; break; }
  sleep 0.1
done
((ok)) || fail "a closed stream did not free its place"
echo "events: the 17th stream was refused (503), a closed one freed its place"

# SIGTERM with 15 streams open: stopped within 2 s (stop_daemon checks).
stop_daemon
for pid in "${PIDS[@]:1}"; do wait "$pid" 2>/dev/null || true; done
echo "events: SIGTERM with open streams stopped the daemon within 2 s"

# A token: the stream takes ?access_token=, the other routes do not.
echo -n "sse-token" >"$WORK/token"
chmod 600 "$WORK/token"
start_daemon --token-file "$WORK/token"
req GET /v1/events --max-time 2
expect_problem 401
code=$(curl -s -o "$WORK/first" -w '%{http_code}' --max-time 1 "$URL/v1/events?access_token=sse-token" || true)
[[ "$code" == 200 ]] || fail "?access_token= was not accepted on /v1/events: $code"
grep -q 'tensegrityd events' "$WORK/first" || fail "no preamble with ?access_token="
req GET "/v1/events?access_token=wrong" --max-time 2
expect_problem 401
req GET "/v1/jobs?access_token=sse-token"
expect_problem 401
stop_daemon
echo "PASS: events"
