#!/usr/bin/env bash
# HTTP fuzz (issue 7): 10,000 malformed requests (fixed seed) to a live tensegrityd, after
# each of which /healthz must answer; the kept regression cases are replayed first.
source "$(dirname "$0")/common.sh"

# A short read timeout: truncated requests hold a connection until it expires.
start_daemon --read-timeout-s 1 --concurrent-jobs 1
python3 "$(dirname "$0")/http_fuzz.py" "$URL" --count "${FUZZ_COUNT:-10000}" --seed 7 --pid "$DAEMON_PID" \
  --regressions "$(dirname "$0")/http_fuzz_regressions" --found "$WORK" || {
  cp "$WORK"/http_fuzz_*.bin "${TMPDIR:-/tmp}/" 2>/dev/null || true
  fail "the daemon did not survive the fuzz (the request is kept in ${TMPDIR:-/tmp})"
}
stop_daemon
check_integrity
echo "PASS http_fuzz"
