#!/usr/bin/env bash
# Labels (tags, user_attrs) of job specs and experiment requests, and the list filters name=, tag= and
# attr= of GET /v1/jobs and /v1/experiments (docs/http.md, "Lists"): bad labels and bad filters are a 422
# naming the field; filtered lists page correctly (every match once, in order, across pages).
source "$(dirname "$0")/common.sh"
start_daemon

job() {  # NAME TAGS_JSON ATTRS_JSON: submits a 1-generation job (it may run; the lists do not care)
  req POST /v1/jobs -d "{\"name\":\"$1\",\"tags\":$2,\"user_attrs\":$3,\"algorithm\":{\"name\":\"centralized\",\"population\":4,\"survivors\":2},\"budget\":{\"generations\":1},\"episode\":{\"settle_s\":0.1,\"duration_s\":0.1},\"test\":{\"seeds\":0}}"
}

# Stored and echoed.
job l1 '["red","even"]' '{"owner":"ana","n":2,"ok":true}'
expect_status 201
[[ "$(json /spec/tags <<<"$BODY")" == '["red","even"]' ]] || fail "tags not echoed: $(json /spec/tags <<<"$BODY")"
[[ "$(json /spec/user_attrs/n <<<"$BODY")" == 2 ]] || fail "user_attrs not echoed"

# Bad labels: a 422 naming each field.
job bad '["ok","has space","ok"]' '{"bad key":1,"list":[1],"long":"'"$(printf 'x%.0s' {1..300})"'"}'
expect_status 422
for field in 'tags[1]' 'tags[2]' 'user_attrs.bad key' 'user_attrs.list' 'user_attrs.long'; do
  grep -qF "\"field\":\"$field\"" <<<"$BODY" || fail "no error on $field: $BODY"
done
job bad '"red"' '[]'
expect_status 422
grep -qF '"field":"tags"' <<<"$BODY" && grep -qF '"field":"user_attrs"' <<<"$BODY" || fail "wrong types not named"

# Seven more jobs: red on the odd ones, n = i.
for i in 2 3 4 5 6 7 8; do
  if ((i % 2)); then tags='["red","odd"]'; else tags='["blue","even"]'; fi
  job "l$i" "$tags" "{\"n\":$i,\"owner\":\"bo\"}"
  expect_status 201
done

# Paging a filtered list: limit=1 over the red jobs gives l7, l5, l3, l1, each once, then no token.
ids=()
token=""
for _ in 1 2 3 4 5 6; do
  req GET "/v1/jobs?tag=red&limit=1${token:+&page_token=$token}"
  expect_status 200
  ids+=("$(json /jobs/0/name <<<"$BODY")")
  token="$(json /next_page_token <<<"$BODY")"
  [[ "$token" == null ]] && break
done
[[ "${ids[*]}" == "l7 l5 l3 l1" ]] || fail "paged red jobs: ${ids[*]}"

# All filters must match: tags as a comma list and repeated, attributes as string, number and bool.
req GET "/v1/jobs?tag=red,odd&attr=owner:bo&limit=2"
[[ "$(json /jobs/0/name <<<"$BODY") $(json /jobs/1/name <<<"$BODY")" == "l7 l5" ]] || fail "red,odd bo: $BODY"
req GET "/v1/jobs?tag=red&tag=even"
[[ "$(json /jobs/0/name <<<"$BODY") $(json /jobs/1 <<<"$BODY" 2>/dev/null || echo null)" == "l1 null" ]] || fail "red and even"
req GET "/v1/jobs?attr=n:4.0"
[[ "$(json /jobs/0/name <<<"$BODY") $(json /jobs/1 <<<"$BODY" 2>/dev/null || echo null)" == "l4 null" ]] || fail "n = 4.0"
req GET "/v1/jobs?attr=ok:true&name=l1"
[[ "$(json /jobs/0/name <<<"$BODY")" == l1 ]] || fail "ok:true"
req GET "/v1/jobs?attr=ok:1"
[[ "$(json /jobs/0 <<<"$BODY" 2>/dev/null || echo null)" == null ]] || fail "a bool matches only true/false"

# Bad filters: a 422 naming the parameter.
req GET "/v1/jobs?tag=has%20space"
expect_status 422
grep -qF '"field":"tag"' <<<"$BODY" || fail "bad tag filter not named"
req GET "/v1/experiments?attr=nocolon"
expect_status 422
grep -qF '"field":"attr"' <<<"$BODY" || fail "bad attr filter not named"
stop_daemon
echo "PASS: labels"
