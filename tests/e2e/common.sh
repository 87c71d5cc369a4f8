# Shared helpers of the end-to-end tests: start the real tensegrityd on a free port with a temporary
# database, talk to it with real curl, poll (never sleep a fixed time), and always kill what we started.
# Sourced by each test with: source common.sh TENSEGRITYD TENSEGRITY E2E_JSON
set -euo pipefail

TENSEGRITYD=${1:?path of tensegrityd}
TENSEGRITY=${2:?path of tensegrity}
JSON=${3:?path of e2e_json}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/tensegrity-e2e.XXXXXX")
DAEMON_PIDS=()
URL=""
CURL_ARGS=()  # extra curl arguments of every req (e.g. an Authorization header)
DB="$WORK/data/tensegrity.db"
# The daemon's default token files beside $DB (server/token.h: the database's name, .token and .header),
# set again by each start_daemon (tests change DB).
TOKEN_FILE="${DB%.db}.token"
HEADER_FILE="${DB%.db}.header"
# The token start_daemon found ("" with --token-file or --no-token, whose tests send their own), and the
# dashboard URL the daemon logged. Every curl sends the token through $CURL_HOME/.curlrc (`curl -q`
# leaves it out); the CLI and the Python client get it as $TENSEGRITY_TOKEN.
TOKEN=""
DASHBOARD_URL=""
export CURL_HOME="$WORK/curl"
mkdir -p "$CURL_HOME"
: >"$CURL_HOME/.curlrc"
unset TENSEGRITY_TOKEN TENSEGRITY_TOKEN_FILE

cleanup() {
  local pid
  for pid in "${DAEMON_PIDS[@]}"; do kill -9 "$pid" 2>/dev/null || true; done
  if [[ "${KEEP_WORK:-0}" != 1 ]]; then rm -rf "$WORK"; fi
}
trap cleanup EXIT

fail() {
  echo "FAIL: $*" >&2
  if [[ -f "$WORK/daemon.err" ]]; then echo "--- daemon log (tail)" >&2; tail -n 30 "$WORK/daemon.err" >&2; fi
  exit 1
}

# json POINTER <<< "$body": one value of a JSON document.
json() { "$JSON" "$@"; }

# start_daemon [flags...]: starts tensegrityd on a free port with $DB and $DAEMON_THREADS (default 2)
# evaluation threads; sets URL, DAEMON_PID, DASHBOARD_URL and TOKEN (use_token). With DAEMON_LAUNCHER set
# (an array, e.g. mpirun and its flags) the daemon is started through it, and DAEMON_PID is the
# launcher's.
DAEMON_LAUNCHER=()
start_daemon() {
  : >"$WORK/daemon.out"
  ${DAEMON_LAUNCHER[@]+"${DAEMON_LAUNCHER[@]}"} "$TENSEGRITYD" --db "$DB" --listen 127.0.0.1:0 --threads "${DAEMON_THREADS:-2}" "$@" >"$WORK/daemon.out" 2>>"$WORK/daemon.err" &
  DAEMON_PID=$!
  DAEMON_PIDS+=("$DAEMON_PID")
  local i port=""
  for ((i = 0; i < 200; i++)); do
    port=$(sed -n 's/^listening on .*:\([0-9][0-9]*\)$/\1/p' "$WORK/daemon.out" | head -n 1)
    [[ -n "$port" ]] && break
    kill -0 "$DAEMON_PID" 2>/dev/null || fail "tensegrityd exited during start-up"
    sleep 0.05
  done
  [[ -n "$port" ]] || fail "tensegrityd did not report its port"
  URL="http://127.0.0.1:$port"
  for ((i = 0; i < 200; i++)); do
    curl -sf "$URL/healthz" >/dev/null 2>&1 && break
    sleep 0.05
  done
  ((i < 200)) || fail "tensegrityd did not answer /healthz"
  # The line is logged before the daemon serves: it is there once /healthz answers.
  DASHBOARD_URL=$(sed -n 's/.*dashboard: \(http[^ ]*\).*/\1/p' "$WORK/daemon.err" | tail -n 1)
  [[ -n "$DASHBOARD_URL" ]] || fail "tensegrityd logged no dashboard URL"
  TOKEN_FILE="${DB%.db}.token"
  HEADER_FILE="${DB%.db}.header"
  local flag own=0
  for flag in "$@"; do
    [[ "$flag" == --token-file* || "$flag" == --no-token ]] && own=1
  done
  if ((own)); then
    use_token ""
  else
    [[ -f "$TOKEN_FILE" ]] || fail "tensegrityd made no token file $TOKEN_FILE"
    use_token "$(cat "$TOKEN_FILE")"
  fi
}

# use_token TOKEN: curl (through $CURL_HOME/.curlrc), the CLI and the Python client ($TENSEGRITY_TOKEN)
# send TOKEN from now on; "" sends none.
use_token() {
  TOKEN=$1
  if [[ -n "$TOKEN" ]]; then
    printf 'header = "Authorization: Bearer %s"\n' "$TOKEN" >"$CURL_HOME/.curlrc"
    export TENSEGRITY_TOKEN=$TOKEN
  else
    : >"$CURL_HOME/.curlrc"
    unset TENSEGRITY_TOKEN
  fi
}

# kill9_daemon: kill -9, then check the database.
kill9_daemon() {
  kill -9 "$DAEMON_PID" 2>/dev/null || true
  wait "$DAEMON_PID" 2>/dev/null || true
  check_integrity
}

# stop_daemon: SIGTERM; it must exit within 2 s (DESIGN.md §10).
stop_daemon() {
  kill -TERM "$DAEMON_PID"
  local i
  for ((i = 0; i < 40; i++)); do
    kill -0 "$DAEMON_PID" 2>/dev/null || { wait "$DAEMON_PID" 2>/dev/null || true; return 0; }
    sleep 0.05
  done
  fail "tensegrityd did not stop within 2 s of SIGTERM"
}

check_integrity() {
  local result
  result=$(sqlite3 "$DB" 'PRAGMA integrity_check')
  [[ "$result" == "ok" ]] || fail "integrity_check: $result"
}

# req METHOD PATH [curl args...]: sets STATUS and BODY.
req() {
  local method=$1 path=$2
  shift 2
  local out
  out=$(curl -s -X "$method" -o "$WORK/body" -w '%{http_code}' ${CURL_ARGS[@]+"${CURL_ARGS[@]}"} "$@" "$URL$path") || true
  STATUS=$out
  BODY=$(cat "$WORK/body" 2>/dev/null || true)
}

expect_status() {
  [[ "$STATUS" == "$1" ]] || fail "${2:-request}: expected HTTP $1, got $STATUS: $BODY"
}

# expect_problem STATUS [FIELD]: the last reply is problem+json with that status (naming FIELD).
expect_problem() {
  local status=$1 field=${2:-}
  expect_status "$status" "problem"
  [[ "$(json /status <<<"$BODY")" == "$status" ]] || fail "problem body status: $BODY"
  json /title <<<"$BODY" >/dev/null || fail "problem without title: $BODY"
  json /type <<<"$BODY" >/dev/null || fail "problem without type: $BODY"
  json /detail <<<"$BODY" >/dev/null || fail "problem without detail: $BODY"
  if [[ -n "$field" ]]; then
    grep -q "\"field\":\"$field\"" <<<"$BODY" || fail "problem does not name $field: $BODY"
  fi
}

# submit FILE [curl args...]: POST /v1/jobs, sets JOB_ID.
submit() {
  local file=$1
  shift
  req POST /v1/jobs -d @"$file" "$@"
  expect_status 201 "submit $file"
  JOB_ID=$(json /id <<<"$BODY")
}

# wait_state ID STATE [timeout_s]: polls GET /v1/jobs/ID until it is in STATE.
wait_state() {
  local id=$1 want=$2 timeout=${3:-120} state="" start=$SECONDS
  while ((SECONDS - start < timeout)); do
    req GET "/v1/jobs/$id"
    state=$(json /state <<<"$BODY" 2>/dev/null || true)
    [[ "$state" == "$want" ]] && return 0
    if [[ "$state" == failed && "$want" != failed ]]; then fail "job $id failed: $BODY"; fi
    kill -0 "$DAEMON_PID" 2>/dev/null || fail "tensegrityd died while job $id was $state"
    sleep 0.05
  done
  fail "job $id did not reach $want within ${timeout}s (state $state)"
}

# wait_generation ID G: polls until the job has committed at least G generations.
wait_generation() {
  local id=$1 want=$2 start=$SECONDS g=0
  while ((SECONDS - start < 120)); do
    req GET "/v1/jobs/$id"
    g=$(json /progress/generation <<<"$BODY" 2>/dev/null || echo 0)
    ((g >= want)) && return 0
    sleep 0.02
  done
  fail "job $id did not reach generation $want"
}

# history_without_wall ID: the job's history rows minus wall_s (the only non-deterministic column).
history_without_wall() {
  curl -s "$URL/v1/jobs/$1/history?format=csv" | cut -d, -f1-8
}
