#!/usr/bin/env bash
# The HTTP fuzz's concurrency mode (issue 18): rounds of 8 parallel requests on three live jobs (running,
# paused, queued), extends of one generation mixed with pause, resume, status and a cancel. Every
# acknowledged extend must be in the final budget (N acknowledged extends add exactly N), each must have
# left its "extend" event, and no extend of a job in an extendable state may get a 409.
source "$(dirname "$0")/common.sh"

# One job runs at a time, so that the others stay queued or paused while the storm goes on.
start_daemon --concurrent-jobs 1
python3 "$(dirname "$0")/http_fuzz.py" "$URL" --mode concurrency --rounds "${STORM_ROUNDS:-25}" --workers 8 \
  --seed 7 || fail "acknowledged extends were lost, or a valid request got an error"
curl -sf "$URL/healthz" >/dev/null || fail "the daemon does not answer after the storm"
stop_daemon
check_integrity
echo "PASS concurrency_fuzz"
