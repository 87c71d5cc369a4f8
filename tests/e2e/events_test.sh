#!/usr/bin/env bash
# GET /v1/events (docs/dashboard.md): a stream read with curl -N sees a tiny job's state changes and
# generation commits as server-sent events; the 9th stream of one address and the 17th in all are 503
# problems, and readers killed with -9 free their places within 2 s; with a token the
# stream takes ?access_token= (and no other route does); SIGTERM stops the daemon within 2 s with
# streams open.
source "$(dirname "$0")/common.sh"

TINY='{"name": "sse", "algorithm": {"name": "centralized", "population": 4, "survivors": 2},
       "budget": {"generations": 3}, "episode": {"settle_s": 0.1, "duration_s": 0.5}, "seed": "18446744073709551615"}'

start_daemon
curl -sN "$URL/v1/events" >"$WORK/events" 2>/dev/null &
STREAM=$!
curl -sN "$URL/v1/events?seeds=string" >"$WORK/events.strings" 2>/dev/null &
STRINGS_STREAM=$!
for ((i = 0; i < 600; i++)); do grep -q 'tensegrityd events' "$WORK/events" && break; sleep 0.05; done
for ((i = 0; i < 600; i++)); do grep -q 'tensegrityd events' "$WORK/events.strings" && break; sleep 0.05; done
grep -q '^retry: ' "$WORK/events" || fail "no stream preamble: $(cat "$WORK/events")"
grep -q '^retry: ' "$WORK/events.strings" || fail "no stream preamble with ?seeds=string"
req POST /v1/jobs -d "$TINY"
expect_status 201 "submit"
JOB_ID=$(json /id <<<"$BODY")
wait_state "$JOB_ID" completed
for ((i = 0; i < 100; i++)); do grep -q '"state":"completed"' "$WORK/events" && break; sleep 0.05; done
for ((i = 0; i < 100; i++)); do grep -q '"state":"completed"' "$WORK/events.strings" && break; sleep 0.05; done
kill "$STREAM" "$STRINGS_STREAM" 2>/dev/null || true
wait "$STREAM" "$STRINGS_STREAM" 2>/dev/null || true
# The same events on both streams; the seed (2^64 - 1) an integer on one, its digits on the other.
grep -q '"seed":18446744073709551615[,}]' "$WORK/events" || fail "no integer seed in the events"
grep -q '"seed":"18446744073709551615"' "$WORK/events.strings" || fail "no string seed with ?seeds=string"
grep -q '"seed":18446744073709551615' "$WORK/events.strings" && fail "an integer seed with ?seeds=string"
sed 's/"seed":"\([0-9]*\)"/"seed":\1/g' "$WORK/events.strings" | grep -v '^: heartbeat' >"$WORK/events.strings.int"
diff <(grep -v '^: heartbeat' "$WORK/events") "$WORK/events.strings.int" >/dev/null ||
  fail "?seeds=string changed more than the seeds: $(diff <(grep -v '^: heartbeat' "$WORK/events") "$WORK/events.strings.int" | head -5)"
req GET '/v1/events?seeds=str' --max-time 5
expect_problem 422 seeds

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

# streams_open: the daemon's count of open event streams (/metrics).
streams_open() { curl -s "$URL/metrics" | sed -n 's/^tensegrity_event_streams //p'; }
# The stream killed above is gone from the daemon's count (it noticed without an event to write).
for ((j = 0; j < 100; j++)); do [[ "$(streams_open)" == 0 ]] && break; sleep 0.05; done
[[ "$(streams_open)" == 0 ]] || fail "the stream closed above is still counted: $(streams_open)"

# The caps: at most 8 streams from one client address, 16 in all (two loopback source addresses here);
# the next is a 503 problem naming both.
# open_streams ADDRESS FIRST COUNT: COUNT streams from ADDRESS, numbered from FIRST, each started.
PIDS=()
open_streams() {
  local address=$1 first=$2 count=$3 i j
  for ((i = first; i < first + count; i++)); do
    curl -sN --interface "$address" "$URL/v1/events" >"$WORK/stream.$i" 2>/dev/null &
    PIDS[i]=$!
  done
  for ((i = first; i < first + count; i++)); do
    for ((j = 0; j < 600; j++)); do grep -q 'tensegrityd events' "$WORK/stream.$i" && break; sleep 0.05; done
    grep -q 'tensegrityd events' "$WORK/stream.$i" || fail "stream $i did not start within 30 s"
  done
}
open_streams 127.0.0.1 0 8
req GET /v1/events --max-time 5 --interface 127.0.0.1
expect_problem 503
grep -q 'from one address' <<<"$BODY" || fail "the per-address cap is not named: $BODY"
open_streams 127.0.0.2 8 8
req GET /v1/events --max-time 5 --interface 127.0.0.3
expect_problem 503
req GET /healthz
expect_status 200 "health with 16 streams open"

# Readers that go free their places at once (issue 18: they were held until the next 15-s heartbeat):
# kill -9 every stream of 127.0.0.1, then a new one from it is served within 2 s, with no event sent
# meanwhile.
for ((i = 0; i < 8; i++)); do kill -9 "${PIDS[i]}" 2>/dev/null || true; done
for ((i = 0; i < 8; i++)); do wait "${PIDS[i]}" 2>/dev/null || true; done
start_ms=$(date +%s%3N)
for ((j = 0; j < 100; j++)); do [[ "$(streams_open)" == 8 ]] && break; sleep 0.02; done
freed_ms=$(($(date +%s%3N) - start_ms))
[[ "$(streams_open)" == 8 ]] || fail "killed streams did not free their places: $(streams_open) open"
((freed_ms < 2000)) || fail "killed streams freed their places after ${freed_ms} ms (at most 2000)"
code=$(curl -s -o /dev/null -w '%{http_code}' --max-time 1 --interface 127.0.0.1 "$URL/v1/events" || true)
[[ "$code" == 200 ]] || fail "a stream from the address whose streams were killed: $code"
echo "events: the 9th stream of one address and the 17th in all were refused (503); 8 killed readers freed their places within ${freed_ms} ms"

# SIGTERM with 8 streams open: stopped within 2 s (stop_daemon checks).
stop_daemon
for ((i = 8; i < 16; i++)); do wait "${PIDS[i]}" 2>/dev/null || true; done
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
