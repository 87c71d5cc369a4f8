#!/usr/bin/env bash
# The tensegrity CLI as a newcomer meets it, through the real binary against a live daemon: --version,
# the connection error with no daemon (exit 3), TENSEGRITY_URL / TENSEGRITY_TOKEN and flags winning over
# them, the daemon's default token file found in the working folder (loopback URLs only), tables by default and --json for scripts, the eta only while a job runs, and the thin verbs
# (extend, delete, history, population, evaluate) with their exit codes.
source "$(dirname "$0")/common.sh"

# cli ARGS...: runs the CLI; sets RC, OUT (stdout) and ERR (stderr).
cli() {
  RC=0
  "$TENSEGRITY" "$@" >"$WORK/out" 2>"$WORK/err" || RC=$?
  OUT=$(cat "$WORK/out")
  ERR=$(cat "$WORK/err")
}
expect_rc() {
  [[ "$RC" == "$1" ]] || fail "${2:-cli}: exit $RC, expected $1; stdout: $OUT; stderr: $ERR"
}

cat >"$WORK/long.json" <<'JSON'
{"name": "long walk", "algorithm": {"name": "random", "samples": 4}, "episode": {"settle_s": 1, "duration_s": 2},
 "budget": {"generations": 1000}, "seed": 2}
JSON
cat >"$WORK/short.json" <<'JSON'
{"name": "short walk", "algorithm": {"name": "random", "samples": 4}, "episode": {"settle_s": 1, "duration_s": 2},
 "budget": {"generations": 2}, "seed": 3}
JSON

# --version prints the project version of CMakeLists.txt.
VERSION=$(sed -n 's/^project(tensegrityd VERSION \([0-9.]*\) .*/\1/p' "$(dirname "$0")/../../CMakeLists.txt")
[[ -n "$VERSION" ]] || fail "no version in CMakeLists.txt"
cli --version
expect_rc 0 --version
[[ "$OUT" == "tensegrity $VERSION" ]] || fail "--version: $OUT"

# --help shows defaults; --quiet only where progress is drawn.
cli jobs --help
grep -q -- '--limit.*=50' <<<"$OUT" || fail "jobs --help lacks the --limit default: $OUT"
grep -q -- '--url.*=http://127.0.0.1:8080' <<<"$OUT" || fail "jobs --help lacks the --url default: $OUT"
grep -q -- '--quiet' <<<"$OUT" && fail "jobs --help offers --quiet"
# The spec reference: every field with its range and default, from the declarations the daemon uses;
# submit --help points to it; an unknown block is a usage error.
cli spec condition
expect_rc 0 "spec condition"
grep -q 'condition.noise  *number \[0, 10\] (default 0.0)' <<<"$OUT" || fail "spec condition lacks condition.noise: $OUT"
cli submit --help
grep -q 'tensegrity spec' <<<"$OUT" || fail "submit --help does not point to tensegrity spec: $OUT"
cli spec wind
expect_rc 2 "spec wind"
cli wait --help
grep -q -- '--quiet' <<<"$OUT" || fail "wait --help lacks --quiet"

# No daemon: the error names the URL and how to start one; exit 3. A port nothing listens on: bind a
# daemon, stop it, and reuse its port.
start_daemon --concurrent-jobs 1
DEAD_URL=$URL
stop_daemon
cli jobs --url "$DEAD_URL"
expect_rc 3 "no daemon"
grep -q "cannot reach $DEAD_URL" <<<"$ERR" || fail "connection error lacks the URL: $ERR"
grep -q "is tensegrityd running? start it with: tensegrityd" <<<"$ERR" || fail "connection error lacks the hint: $ERR"
TENSEGRITY_URL=$DEAD_URL cli status 1
expect_rc 3 "no daemon via TENSEGRITY_URL"
grep -q "cannot reach $DEAD_URL" <<<"$ERR" || fail "TENSEGRITY_URL not used: $ERR"

start_daemon --concurrent-jobs 1
export TENSEGRITY_URL=$URL

# The flag wins over the environment.
TENSEGRITY_URL=$DEAD_URL cli jobs --url "$URL"
expect_rc 0 "--url over TENSEGRITY_URL"

# submit: a summary by default, the resource with --json; the id is read from the reply.
cli submit --spec "$WORK/long.json" --json
expect_rc 0 "submit --json"
LONG=$(json /id <<<"$OUT") || fail "submit --json is not JSON: $OUT"
cli submit --spec "$WORK/short.json"
expect_rc 0 submit
grep -q '^job: *[0-9]' <<<"$OUT" || fail "submit summary: $OUT"
SHORT=$(sed -n 's/^job: *\([0-9]*\)$/\1/p' <<<"$OUT")
grep -q '^state: *queued' <<<"$OUT" || fail "submit summary state: $OUT"
wait_generation "$LONG" 1

# jobs: a table with its header and no genomes or specs; --json parses and holds the specs.
cli jobs
expect_rc 0 jobs
head -n 1 <<<"$OUT" | grep -Eq '^id +name +state +algorithm +generation +evaluations +best_fitness_m +updated_at$' ||
  fail "jobs header: $OUT"
grep -Eq "^$LONG +long walk +running +random " <<<"$OUT" || fail "jobs row of $LONG: $OUT"
grep -q 'genome\|spec\|{' <<<"$OUT" && fail "jobs prints specs: $OUT"
(($(wc -l <<<"$OUT") == 3)) || fail "jobs: expected a header and 2 rows: $OUT"
cli jobs --json
expect_rc 0 "jobs --json"
[[ "$(json --length /jobs <<<"$OUT")" == 2 ]] || fail "jobs --json: $OUT"
json /jobs/0/spec/algorithm/name <<<"$OUT" >/dev/null || fail "jobs --json lacks specs: $OUT"

# status of a running job shows the eta; of a paused one, none.
cli status "$LONG"
expect_rc 0 status
grep -q '^state: *running' <<<"$OUT" || fail "status running: $OUT"
grep -q '^generation: *[0-9]* / 1000$' <<<"$OUT" || fail "status generation: $OUT"
grep -q '^eta_s:' <<<"$OUT" || fail "running status lacks eta_s: $OUT"
cli pause "$LONG"
expect_rc 0 pause
grep -q '^state: *paused' <<<"$OUT" || fail "pause: $OUT"
cli status "$LONG"
grep -q '^eta_s:' <<<"$OUT" && fail "paused status shows an eta: $OUT"
cli pause "$LONG"
expect_rc 1 "second pause"
grep -q "HTTP 409" <<<"$ERR" || fail "second pause: $ERR"

# extend: adds to the budget; exactly one of --generations / --evaluations.
cli extend "$LONG" --generations 5 --json
expect_rc 0 extend
[[ "$(json /spec/budget/generations <<<"$OUT")" == 1005 ]] || fail "extend: $OUT"
cli extend "$LONG"
expect_rc 2 "extend without a count"
cli extend "$LONG" --generations 1 --evaluations 1
expect_rc 2 "extend with both counts"
cli extend "$LONG" --generations 0
expect_rc 2 "extend by 0"
cli cancel "$LONG"
expect_rc 0 cancel
grep -q '^state: *cancelled' <<<"$OUT" || fail "cancel: $OUT"
grep -q '^eta_s:' <<<"$OUT" && fail "cancelled job shows an eta: $OUT"

# wait: ends with the summary, exit 0 for a completed job; no eta on the final progress line.
cli wait "$SHORT"
expect_rc 0 wait
grep -q '^state: *completed' <<<"$OUT" || fail "wait: $OUT"
LAST_FRAME=${ERR##*$'\r'}
grep -q 'generation 2/2' <<<"$LAST_FRAME" || fail "the final progress line: $LAST_FRAME"
grep -q 'eta' <<<"$LAST_FRAME" && fail "the final progress line of a completed job shows an eta: $LAST_FRAME"
cli wait "$LONG" --quiet
expect_rc 1 "wait on a cancelled job"
[[ -z "$ERR" ]] || fail "wait --quiet drew progress: $ERR"

# history: a table, --json, and --csv as the daemon writes it.
cli history "$SHORT"
expect_rc 0 history
head -n 1 <<<"$OUT" | grep -Eq '^generation +evaluations +best_m' || fail "history header: $OUT"
(($(wc -l <<<"$OUT") == 3)) || fail "history: expected a header and 2 rows: $OUT"
cli history "$SHORT" --json
[[ "$(json --length /history <<<"$OUT")" == 2 ]] || fail "history --json: $OUT"
cli history "$SHORT" --csv
[[ "$OUT" == "$(curl -s "$URL/v1/jobs/$SHORT/history?format=csv")" ]] || fail "history --csv differs from the API"

# events: the log of the long job (created, started, paused, extended, cancelled), oldest first.
cli events "$LONG"
expect_rc 0 events
head -n 1 <<<"$OUT" | grep -Eq '^id +at +kind +message' || fail "events header: $OUT"
sed -n 2p <<<"$OUT" | grep -q 'created as queued' || fail "the first event is the creation: $OUT"
grep -q 'running -> paused' <<<"$OUT" || fail "events lack the pause: $OUT"
grep -q ' extend ' <<<"$OUT" || fail "events lack the extension: $OUT"
tail -n 1 <<<"$OUT" | grep -q -- '-> cancelled' || fail "the last event is the cancellation: $OUT"
cli events "$LONG" --limit 1
(($(wc -l <<<"$OUT") == 3)) && grep -q '^(more: --after [0-9]*)$' <<<"$OUT" || fail "events --limit 1: $OUT"
cli events "$LONG" --json --after "$(sed -n 's/^(more: --after \([0-9]*\))$/\1/p' <<<"$OUT")"
[[ "$(json /events/0/message <<<"$OUT")" == "queued -> running"* ]] || fail "events --after: $OUT"
cli events "$LONG" --after -1
expect_rc 2 "events --after -1"

# population: the daemon's JSON.
cli population "$SHORT"
expect_rc 0 population
json /populations <<<"$OUT" >/dev/null || fail "population: $OUT"

# policies: a table; best: the policy JSON.
cli policies
expect_rc 0 policies
head -n 1 <<<"$OUT" | grep -Eq '^id +job_id +generation +fitness_m +created_at$' || fail "policies header: $OUT"
cli best "$SHORT"
expect_rc 0 best
POLICY=$(json /id <<<"$OUT")
FITNESS=$(json /fitness_m <<<"$OUT")

# trajectory of a stored policy (--policy-id, simulated by the daemon) equals the local trajectory of
# its exported JSON (same robot, condition, episode, seed); --policy and --policy-id exclude each other,
# and --url only goes with --policy-id.
echo "$OUT" >"$WORK/best.json"
"$TENSEGRITY" trajectory --policy "$WORK/best.json" --fps 10 --seed 4 | json /frames >"$WORK/local_frames.json" ||
  fail "local trajectory"
(($(json --length "" <"$WORK/local_frames.json") > 10)) || fail "local trajectory has too few frames"
cli trajectory --policy-id "$POLICY" --fps 10 --seed 4
expect_rc 0 "trajectory --policy-id"
[[ "$(json /frames <<<"$OUT")" == "$(cat "$WORK/local_frames.json")" ]] ||
  fail "the daemon's trajectory of policy $POLICY differs from the local one"
cli trajectory --policy "$WORK/best.json" --policy-id "$POLICY"
expect_rc 2 "trajectory with --policy and --policy-id"
cli trajectory --policy "$WORK/best.json" --url "$URL"
expect_rc 2 "trajectory --url without --policy-id"
cli trajectory
expect_rc 2 "trajectory without a policy"
grep -q -- "--policy-id" <<<"$ERR" || fail "trajectory without a policy: $ERR"

# evaluate: an evaluation job on the given seeds; the deterministic condition reproduces the fitness.
cli evaluate "$POLICY" --seeds 1,2 --json
expect_rc 0 evaluate
EVAL=$(json /id <<<"$OUT")
[[ "$(json /spec/seeds <<<"$OUT")" == "[1,2]" ]] || fail "evaluate seeds: $OUT"
cli wait "$EVAL" --quiet --json
expect_rc 0 "wait evaluation"
[[ "$(json /results/1/distance_m <<<"$OUT")" == "$FITNESS" ]] || fail "evaluation result: $OUT"
cli evaluate "$POLICY" --episode '{"dt_s": -1}'
expect_rc 1 "evaluate with a bad episode"
grep -q 'episode.dt_s' <<<"$ERR" || fail "evaluate error names the field: $ERR"

# delete: a job that is not running; then 404 (exit 1).
cli delete "$LONG"
expect_rc 0 delete
cli status "$LONG"
expect_rc 1 "status of a deleted job"
grep -q "HTTP 404" <<<"$ERR" || fail "deleted: $ERR"

# TENSEGRITY_TOKEN: used when no --token-file is given; --token-file wins.
stop_daemon
echo "s3cret-token-of-the-cli-test" >"$WORK/token"
echo "wrong" >"$WORK/wrong"
start_daemon --token-file "$WORK/token"
export TENSEGRITY_URL=$URL
cli jobs
expect_rc 1 "no token"
grep -q "HTTP 401" <<<"$ERR" || fail "no token: $ERR"
TENSEGRITY_TOKEN=s3cret-token-of-the-cli-test cli jobs
expect_rc 0 "TENSEGRITY_TOKEN"
TENSEGRITY_TOKEN=s3cret-token-of-the-cli-test cli jobs --token-file "$WORK/wrong"
expect_rc 1 "--token-file over TENSEGRITY_TOKEN"
cli jobs --token-file "$WORK/token"
expect_rc 0 "--token-file"
stop_daemon

# The default token (docs/cli.md, "The token"): with no flag and no environment, the CLI reads
# data/tensegrity.token of its working folder (the daemon's is $WORK/data), for a loopback URL only;
# $TENSEGRITY_TOKEN_FILE comes before it, $TENSEGRITY_TOKEN before that, --token-file first.
start_daemon --listen 0.0.0.0:0  # reachable on loopback and on this machine's other addresses
export TENSEGRITY_URL=$URL
unset TENSEGRITY_TOKEN  # nothing set, as for a user
mkdir -p "$WORK/elsewhere"
cd "$WORK"
cli jobs
expect_rc 0 "the default token file of the working folder"
cli jobs --url "http://localhost:${URL##*:}"
expect_rc 0 "localhost is loopback"
TENSEGRITY_TOKEN_FILE="$WORK/wrong" cli jobs
expect_rc 1 "\$TENSEGRITY_TOKEN_FILE before the default file"
TENSEGRITY_TOKEN=wrong TENSEGRITY_TOKEN_FILE="$TOKEN_FILE" cli jobs
expect_rc 1 "\$TENSEGRITY_TOKEN before \$TENSEGRITY_TOKEN_FILE"
TENSEGRITY_TOKEN=wrong cli jobs --token-file "$TOKEN_FILE"
expect_rc 0 "--token-file before \$TENSEGRITY_TOKEN"
TENSEGRITY_TOKEN_FILE="$WORK/missing" cli jobs
expect_rc 2 "an unreadable \$TENSEGRITY_TOKEN_FILE"
grep -q "cannot read '$WORK/missing'" <<<"$ERR" || fail "unreadable \$TENSEGRITY_TOKEN_FILE: $ERR"
# Another address of this machine: the default token is not sent there (401), an explicit one is.
OTHER=$(hostname -I 2>/dev/null | tr ' ' '\n' | grep -E '^[0-9]+\.[0-9]+\.[0-9]+\.[0-9]+$' | grep -v '^127\.' | head -n 1 || true)
if [[ -n "$OTHER" ]]; then
  cli jobs --url "http://$OTHER:${URL##*:}"
  expect_rc 1 "the default token sent to $OTHER"
  grep -q "HTTP 401" <<<"$ERR" || fail "non-loopback URL: $ERR"
  TENSEGRITY_TOKEN_FILE="$TOKEN_FILE" cli jobs --url "http://$OTHER:${URL##*:}"
  expect_rc 0 "\$TENSEGRITY_TOKEN_FILE to $OTHER"
else
  echo "SKIP: no non-loopback IPv4 address here: the default token's loopback rule is not checked"
fi
cd "$WORK/elsewhere"
cli jobs
expect_rc 1 "no token file in the working folder"
grep -q "HTTP 401" <<<"$ERR" || fail "no token: $ERR"
grep -q "data/tensegrity.token" <<<"$ERR" || fail "the 401 does not say where the CLI looks for the token: $ERR"
TENSEGRITY_TOKEN_FILE="$TOKEN_FILE" cli jobs
expect_rc 0 "\$TENSEGRITY_TOKEN_FILE"
cd - >/dev/null
stop_daemon
echo "PASS"
