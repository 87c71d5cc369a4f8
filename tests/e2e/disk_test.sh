#!/usr/bin/env bash
# The store's disk (issue 18, findings 9 and 5; docs/store.md): one checkpoint per job; deleting a big
# job shrinks the file to what remains and leaves the WAL under its bound; a backup killed mid-copy
# leaves nothing after the next start; backups only under the backup folder, with a free-space check;
# admission counts every unfinished job (paused ones and evaluation jobs included); past the store-size
# limit new jobs get 507 while a running job goes on.
source "$(dirname "$0")/common.sh"

DATA="$WORK/data"
WAL_LIMIT=$((8 << 20))  # store::kWalLimitBytes

cat >"$WORK/tiny.json" <<'EOF'
{"algorithm": {"name": "random", "samples": 1}, "episode": {"settle_s": 0, "duration_s": 0.01, "dt_s": 0.01},
 "budget": {"generations": 3}, "seed": 5}
EOF
# A CCEA job of population 2000: each checkpoint about 4.3 MB.
cat >"$WORK/big.json" <<'EOF'
{"algorithm": {"name": "ccea", "population": 2000}, "episode": {"settle_s": 0, "duration_s": 0.01, "dt_s": 0.01},
 "budget": {"generations": 3}, "seed": 6}
EOF
cat >"$WORK/long.json" <<'EOF'
{"algorithm": {"name": "random", "samples": 1}, "episode": {"settle_s": 0, "duration_s": 0.5},
 "budget": {"generations": 100000}, "seed": 7}
EOF

# q SQL: one value from the live database (a WAL reader beside the daemon).
q() { sqlite3 "$DB" "$1"; }
wal_size() { stat -c %s "$DB-wal" 2>/dev/null || echo 0; }

# --- 1. One checkpoint per job; a delete gives its pages back; the WAL stays bounded -----------------
start_daemon
submit "$WORK/tiny.json"
TINY=$JOB_ID
wait_state "$TINY" completed
submit "$WORK/big.json"
BIG=$JOB_ID
wait_state "$BIG" completed
[[ "$(q "SELECT count(*) FROM checkpoints WHERE job_id = $BIG")" == 1 ]] ||
  fail "job $BIG keeps $(q "SELECT count(*) FROM checkpoints WHERE job_id = $BIG") checkpoints, not only its latest"
CHECKPOINT=$(q "SELECT length(state) FROM checkpoints WHERE job_id = $BIG")
((CHECKPOINT > 4000000)) || fail "the big job's checkpoint is only $CHECKPOINT bytes"
# The file holds one checkpoint's pages, not one per generation.
(($(stat -c %s "$DB") < CHECKPOINT + 2000000)) || fail "the file is $(stat -c %s "$DB") bytes for a $CHECKPOINT-byte checkpoint"
(($(wal_size) <= WAL_LIMIT)) || fail "the WAL is $(wal_size) bytes after the job, over $WAL_LIMIT"

req DELETE "/v1/jobs/$BIG"
expect_status 200 "delete the big job"
PAGES=$(q "PRAGMA page_count")
[[ "$(q "PRAGMA freelist_count")" == 0 ]] || fail "$(q "PRAGMA freelist_count") free pages left after the delete"
SIZE=$(stat -c %s "$DB")
((SIZE == PAGES * 4096 && SIZE < 1000000)) || fail "the file is $SIZE bytes after the delete ($PAGES pages in use)"
(($(wal_size) <= WAL_LIMIT)) || fail "the WAL is $(wal_size) bytes after the delete, over $WAL_LIMIT"
req GET "/v1/jobs/$TINY"
expect_status 200 "the small job after the delete"
stop_daemon
check_integrity

# --- 2. A backup killed mid-copy leaves nothing after the next start --------------------------------
# 150 MB of ballast (a finished job's checkpoint) make the copy take long enough to be caught.
q "INSERT INTO jobs (kind, name, spec, state, created_at, updated_at) VALUES ('optimize', 'ballast', '{}', 'completed', 'x', 'x');
   INSERT INTO checkpoints (job_id, generation, schema_version, format, state, created_at)
     VALUES (last_insert_rowid(), 1, 1, 'msgpack', randomblob(150000000), 'x')"
BALLAST=$(q "SELECT id FROM jobs WHERE name = 'ballast'")
start_daemon
curl -s -d "{\"path\": \"$DATA/killed.db\"}" "$URL/v1/backup" >/dev/null 2>&1 &
CURL=$!
partials() { find "$DATA" -maxdepth 1 -name '*partial*' | sort; }
for ((i = 0; i < 1000; i++)); do
  [[ -n "$(partials)" ]] && break
  sleep 0.01
done
[[ -n "$(partials)" ]] || fail "the backup's temporary file never appeared"
kill9_daemon
wait "$CURL" 2>/dev/null || true
echo "left by the killed backup: $(partials | xargs -n1 basename | tr '\n' ' ')"
start_daemon
[[ -z "$(partials)" ]] || fail "the killed backup's files are still there after a restart: $(partials)"
[[ ! -e "$DATA/killed.db" ]] || fail "a half-made backup appeared as killed.db"
grep -q "left by an interrupted backup" "$WORK/daemon.err" || fail "the start-up cleanup is not logged"
req POST /v1/backup -d "{\"path\": \"$DATA/killed.db\"}"
expect_status 200 "the same backup after the restart"
[[ "$(sqlite3 "$DATA/killed.db" 'PRAGMA integrity_check')" == ok ]] || fail "killed.db: integrity"

# --- 3. Backups only under the backup folder, symbolic links resolved, with a free-space check -------
mkdir -p "$WORK/outside" "$DATA/sub"
ln -s "$WORK/outside" "$DATA/escape"
ln -s "$WORK/outside/target.db" "$DATA/link.db"
SHM="/dev/shm/tensegrity-e2e-$$.db"
for path in "$SHM" "$WORK/outside/x.db" "$WORK/x.db" "$DATA/escape/x.db" "$DATA/link.db"; do
  req POST /v1/backup -d "{\"path\": \"$path\"}"
  rm -f "$SHM"
  expect_problem 422 path
done
[[ -z "$(ls -A "$WORK/outside")" && ! -e "$WORK/x.db" ]] || fail "a refused backup wrote a file: $(ls -A "$WORK/outside")"
req POST /v1/backup -d "{\"path\": \"$DATA/sub/ok.db\"}"
expect_status 200 "a backup in a subfolder of the backup folder"
stop_daemon

# --backup-dir moves the folder; a reserve larger than the disk refuses with 507 naming path.
start_daemon --backup-dir "$WORK/outside" --backup-reserve-mib 1073741824
req POST /v1/backup -d "{\"path\": \"$WORK/outside/x.db\"}"
expect_problem 507 path
[[ "$(json /type <<<"$BODY")" == /problems/insufficient-storage ]] || fail "507 type: $BODY"
[[ ! -e "$WORK/outside/x.db" ]] || fail "a backup refused for lack of space wrote its file"
stop_daemon
start_daemon --backup-dir "$WORK/outside"
req POST /v1/backup -d "{\"path\": \"$WORK/outside/x.db\"}"
expect_status 200 "a backup in --backup-dir"
req POST /v1/backup -d "{\"path\": \"$DATA/y.db\"}"
expect_problem 422 path
stop_daemon

# --- 4. Admission: every unfinished job counts, paused ones and evaluation jobs too -------------------
experiment() { jq -cn --slurpfile base "$WORK/long.json" '{base: $base[0], vary: {seed: [1, 2]}, runs: 1}'; }
start_daemon --max-unfinished-jobs 3
req POST /v1/experiments -d "$(experiment)"
expect_status 201 "the first experiment"
EXPERIMENT=$(json /id <<<"$BODY")
req POST "/v1/experiments/$EXPERIMENT/pause"
expect_status 200 "pause the first experiment"
req POST /v1/experiments -d "$(experiment)"
expect_problem 503
grep -q "unfinished" <<<"$BODY" || fail "the 503 does not say why: $BODY"
req POST /v1/jobs -d @"$WORK/long.json"
expect_status 201 "the third unfinished job"
LONG=$(json /id <<<"$BODY")
req POST /v1/jobs -d @"$WORK/tiny.json"
expect_problem 503
POLICY=$(curl -s "$URL/v1/jobs/$TINY/best" | json /id)
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1]}'
expect_problem 503
[[ "$(q "SELECT count(*) FROM jobs WHERE state IN ('queued', 'running', 'paused', 'interrupted')")" == 3 ]] ||
  fail "admission let more than 3 unfinished jobs in"
# A job that ends frees its place (the old flag name still works).
stop_daemon
start_daemon --max-queued-jobs 4
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1, 2, 3], "episode": {"settle_s": 0, "duration_s": 600}}'
expect_status 202 "an evaluation job within the limit"
EVALUATION=$(json /id <<<"$BODY")
req POST /v1/jobs -d @"$WORK/tiny.json"
expect_problem 503
req POST "/v1/jobs/$EVALUATION/cancel"
expect_status 200 "cancel the evaluation job"
req POST /v1/jobs -d @"$WORK/tiny.json"
expect_status 201 "a job once the evaluation job has ended"
stop_daemon

# --- 5. Past the store-size limit, new jobs get 507 and the running job goes on ----------------------
# The 150 MB ballast is past 100 MiB; the long job, created before, resumes at the start.
RUNNING=$LONG
start_daemon --max-store-mib 100 --max-unfinished-jobs 100
wait_state "$RUNNING" running
BEFORE=$(curl -s "$URL/v1/jobs/$RUNNING" | json /progress/generation)
req POST /v1/jobs -d @"$WORK/tiny.json"
expect_problem 507
[[ "$(json /type <<<"$BODY")" == /problems/insufficient-storage ]] || fail "507 type: $BODY"
req POST /v1/experiments -d "$(experiment)"
expect_problem 507
req POST "/v1/policies/$POLICY/evaluate" -d '{"seeds": [1]}'
expect_problem 507
wait_generation "$RUNNING" $((BEFORE + 2))
[[ "$(curl -s "$URL/v1/jobs/$RUNNING" | json /state)" == running ]] || fail "the running job did not go on"
# Deleting makes room again.
req DELETE "/v1/jobs/$BALLAST"
expect_status 200 "delete the ballast"
req POST /v1/jobs -d @"$WORK/tiny.json"
expect_status 201 "a job once the store is below its limit"
stop_daemon
check_integrity
echo "PASS disk"
