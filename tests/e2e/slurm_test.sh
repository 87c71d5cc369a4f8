#!/usr/bin/env bash
# The README's Slurm recipe, clients/slurm/tensegrityd.sbatch, under a real single-node Slurm (Debian's
# slurm-wlm and munge, .ci/install-deps) set up here: a private munged and key, a minimal slurm.conf
# (no cgroups, no systemd: linuxproc process tracking, as a container allows), slurmctld and slurmd.
# The recipe, submitted with 3 MPI ranks on this one node, runs a job that is interrupted three times
# mid-run, each time as the recipe must survive it:
#   1. `scontrol requeue` (what Slurm does after a node failure or a preemption): rank 0 stops cleanly
#      on Slurm's SIGTERM, the batch job is requeued and restarts;
#   2. SIGUSR1 to the batch shell (what --signal=B:USR1@300 sends before the time limit): the script
#      requeues its own job, the same clean stop;
#   3. kill -9 of an evaluator rank (the MPI job dies): the script requeues its own job.
# (The evaluator ranks are SIGSTOPped just before each interruption, so that it lands mid-run however
# fast the job runs; Slurm sends SIGCONT before SIGTERM.) Each restart finds the database in the shared
# folder (DB), publishes the new URL, and resumes the job; its final history and best policy must be
# bit-identical to an uninterrupted run of the same spec on a plain daemon (no Slurm, no MPI), which
# runs meanwhile. Skipped (77) only when not root (slurmd must run as root).
source "$(dirname "$0")/common.sh"

if ((EUID != 0)); then
  echo "SKIP: a private Slurm (slurmctld, slurmd, munged) needs root; run as root, as CI does"
  exit 77
fi
for tool in munged mungekey slurmctld slurmd sbatch squeue scontrol scancel sinfo srun jq sqlite3; do
  command -v "$tool" >/dev/null || fail "$tool not found: .ci/install-deps installs slurm-wlm, munge, jq and sqlite3"
done
grep -q 'libmpi' <<<"$(ldd "$TENSEGRITYD")" ||
  fail "$TENSEGRITYD was built without MPI: the Slurm recipe runs it as an MPI job (install libopenmpi-dev)"

REPO=$(cd "$(dirname "$0")/../.." && pwd)
RECIPE="$REPO/clients/slurm/tensegrityd.sbatch"
NODE=$(hostname -s)
getent hosts "$NODE" >/dev/null || fail "this machine's name $NODE does not resolve: the recipe's URL names the node"
GENERATIONS=36
cat >"$WORK/job.json" <<JSON
{"name": "slurm", "algorithm": {"name": "ccea", "samples": 4}, "budget": {"generations": $GENERATIONS},
 "condition": "noise:0.05", "episode": {"settle_s": 0.1, "duration_s": 3}, "seed": 7}
JSON

# result ID: the job's history (every column but wall_s) and its best policy (but its time stamps),
# through the CLI.
result() {
  "$TENSEGRITY" history "$1" --csv | cut -d, -f1-8
  "$TENSEGRITY" best "$1" | jq -S 'walk(if type == "object" then del(.created_at, .updated_at) else . end)'
}

# ---- the reference: a plain daemon, no Slurm, no MPI, its job running meanwhile ------------------------
DB="$WORK/reference.db"
DAEMON_THREADS=1 start_daemon
submit "$WORK/job.json"
REFERENCE_URL=$URL REFERENCE_TOKEN=$TOKEN REFERENCE_JOB=$JOB_ID REFERENCE_PID=$DAEMON_PID
use_token ""

# ---- a private single-node Slurm ---------------------------------------------------------------------
# munged refuses a socket in a folder that not everyone may enter.
chmod 755 "$WORK"
mkdir -p "$WORK/munge" "$WORK/run" "$WORK/slurm/state" "$WORK/slurm/spool" "$WORK/shared"
chmod 700 "$WORK/munge"
chmod 755 "$WORK/run"
export SLURM_CONF="$WORK/slurm/slurm.conf"
SLURM_PIDS=()

# stop_slurm: cancels the job, stops slurmd, slurmctld and munged, then kills whatever of the job is
# left (every process whose environment names this test's slurm.conf: the batch shell, srun, the ranks),
# before common.sh's cleanup removes $WORK.
# Best effort: nothing here may end the trap early (set +e), and the test's own exit status stays.
stop_slurm() {
  local status=$? pid i
  set +e
  [[ -n "${SLURM_JOB:-}" ]] && timeout 10 scancel "$SLURM_JOB" 2>/dev/null
  for ((i = 0; i < 100; i++)); do
    [[ -n "${SLURM_JOB:-}" ]] || break
    [[ $(timeout 5 squeue -h -j "$SLURM_JOB" -o %T 2>/dev/null) == "" ]] && break
    sleep 0.1
  done
  for pid in "${SLURM_PIDS[@]}"; do kill -TERM "$pid" 2>/dev/null; done
  [[ -f "$WORK/run/munged.pid" ]] && kill -TERM "$(cat "$WORK/run/munged.pid")" 2>/dev/null
  for pid in "${SLURM_PIDS[@]}"; do timeout 5 tail --pid="$pid" -f /dev/null; done
  for pid in $(grep -lsxzF "SLURM_CONF=$SLURM_CONF" /proc/[0-9]*/environ | cut -d/ -f3 || true); do
    [[ $pid != "$$" && $pid != "$BASHPID" ]] && kill -9 "$pid" 2>/dev/null
  done
  sleep 0.2
  cleanup
  exit "$status"
}
trap stop_slurm EXIT

mungekey --create --keyfile="$WORK/munge/munge.key"
munged --socket="$WORK/run/munge.sock" --key-file="$WORK/munge/munge.key" --pid-file="$WORK/run/munged.pid" \
  --seed-file="$WORK/munge/seed" --log-file="$WORK/munge/munged.log" ||
  fail "munged did not start: $(tail -n 5 "$WORK/munge/munged.log")"

free_port() { shuf -i 20000-60000 -n 1; }
MEMORY_MB=$(free -m | awk '/^Mem:/ { print int($2 / 2) }')
cat >"$SLURM_CONF" <<CONF
ClusterName=tensegrity-e2e
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$WORK/run/munge.sock
CredType=cred/munge
StateSaveLocation=$WORK/slurm/state
SlurmdSpoolDir=$WORK/slurm/spool
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/slurm/slurmctld.log
SlurmdLogFile=$WORK/slurm/slurmd.log
# No cgroups and no systemd (a container has neither): processes tracked by parentage, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
# Jobs are not requeueable by default here: only the recipe's own #SBATCH --requeue makes it so.
JobRequeue=0
# SIGKILL 5 s after SIGTERM (30 s by default): rank 0 stops in well under a second, but after an evaluator
# was killed it waits for that rank's answer until then.
KillWait=5
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$MEMORY_MB State=UNKNOWN
PartitionName=e2e Nodes=$NODE Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES
CONF
slurmctld -D -f "$SLURM_CONF" >"$WORK/slurm/slurmctld.out" 2>&1 &
SLURM_PIDS+=($!)
slurmd -D -f "$SLURM_CONF" >"$WORK/slurm/slurmd.out" 2>&1 &
SLURM_PIDS+=($!)

# slurm_fail MESSAGE: fails with the Slurm logs and the batch job's output.
slurm_fail() {
  local file
  for file in "$WORK/slurm/slurmctld.log" "$WORK/slurm/slurmd.log" "$WORK/slurm/job.log"; do
    [[ -f $file ]] && { echo "--- $file (tail)" >&2; tail -n 20 "$file" >&2; }
  done
  fail "$@"
}

start=$SECONDS
until [[ $(sinfo -h -n "$NODE" -o %t 2>/dev/null) == idle ]]; do
  ((SECONDS - start < 30)) || slurm_fail "node $NODE not idle within 30 s: $(sinfo 2>&1)"
  sleep 0.2
done
echo "slurm: node $NODE idle after $((SECONDS - start)) s"

# ---- the recipe: 3 ranks on the one node (rank 0 shares a CPU: --overcommit) ----------------------------
# Command-line options override the script's #SBATCH lines; the recipe itself is unchanged.
SHARED_DB="$WORK/shared/tensegrity.db"
URL_FILE="$WORK/shared/tensegrity.url"
export TENSEGRITY_TOKEN_FILE="$WORK/shared/tensegrity.token"
# The recipe's variables come from the submitting shell (sbatch's default --export=ALL); an explicit
# --export=ALL,DB=... would make slurmd load root's login environment again at each restart (5 s here).
SLURM_JOB=$(DB=$SHARED_DB PORT=0 TENSEGRITYD=$TENSEGRITYD sbatch --parsable --nodes=1 --ntasks=3 --exclusive \
  --overcommit --time=20 --output="$WORK/slurm/job.log" "$RECIPE") || slurm_fail "sbatch refused the recipe"

# job_field NAME: a field of the Slurm job (scontrol show job), e.g. JobState or Restarts.
job_field() { scontrol show job -o "$SLURM_JOB" | tr ' ' '\n' | sed -n "s/^$1=//p"; }

# find_ranks: sets RANK_PIDS (rank -> pid) to the batch job's tensegrityd ranks (Slurm tasks), true
# once it has all 3. Shell builtins only (no process per /proc entry): it runs while the job runs.
find_ranks() {
  local comm name pid entry job conf rank
  local -a environ
  RANK_PIDS=()
  for comm in /proc/[0-9]*/comm; do
    { read -r name <"$comm"; } 2>/dev/null || continue
    [[ $name == tensegrityd ]] || continue
    pid=${comm#/proc/}
    pid=${pid%/comm}
    { mapfile -d '' -t environ <"/proc/$pid/environ"; } 2>/dev/null || continue
    job="" conf="" rank=""
    for entry in "${environ[@]}"; do
      case $entry in
        SLURM_JOB_ID=*) job=${entry#*=} ;;
        SLURM_CONF=*) conf=${entry#*=} ;;
        SLURM_PROCID=*) rank=${entry#*=} ;;
      esac
    done
    [[ $job == "$SLURM_JOB" && $conf == "$SLURM_CONF" && -n $rank ]] && RANK_PIDS[rank]=$pid
  done
  ((${#RANK_PIDS[@]} == 3))
}

# freeze / thaw: SIGSTOP / SIGCONT the two evaluator ranks. A frozen job makes no progress, so that each
# interruption lands mid-run and each check between restarts costs no generations, however fast the job
# runs and however slowly Slurm acts on this machine. Slurm itself sends SIGCONT before its SIGTERM.
freeze() { kill -STOP "${RANK_PIDS[1]}" "${RANK_PIDS[2]}"; }
thaw() { kill -CONT "${RANK_PIDS[1]}" "${RANK_PIDS[2]}"; }

# wait_daemon RESTARTS: waits until the batch job has published the daemon's URL (rank 0 then listens
# and every rank is up), freezes the evaluators, checks the URL (the first node), the 3 MPI ranks and
# that the batch job has restarted RESTARTS times, then thaws them; sets URL, TENSEGRITY_URL and
# RANK_PIDS (the ranks' pids).
wait_daemon() {
  local start=$SECONDS
  until [[ -s $URL_FILE ]]; do
    ((SECONDS - start < 60)) || slurm_fail "no daemon URL in $URL_FILE within 60 s (job $(job_field JobState))"
    sleep 0.02
  done
  find_ranks || fail "not 3 MPI ranks of job $SLURM_JOB: pids ${RANK_PIDS[*]}"
  freeze
  URL=$(cat "$URL_FILE")
  export TENSEGRITY_URL=$URL
  [[ $URL =~ ^http://$NODE:[0-9]+$ ]] || fail "the URL file names $URL, not the first node $NODE"
  [[ $(curl -s "$URL/healthz" | jq .mpi_ranks) == 3 ]] || fail "not 3 MPI ranks at $URL: $(curl -s "$URL/healthz")"
  [[ $(job_field Restarts) == "$1" ]] || fail "the batch job restarted $(job_field Restarts) times, expected $1"
  thaw
}

# wait_generation_cli ID G: waits until the job has committed at least G generations (through the CLI).
wait_generation_cli() {
  local start=$SECONDS g
  while ((SECONDS - start < 60)); do
    g=$("$TENSEGRITY" status "$1" --json | jq .progress.generation) || g=0
    ((g >= $2)) && return 0
    sleep 0.02
  done
  slurm_fail "job $1 did not reach generation $2 within 60 s"
}

# interrupted_then_restarted RESTARTS WHAT: waits until the batch job is back in the queue (its daemon and
# every rank gone), checks the shared database and that the job is stored there mid-run (sets STORED,
# its generation), releases Slurm's hold on a requeued job (about 2 minutes, as after a node failure)
# and waits for the restarted daemon.
interrupted_then_restarted() {
  local restarts=$1 what=$2 start=$SECONDS
  until [[ $(job_field JobState) == PENDING ]]; do
    ((SECONDS - start < 30)) || slurm_fail "$what: the batch job was not requeued within 30 s ($(job_field JobState))"
    sleep 0.1
  done
  [[ ! -e $URL_FILE ]] || fail "$what: the URL file of a stopped daemon is left"
  check_integrity
  STORED=$(sqlite3 "$DB" "SELECT generation FROM jobs WHERE id = $JOB_ID AND state != 'completed'")
  [[ -n $STORED ]] || fail "$what: the job had completed already: no interruption tested"
  echo "$what: requeued after $((SECONDS - start)) s, the job stored at generation $STORED of $GENERATIONS ($SECONDS s)"
  # Slurm revokes the old launch's credential and refuses a new launch within the same second ("Job
  # credential revoked": the job then fails), so the hold is released a little later.
  sleep 2
  scontrol update JobId="$SLURM_JOB" StartTime=now
  wait_daemon "$restarts"
}

DB=$SHARED_DB
[[ $(job_field Requeue) == 1 ]] || slurm_fail "the batch job is not requeueable: the recipe's #SBATCH --requeue was not read"
wait_daemon 0
echo "recipe: job $SLURM_JOB serves at $URL with 3 MPI ranks"
JOB_ID=$("$TENSEGRITY" submit --spec "$WORK/job.json" --json | jq -r .id)
[[ $JOB_ID =~ ^[0-9]+$ ]] || fail "submit through the CLI gave no job id"
STORED=0

# 1. scontrol requeue (as after a node failure or a preemption): Slurm's SIGTERM to every process of the
#    job; rank 0 stops cleanly and stops its evaluators.
wait_generation_cli "$JOB_ID" 2
freeze
scontrol requeue "$SLURM_JOB"
interrupted_then_restarted 1 "scontrol requeue"
(($(grep -c "evaluator rank(s) stopped" "$WORK/slurm/job.log") == 1)) || slurm_fail "rank 0 did not stop its evaluators on SIGTERM"

# 2. The time limit's SIGUSR1 to the batch shell (--signal=B:USR1@300): the script requeues its job.
wait_generation_cli "$JOB_ID" $((STORED + 1))
freeze
scancel --batch --signal=USR1 "$SLURM_JOB"
interrupted_then_restarted 2 "SIGUSR1 (time limit)"
grep -q "time limit near: requeued" "$WORK/slurm/job.log" || slurm_fail "the script did not requeue itself on SIGUSR1"
(($(grep -c "evaluator rank(s) stopped" "$WORK/slurm/job.log") == 2)) || slurm_fail "rank 0 did not stop its evaluators on SIGTERM"

# 3. kill -9 of evaluator rank 1: the MPI job dies (srun --kill-on-bad-exit), the script requeues its job.
wait_generation_cli "$JOB_ID" $((STORED + 1))
freeze
kill -9 "${RANK_PIDS[1]}"
interrupted_then_restarted 3 "kill -9 of rank 1"
grep -q "died after it had served: requeued" "$WORK/slurm/job.log" || slurm_fail "the script did not requeue itself after rank 1 died"

# ---- the result ----------------------------------------------------------------------------------------
# wait_completed ID: waits until the job of the daemon at $TENSEGRITY_URL has completed.
wait_completed() {
  local start=$SECONDS
  until [[ $("$TENSEGRITY" status "$1" --json | jq -r .state) == completed ]]; do
    ((SECONDS - start < 120)) || slurm_fail "job $1 at $TENSEGRITY_URL did not complete within 120 s"
    sleep 0.1
  done
}
wait_completed "$JOB_ID"
RESULT=$(result "$JOB_ID")
[[ $(grep -c . <<<"$RESULT") -gt $GENERATIONS ]] || fail "result too short: $RESULT"
TENSEGRITY_URL=$REFERENCE_URL TENSEGRITY_TOKEN=$REFERENCE_TOKEN wait_completed "$REFERENCE_JOB"
REFERENCE=$(TENSEGRITY_URL=$REFERENCE_URL TENSEGRITY_TOKEN=$REFERENCE_TOKEN result "$REFERENCE_JOB")
DAEMON_PID=$REFERENCE_PID stop_daemon
[[ $RESULT == "$REFERENCE" ]] || fail "the job, interrupted three times under Slurm, differs from the uninterrupted run:
$(diff <(echo "$REFERENCE") <(echo "$RESULT") | head -n 20)"
echo "result: history and best policy bit-identical to the uninterrupted run on a plain daemon ($SECONDS s)"
