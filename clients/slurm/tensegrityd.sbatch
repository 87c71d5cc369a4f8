#!/bin/bash
# tensegrityd as one MPI job under Slurm (docs/mpi.md, README "Many machines: MPI and Slurm"): rank 0 is
# the daemon (API, scheduler, store) on the first node of the allocation, ranks 1..N-1 evaluate.
#
#   sbatch clients/slurm/tensegrityd.sbatch [daemon flags...]     # from the repository's folder
#
# The allocation below is 4 nodes of 32 cores, 128 ranks of one core each: rank 0 on the first node
# with a core of its own (it needs almost no CPU: docs/mpi.md) and 127 evaluators. To keep all 128
# cores for evaluators and run rank 0 on top of them, sharing a core of the first node, ask for one
# task more than cores: sbatch --exclusive --ntasks=129 --overcommit clients/slurm/tensegrityd.sbatch
# (--overcommit alone would allocate one CPU a node; --ntasks-per-node=33 would ask for 4 x 33 = 132
# tasks, and 33 cores a node).
#
# Environment (sbatch passes the submitting shell's: DB=/project/me/t.db sbatch ...):
#   DB          the database, default $SLURM_SUBMIT_DIR/data/tensegrity.db. It MUST be on storage that
#               every node sees (home, project or scratch space, not a node's /tmp or local disk): a
#               requeued job may start on other nodes, and resumes its jobs from this file. Only rank 0
#               of one job opens it at a time, which SQLite's WAL needs on a network file system (its
#               locks must work: NFSv4, Lustre or GPFS with locking). For a local disk instead, pin the
#               nodes (sbatch --nodelist=...) and accept that a requeued job waits for them.
#   PORT        the port rank 0 listens on, on every interface (default 8080; 0: any free port).
#   THREADS     evaluation threads per evaluator rank (default 1, one a task's CPU; 0: all its node's).
#   TENSEGRITYD the daemon, default $SLURM_SUBMIT_DIR/build/release/server/tensegrityd.
#   LAUNCH      the MPI launcher, default "srun --mpi=pmix --kill-on-bad-exit=1". "mpirun" (which reads
#               Slurm's allocation) runs too, but on Slurm's SIGTERM it kills the ranks at once: no clean
#               stop (the jobs still resume from their last checkpoints).
#   MAX_RESTARTS how many times the job requeues itself after its MPI job died (default 10).
#
# Clients find the daemon in ${DB%.db}.url (http://FIRST_NODE:PORT, written once rank 0 listens and
# removed when it stops) and its token beside it, ${DB%.db}.token (made at the first start):
#   TENSEGRITY_URL=$(cat data/tensegrity.url) TENSEGRITY_TOKEN_FILE=data/tensegrity.token tensegrity jobs
#
# Stopping and requeueing. Slurm sends SIGTERM to every process of the job on scancel, on
# `scontrol requeue`, on preemption and at the time limit; rank 0 then stops as a daemon does (its jobs
# resume at the next start), tells the evaluators (which ignore the signal) to leave, and every rank
# finalises MPI, well within Slurm's KillWait (30 s by default) before SIGKILL. --requeue puts the job
# back in the queue after a node failure or a preemption (Slurm holds a requeued job about 2 minutes
# before it starts it again), and the restarted daemon resumes every job from its last checkpoint with
# the same final result. Two cases --requeue does not cover are handled here: the time limit (SIGUSR1
# 5 minutes before it: the job requeues itself, which stops it as above) and an MPI job that died
# after the daemon had served (a rank killed or out of memory: the job requeues itself, at most
# MAX_RESTARTS times; a daemon that never served, e.g. after a bad flag, is not retried).
#
#SBATCH --job-name=tensegrityd
#SBATCH --nodes=4
#SBATCH --ntasks=128
#SBATCH --cpus-per-task=1
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --signal=B:USR1@300
#SBATCH --open-mode=append
#SBATCH --output=tensegrityd-%j.log
set -uo pipefail

DB=${DB:-$SLURM_SUBMIT_DIR/data/tensegrity.db}
PORT=${PORT:-8080}
THREADS=${THREADS:-1}
TENSEGRITYD=${TENSEGRITYD:-$SLURM_SUBMIT_DIR/build/release/server/tensegrityd}
read -r -a LAUNCH <<<"${LAUNCH:-srun --mpi=pmix --kill-on-bad-exit=1}"
MAX_RESTARTS=${MAX_RESTARTS:-10}
URL_FILE=${DB%.db}.url
# The batch script runs on the first node of the allocation, where srun and mpirun place rank 0.
FIRST_NODE=$(scontrol show hostnames "$SLURM_JOB_NODELIST" | head -n 1)
echo "tensegrityd job $SLURM_JOB_ID (restart ${SLURM_RESTART_COUNT:-0}) on $SLURM_JOB_NODELIST," \
  "$SLURM_NTASKS ranks, database $DB"
mkdir -p "$(dirname "$DB")"
rm -f "$URL_FILE"

# publish_url: passes the daemon's stdout through and, at its "listening on HOST:PORT" line, writes the
# URL file (atomically: clients never read half of it).
publish_url() {
  local line
  while IFS= read -r line; do
    echo "$line"
    if [[ $line =~ ^listening\ on\ .*:([0-9]+)$ ]]; then
      echo "http://$FIRST_NODE:${BASH_REMATCH[1]}" >"$URL_FILE.tmp" && mv "$URL_FILE.tmp" "$URL_FILE"
      echo "tensegrityd: http://$FIRST_NODE:${BASH_REMATCH[1]} (in $URL_FILE)"
    fi
  done
}

stopping=0  # 1 once Slurm stops the job (scancel, requeue, preemption): its end is then no failure
# SIGTERM reaches every process of the job from Slurm itself: rank 0 stops, this script waits for it.
trap 'stopping=1' TERM
# SIGUSR1, 5 minutes before the time limit (--signal): requeue the job now, which stops it as above.
trap 'stopping=1; echo "tensegrityd: time limit near: requeued"; scontrol requeue "$SLURM_JOB_ID"' USR1

"${LAUNCH[@]}" "$TENSEGRITYD" --db "$DB" --listen "0.0.0.0:$PORT" --threads "$THREADS" "$@" > >(publish_url) &
launcher=$!
# wait returns early when a trapped signal arrives; the last wait gives the launcher's exit status.
while kill -0 "$launcher" 2>/dev/null; do wait "$launcher"; done
wait "$launcher"
status=$?
served=0
[[ -f $URL_FILE ]] && served=1
rm -f "$URL_FILE"
echo "tensegrityd: the MPI job ended with status $status"

if ((!stopping && status != 0 && served)); then
  if ((${SLURM_RESTART_COUNT:-0} < MAX_RESTARTS)); then
    echo "tensegrityd: the MPI job died after it had served: requeued"
    scontrol requeue "$SLURM_JOB_ID"
  else
    echo "tensegrityd: the MPI job died after it had served, and the job has restarted $MAX_RESTARTS times: not requeued"
  fi
fi
exit "$status"
