#!/usr/bin/env bash
# Crash-resume (DESIGN.md §9-§10, §15): kill -9 the daemon at several points of a running job (right
# after a commit, and in the middle of a generation), restart it, let the job finish: its final best
# genome and whole history (wall_s aside) are bit-identical to an uninterrupted run of the same spec;
# PRAGMA integrity_check is ok after every kill. Then SIGTERM mid-job: it stops within 2 s and the job
# resumes at the next start. Run for centralized, nlopt (resumed by replay), ccea, wave_grid and cmaes,
# and for the controller families beyond the sinusoid: a cpg searched by ccea (one agent per cable) and a
# feedback policy searched by centralized evolution.
# Then a job interrupted under an earlier version, when wave_grid was called handcoded, resumes, and so
# does one stored under looser request limits than today's.
source "$(dirname "$0")/common.sh"

# The best policy of a job, without what names its record: its kind, signals and genome.
best_policy() {
  curl -s "$URL/v1/jobs/$1/best" | python3 -c '
import json, sys
d = json.load(sys.stdin)
print(json.dumps({k: d.get(k) for k in ("kind", "cables", "genome", "reduced_genome", "oscillators", "gains")},
                 sort_keys=True))'
}

run_case() {
  local label=$1 spec=$2
  local generations
  generations=$(json /budget/generations <"$spec")

  # The reference: one uninterrupted run.
  DB="$WORK/$label-reference.db"
  start_daemon
  submit "$spec"
  local ref_id=$JOB_ID
  wait_state "$ref_id" completed
  local ref_history ref_best
  ref_history=$(history_without_wall "$ref_id")
  ref_best=$(best_policy "$ref_id")
  stop_daemon
  [[ $(wc -l <<<"$ref_history") == $((generations + 1)) ]] || fail "$label reference history: $ref_history"

  # The interrupted run: kill -9 right after commits and mid-generation, restarting each time.
  DB="$WORK/$label-crash.db"
  start_daemon
  submit "$spec"
  local id=$JOB_ID g=0 kills=0
  for point in after-commit mid-generation after-commit mid-generation; do
    wait_generation "$id" $((g + 1))
    g=$(json /progress/generation <<<"$BODY")
    ((g < generations)) || break
    if [[ $point == mid-generation ]]; then
      # Half a generation's wall time into the next generation (from the last committed row).
      local wall
      wall=$(curl -s "$URL/v1/jobs/$id/history?after=$((g - 1))" | json /history/0/wall_s)
      sleep "$(awk -v w="$wall" 'BEGIN { printf "%.3f", w / 2 }')"
    fi
    kill9_daemon
    kills=$((kills + 1))
    start_daemon
    req GET "/v1/jobs/$id"
    local state
    state=$(json /state <<<"$BODY")
    [[ $state == running || $state == interrupted || $state == completed ]] || fail "$label after restart: $BODY"
  done
  ((kills >= 2)) || fail "$label: only $kills kills landed before the job finished; make generations slower"
  wait_state "$id" completed
  [[ "$(history_without_wall "$id")" == "$ref_history" ]] ||
    fail "$label history after $kills kills differs:"$'\n'"$(history_without_wall "$id")"$'\n'"reference:"$'\n'"$ref_history"
  [[ "$(best_policy "$id")" == "$ref_best" ]] || fail "$label best policy differs"

  # SIGTERM while running: stops within 2 s; the job resumes and ends the same.
  submit "$spec"
  local term_id=$JOB_ID
  wait_generation "$term_id" 1
  stop_daemon
  check_integrity
  start_daemon
  wait_state "$term_id" completed
  [[ "$(history_without_wall "$term_id")" == "$ref_history" ]] || fail "$label history after SIGTERM differs"
  stop_daemon
  check_integrity
  echo "$label: $kills kills, identical history and best"
}

# Generations of 8 evaluations of 1 s settle + 3 s control: long enough to land kills inside them.
cat >"$WORK/centralized.json" <<'EOF'
{"algorithm": {"name": "centralized", "population": 8, "survivors": 4},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 8}, "seed": 5}
EOF
cat >"$WORK/nlopt.json" <<'EOF'
{"algorithm": {"name": "nlopt", "nlopt_algorithm": "LN_SBPLX", "samples": 6},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 6}, "seed": 9}
EOF

cat >"$WORK/ccea.json" <<'EOF'
{"algorithm": {"name": "ccea", "population": 4, "survivors": 2, "samples": 8},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 8}, "seed": 6}
EOF
cat >"$WORK/wave_grid.json" <<'EOF'
{"algorithm": {"name": "wave_grid", "grid": [16, 4], "samples": 8},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 8}, "seed": 7}
EOF
cat >"$WORK/cmaes.json" <<'EOF'
{"algorithm": {"name": "cmaes", "population": 8},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 8}, "seed": 8}
EOF

# The robust objective: 2 jittered episodes per candidate on common random numbers (the seeds of a
# generation's repeats, shared by its candidates), so kills land between a generation's draws too.
cat >"$WORK/robust.json" <<'EOF'
{"algorithm": {"name": "centralized", "population": 6, "survivors": 3},
 "objective": {"repeats": 2, "common_random_numbers": true}, "condition": {"start_jitter_m": 0.05},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 6}, "seed": 10}
EOF

# The other controller families: a cpg (7 genes a cable, CCEA's one agent per cable) and a feedback map
# (9 shared genes) that reads the sensors at 50 Hz with noise, so the kills land inside closed-loop
# episodes whose sensor draws must resume too.
cat >"$WORK/cpg.json" <<'EOF'
{"algorithm": {"name": "ccea", "population": 4, "survivors": 2, "samples": 8, "genes_per_agent": 7},
 "policy": {"kind": "cpg"},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 8}, "seed": 11}
EOF
cat >"$WORK/feedback.json" <<'EOF'
{"algorithm": {"name": "centralized", "population": 8, "survivors": 4}, "policy": {"kind": "feedback"},
 "condition": {"sensors": {"rate_hz": 50, "orientation_noise_rad": 0.02, "contact_miss_probability": 0.1}},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 8}, "seed": 12}
EOF

run_case centralized "$WORK/centralized.json"
run_case cpg "$WORK/cpg.json"
run_case feedback "$WORK/feedback.json"
run_case nlopt "$WORK/nlopt.json"
run_case ccea "$WORK/ccea.json"
run_case wave_grid "$WORK/wave_grid.json"
run_case cmaes "$WORK/cmaes.json"

# A job interrupted under an earlier version, when the grid search was called handcoded: its stored spec
# and its checkpoint name the algorithm "handcoded" with a "grid" (optim::UpgradeStoredAlgorithm reads
# that as wave_grid). Made from a wave_grid job killed after a commit by writing the old name into the
# store (the checkpoint is MessagePack, where either name is a 9-byte string), it resumes as wave_grid and
# ends with the history of an uninterrupted run.
cat >"$WORK/old_name.json" <<'EOF'
{"algorithm": {"name": "wave_grid", "grid": [8, 4], "samples": 4},
 "episode": {"settle_s": 1, "duration_s": 3}, "budget": {"generations": 8}, "seed": 7}
EOF
# killed_job_rewritten LABEL PYTHON: submits old_name.json to a fresh daemon on $DB, kills it -9 after
# the job's first commit and runs PYTHON on the store the kill left (`db`, the job's id `job` bound), then
# commits. The kill must land before the job ends, or there is nothing to resume: that is read in the
# store, not from a restarted daemon, which may finish the last generation before it is asked. Sets JOB_ID.
killed_job_rewritten() {
  local label=$1 rewrite=$2
  start_daemon
  submit "$WORK/old_name.json"
  wait_generation "$JOB_ID" 1
  kill9_daemon
  python3 - "$DB" "$JOB_ID" "$rewrite" <<'EOF' || fail "the $label job could not be rewritten"
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
job = int(sys.argv[2])
state, generation = db.execute("SELECT state, generation FROM jobs WHERE id = ?", (job,)).fetchone()
assert state == "running" and generation < 8, f"the job was {state} at generation {generation} when killed; make it slower"
exec(sys.argv[3])
db.commit()
EOF
}

DB="$WORK/old-name.db"
killed_job_rewritten old-name '
db.execute("UPDATE jobs SET spec = json_set(spec, ?, ?) WHERE id = ?", ("$.algorithm.name", "handcoded", job))
rows = db.execute("SELECT generation, state FROM checkpoints WHERE job_id = ?", (job,)).fetchall()
assert rows, "no checkpoint to rewrite"
for generation, state in rows:
    assert state.count(b"\xa9wave_grid") == 1, state
    db.execute("UPDATE checkpoints SET state = ? WHERE job_id = ? AND generation = ?",
               (state.replace(b"\xa9wave_grid", b"\xa9handcoded"), job, generation))
'
OLD_ID=$JOB_ID
start_daemon
req GET "/v1/jobs/$OLD_ID"
[[ $(json /spec/algorithm/name <<<"$BODY") == handcoded ]] || fail "the old spec was not written: $BODY"
wait_state "$OLD_ID" completed
submit "$WORK/old_name.json"
wait_state "$JOB_ID" completed
[[ "$(history_without_wall "$OLD_ID")" == "$(history_without_wall "$JOB_ID")" ]] ||
  fail "the resumed old-name job's history differs:"$'\n'"$(history_without_wall "$OLD_ID")"$'\n'"$(history_without_wall "$JOB_ID")"
[[ "$(curl -s "$URL/v1/jobs/$OLD_ID/best" | json /cables)" == "$(curl -s "$URL/v1/jobs/$JOB_ID/best" | json /cables)" ]] ||
  fail "the resumed old-name job's best differs"
stop_daemon
check_integrity
echo "old name: a handcoded grid job of an earlier version resumed as wave_grid, identical history and best"

# A job accepted under looser limits resumes (DESIGN.md §9): its stored spec is decoded, never judged again
# against today's request limits. Made from a job killed after a commit by writing into its stored spec
# what a request may not ask today (a held-out test of 101 seeds, at most 100; a 300-byte name, at most
# 200): it resumes, completes, and tests its best on the 101 seeds.
DB="$WORK/looser.db"
killed_job_rewritten looser-limit '
db.execute("UPDATE jobs SET spec = json_set(spec, ?, 101, ?, ?) WHERE id = ?", ("$.test.seeds", "$.name", "n" * 300, job))
'
LOOSE_ID=$JOB_ID
start_daemon
wait_state "$LOOSE_ID" completed
[[ $(json /spec/test/seeds <<<"$BODY") == 101 && $(json /best_test/seeds <<<"$BODY") == 101 ]] ||
  fail "the looser-limit job did not test on its 101 seeds: $BODY"
req POST /v1/jobs -d "$(python3 -c 'import json, sys; s = json.load(open(sys.argv[1])); s["test"] = {"seeds": 101}; print(json.dumps(s))' "$WORK/old_name.json")"
[[ $STATUS == 422 && $(json /errors/0/field <<<"$BODY") == test.seeds ]] || fail "a request for 101 test seeds: $STATUS $BODY"
stop_daemon
check_integrity
echo "looser limits: a job stored with a test of 101 seeds (a request may ask 100) resumed and tested on them"
run_case robust "$WORK/robust.json"
echo "PASS crash_resume"
