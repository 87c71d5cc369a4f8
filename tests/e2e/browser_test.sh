#!/usr/bin/env bash
# The dashboard in headless chromium against a live daemon (tests/browser/dashboard.mjs; docs/dashboard.md).
# Screenshots go to <build>/browser-artifacts. Skips (exit 0, saying so) only when chromium cannot start.
source "$(dirname "$0")/common.sh"
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
ARTIFACTS="$(cd "$(dirname "$TENSEGRITYD")/.." && pwd)/browser-artifacts"

command -v node >/dev/null || fail "node is missing (run .ci/install-deps)"
[[ -d "$ROOT/server/web/node_modules/playwright-core" ]] || fail "playwright-core is missing (run .ci/install-deps)"
start_daemon
status=0
node "$ROOT/tests/browser/dashboard.mjs" "$URL" "$ARTIFACTS" || status=$?
if ((status == 77)); then
  echo "SKIP: the browser test did not run: chromium cannot start here"
  exit 0
fi
((status == 0)) || fail "the browser test failed (screenshots in $ARTIFACTS)"
stop_daemon
echo "PASS: browser (screenshots in $ARTIFACTS)"
