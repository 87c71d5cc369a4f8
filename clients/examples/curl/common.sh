# Sourced by the walk-throughs in this folder: the daemon's address, curl as every step uses it, and two
# small helpers. Requires bash, curl >= 7.76 (--fail-with-body) and jq.
set -euo pipefail

# The daemon: $TENSEGRITY_URL, else the default of tensegrityd.
URL=${TENSEGRITY_URL:-http://127.0.0.1:8080}

# The bearer token, found as the CLI finds it (docs/cli.md, "The token"): $TENSEGRITY_TOKEN, else the file
# $TENSEGRITY_TOKEN_FILE, else data/tensegrity.token in this folder (the token tensegrityd makes beside
# its default database data/tensegrity.db) when URL is loopback. AUTH: the curl arguments that send it.
AUTH=()
if [[ -n "${TENSEGRITY_TOKEN:-}" ]]; then
  AUTH=(-H "Authorization: Bearer $TENSEGRITY_TOKEN")
elif [[ -n "${TENSEGRITY_TOKEN_FILE:-}" ]]; then
  AUTH=(-H "Authorization: Bearer $(cat "$TENSEGRITY_TOKEN_FILE")")
elif [[ "$URL" =~ ^http://(127\.[0-9]+\.[0-9]+\.[0-9]+|localhost|\[::1\])(:[0-9]+)?(/.*)?$ && -f data/tensegrity.token ]]; then
  AUTH=(-H "Authorization: Bearer $(cat data/tensegrity.token)")
fi

# api ARGS...: curl quiet but showing errors; an HTTP error status (4xx, 5xx) prints the problem+json and
# fails the step, and so the script. Sends the bearer token when there is one.
api() { curl -sS --fail-with-body ${AUTH[@]+"${AUTH[@]}"} "$@"; }

# expect STATUS ARGS...: a request that must answer STATUS (an error the walk-through shows on purpose);
# prints the reply and fails unless the status is STATUS.
expect() {
  local want=$1 body status
  shift
  body=$(mktemp)
  status=$(curl -sS -o "$body" -w '%{http_code}' ${AUTH[@]+"${AUTH[@]}"} "$@")
  cat "$body"
  echo
  rm -f "$body"
  [[ "$status" == "$want" ]] || { echo "expected HTTP $want, got $status" >&2; return 1; }
}

# wait_job ID STATE [TIMEOUT_S]: polls GET /v1/jobs/ID until it is in STATE (a failed job fails it).
wait_job() {
  local id=$1 want=$2 timeout=${3:-300} start=$SECONDS state
  while ((SECONDS - start < timeout)); do
    state=$(api "$URL/v1/jobs/$id" | jq -r .state)
    [[ "$state" == "$want" ]] && return 0
    [[ "$state" == failed ]] && { echo "job $id failed" >&2; return 1; }
    sleep 0.2
  done
  echo "job $id is still $state after ${timeout}s" >&2
  return 1
}
