#!/usr/bin/env bash
# Store fault injection during a job (SQLite-style anomaly test): fail the Nth store write step for
# growing N. Each time the job either completes or fails with a clear error (or the submission itself
# is refused with 503), the daemon keeps serving, and PRAGMA integrity_check is ok. With every write
# failing from N on, reads keep working.
source "$(dirname "$0")/common.sh"

cat >"$WORK/job.json" <<'EOF'
{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 1, "duration_s": 2},
 "budget": {"generations": 3}, "seed": 8}
EOF

completed=0
failed=0
refused=0
for n in 1 2 3 4 5 6 8 10 13 16 20 25; do
  DB="$WORK/fault-$n.db"
  start_daemon --fault-injection "$n"
  req POST /v1/jobs -d @"$WORK/job.json"
  if [[ "$STATUS" == 503 ]]; then
    expect_problem 503
    refused=$((refused + 1))
  else
    expect_status 201 "submit with fault $n"
    id=$(json /id <<<"$BODY")
    start=$SECONDS
    while :; do
      req GET "/v1/jobs/$id"
      state=$(json /state <<<"$BODY")
      [[ $state == completed || $state == failed ]] && break
      ((SECONDS - start < 60)) || fail "fault $n: job stuck in $state"
      sleep 0.05
    done
    if [[ $state == failed ]]; then
      json /error <<<"$BODY" | grep -q "store write failed" || fail "fault $n: unclear error: $BODY"
      failed=$((failed + 1))
    else
      [[ "$(json /progress/generation <<<"$BODY")" == 3 ]] || fail "fault $n: completed early: $BODY"
      completed=$((completed + 1))
    fi
  fi
  req GET /healthz
  expect_status 200 "healthz with fault $n"
  # The daemon still takes and runs a new job (after the one injected fault, nothing fails).
  submit "$WORK/job.json"
  wait_state "$JOB_ID" completed
  stop_daemon
  check_integrity
done
echo "faults: $completed completed, $failed failed cleanly, $refused submissions refused"
((failed >= 1)) || fail "no fault hit a generation commit"
((completed >= 1)) || fail "no run survived its fault (retry)"

# Every write failing from the 3rd on: the job cannot record anything; the daemon still answers reads.
DB="$WORK/sticky.db"
start_daemon --fault-injection 3+
req POST /v1/jobs -d @"$WORK/job.json"
req GET /v1/jobs
expect_status 200 "list with a failing disk"
req GET /healthz
expect_status 200 "healthz with a failing disk"
stop_daemon
check_integrity
echo "PASS fault_injection"
