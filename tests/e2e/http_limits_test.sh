#!/usr/bin/env bash
# The HTTP layer's bounds and local security of issue 18, through the real daemon and curl:
# - framing (http_wire.py: half-close, ambiguous lengths, POST without a length, pipelining);
# - Host against the names served (DNS rebinding) on loopback, and on 0.0.0.0 only with --allow-host;
#   framing and sniffing headers;
#   cross-site fetches (Sec-Fetch-Site); 405 with Allow; gzip of the dashboard's files;
# - the listening rule judged on the address bound;
# - paged histories (JSON and CSV) and populations; a trajectory streamed, equal to the CLI's;
# - heavy requests admitted --max-heavy-requests at once (503 + Retry-After), and a trajectory whose
#   client left ends its simulation (its slot frees, which it does only once the simulation ended); a
#   trajectory counts against --max-unfinished-jobs;
# - RSS after a storm of parallel population requests returns near its base level.
source "$(dirname "$0")/common.sh"

start_daemon --max-heavy-requests 1
PORT=${URL##*:}
# The daemon's files are its user's alone (umask 077): the database folder it made, the database.
[[ "$(stat -c %a "$(dirname "$DB")")" == 700 ]] || fail "the database folder is $(stat -c %a "$(dirname "$DB")")"
[[ "$(stat -c %a "$DB")" == 600 ]] || fail "the database is $(stat -c %a "$DB")"

# ---- framing ----------------------------------------------------------------------------------------
python3 "$(dirname "$0")/http_wire.py" "$URL" --token "$TENSEGRITY_TOKEN" || fail "wire checks"

# ---- Host, headers, cross-site, methods ---------------------------------------------------------------
req GET /v1/jobs -H 'Host: evil.example:80'
expect_problem 403
grep -q -- '--allow-host' <<<"$BODY" || fail "the Host refusal does not say how to allow it: $BODY"
req GET /healthz -H 'Host: evil.example'
expect_problem 403
for host in "localhost:$PORT" "127.0.0.1:$PORT" "127.0.0.1" "[::1]:$PORT" "app.localhost"; do
  req GET /v1/jobs -H "Host: $host"
  expect_status 200 "Host $host"
done
curl -s -D "$WORK/headers" -o /dev/null "$URL/"
for header in "X-Frame-Options: DENY" "Content-Security-Policy: frame-ancestors 'none'" \
  "X-Content-Type-Options: nosniff"; do
  grep -qi "^$header" "$WORK/headers" || fail "the dashboard's page lacks '$header'"
done
curl -s -D "$WORK/headers" -o /dev/null "$URL/v1/jobs"
grep -qi "^X-Frame-Options: DENY" "$WORK/headers" || fail "an API reply lacks X-Frame-Options"
# A page of another site (an <img>, a form) may neither read the API nor start work on it.
req GET /v1/jobs -H 'Sec-Fetch-Site: cross-site'
expect_problem 403
req GET /v1/jobs -H 'Sec-Fetch-Site: same-site'
expect_problem 403
req GET /v1/jobs -H 'Sec-Fetch-Site: same-origin'
expect_status 200 "a same-origin fetch"
req GET / -H 'Sec-Fetch-Site: cross-site'
expect_status 200 "a link from another site to the dashboard"
req POST /healthz
expect_problem 405
curl -s -D "$WORK/headers" -o /dev/null -X DELETE "$URL/v1/jobs"
grep -qi '^Allow: POST, GET, HEAD' "$WORK/headers" || fail "405 without Allow: $(cat "$WORK/headers")"
# The dashboard's files: gzip when accepted (compressed at build time), each encoding its own ETag.
curl -s -H 'Accept-Encoding: gzip' -D "$WORK/headers" -o "$WORK/app.js.gz" "$URL/assets/app.js"
grep -qi '^Content-Encoding: gzip' "$WORK/headers" || fail "no gzip for app.js"
curl -s -o "$WORK/app.js" "$URL/assets/app.js"
gunzip -c "$WORK/app.js.gz" | cmp -s - "$WORK/app.js" || fail "the gzip copy of app.js differs"
echo "http_limits: Host, headers, cross-site fetches, 405, gzip: ok"
stop_daemon

# On a non-loopback address (a container's 0.0.0.0; always with a token) any Host is served, unless
# --allow-host lists the names.
start_daemon --listen 0.0.0.0:0
req GET /v1/jobs -H 'Host: node17.cluster.example:8080'
expect_status 200 "a node's name on 0.0.0.0"
stop_daemon
start_daemon --listen 0.0.0.0:0 --allow-host node17.cluster.example
req GET /v1/jobs -H 'Host: node17.cluster.example:8080'
expect_status 200 "an allowed name on 0.0.0.0"
req GET /v1/jobs -H 'Host: evil.example'
expect_problem 403
stop_daemon
start_daemon --max-heavy-requests 1

# ---- the listening rule, on the address bound --------------------------------------------------------
set +e
"$TENSEGRITYD" --db "$WORK/rule.db" --listen 127.attacker.invalid:0 --no-token >"$WORK/rule.out" 2>"$WORK/rule.err"
code=$?
set -e
((code != 0)) || fail "--listen 127.attacker.invalid started"
grep -q '^listening' "$WORK/rule.out" && fail "--listen 127.attacker.invalid listened"
echo "http_limits: --listen 127.attacker.invalid refused (exit $code): $(tail -n 1 "$WORK/rule.err" | cut -c 1-120)"

# ---- paged history and population, a streamed trajectory -----------------------------------------------
cat >"$WORK/job.json" <<'EOF'
{"name": "limits", "algorithm": {"name": "centralized", "population": 10, "survivors": 5},
 "episode": {"settle_s": 0.5, "duration_s": 1}, "budget": {"generations": 5}, "seed": 4}
EOF
submit "$WORK/job.json"
wait_state "$JOB_ID" completed
req GET "/v1/jobs/$JOB_ID/history?limit=2"
expect_status 200 "history page 1"
[[ "$(jq -c '[.history[].generation, .next_after]' <<<"$BODY")" == "[1,2,2]" ]] || fail "history page 1: $BODY"
req GET "/v1/jobs/$JOB_ID/history?after=4&limit=2"
[[ "$(jq -c '[.history[].generation, .next_after]' <<<"$BODY")" == "[5,null]" ]] || fail "history page 3: $BODY"
req GET "/v1/jobs/$JOB_ID/history?limit=100001"
expect_problem 422 limit
# CSV pages laid end to end are the whole CSV.
whole=$(curl -s "$URL/v1/jobs/$JOB_ID/history?format=csv")
paged=$(curl -s "$URL/v1/jobs/$JOB_ID/history?format=csv&limit=3"
  curl -s "$URL/v1/jobs/$JOB_ID/history?format=csv&limit=3&after=3" | tail -n +2)
[[ "$whole" == "$paged" ]] || fail "CSV pages differ from the whole CSV"
req GET "/v1/jobs/$JOB_ID/population?limit=3"
[[ "$(jq -c '[.members_total, (.populations[0].members | length), .next_after]' <<<"$BODY")" == "[10,3,3]" ]] ||
  fail "population page 1: $BODY"
req GET "/v1/jobs/$JOB_ID/population?after=9&limit=3"
[[ "$(jq -c '[(.populations[0].members | length), .next_after]' <<<"$BODY")" == "[1,null]" ]] ||
  fail "population last page: $BODY"
req GET "/v1/jobs/$JOB_ID/population?limit=10001"
expect_problem 422 limit
# The trajectory streams (chunked) and equals the local CLI's frames for the same policy and seed.
curl -s "$URL/v1/jobs/$JOB_ID/best" >"$WORK/best.json"
POLICY=$(jq -r .id "$WORK/best.json")
SEED=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["evaluation_seed"])' "$WORK/best.json")
curl -s -D "$WORK/headers" -o "$WORK/served.json" "$URL/v1/policies/$POLICY/trajectory?fps=20&seed=$SEED"
grep -qi '^Transfer-Encoding: chunked' "$WORK/headers" || fail "the trajectory is not streamed"
"$TENSEGRITY" trajectory --policy "$WORK/best.json" --seed "$SEED" --fps 20 \
  --episode '{"settle_s": 0.5, "duration_s": 1}' >"$WORK/local.json"
python3 - "$WORK/served.json" "$WORK/local.json" <<'EOF' || fail "the streamed trajectory differs from the CLI's"
import json, sys
served, local = (json.load(open(p)) for p in sys.argv[1:])
assert served == local, "served and local trajectories differ"
print(f"http_limits: streamed trajectory of {len(served['frames'])} frames equals the CLI's, value for value")
EOF

# ---- heavy requests: admission, and the work of a client that left ----------------------------------------
# A long trajectory (2e6 physics steps, one frame a simulated second) holds the only heavy slot.
LONG='%7B%22settle_s%22%3A1%2C%22duration_s%22%3A19%2C%22dt_s%22%3A1e-05%7D'
curl -s -N -D "$WORK/long.headers" -o "$WORK/long.json" "$URL/v1/policies/$POLICY/trajectory?fps=1&episode=$LONG" &
LONG_CURL=$!
for ((i = 0; i < 200; i++)); do grep -q '^HTTP/1.1 200' "$WORK/long.headers" 2>/dev/null && break; sleep 0.05; done
grep -q '^HTTP/1.1 200' "$WORK/long.headers" || fail "the long trajectory did not start"
curl -s -D "$WORK/headers" -o "$WORK/body" "$URL/v1/jobs/$JOB_ID/history"
grep -q '^HTTP/1.1 503' "$WORK/headers" || fail "a second heavy request was not refused: $(head -n 1 "$WORK/headers")"
grep -qi '^Retry-After: ' "$WORK/headers" || fail "the 503 has no Retry-After"
req GET "/v1/jobs/$JOB_ID"
expect_status 200 "a light request while the heavy slot is taken"
# The client leaves: its simulation ends, and only then is the slot free again.
kill -9 "$LONG_CURL"
wait "$LONG_CURL" 2>/dev/null || true
start_ms=$(date +%s%3N)
freed=0
for ((i = 0; i < 100; i++)); do
  code=$(curl -s -o /dev/null -w '%{http_code}' "$URL/v1/jobs/$JOB_ID/history")
  [[ "$code" == 200 ]] && { freed=1; break; }
  sleep 0.05
done
((freed)) || fail "the trajectory of a client that left kept simulating (its slot stayed taken)"
echo "http_limits: a second heavy request got 503 + Retry-After; the left client's simulation ended within $(($(date +%s%3N) - start_ms)) ms"
stop_daemon

# ---- a trajectory counts against the job admission limit ----------------------------------------------
start_daemon --max-unfinished-jobs 1
req POST /v1/policies -d @../fixtures/handcoded_policy.json
expect_status 201 "import a policy"
POLICY=$(json /id <<<"$BODY")
cat >"$WORK/forever.json" <<'EOF'
{"name": "forever", "algorithm": {"name": "random", "samples": 1}, "budget": {"generations": 100000},
 "episode": {"settle_s": 0.1, "duration_s": 0.5}, "seed": 1}
EOF
submit "$WORK/forever.json"
SHORT='%7B%22settle_s%22%3A0.1%2C%22duration_s%22%3A1%7D'
req GET "/v1/policies/$POLICY/trajectory?fps=1&episode=$SHORT"
expect_problem 503
grep -q 'unfinished' <<<"$BODY" || fail "the trajectory's refusal does not name the limit: $BODY"
req POST "/v1/jobs/$JOB_ID/cancel"
expect_status 200 "cancel"
req GET "/v1/policies/$POLICY/trajectory?fps=1&episode=$SHORT"
expect_status 200 "a trajectory once the job ended"
stop_daemon
echo "http_limits: a trajectory is refused (503) at --max-unfinished-jobs, served once a job ended"

# ---- RSS after a storm --------------------------------------------------------------------------------
# Six parallel population requests of a CCEA job with population 2,000 (48,000 members) at the largest
# page: the daemon's RSS afterwards stays within 64 MB of what it was before them (it kept 2.5 GB after
# six 30 MB replies).
start_daemon
cat >"$WORK/ccea.json" <<'EOF'
{"name": "big", "algorithm": {"name": "ccea", "population": 2000}, "budget": {"generations": 2},
 "episode": {"settle_s": 0, "duration_s": 0.01, "dt_s": 0.01}, "seed": 3}
EOF
submit "$WORK/ccea.json"
wait_state "$JOB_ID" completed
rss_mb() { awk '/VmRSS/ {printf "%d", $2 / 1024}' "/proc/$DAEMON_PID/status"; }
req GET "/v1/jobs/$JOB_ID/population?limit=10000"  # warm: the first decode sizes the heap
base=$(rss_mb)
PIDS=()
for ((i = 0; i < 6; i++)); do
  curl -s -o "$WORK/pop.$i" -w '%{http_code}\n' "$URL/v1/jobs/$JOB_ID/population?limit=10000" >"$WORK/pop.$i.code" &
  PIDS+=($!)
done
for pid in "${PIDS[@]}"; do wait "$pid"; done
after=$(rss_mb)
statuses=$(cat "$WORK"/pop.*.code | sort | uniq -c | tr -s ' \n' ' ')
echo "http_limits: RSS $base MB before six parallel population pages, $after MB after (statuses:$statuses)"
((after < base + 64)) || fail "RSS grew from $base MB to $after MB"
stop_daemon
echo "PASS http_limits"
