#!/usr/bin/env bash
# The tensegrity CLI as a newcomer meets it, through the real binary against a live daemon: --version,
# the connection error with no daemon (exit 3), TENSEGRITY_URL / TENSEGRITY_TOKEN and flags winning over
# them, the daemon's default token file found in the working folder (loopback URLs only), tables by default and --json for scripts, the eta only while a job runs, and the thin verbs
# (extend, delete, history, population, evaluate) with their exit codes; and the conventions of gh and
# kubectl: client flags before or after the verb, "-" as stdin, submit --wait, -o table|json|csv on every
# listing, --all across pages, the experiment verbs, usage errors (exit 2) before any request, no \r
# frames on a redirected stderr, and the completion scripts and man page generated from the verb table.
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
VERSION=$(head -n 1 "$(dirname "$0")/../../clients/python/tensegrity_client/VERSION")
[[ -n "$VERSION" ]] || fail "no version in clients/python/tensegrity_client/VERSION"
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
(($(wc -l <<<"$OUT") == 3)) && grep -q '^(more: --all, or --after [0-9]*)$' <<<"$OUT" || fail "events --limit 1: $OUT"
cli events "$LONG" --json --after "$(sed -n 's/^(more: --all, or --after \([0-9]*\))$/\1/p' <<<"$OUT")"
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
# --seed-format string (before or after the verb): every seed as its digits, for jq 1.6, which rounds
# integers past 2^53; the policy written so evaluates, at its evaluation seed, to its fitness.
BEST_OUT=$OUT
SEED=$(json /evaluation_seed <<<"$OUT")
[[ $SEED =~ ^[0-9]+$ ]] || fail "best has no evaluation_seed: $OUT"
cli --seed-format string best "$SHORT"
expect_rc 0 "best --seed-format string"
grep -q "\"evaluation_seed\": \"$SEED\"" <<<"$OUT" || fail "--seed-format string: $(grep evaluation_seed <<<"$OUT")"
echo "$OUT" >"$WORK/best_strings.json"
cli eval --policy "$WORK/best_strings.json" --seed "$SEED"
expect_rc 0 "eval of a policy file with its seed as digits"
[[ "$(json /distance_m <<<"$OUT")" == "$FITNESS" ]] ||
  fail "the policy with string seeds evaluates to $(json /distance_m <<<"$OUT") m at its seed, not $FITNESS"
cli status "$SHORT" -o json --seed-format string
expect_rc 0 "status -o json --seed-format string"
[[ $(json /spec/seed <<<"$OUT") =~ ^[0-9]+$ ]] && grep -q '"seed": "[0-9]*"' <<<"$OUT" ||
  fail "status --seed-format string: the spec's seed is not a string: $(grep '"seed"' <<<"$OUT")"
OUT=$BEST_OUT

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

# ---- the conventions of gh and kubectl (docs/cli.md) ----

# The client flags go before or after the verb; before a local verb they are a usage error.
TENSEGRITY_URL=$DEAD_URL cli --url "$URL" jobs
expect_rc 0 "--url before the verb"
TENSEGRITY_URL=$DEAD_URL cli --url "$URL" --json status "$SHORT"
expect_rc 0 "--url --json before the verb"
[[ "$(json /id <<<"$OUT")" == "$SHORT" ]] || fail "--json before the verb: $OUT"
cli -o json experiment status 999999
expect_rc 1 "-o before a grouped verb"
grep -q "HTTP 404" <<<"$ERR" || fail "-o before experiment status: $ERR"
cli --url "$URL" eval --policy "$WORK/best.json"
expect_rc 2 "--url before a local verb"
grep -q -- "--url is for the client verbs" <<<"$ERR" || fail "--url before eval: $ERR"

# "-" reads standard input: --spec - from a pipe, --policy -.
OUT=$(cat "$WORK/short.json" | "$TENSEGRITY" submit --spec - -o json) || fail "submit --spec - from a pipe"
[[ "$(json /name <<<"$OUT")" == "short walk" ]] || fail "submit --spec -: $OUT"
PIPED=$(json /id <<<"$OUT")
FROM_FILE=$("$TENSEGRITY" eval --policy "$WORK/best.json" --seed 4 | json /distance_m)
FROM_STDIN=$("$TENSEGRITY" eval --policy - --seed 4 <"$WORK/best.json" | json /distance_m) || fail "eval --policy -"
[[ "$FROM_STDIN" == "$FROM_FILE" ]] || fail "eval --policy - gives $FROM_STDIN, the file $FROM_FILE"

# submit --wait: the progress, then the summary, exit 0 once completed. Stderr is a file here, not a
# terminal: no \r frames, only the last progress line, once.
cli submit --spec "$WORK/short.json" --wait
expect_rc 0 "submit --wait"
grep -q '^state: *completed' <<<"$OUT" || fail "submit --wait summary: $OUT"
[[ "$ERR" != *$'\r'* ]] || fail "submit --wait wrote \\r frames to a redirected stderr: $(od -c <<<"$ERR" | head)"
(($(wc -l <<<"$ERR") == 1)) && grep -Eq '^(\[[# ]+\] )?generation 2/2  evaluations [0-9]+  best [0-9.-]+ m$' <<<"$ERR" ||
  fail "submit --wait: expected one plain progress line on stderr: $ERR"
cli wait "$SHORT"
[[ "$ERR" != *$'\r'* ]] || fail "wait wrote \\r frames to a redirected stderr"
# On a terminal (script(1) gives the CLI one) the line is drawn in place, with \r.
if command -v script >/dev/null; then
  script -qec "$(printf '%q ' "$TENSEGRITY" wait "$SHORT")" /dev/null >"$WORK/tty" </dev/null || fail "wait on a terminal"
  grep -q $'\r.*generation 2/2' "$WORK/tty" || fail "wait on a terminal drew no \\r frame: $(od -c "$WORK/tty" | head)"
else
  echo "SKIP: no script(1) here: the frames on a terminal are not checked"
fi
cli submit --spec "$WORK/short.json" --wait --quiet -o json
expect_rc 0 "submit --wait --quiet -o json"
[[ "$(json /state <<<"$OUT")" == completed && -z "$ERR" ]] || fail "submit --wait --quiet -o json: $OUT $ERR"
# A job cancelled while submit --wait waits: exit 1, like wait.
"$TENSEGRITY" submit --spec "$WORK/long.json" --wait --quiet -o json >"$WORK/waited" 2>&1 &
WAITER=$!
WAITED=""
for _ in $(seq 200); do
  WAITED=$("$TENSEGRITY" jobs --status queued,running -o json | json /jobs/0/id 2>/dev/null) && break
  sleep 0.05
done
[[ -n "$WAITED" ]] || fail "the job of submit --wait did not appear"
wait_state "$WAITED" running
cli cancel "$WAITED"
expect_rc 0 "cancel the job submit --wait waits for"
RC=0
wait "$WAITER" || RC=$?
OUT=$(cat "$WORK/waited")
expect_rc 1 "submit --wait of a cancelled job"
[[ "$(json /state <<<"$OUT")" == cancelled ]] || fail "submit --wait of a cancelled job: $OUT"

# Experiments: create (from stdin), pause, resume, wait, cancel, delete.
cat >"$WORK/tiny_experiment.json" <<'JSON'
{"name": "tiny", "base": {"episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 1}, "seed": 1},
 "arms": [{"name": "two", "set": {"algorithm": {"name": "random", "samples": 2}}},
          {"name": "three", "set": {"algorithm": {"name": "random", "samples": 3}}}],
 "runs": 1}
JSON
OUT=$("$TENSEGRITY" experiment create --spec - -o json <"$WORK/tiny_experiment.json") || fail "experiment create --spec -"
EXP=$(json /id <<<"$OUT")
cli experiment pause "$EXP" -o json
expect_rc 0 "experiment pause"
[[ "$(json /state <<<"$OUT")" == paused ]] || fail "experiment pause: $OUT"
[[ "$(json /progress/by_state/paused <<<"$OUT")" == 2 ]] || fail "experiment pause: not both jobs paused: $OUT"
cli experiment resume "$EXP"
expect_rc 0 "experiment resume"
grep -q "^experiment $EXP .* state \(queued\|running\|completed\)" <<<"$OUT" || fail "experiment resume: $OUT"
cli experiment wait "$EXP" --quiet
expect_rc 0 "experiment wait"
cli experiment export "$EXP" --output-file "$WORK/curves.csv"
expect_rc 0 "experiment export --output-file"
head -n 1 "$WORK/curves.csv" | grep -q '^arm,arm_index,run,job_id' || fail "export --output-file: $(head -n 2 "$WORK/curves.csv")"
cli experiment export "$EXP" -o "$WORK/curves.csv"
expect_rc 2 "experiment export -o FILE (now --output-file)"
grep -q -- "--output-file" <<<"$ERR" || fail "export -o FILE does not name --output-file: $ERR"
OUT=$("$TENSEGRITY" experiment create --spec "$WORK/tiny_experiment.json" -o json) || fail "experiment create"
EXP2=$(json /id <<<"$OUT")
cli experiment cancel "$EXP2" -o json
expect_rc 0 "experiment cancel"
[[ "$(json /progress/by_state/cancelled <<<"$OUT")" == 2 ]] || fail "experiment cancel: $OUT"
OUT=$("$TENSEGRITY" experiment create --spec "$WORK/tiny_experiment.json" -o json) || fail "experiment create"
EXP3=$(json /id <<<"$OUT")
cli experiment cancel "$EXP3"
expect_rc 0 "experiment cancel"
cli experiment delete "$EXP3"
expect_rc 0 "experiment delete"
[[ "$OUT" == deleted ]] || fail "experiment delete: $OUT"
cli experiment status "$EXP3"
expect_rc 1 "status of a deleted experiment"
grep -q "HTTP 404" <<<"$ERR" || fail "deleted experiment: $ERR"

# -o table|json|csv on every listing: table is the default, json the daemon's reply (as many items as
# the table has rows), csv the table's rows under its header, comma-separated.
# check_formats LABEL POINTER VERB...: POINTER is the JSON array the rows come from ("" for one row).
check_formats() {
  local label=$1 pointer=$2 rows
  shift 2
  cli "$@"
  expect_rc 0 "$label"
  local table=$OUT
  cli "$@" -o table
  [[ "$OUT" == "$table" ]] || fail "$label -o table differs from the default: $OUT"
  cli "$@" -o json
  expect_rc 0 "$label -o json"
  if [[ -n "$pointer" ]]; then rows=$(json --length "$pointer" <<<"$OUT") || fail "$label -o json: $OUT"; else
    rows=1
    json /id <<<"$OUT" >/dev/null || fail "$label -o json: $OUT"
  fi
  ((rows > 0)) || fail "$label: nothing to list"
  cli "$@" -o csv
  expect_rc 0 "$label -o csv"
  (($(wc -l <<<"$OUT") == rows + 1)) || fail "$label -o csv: expected a header and $rows rows: $OUT"
  local header
  header=$(head -n 1 <<<"$table" | tr -s ' ' ',')
  [[ "$label" == status* ]] || [[ "$(head -n 1 <<<"$OUT")" == "$header" ]] ||
    fail "$label -o csv header: $(head -n 1 <<<"$OUT"), the table's: $header"
}
check_formats jobs /jobs jobs
check_formats policies /policies policies
check_formats experiments /experiments experiments
check_formats events /events events "$SHORT"
check_formats "status" "" status "$SHORT"
cli status "$SHORT" -o csv
head -n 1 <<<"$OUT" | grep -q '^job,name,kind,state,algorithm,generation' || fail "status -o csv header: $OUT"
[[ "$(sed -n 2p <<<"$OUT" | cut -d, -f1,4)" == "$SHORT,completed" ]] || fail "status -o csv row: $OUT"
cli history "$SHORT" -o csv
[[ "$OUT" == "$(curl -s "$URL/v1/jobs/$SHORT/history?format=csv")" ]] || fail "history -o csv differs from the API"
cli history "$SHORT" -o json
[[ "$(json --length /history <<<"$OUT")" == 2 ]] || fail "history -o json: $OUT"
cli experiment status "$EXP" -o csv
expect_rc 0 "experiment status -o csv"
head -n 1 <<<"$OUT" | grep -qx 'measure,arm,completed,n_eff,mean_m,sd_m,ci95_m,median_m,q1_m,q3_m' ||
  fail "experiment status -o csv header: $OUT"
(($(grep -c '^test,' <<<"$OUT") == 2 && $(grep -c '^training,' <<<"$OUT") == 2)) ||
  fail "experiment status -o csv: expected 2 arms per measure: $OUT"
cli experiment status "$EXP" -o json
[[ "$(json /id <<<"$OUT")" == "$EXP" ]] || fail "experiment status -o json: $OUT"

# --all follows the pages past --limit: every item, each once, in the order of one big page.
cli jobs -o json --limit 1000
ALL_JOBS=$(json /jobs <<<"$OUT" | tr -d ' \n')
(($(json --length /jobs <<<"$OUT") > 5)) || fail "too few jobs to page: $OUT"
cli jobs --limit 2
grep -qx '(more: --all, or raise --limit)' <<<"$OUT" || fail "jobs --limit 2 lacks the hint: $OUT"
cli jobs -o json --limit 2 --all
expect_rc 0 "jobs --all"
[[ "$(json /jobs <<<"$OUT" | tr -d ' \n')" == "$ALL_JOBS" ]] || fail "jobs --limit 2 --all differs from one page"
[[ "$(json /next_page_token <<<"$OUT")" == null ]] || fail "jobs --all leaves a page token: $OUT"
cli jobs --limit 2 --all -o csv
(($(wc -l <<<"$OUT") == $(json --length "" <<<"$ALL_JOBS") + 1)) || fail "jobs --all -o csv: $OUT"
for listing in policies experiments "events $SHORT"; do
  # shellcheck disable=SC2086  # the listing's words
  cli $listing -o json --limit 1000
  key=${listing%% *}
  WHOLE=$(json "/$key" <<<"$OUT" | tr -d ' \n')
  # shellcheck disable=SC2086
  cli $listing -o json --limit 1 --all
  expect_rc 0 "$listing --all"
  [[ "$(json "/$key" <<<"$OUT" | tr -d ' \n')" == "$WHOLE" ]] || fail "$listing --limit 1 --all differs from one page: $OUT"
  (($(json --length "/$key" <<<"$OUT") > 1)) || fail "$listing: one item only, no paging tested"
done

# Usage errors exit 2 before any request (the URL is a dead one: a request would exit 3), with a message.
export TENSEGRITY_URL=$DEAD_URL
usage_error() {
  local what=$1 message=$2
  shift 2
  cli "$@"
  expect_rc 2 "$what"
  grep -q -- "$message" <<<"$ERR" || fail "$what: the message lacks '$message': $ERR"
}
usage_error "wait ''" "an id is 1 to 18 decimal digits" wait ''
usage_error "status abc" "an id is 1 to 18 decimal digits" status abc
usage_error "status 01" "no leading zero" status 01
usage_error "experiment pause -1" "" experiment pause -1
usage_error "policies --job x" "an id is" policies --job x
usage_error "trajectory --policy-id ''" "an id is" trajectory --policy-id ''
usage_error "jobs -o xml" "must be table, json, csv" jobs -o xml
usage_error "--json -o csv" "disagree" --json jobs -o csv
usage_error "best -o csv" "best prints JSON" best "$SHORT" -o csv
usage_error "jobs --limit 0" "limit" jobs --limit 0
usage_error "--seed-format bogus" "integer,string" jobs --seed-format bogus
usage_error "an unknown verb" "frobnicate" frobnicate
usage_error "completion tcsh" "tcsh" completion tcsh
usage_error "no verb" "" ""
export TENSEGRITY_URL=$URL

# Shell completion from the verb table: bash's script is valid and completes verbs, grouped verbs,
# options and -o's values; zsh's and fish's parse where those shells are installed.
cli completion bash
expect_rc 0 "completion bash"
echo "$OUT" >"$WORK/completion.bash"
bash -n "$WORK/completion.bash" || fail "completion bash does not parse"
# completes WORD...: what the completion offers for the last word of `WORD...`.
completes() {
  bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); _tensegrity; printf "%s\n" "${COMPREPLY[@]}"' \
    _ "$WORK/completion.bash" "$@"
}
[[ "$(completes tensegrity sub)" == submit ]] || fail "completing 'tensegrity sub': $(completes tensegrity sub)"
[[ "$(completes tensegrity --url "$URL" experiment pa)" == pause ]] || fail "completing 'experiment pa'"
grep -qx -- --url <<<"$(completes tensegrity experiment status --u)" || fail "completing 'experiment status --u'"
[[ "$(completes tensegrity jobs -o '' | sort | tr '\n' ' ')" == "csv json table " ]] || fail "completing -o's values"
cli --help
VERBS=$(sed -n '/^Subcommands:/,/^$/p' <<<"$OUT" | awk 'NR > 1 && NF { print $1 }')
[[ -n "$VERBS" ]] || fail "no verbs in --help: $OUT"
OFFERED=$(completes tensegrity '')
for verb in $VERBS; do
  grep -qx "$verb" <<<"$OFFERED" || fail "completion does not offer $verb: $OFFERED"
done
cli completion zsh
expect_rc 0 "completion zsh"
echo "$OUT" >"$WORK/completion.zsh"
if command -v zsh >/dev/null; then
  zsh -n "$WORK/completion.zsh" || fail "completion zsh does not parse"
  # bashcompinit calls the function in sh emulation (0-based arrays), as here.
  # shellcheck disable=SC2016  # zsh expands it
  ZSH_OFFERS=$(zsh -c 'source "$1"; offer() { emulate -L sh; COMP_WORDS=(tensegrity sub); COMP_CWORD=1; _tensegrity; echo "${COMPREPLY[@]}"; }; offer' \
    _ "$WORK/completion.zsh") || fail "completion zsh: sourcing it failed"
  [[ "$ZSH_OFFERS" == submit ]] || fail "completion zsh: 'tensegrity sub' offers '$ZSH_OFFERS'"
else
  echo "SKIP: no zsh here: the zsh completion is not parsed"
fi
cli completion fish
expect_rc 0 "completion fish"
grep -v '^#' <<<"$OUT" | grep -v '^complete -c tensegrity ' && fail "completion fish: a line that is not a complete command"
grep -q "complete -c tensegrity -n '__fish_use_subcommand' -a submit " <<<"$OUT" || fail "completion fish lacks submit: $OUT"
if command -v fish >/dev/null; then
  echo "$OUT" >"$WORK/completion.fish"
  fish -n "$WORK/completion.fish" || fail "completion fish does not parse"
  # shellcheck disable=SC2016  # fish expands it
  FISH_OFFERS=$(fish -c 'source $argv[1]; complete -C "tensegrity sub"; complete -C "tensegrity experiment pa"' "$WORK/completion.fish" | cut -f 1 | tr '\n' ' ')
  [[ "$FISH_OFFERS" == "submit pause " ]] || fail "completion fish offers '$FISH_OFFERS' for 'sub' and 'experiment pa'"
else
  echo "SKIP: no fish here: the fish completion is only checked line by line"
fi

# The man page, from the same declarations: every verb has its section; groff reads it without a
# warning; the build wrote the same page beside the binary.
cli man
expect_rc 0 man
echo "$OUT" >"$WORK/tensegrity.1"
for verb in $VERBS; do
  grep -q "^\.SS \"tensegrity $verb" "$WORK/tensegrity.1" || fail "the man page lacks $verb"
done
grep -q '^\.SS "tensegrity experiment pause ID"' "$WORK/tensegrity.1" || fail "the man page lacks experiment pause"
if command -v groff >/dev/null; then
  groff -man -Tutf8 -ww -z "$WORK/tensegrity.1" 2>"$WORK/groff.err" || fail "groff refuses the man page"
  [[ ! -s "$WORK/groff.err" ]] || fail "groff warns on the man page: $(head "$WORK/groff.err")"
  RENDERED=$(groff -man -Tutf8 -P-cbou "$WORK/tensegrity.1" 2>/dev/null)
  grep -q '^ *tensegrity experiment pause ID$' <<<"$RENDERED" || fail "the rendered man page lacks experiment pause"
else
  echo "SKIP: no groff here: the man page is not rendered"
fi
BUILT_MAN="$(dirname "$TENSEGRITY")/tensegrity.1"
[[ -f "$BUILT_MAN" ]] && cmp -s "$BUILT_MAN" <("$TENSEGRITY" man) || fail "the build's $BUILT_MAN differs from tensegrity man"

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
cli --token-file "$WORK/token" jobs
expect_rc 0 "--token-file before the verb"
RC=0
"$TENSEGRITY" jobs --token-file - <"$WORK/token" >/dev/null || RC=$?
expect_rc 0 "--token-file - (stdin)"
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
