#!/usr/bin/env bash
# Racing state changes (issue 7): when several requests race for one job, the losers' 409 names the
# state the job is actually in, never the one the request started from ("Cannot resume a job that is
# paused" for a job that a rival request had already resumed).
source "$(dirname "$0")/common.sh"

start_daemon --concurrent-jobs 1
# A blocker holds the one slot, so the raced job stays queued or paused, never running.
req POST /v1/jobs -d '{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 1, "duration_s": 500},
  "budget": {"generations": 100}}'
expect_status 201 "blocker"
BLOCKER=$(json /id <<<"$BODY")
wait_state "$BLOCKER" running
req POST /v1/jobs -d '{"algorithm": {"name": "random", "samples": 2}, "budget": {"generations": 1}}'
expect_status 201 "raced job"
RACED=$(json /id <<<"$BODY")

WINS=0
LOSSES=0
for ((round = 0; round < 20; round++)); do
  req POST "/v1/jobs/$RACED/pause"
  expect_status 200 "pause round $round"
  # Eight resumes at once: one wins (paused -> queued), the others lose with a 409.
  CURLS=()
  for ((k = 0; k < 8; k++)); do
    curl -s -o "$WORK/race.$k" -w '%{http_code}' -X POST "$URL/v1/jobs/$RACED/resume" >"$WORK/race.$k.status" &
    CURLS+=($!)
  done
  wait "${CURLS[@]}"
  for ((k = 0; k < 8; k++)); do
    status=$(cat "$WORK/race.$k.status")
    if [[ "$status" == 200 ]]; then
      WINS=$((WINS + 1))
    else
      [[ "$status" == 409 ]] || fail "round $round: resume answered $status: $(cat "$WORK/race.$k")"
      LOSSES=$((LOSSES + 1))
      detail=$(json /detail <"$WORK/race.$k")
      [[ "$detail" == "Cannot resume a job that is queued." ]] || fail "round $round: 409 detail '$detail'"
    fi
  done
done
((WINS == 20)) || fail "expected one winning resume per round, got $WINS"
echo "race: $LOSSES losing resumes, each naming the state found"
req POST "/v1/jobs/$BLOCKER/cancel"
stop_daemon
