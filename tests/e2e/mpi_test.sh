#!/usr/bin/env bash
# tensegrityd under Open MPI (docs/mpi.md), 3 ranks on this machine: rank 0 serves the API, ranks 1 and 2
# evaluate. A tiny job and a tiny experiment give the same history, best genome and held-out test (bit for bit) as on a
# single-process daemon; /healthz says mpi_ranks 3 and /metrics counts evaluations on ranks 1 and 2;
# kill -9 of one evaluator rank mid-job ends the MPI job, and the daemon restarted under mpirun resumes
# the job from its checkpoint and ends with the same result. The watchdog (--mpi-watchdog-s 2): an
# evaluation longer than the watchdog's time is no silence; SIGSTOP of an evaluator rank makes /healthz
# degraded (naming the rank) and the job interrupted within the watchdog's time, SIGCONT resumes it, and
# it ends as the single-process run did; SIGSTOP again, then SIGTERM to rank 0 ends the MPI job (the
# stopped rank cannot finalise), and a restart resumes the job to the same result. SIGTERM to rank 0
# stops every rank cleanly (mpirun exits 0). Skipped (77) only without mpirun or with a tensegrityd
# built without MPI.
source "$(dirname "$0")/common.sh"

if ! command -v mpirun >/dev/null 2>&1; then
  echo "SKIP: mpirun not found (apt-get install openmpi-bin libopenmpi-dev, as .ci/install-deps does)"
  exit 77
fi
# ldd's whole output first: `ldd | grep -q` under pipefail fails when grep exits at the first match and
# ldd dies of SIGPIPE, which skipped this test on an MPI build.
if ! grep -q 'libmpi' <<<"$(ldd "$TENSEGRITYD")"; then
  echo "SKIP: $TENSEGRITYD was built without MPI (-DTENSEGRITY_MPI=OFF, or MPI not found by CMake)"
  exit 77
fi
command -v jq >/dev/null || fail "jq is needed"
MPIRUN=(mpirun --allow-run-as-root --oversubscribe -np 3 --mca btl self,vader)

cat >"$WORK/job.json" <<'JSON'
{"name": "mpi", "algorithm": {"name": "ccea", "samples": 4}, "budget": {"generations": 14},
 "condition": "noise:0.05", "episode": {"settle_s": 0.1, "duration_s": 0.5}, "seed": 5}
JSON
cat >"$WORK/experiment.json" <<'JSON'
{"name": "mpi experiment",
 "base": {"episode": {"settle_s": 0.1, "duration_s": 0.5}, "budget": {"generations": 3}, "seed": 2},
 "arms": [{"name": "random", "set": {"algorithm": {"name": "random", "samples": 4}}},
          {"name": "centralized", "set": {"algorithm": {"name": "centralized", "population": 4, "survivors": 2}}}],
 "runs": 2}
JSON

# result JOB_ID: its history (wall_s aside), best genome and the best's held-out test (its episodes run
# on the evaluator ranks too), one text.
result() {
  history_without_wall "$1"
  curl -s "$URL/v1/jobs/$1/best" | jq -c '[.genome, .test]'
}

# run_experiment: creates the experiment, waits until it completes; sets EXPERIMENT_JOBS (job ids).
run_experiment() {
  req POST /v1/experiments -d @"$WORK/experiment.json"
  expect_status 201 "experiment"
  local id start=$SECONDS
  id=$(jq -r .id <<<"$BODY")
  until [[ $(curl -s "$URL/v1/experiments/$id" | jq -r .state) == completed ]]; do
    ((SECONDS - start < 120)) || fail "experiment $id did not complete"
    kill -0 "$DAEMON_PID" 2>/dev/null || fail "the daemon died during experiment $id"
    sleep 0.1
  done
  mapfile -t EXPERIMENT_JOBS < <(curl -s "$URL/v1/experiments/$id" | jq -r '.jobs[].job_id')
  ((${#EXPERIMENT_JOBS[@]} == 4)) || fail "experiment jobs: ${EXPERIMENT_JOBS[*]}"
}

# rank_pid K: the pid of MPI rank K of the running mpirun.
rank_pid() {
  local pid
  for pid in $(pgrep -P "$DAEMON_PID"); do
    if tr '\0' '\n' <"/proc/$pid/environ" 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=$1"; then
      echo "$pid"
      return 0
    fi
  done
  return 1
}

# wait_mpirun_exit TIMEOUT_S: waits for mpirun to end; sets MPIRUN_RC.
wait_mpirun_exit() {
  local start=$SECONDS
  while kill -0 "$DAEMON_PID" 2>/dev/null; do
    ((SECONDS - start < $1)) || fail "mpirun did not end within $1 s"
    # A zombie (exited, not yet waited for) counts as ended.
    [[ $(ps -o stat= -p "$DAEMON_PID" 2>/dev/null) == Z* ]] && break
    sleep 0.1
  done
  MPIRUN_RC=0
  wait "$DAEMON_PID" 2>/dev/null || MPIRUN_RC=$?
}

# health_field FILTER: a jq filter over /healthz.
health_field() { curl -s "$URL/healthz" | jq -r "$1"; }

# stall_and_expect_interrupt JOB RANK: SIGSTOPs evaluator RANK while JOB runs, then waits until /healthz
# is degraded naming RANK and JOB is interrupted, at most the watchdog's time after the rank's last
# message plus 3 s; sets STALLED_PID.
stall_and_expect_interrupt() {
  local job=$1 rank=$2 start
  STALLED_PID=$(rank_pid "$rank") || fail "no rank $rank under mpirun $DAEMON_PID"
  kill -STOP "$STALLED_PID"
  start=$SECONDS
  until [[ $(health_field '.status') == degraded && $(curl -s "$URL/v1/jobs/$job" | jq -r .state) == interrupted ]]; do
    ((SECONDS - start <= WATCHDOG_S + 3)) ||
      fail "rank $rank stopped: no degraded /healthz and interrupted job $job within $((WATCHDOG_S + 3)) s: \
$(curl -s "$URL/healthz") $(curl -s "$URL/v1/jobs/$job" | jq -c '{state, progress}')"
    sleep 0.1
  done
  [[ $(health_field '.mpi_silent_ranks[0].rank') == "$rank" ]] || fail "/healthz does not name rank $rank: $(curl -s "$URL/healthz")"
  jq -e '.mpi_silent_ranks[0].silent_s >= 2' <<<"$(curl -s "$URL/healthz")" >/dev/null ||
    fail "/healthz: silent for less than the watchdog's time: $(curl -s "$URL/healthz")"
  curl -s "$URL/v1/jobs/$job/events" | grep -q "interrupted: MPI rank $rank answered nothing for" ||
    fail "the interruption of job $job does not name rank $rank: $(curl -s "$URL/v1/jobs/$job/events")"
  echo "rank $rank stopped at generation $(curl -s "$URL/v1/jobs/$job" | jq .progress.generation): /healthz degraded and job $job interrupted after $((SECONDS - start)) s: $(health_field .mpi)"
}

# ---- the reference: one process --------------------------------------------------------------------
DB="$WORK/reference.db"
start_daemon
[[ $(curl -s "$URL/healthz" | jq .mpi_ranks) == 1 ]] || fail "single process: mpi_ranks is not 1"
submit "$WORK/job.json"
wait_state "$JOB_ID" completed
REF_JOB=$(result "$JOB_ID")
run_experiment
REF_EXPERIMENT=""
for id in "${EXPERIMENT_JOBS[@]}"; do REF_EXPERIMENT+=$(result "$id")$'\n'; done
stop_daemon

# ---- under mpirun: kill -9 an evaluator mid-job, restart, resume --------------------------------------
DB="$WORK/mpi.db"
DAEMON_LAUNCHER=("${MPIRUN[@]}")
DAEMON_THREADS=1 start_daemon
[[ $(curl -s "$URL/healthz" | jq .mpi_ranks) == 3 ]] || fail "mpi_ranks is not 3: $(curl -s "$URL/healthz")"
submit "$WORK/job.json"
MPI_JOB=$JOB_ID
wait_generation "$MPI_JOB" 3
EVALUATOR=$(rank_pid 1) || fail "no rank 1 under mpirun $DAEMON_PID"
kill -9 "$EVALUATOR"
wait_mpirun_exit 30
((MPIRUN_RC != 0)) || fail "mpirun exited 0 after a rank was killed"
req GET "/v1/jobs/$MPI_JOB" >/dev/null 2>&1 || true
check_integrity
echo "rank 1 killed at generation >= 3: mpirun ended ($MPIRUN_RC)"

WATCHDOG_S=2
DAEMON_THREADS=1 start_daemon --mpi-watchdog-s "$WATCHDOG_S"
wait_state "$MPI_JOB" completed
[[ $(result "$MPI_JOB") == "$REF_JOB" ]] || fail "the resumed MPI job differs from the single-process one:
$(result "$MPI_JOB")
--- reference
$REF_JOB"
echo "job: resumed under mpirun, identical history and best genome"

run_experiment
MPI_EXPERIMENT=""
for id in "${EXPERIMENT_JOBS[@]}"; do MPI_EXPERIMENT+=$(result "$id")$'\n'; done
[[ "$MPI_EXPERIMENT" == "$REF_EXPERIMENT" ]] || fail "the MPI experiment differs from the single-process one"
echo "experiment: identical histories and best genomes"

METRICS=$(curl -s "$URL/metrics")
for rank in 1 2; do
  n=$(sed -n "s/^tensegrity_evaluations_total{rank=\"$rank\"} \([0-9]*\)$/\1/p" <<<"$METRICS")
  [[ -n "$n" ]] && ((n > 0)) || fail "no evaluations counted on rank $rank: $(grep evaluations_total <<<"$METRICS")"
done
grep '^tensegrity_evaluations_total' <<<"$METRICS"

# ---- the watchdog: a long evaluation is no silence ---------------------------------------------------
# Two 400-s episodes (about 3 s of CPU each, longer than the watchdog's 2 s), one on each evaluator: their
# communicator threads answer the pings meanwhile.
req POST /v1/jobs -d '{"name": "long", "algorithm": {"name": "random", "samples": 2}, "budget": {"generations": 1},
  "episode": {"settle_s": 0.1, "duration_s": 400}, "seed": 1}'
expect_status 201 "a job of long evaluations"
LONG_JOB=$(json /id <<<"$BODY")
start=$SECONDS
until [[ $(curl -s "$URL/v1/jobs/$LONG_JOB" | jq -r .state) == completed ]]; do
  [[ $(health_field .status) == ok ]] || fail "degraded during long evaluations: $(curl -s "$URL/healthz")"
  ((SECONDS - start < 120)) || fail "the job of long evaluations did not complete"
  sleep 0.2
done
echo "two evaluations of $((SECONDS - start)) s, longer than the watchdog's ${WATCHDOG_S} s: /healthz ok throughout"

# ---- the watchdog: SIGSTOP an evaluator, then SIGCONT: the job resumes by itself ----------------------
submit "$WORK/job.json"
STALL_JOB=$JOB_ID
wait_generation "$STALL_JOB" 2
stall_and_expect_interrupt "$STALL_JOB" 1
sleep 1  # not a wait for an event: the job must stay interrupted (held) while the rank is silent
[[ $(curl -s "$URL/v1/jobs/$STALL_JOB" | jq -r .state) == interrupted ]] || fail "job $STALL_JOB left interrupted while rank 1 was silent"
kill -CONT "$STALLED_PID"
wait_state "$STALL_JOB" completed
[[ $(health_field .status) == ok ]] || fail "/healthz not ok after SIGCONT: $(curl -s "$URL/healthz")"
[[ $(result "$STALL_JOB") == "$REF_JOB" ]] || fail "the job resumed after SIGCONT differs from the single-process one:
$(result "$STALL_JOB")
--- reference
$REF_JOB"
echo "SIGCONT: /healthz ok, the job resumed by itself and ended identical to the single-process run"

# ---- the watchdog: SIGSTOP, then SIGTERM to rank 0 and a restart ---------------------------------------
submit "$WORK/job.json"
RESTART_JOB=$JOB_ID
wait_generation "$RESTART_JOB" 2
stall_and_expect_interrupt "$RESTART_JOB" 2
kill -TERM "$(rank_pid 0)" || fail "no rank 0"
wait_mpirun_exit 30
((MPIRUN_RC != 0)) || fail "mpirun exited 0 with a stopped rank"
grep -q "did not answer the stop message within" "$WORK/daemon.err" || fail "rank 0 did not say why it ended the MPI job"
kill -9 "$STALLED_PID" 2>/dev/null || true
check_integrity
DAEMON_THREADS=1 start_daemon --mpi-watchdog-s "$WATCHDOG_S"
wait_state "$RESTART_JOB" completed
[[ $(result "$RESTART_JOB") == "$REF_JOB" ]] || fail "the job resumed after a restart differs from the single-process one"
echo "SIGTERM with rank 2 stopped: mpirun ended ($MPIRUN_RC); restarted, the job ended identical to the single-process run"

# ---- SIGTERM to rank 0: every rank stops, mpirun exits 0 ---------------------------------------------
kill -TERM "$(rank_pid 0)" || fail "no rank 0"
wait_mpirun_exit 20
((MPIRUN_RC == 0)) || fail "mpirun exited $MPIRUN_RC after SIGTERM to rank 0"
grep -q "evaluator rank(s) stopped" "$WORK/daemon.err" || fail "rank 0 did not report the evaluators stopped"
check_integrity
echo "SIGTERM: clean stop of all ranks"
