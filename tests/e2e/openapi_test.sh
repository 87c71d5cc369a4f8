#!/usr/bin/env bash
# The API document against the live daemon: every route's replies validate against the schemas of
# /v1/openapi.json (tests/e2e/openapi_validate.py), with --no-token and with the default bearer token;
# the bearer scheme is always declared (optional without a token); /docs and the problem pages are served without a token.
source "$(dirname "$0")/common.sh" "$@"

# Debian's python3 with Debian's python3-jsonschema (from .ci/install-deps), whatever python3 is first on PATH.
PY=/usr/bin/python3
"$PY" -c 'import jsonschema' 2>/dev/null || fail "python3-jsonschema is missing (run .ci/install-deps)"

# openapi_validate.py writes its backup in /tmp.
start_daemon --no-token --backup-dir /tmp
"$PY" "$(dirname "$0")/openapi_validate.py" "$URL" || fail "replies do not match the document (no token)"
doc=$(curl -sf "$URL/v1/openapi.json")
# The bearer scheme is declared without a token too (a generated client must reach a daemon with one),
# as optional: the requirements are none or the bearer token.
[[ $(json /components/securitySchemes/bearer/scheme <<<"$doc") == bearer ]] || fail "no bearer scheme without a token"
[[ $(json /security/0 <<<"$doc") == "{}" ]] || fail "the token is not optional without one"
stop_daemon

# The default token (made beside the database); curl -q: without it.
start_daemon --backup-dir /tmp
"$PY" "$(dirname "$0")/openapi_validate.py" "$URL" "$TOKEN" || fail "replies do not match the document (token)"
doc=$(curl -q -sf "$URL/v1/openapi.json") || fail "/v1/openapi.json needs no token"
[[ $(json /components/securitySchemes/bearer/scheme <<<"$doc") == bearer ]] || fail "no bearer scheme with a token"
curl -q -sf "$URL/docs" | grep -q "API reference" || fail "/docs is not served without a token"
stop_daemon
echo "e2e_openapi: ok"
