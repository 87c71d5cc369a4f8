#!/usr/bin/env bash
# Bad input over real HTTP: malformed JSON, wrong types, out-of-range values, unknown algorithm and
# condition, a 10 MiB body, unknown ids, path tricks, missing or wrong token. Each gets the right status
# and a problem+json naming the field; afterwards the daemon is healthy and no existing job changed.
source "$(dirname "$0")/common.sh"

cat >"$WORK/job.json" <<'EOF'
{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 1, "duration_s": 2},
 "budget": {"generations": 1}, "seed": 4}
EOF
echo -n "s3cret-token" >"$WORK/token"
start_daemon --token-file "$WORK/token"
AUTH=(-H "Authorization: Bearer s3cret-token")

# Token: /healthz is open; everything else needs the right bearer token.
req GET /healthz
expect_status 200 healthz
req GET /v1/jobs
expect_problem 401
req GET /v1/jobs -H "Authorization: Bearer wrong"
expect_problem 401
req GET /v1/jobs -H "Authorization: s3cret-token"
expect_problem 401
req POST /v1/jobs -d @"$WORK/job.json"
expect_problem 401
req GET /metrics
expect_problem 401

# One job that must not change.
submit "$WORK/job.json" "${AUTH[@]}"
KEEP=$JOB_ID
CURL_ARGS=("${AUTH[@]}")
wait_state "$KEEP" completed
CURL_ARGS=()
req GET "/v1/jobs/$KEEP" "${AUTH[@]}"
KEEP_BEFORE=$BODY
[[ "$(json /state <<<"$BODY")" == completed ]] || fail "setup job: $BODY"

# Malformed JSON (400) and bodies of the wrong shape (422).
for body in '{"algorithm": ' 'not json' '{"a":1}}' ''; do
  req POST /v1/jobs "${AUTH[@]}" --data-binary "$body"
  expect_problem 400
done
req POST /v1/jobs "${AUTH[@]}" -d '[1, 2, 3]'
expect_problem 422 spec

# Wrong types, out-of-range values, unknown names: each field named, all at once.
req POST /v1/jobs "${AUTH[@]}" -H 'Content-Type: application/json' -d '{
  "algorithm": {"name": "ccea", "samples": "fifty", "population": 100000000},
  "episode": {"dt_s": -0.001, "duration_s": "long"},
  "robot": {"stiffness_N_per_m": -5},
  "budget": {"generations": -3},
  "seed": "seven", "name": ["x"], "colour": "red"}'
expect_problem 422
for field in algorithm.samples algorithm.population episode.dt_s episode.duration_s robot.stiffness_N_per_m \
  budget.generations seed name colour; do
  grep -q "\"field\":\"$field\"" <<<"$BODY" || fail "not named: $field in $BODY"
done
req POST /v1/jobs "${AUTH[@]}" -d '{"algorithm": {"name": "gradient_descent"}}'
expect_problem 422 algorithm.name
req POST /v1/jobs "${AUTH[@]}" -d '{"algorithm": {"name": "nlopt", "nlopt_algorithm": "LD_MMA"}}'
expect_problem 422 algorithm.nlopt_algorithm
req POST /v1/jobs "${AUTH[@]}" -d '{"algorithm": {"name": "random"}, "condition": "hurricane"}'
expect_problem 422
grep -q '"field":"condition' <<<"$BODY" || fail "unknown condition not named: $BODY"
req POST /v1/jobs "${AUTH[@]}" -d '{"algorithm": {"name": "random"}, "condition": {"broken_cables": [24]}}'
expect_problem 422
grep -q '"field":"condition.broken_cables' <<<"$BODY" || fail "broken cable out of range not named: $BODY"

# A 10 MiB body: 413 (the limit is 1 MiB), as a file upload and as a JSON body.
head -c $((10 * 1024 * 1024)) /dev/zero | tr '\0' ' ' >"$WORK/big.json"
req POST /v1/jobs "${AUTH[@]}" --data-binary @"$WORK/big.json"
expect_problem 413
req POST /v1/policies "${AUTH[@]}" -H 'Content-Type: application/json' --data-binary @"$WORK/big.json"
expect_problem 413

# Unknown ids and path tricks: 404 (or 400) problem+json, never a 500, never another resource.
for path in /v1/jobs/999999 /v1/jobs/0 /v1/jobs/-1 /v1/jobs/01 /v1/jobs/1.0 /v1/jobs/abc \
  "/v1/jobs/1%20OR%201=1" "/v1/jobs/1;DROP%20TABLE%20jobs" "/v1/jobs/%2e%2e%2f%2e%2e%2fetc%2fpasswd" \
  /v1/jobs/../../etc/passwd "/v1/jobs/$KEEP%00" "/v1/jobs/${KEEP}abc" /v1/policies/999999 /v1/policies/x \
  "/v1/jobs/99999999999999999999/history" /v1/experiments/1/../../jobs; do
  req GET "$path" "${AUTH[@]}" --path-as-is
  [[ "$STATUS" == 404 || "$STATUS" == 400 ]] || fail "GET $path: $STATUS $BODY"
  expect_problem "$STATUS"
done
req POST /v1/jobs/999999/pause "${AUTH[@]}"
expect_problem 404
req DELETE /v1/jobs/abc "${AUTH[@]}"
expect_problem 404
req GET "/v1/jobs?limit=0" "${AUTH[@]}"
expect_problem 422 limit
req GET "/v1/jobs?status=sleeping" "${AUTH[@]}"
expect_problem 422 status
req GET "/v1/jobs?page_token=garbage" "${AUTH[@]}"
expect_problem 422 page_token
req GET "/v1/jobs/$KEEP/history?after=x" "${AUTH[@]}"
expect_problem 422 after

# The daemon is healthy and the job is as it was.
req GET /healthz
expect_status 200 "healthz after bad input"
req GET "/v1/jobs/$KEEP" "${AUTH[@]}"
[[ "$BODY" == "$KEEP_BEFORE" ]] || fail "job changed: $BODY"
req GET "/v1/jobs" "${AUTH[@]}"
[[ "$(json --length /jobs <<<"$BODY")" == 1 ]] || fail "bad input created jobs: $BODY"

stop_daemon
check_integrity

# Bad flags exit 2 with a message naming the flag.
set +e
"$TENSEGRITYD" --concurrent-jobs 0 --db "$WORK/x.db" 2>"$WORK/flag.err"
[[ $? == 2 ]] || fail "bad flag exit code"
grep -q concurrent-jobs "$WORK/flag.err" || fail "bad flag not named: $(cat "$WORK/flag.err")"
"$TENSEGRITYD" --listen nowhere --db "$WORK/x.db" 2>"$WORK/flag.err"
[[ $? == 2 ]] || fail "bad --listen exit code"
"$TENSEGRITY" eval --policy "$WORK/missing.json" 2>"$WORK/cli.err"
[[ $? == 2 ]] && grep -q missing.json "$WORK/cli.err" || fail "tensegrity eval of a missing file"
echo '{"genome": [2]}' >"$WORK/badpolicy.json"
"$TENSEGRITY" eval --policy "$WORK/badpolicy.json" 2>"$WORK/cli.err"
[[ $? == 2 ]] && grep -q genome "$WORK/cli.err" || fail "tensegrity eval of a bad genome: $(cat "$WORK/cli.err")"
echo '{"algorithm": {"name": "ccea", "samples": 0}}' >"$WORK/badspec.json"
"$TENSEGRITY" optimize --spec "$WORK/badspec.json" 2>"$WORK/cli.err"
[[ $? == 2 ]] && grep -q algorithm.samples "$WORK/cli.err" || fail "optimize of a bad spec: $(cat "$WORK/cli.err")"
set -e
echo "PASS bad_input"
