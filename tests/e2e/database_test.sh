#!/usr/bin/env bash
# The database file: after SIGTERM the .db alone holds everything (WAL checkpointed, connections
# closed); POST /v1/backup and `tensegrity backup` write consistent copies while a job commits
# generations, and refuse paths that are relative, exist or are not .db files.
source "$(dirname "$0")/common.sh"

cat >"$WORK/tiny.json" <<'EOF'
{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 1, "duration_s": 1},
 "budget": {"generations": 3}, "seed": 5}
EOF
cat >"$WORK/long.json" <<'EOF'
{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 1, "duration_s": 1},
 "budget": {"generations": 5000}, "seed": 6}
EOF

# q FILE SQL: one value from a database file, read by the sqlite3 shell.
q() { sqlite3 "$1" "$2"; }

# The generations of job $2 in database $1, every column but wall_s, in order.
rows() { q "$1" "SELECT generation, evaluations, best_m, best_so_far_m, mean_m, median_m, worst_m FROM generations WHERE job_id = $2 ORDER BY generation"; }

# --- 1. A clean stop leaves a .db that stands alone -------------------------------------------------
start_daemon
submit "$WORK/tiny.json"
TINY=$JOB_ID
wait_state "$TINY" completed
stop_daemon
if [[ -e "$DB-wal" ]]; then
  [[ ! -s "$DB-wal" ]] || fail "the -wal file still holds $(stat -c %s "$DB-wal") bytes after SIGTERM"
fi
mkdir "$WORK/copy"
cp "$DB" "$WORK/copy/only.db"  # the .db alone, as a user shares it
[[ "$(q "$WORK/copy/only.db" 'PRAGMA integrity_check')" == ok ]] || fail "copied .db: integrity"
[[ "$(q "$WORK/copy/only.db" "SELECT state FROM jobs WHERE id = $TINY")" == completed ]] ||
  fail "copied .db lacks the completed job"
[[ "$(q "$WORK/copy/only.db" "SELECT count(*) FROM generations WHERE job_id = $TINY")" == 3 ]] ||
  fail "copied .db lacks the job's 3 generations"
[[ "$(q "$WORK/copy/only.db" "SELECT count(*) FROM policies WHERE job_id = $TINY")" == 1 ]] ||
  fail "copied .db lacks the job's best policy"

# --- 2. Online backups while a job commits generations -----------------------------------------------
# The backups of this test go to $WORK (the backup folder is the database's folder by default).
start_daemon --concurrent-jobs 1 --backup-dir "$WORK"
submit "$WORK/long.json"
LONG=$JOB_ID
wait_generation "$LONG" 2
BEFORE=$(curl -s "$URL/v1/jobs/$LONG" | json /progress/generation)
req POST /v1/backup -d "{\"path\": \"$WORK/online.db\"}"
expect_status 200 backup
AFTER=$(curl -s "$URL/v1/jobs/$LONG" | json /progress/generation)
[[ "$(json /path <<<"$BODY")" == "$WORK/online.db" ]] || fail "backup path: $BODY"
[[ "$(json /size_bytes <<<"$BODY")" == "$(stat -c %s "$WORK/online.db")" ]] || fail "backup size: $BODY"
[[ "$(q "$WORK/online.db" 'PRAGMA integrity_check')" == ok ]] || fail "backup: integrity"
[[ "$(q "$WORK/online.db" 'PRAGMA journal_mode')" == delete ]] || fail "backup is not a single file"
# The backup is one commit's state: the job's progress is its newest history row, taken between the
# two reads around the request.
SAVED=$(q "$WORK/online.db" "SELECT count(*) FROM generations WHERE job_id = $LONG")
[[ "$(q "$WORK/online.db" "SELECT generation FROM jobs WHERE id = $LONG")" == "$SAVED" ]] ||
  fail "backup: job progress and history disagree"
((BEFORE <= SAVED && SAVED <= AFTER)) || fail "backup holds $SAVED generations, not in [$BEFORE, $AFTER]"
[[ "$(q "$WORK/online.db" "SELECT count(*) FROM generations WHERE job_id = $TINY")" == 3 ]] ||
  fail "backup lacks the first job"

# The CLI verb; a relative FILE is taken from the caller's folder.
wait_generation "$LONG" $((SAVED + 2))
"$TENSEGRITY" backup --url "$URL" "$WORK/cli.db" >"$WORK/cli.out" || fail "tensegrity backup failed"
[[ "$(json /path <"$WORK/cli.out")" == "$WORK/cli.db" ]] || fail "tensegrity backup output: $(cat "$WORK/cli.out")"
(cd "$WORK" && "$TENSEGRITY" backup --url "$URL" rel.db >/dev/null) || fail "tensegrity backup rel.db"
[[ "$(q "$WORK/rel.db" 'PRAGMA integrity_check')" == ok ]] || fail "rel.db: integrity"
CLI_SAVED=$(q "$WORK/cli.db" "SELECT count(*) FROM generations WHERE job_id = $LONG")
((CLI_SAVED > SAVED)) || fail "the second backup does not hold the newer generations"
if "$TENSEGRITY" backup --url "$URL" "$WORK/cli.db" 2>"$WORK/cli.err"; then
  fail "tensegrity backup overwrote an existing file"
fi
grep -q "path" "$WORK/cli.err" || fail "tensegrity backup error does not name the path: $(cat "$WORK/cli.err")"

# Refusals, each naming the field; no file is created or replaced.
req POST /v1/backup -d '{"path": "relative.db"}'
expect_problem 422 path
req POST /v1/backup -d "{\"path\": \"$WORK/online.db\"}"
expect_problem 422 path
req POST /v1/backup -d "{\"path\": \"$WORK/x.txt\"}"
expect_problem 422 path
req POST /v1/backup -d "{\"path\": \"$WORK/no/such/folder.db\"}"
expect_problem 422 path
req POST /v1/backup -d "{\"path\": \"$WORK/copy/../up.db\"}"
expect_problem 422 path
req POST /v1/backup -d '{}'
expect_problem 422 path
req POST /v1/backup -d "{\"path\": \"$WORK/y.db\", \"overwrite\": true}"
expect_problem 422 overwrite
req POST /v1/backup -d '{"path": '
expect_problem 400
[[ ! -e "$WORK/x.txt" && ! -e "$WORK/y.db" && ! -e "$WORK/up.db" ]] || fail "a refused backup made a file"
ls -A "$WORK" | grep -q partial && fail "a temporary backup file was left behind"

# After the stop, each backup's history is a prefix of the job's full history, value for value.
stop_daemon
LIVE=$(rows "$DB" "$LONG")
for copy in online cli; do
  BACKUP_ROWS=$(rows "$WORK/$copy.db" "$LONG")
  [[ "$LIVE" == "$BACKUP_ROWS"* ]] || fail "$copy.db history is not a prefix of the job's history"
done
[[ ! -s "$DB-wal" ]] || fail "the -wal file is not empty after the second SIGTERM"

# --- 3. With a token, a backup needs it like every other route ------------------------------------
echo "s3cret-token-for-backup" >"$WORK/token"
start_daemon --token-file "$WORK/token" --backup-dir "$WORK"
req POST /v1/backup -d "{\"path\": \"$WORK/tok.db\"}"
expect_problem 401
[[ ! -e "$WORK/tok.db" ]] || fail "an unauthorised backup made a file"
req POST /v1/backup -H "Authorization: Bearer s3cret-token-for-backup" -d "{\"path\": \"$WORK/tok.db\"}"
expect_status 200 "backup with token"
stop_daemon
echo PASS
