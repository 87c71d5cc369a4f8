#!/usr/bin/env bash
# The README's walk-through, verbatim: every ```sh block that follows a `<!-- walkthrough -->` line is
# run, in order, as one bash script (set -euo pipefail) against a live daemon on a fresh database, so a
# command that fails (curl -f on an HTTP error, a CLI exit code) fails the test. Two substitutions only:
# the daemon is found through $TENSEGRITY_URL (the walk-through's one default, 127.0.0.1:8080, must be
# written ${TENSEGRITY_URL:-...}), and ./build/release/ is the build under test. It runs in a scratch
# folder where clients/ and tests/ are the repository's and data/ is the daemon's (as for a daemon
# started there on its default --db), so its relative paths work, it finds the daemon's token files
# there and nowhere else (not the harness's), and its files stay out of the tree. README=FILE runs
# another copy (to check that a broken walk-through fails).
source "$(dirname "$0")/common.sh"

REPO=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=$(cd "$(dirname "$TENSEGRITY")/.." && pwd)
README=${README:-$REPO/README.md}

awk '/^<!-- walkthrough -->$/ { marked = 1; next }
     marked && /^```sh$/ { inside = 1; marked = 0; next }
     inside && /^```$/ { inside = 0; print ""; next }
     inside { print }
     { marked = 0 }' "$README" >"$WORK/walkthrough.sh"
BLOCKS=$(grep -c '^<!-- walkthrough -->$' "$README" || true)
((BLOCKS >= 2)) || fail "README has $BLOCKS marked walk-through blocks, expected at least 2"
[[ -s "$WORK/walkthrough.sh" ]] || fail "no commands under the walkthrough markers"

# Everything must reach the daemon under test: no address but through TENSEGRITY_URL.
if grep -v -F '${TENSEGRITY_URL:-http://127.0.0.1:8080}' "$WORK/walkthrough.sh" | grep -E '127\.0\.0\.1|localhost|:8080'; then
  fail "the walk-through names an address other than through \${TENSEGRITY_URL:-http://127.0.0.1:8080}"
fi
sed -i "s#\./build/release/#$BUILD/#g" "$WORK/walkthrough.sh"

start_daemon
mkdir -p "$WORK/run"
ln -s "$REPO/clients" "$WORK/run/clients"
ln -s "$REPO/tests" "$WORK/run/tests"
ln -s "$(dirname "$DB")" "$WORK/run/data"
mkdir -p "$WORK/user"
start=$SECONDS
(cd "$WORK/run" && env -u TENSEGRITY_TOKEN CURL_HOME="$WORK/user" TENSEGRITY_URL="$URL" \
  timeout 240 bash -euo pipefail -x "$WORK/walkthrough.sh") \
  >"$WORK/walkthrough.out" 2>"$WORK/walkthrough.err" || {
  echo "--- walk-through output" >&2
  cat "$WORK/walkthrough.out" >&2
  echo "--- walk-through trace (tail)" >&2
  tail -n 40 "$WORK/walkthrough.err" >&2
  fail "the README walk-through failed"
}
elapsed=$((SECONDS - start))

# It did what it says: the long job was paused, resumed and cancelled; the CLI's job completed twice.
req GET "/v1/jobs?limit=10"
expect_status 200 "list jobs"
grep -q '"state":"cancelled"' <<<"$BODY" || fail "no cancelled job after the walk-through: $BODY"
grep -q '"state":"completed"' <<<"$BODY" || fail "no completed job after the walk-through: $BODY"
[[ -s "$WORK/run/best.json" ]] || fail "the walk-through wrote no best.json"
grep -qx 401 "$WORK/walkthrough.out" || fail "the walk-through's request without the token did not get 401"
echo "readme: $BLOCKS blocks, $(grep -c . "$WORK/walkthrough.sh") lines, ran in ${elapsed}s"
cat "$WORK/walkthrough.out"
check_integrity
echo "PASS readme"
