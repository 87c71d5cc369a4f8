#!/usr/bin/env bash
# Store fault injection during a job (SQLite-style anomaly test): fail the Nth store write step for
# growing N. A failed generation commit interrupts the job, it does not fail it (DESIGN.md §10):
# /healthz reports the store degraded, POST /resume continues from the last commit, and the job ends
# bit-identical to an uninterrupted run (or the submission itself is refused with 503). The daemon keeps
# serving, and PRAGMA integrity_check is ok. With every write failing from N on, the job keeps a thread
# behind it, the daemon still stops within 2 s, and the next start finishes the job identically.
source "$(dirname "$0")/common.sh"

cat >"$WORK/job.json" <<'EOF2'
{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 1, "duration_s": 2},
 "budget": {"generations": 3}, "seed": 8}
EOF2

# expect_same_as_reference ID: history (minus wall time) and best policy equal the uninterrupted run's.
expect_same_as_reference() {
  [[ "$(history_without_wall "$1")" == "$REF_HISTORY" ]] || fail "job $1: history differs from the reference"
  [[ "$(curl -s "$URL/v1/jobs/$1/best" | json /genome)" == "$REF_BEST" ]] || fail "job $1: best differs"
}

# The reference: the same job without faults.
DB="$WORK/reference.db"
start_daemon
submit "$WORK/job.json"
wait_state "$JOB_ID" completed
REF_HISTORY=$(history_without_wall "$JOB_ID")
REF_BEST=$(curl -s "$URL/v1/jobs/$JOB_ID/best" | json /genome)
stop_daemon

completed=0
interrupted=0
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
      [[ $state == completed || $state == interrupted ]] && break
      [[ $state == failed ]] && fail "fault $n: a store fault failed the job: $BODY"
      ((SECONDS - start < 60)) || fail "fault $n: job stuck in $state"
      sleep 0.05
    done
    if [[ $state == interrupted ]]; then
      interrupted=$((interrupted + 1))
      req GET /healthz
      expect_status 200 "healthz after fault $n"
      [[ "$(json /status <<<"$BODY")" == degraded ]] || fail "fault $n: healthz not degraded: $BODY"
      json /store <<<"$BODY" | grep -q "io_error" || fail "fault $n: healthz without the store error: $BODY"
      # Held, not retried in a loop: it stays interrupted until asked.
      req GET "/v1/jobs/$id"
      [[ "$(json /state <<<"$BODY")" == interrupted ]] || fail "fault $n: interrupted job moved on: $BODY"
      req POST "/v1/jobs/$id/resume"
      expect_status 200 "resume after fault $n"
      wait_state "$id" completed
      req GET /healthz
      [[ "$(json /status <<<"$BODY")" == ok ]] || fail "fault $n: healthz still degraded: $BODY"
    else
      completed=$((completed + 1))
    fi
    expect_same_as_reference "$id"
  fi
  req GET /healthz
  expect_status 200 "healthz with fault $n"
  stop_daemon
  check_integrity
done
echo "faults: $completed completed, $interrupted interrupted and resumed, $refused submissions refused"
((interrupted >= 1)) || fail "no fault hit a generation commit"
((completed >= 1)) || fail "no run survived its fault (retry)"

# Every write failing from the Nth on, N past the submission: the job cannot record anything. It stays
# `running` with its thread retrying (not abandoned), healthz is degraded, reads work, SIGTERM stops the
# daemon within 2 s, and the next start without faults resumes the job to the reference result.
sticky=0
for n in 4 6 8 10; do
  DB="$WORK/sticky-$n.db"
  start_daemon --fault-injection "$n+"
  req POST /v1/jobs -d @"$WORK/job.json"
  if [[ "$STATUS" != 201 ]]; then
    stop_daemon
    continue
  fi
  id=$(json /id <<<"$BODY")
  for ((i = 0; i < 600; i++)); do
    req GET /healthz
    [[ "$(json /status <<<"$BODY")" == degraded ]] && break
    sleep 0.05
  done
  [[ "$(json /status <<<"$BODY")" == degraded ]] || fail "sticky $n: healthz never degraded: $BODY"
  req GET "/v1/jobs/$id"
  expect_status 200 "read with a failing disk"
  state=$(json /state <<<"$BODY")
  if [[ $state == running ]]; then
    # A running job has a thread behind it.
    req GET /healthz
    [[ "$(json /active_jobs <<<"$BODY")" == 1 ]] || fail "sticky $n: running job without a thread: $BODY"
    sticky=$((sticky + 1))
  fi
  [[ $state == failed ]] && fail "sticky $n: the job failed: $BODY"
  req GET /v1/jobs
  expect_status 200 "list with a failing disk"
  stop_daemon
  check_integrity
  start_daemon
  wait_state "$id" completed
  expect_same_as_reference "$id"
  stop_daemon
done
((sticky >= 1)) || fail "no persistent fault caught a running job"
echo "PASS fault_injection ($sticky persistent-fault runs resumed at the next start)"
