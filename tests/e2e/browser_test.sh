#!/usr/bin/env bash
# The dashboard in headless chromium against a live daemon (tests/browser/dashboard.mjs; docs/dashboard.md),
# opened through the dashboard URL the daemon logs (its default token in the fragment). Then
# tests/browser/access.mjs: the token field and --allow-origin. Screenshots go to
# <build>/browser-artifacts. Skips (exit 0, saying so) only when chromium cannot start.
source "$(dirname "$0")/common.sh"
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
ARTIFACTS="$(cd "$(dirname "$TENSEGRITYD")/.." && pwd)/browser-artifacts"

command -v node >/dev/null || fail "node is missing (run .ci/install-deps)"
[[ -d "$ROOT/server/web/node_modules/playwright-core" ]] || fail "playwright-core is missing (run .ci/install-deps)"
start_daemon  # the default token: the page logs in through the URL the daemon logged
status=0
node "$ROOT/tests/browser/dashboard.mjs" "$DASHBOARD_URL" "$ARTIFACTS" || status=$?
if ((status == 77)); then
  echo "SKIP: the browser test did not run: chromium cannot start here"
  exit 0
fi
((status == 0)) || fail "the browser test failed (screenshots in $ARTIFACTS)"
stop_daemon

# The same page behind a token, through a tunnel's port that --allow-origin names and through one it
# does not (tests/browser/access.mjs forwards both to the daemon).
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
ALLOWED_PORT=$(free_port)
FOREIGN_PORT=$(free_port)
while [[ "$FOREIGN_PORT" == "$ALLOWED_PORT" ]]; do FOREIGN_PORT=$(free_port); done
echo "dashboard-token-$$" >"$WORK/token"
chmod 600 "$WORK/token"
start_daemon --token-file "$WORK/token" --allow-origin "http://localhost:$ALLOWED_PORT"
node "$ROOT/tests/browser/access.mjs" "$URL" "dashboard-token-$$" "$ALLOWED_PORT" "$FOREIGN_PORT" ||
  fail "the browser test of the token and the origins failed"
stop_daemon
echo "PASS: browser (screenshots in $ARTIFACTS)"
