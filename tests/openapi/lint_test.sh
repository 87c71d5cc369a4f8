#!/usr/bin/env bash
# Lints the live /v1/openapi.json (with --no-token and with the default token) with Redocly's
# recommended rules: 0 errors.
# @redocly/cli comes from the npm registry, pinned by tests/openapi/package-lock.json, installed with
# `npm ci` into the build tree (once; later runs reuse it).
source "$(dirname "$0")/../e2e/common.sh" "$@"
here=$(cd "$(dirname "$0")" && pwd)
tools="$(cd "$(dirname "$TENSEGRITYD")/.." && pwd)/openapi-lint"

command -v npm >/dev/null || fail "npm is missing (Node.js and npm are part of the machine)"
mkdir -p "$tools"
if ! cmp -s "$here/package-lock.json" "$tools/package-lock.json" || [[ ! -x "$tools/node_modules/.bin/redocly" ]]; then
  cp "$here/package.json" "$here/package-lock.json" "$tools/"
  (cd "$tools" && npm ci --no-audit --no-fund --loglevel=error) || fail "npm ci of @redocly/cli failed"
fi
cp "$here/redocly.yaml" "$WORK/redocly.yaml"

lint() {  # lint NAME: lints $WORK/NAME.json, prints the summary, fails on any error
  local out="$WORK/$1.lint"
  (cd "$WORK" && NO_UPDATE_NOTIFIER=1 "$tools/node_modules/.bin/redocly" lint --config redocly.yaml \
      --format=stylish "$1.json") >"$out" 2>&1 || { cat "$out" >&2; fail "redocly lint found errors in $1"; }
  local errors warnings
  errors=$(grep -c ' error ' "$out" || true)
  warnings=$(grep -c ' warning ' "$out" || true)
  echo "openapi_lint $1: $errors errors, $warnings warnings"
  grep -E ' (error|warning) ' "$out" || true
}

start_daemon --no-token
curl -sf "$URL/v1/openapi.json" >"$WORK/no-token.json" || fail "no document"
stop_daemon
start_daemon  # the default token
curl -q -sf "$URL/v1/openapi.json" >"$WORK/token.json" || fail "no document with a token"
stop_daemon

lint no-token
lint token
