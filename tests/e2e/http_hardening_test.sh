#!/usr/bin/env bash
# The HTTP layer under hostile input (issue 7): invalid UTF-8 in path, query and id; a multi-range
# Range header; 95,000 unknown keys; foreign and allowed Origins with CORS; the listening rule; the
# token file's mode; the Bearer scheme in any case. The daemon must answer each with a small
# problem+json (or the resource) and stay up.
source "$(dirname "$0")/common.sh"

echo -n "s3cret-token" >"$WORK/token"
chmod 600 "$WORK/token"
start_daemon --token-file "$WORK/token" --allow-origin http://notebook.example:8888
AUTH=(-H "Authorization: Bearer s3cret-token")
CURL_ARGS=("${AUTH[@]}")

healthy() {
  kill -0 "$DAEMON_PID" 2>/dev/null || fail "tensegrityd died after $1"
  curl -sf -m 2 "$URL/healthz" >/dev/null || fail "/healthz does not answer after $1"
}

# Invalid UTF-8 anywhere in path, query or id: a 4xx problem+json (bad bytes replaced), never 500, never
# an abort; with and without the token.
for path in "/%FF" "/v1/%C3%28" "/v1/jobs/%FF" "/v1/jobs/%FF/history" "/v1/jobs?limit=%FF" \
  "/v1/jobs?status=%FF%FE" "/v1/jobs?page_token=%FF" "/v1/policies?sort=%ED%A0%80" \
  "/v1/policies/%FF/trajectory?condition=%FF&episode=%FF" "/v1/jobs/1/history?after=%FF&format=%FF"; do
  for auth in with without; do
    if [[ $auth == with ]]; then req GET "$path"; else req GET "$path" -H "Authorization: Bearer %FF"; fi
    [[ "$STATUS" =~ ^4 ]] || fail "GET $path ($auth token): expected 4xx, got $STATUS: $BODY"
    expect_problem "$STATUS"
    healthy "GET $path"
  done
done
req POST "/v1/jobs/%FF/cancel"
expect_problem 404
req DELETE "/v1/jobs/%FF%00"
expect_problem 404
# A body whose string holds raw invalid UTF-8 is malformed JSON.
req POST /v1/jobs --data-binary $'{"name": "\xff", "algorithm": {"name": "random"}}'
expect_problem 400
healthy "invalid UTF-8 bodies"

# Methods of any bytes: answered, and counted in /metrics as "other" (no new series per method, no
# broken exposition format).
req 'FUZZ"}x' /v1/jobs
[[ "$STATUS" =~ ^4 ]] || fail "odd method: $STATUS"
req GET /metrics
grep -q 'FUZZ' <<<"$BODY" && fail "a client's method became a metrics label: $(grep FUZZ <<<"$BODY")"
grep -q 'method="other"' <<<"$BODY" || fail "odd method not counted as other"

# Range: ignored. 2,660 ranges of the whole 20 KB OpenAPI document made a 54.7 MB multipart reply.
RANGES="bytes=$(python3 -c 'print(",".join(["0-"] * 2660))')"
full=$(curl -s -o /dev/null -w '%{size_download}' "${AUTH[@]}" "$URL/v1/openapi.json")
out=$(curl -s -o /dev/null -w '%{http_code} %{size_download}' "${AUTH[@]}" -H "Range: $RANGES" "$URL/v1/openapi.json")
[[ "$out" == "200 $full" ]] || fail "multi-range: expected '200 $full', got '$out'"
out=$(curl -s -o /dev/null -w '%{http_code} %{size_download}' "${AUTH[@]}" -H "Range: bytes=0-9" "$URL/v1/openapi.json")
[[ "$out" == "200 $full" ]] || fail "single range: expected '200 $full', got '$out'"
out=$(curl -s -o /dev/null -w '%{http_code} %{size_download}' -H "Range: $RANGES" "$URL/v1/jobs")
[[ "${out%% *}" == 401 && "${out##* }" -lt 2000 ]] || fail "multi-range on an error: $out"
healthy "Range"

# 95,000 unknown keys (under the 1 MiB body limit): 422 with the error list capped at
# kMaxProblemErrors (100) entries plus one that counts the rest, in a reply under 64 KB.
python3 -c '
import json
body = {"algorithm": {"name": "random"}}
body.update({"k%d" % i: 1 for i in range(95000)})
print(json.dumps(body, separators=(",", ":")))' >"$WORK/keys.json"
[[ $(stat -c %s "$WORK/keys.json") -lt 1048576 ]] || fail "the test body exceeds the body limit"
start_ns=$(date +%s%N)
req POST /v1/jobs --data-binary @"$WORK/keys.json"
elapsed_ms=$((($(date +%s%N) - start_ns) / 1000000))
expect_problem 422 k0
[[ "$(json --length /errors <<<"$BODY")" == 101 ]] || fail "errors not capped at 100 + 1"
[[ "$(json /errors/100/field <<<"$BODY")" == errors ]] || fail "no count entry: $(json /errors/100 <<<"$BODY")"
grep -q "94900 more" <<<"$BODY" || fail "count entry does not say 94900 more: $(json /errors/100 <<<"$BODY")"
((${#BODY} < 65536)) || fail "95,000-key reply is ${#BODY} bytes"
echo "95,000 unknown keys refused in ${elapsed_ms} ms with a ${#BODY}-byte reply"
# The same inside a block (algorithm, episode): each block's keys are parsed one by one.
python3 -c '
import json
body = {"algorithm": {"name": "random"}, "episode": {"k%d" % i: 1 for i in range(60000)}}
print(json.dumps(body, separators=(",", ":")))' >"$WORK/block_keys.json"
req POST /v1/jobs --data-binary @"$WORK/block_keys.json"
expect_problem 422 episode.k0
((${#BODY} < 65536)) || fail "60,000-key block reply is ${#BODY} bytes"
healthy "95,000 keys"

# Bearer scheme in any case; wrong schemes and tokens still 401.
CURL_ARGS=()
for scheme in Bearer bearer BEARER bEaReR; do
  req GET /v1/jobs -H "Authorization: $scheme s3cret-token"
  expect_status 200 "scheme $scheme"
done
for header in "Basic s3cret-token" "Bearers3cret-token" "Bearer s3cret-tokenX" "Bearer"; do
  req GET /v1/jobs -H "Authorization: $header"
  [[ "$STATUS" == 401 ]] || fail "Authorization '$header': $STATUS"
done
CURL_ARGS=("${AUTH[@]}")

# Origin: a foreign origin may not change state (a text/plain POST is what any web page can send);
# the daemon's own origin and --allow-origin ones may. GETs are not refused (a foreign page gets no
# CORS headers, so the browser hides the reply).
PORT=${URL##*:}
JOB='{"algorithm": {"name": "random", "samples": 1}, "episode": {"settle_s": 1, "duration_s": 1}, "budget": {"generations": 1}}'
for origin in http://evil.example "http://127.0.0.1:$((PORT + 1))" "https://127.0.0.1:$PORT" null \
  "http://localhost.evil.example:$PORT"; do
  for method in POST DELETE PUT PATCH; do
    req "$method" /v1/jobs -H "Origin: $origin" -H 'Content-Type: text/plain' --data-binary "$JOB"
    expect_problem 403
  done
done
req GET /v1/jobs -H "Origin: http://evil.example"
expect_status 200 "foreign GET"
curl -s -D "$WORK/headers" -o /dev/null "${AUTH[@]}" -H "Origin: http://evil.example" "$URL/v1/jobs"
! grep -qi '^access-control-allow-origin' "$WORK/headers" || fail "CORS headers for a foreign origin"
for origin in "http://127.0.0.1:$PORT" "http://localhost:$PORT" "http://[::1]:$PORT" \
  http://notebook.example:8888; do
  req POST /v1/jobs -H "Origin: $origin" --data-binary "$JOB"
  expect_status 201 "POST from $origin"
done
req GET /v1/jobs
[[ "$(json --length /jobs <<<"$BODY")" == 4 ]] || fail "refused requests created jobs: $BODY"

# CORS for the allowed origin: the reply carries Access-Control-Allow-Origin; a preflight (no token, as
# browsers send it) answers 204 with the methods and headers, Authorization included.
curl -s -D "$WORK/headers" -o /dev/null "${AUTH[@]}" -H "Origin: http://notebook.example:8888" "$URL/v1/jobs"
grep -qi '^access-control-allow-origin: http://notebook.example:8888' "$WORK/headers" ||
  fail "no CORS header for the allowed origin: $(cat "$WORK/headers")"
out=$(curl -s -D "$WORK/headers" -o /dev/null -w '%{http_code}' -X OPTIONS -H "Origin: http://notebook.example:8888" \
  -H "Access-Control-Request-Method: POST" -H "Access-Control-Request-Headers: authorization, content-type" \
  "$URL/v1/jobs")
[[ "$out" == 204 ]] || fail "preflight: $out"
grep -qi '^access-control-allow-methods:.*POST' "$WORK/headers" || fail "preflight methods: $(cat "$WORK/headers")"
grep -qi '^access-control-allow-headers:.*Authorization' "$WORK/headers" || fail "preflight headers"
grep -qi '^access-control-allow-origin: http://notebook.example:8888' "$WORK/headers" || fail "preflight origin"
healthy "origins"
stop_daemon

# Listening rule: a non-loopback address needs a token (the default one, or --token-file): with
# --no-token it needs --insecure; exit 2 with a message.
set +e
"$TENSEGRITYD" --db "$WORK/x.db" --listen 0.0.0.0:0 --no-token >/dev/null 2>"$WORK/listen.err"
code=$?
set -e
[[ $code == 2 ]] || fail "non-loopback without a token: exit $code"
grep -q -- "--token-file" "$WORK/listen.err" || fail "listening rule message: $(cat "$WORK/listen.err")"
grep -q -- "--insecure" "$WORK/listen.err" || fail "listening rule message: $(cat "$WORK/listen.err")"
start_daemon --listen 0.0.0.0:0 --no-token --insecure
stop_daemon
# A token file that others can read: a warning naming it.
chmod 644 "$WORK/token"
: >"$WORK/daemon.err"
start_daemon --listen 0.0.0.0:0 --token-file "$WORK/token"
grep -q "readable by group or others" "$WORK/daemon.err" || fail "no warning for a 644 token file"
stop_daemon
echo "PASS http_hardening"
