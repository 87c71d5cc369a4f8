#!/usr/bin/env bash
# The default token (issue 18, finding 5; docs/http.md "Tokens"): without --token-file or --no-token the
# daemon makes a random token beside its database at the first start (data/tensegrity.token, 0600, and
# data/tensegrity.header for curl -H @FILE), reuses it after a restart, logs the dashboard URL with the
# token in its fragment, and refuses a token file that a symlink, another user or group/others could
# have changed or read. --no-token restores the old loopback behaviour; --token-file works as before.
source "$(dirname "$0")/common.sh"

# mode FILE: its permission bits in octal (600).
mode() { stat -c '%a' "$1"; }
# status [curl args...] URL: the HTTP status of a request that sends nothing curl's config would add.
status() { curl -q -s -o "$WORK/reply" -w '%{http_code}' "$@" || true; }
# refused FLAGS... : the daemon must exit 2 without serving; sets ERR to its stderr.
refused() {
  local code=0
  timeout 20 "$TENSEGRITYD" --db "$DB" --listen 127.0.0.1:0 "$@" >"$WORK/refused.out" 2>"$WORK/refused.err" || code=$?
  ERR=$(cat "$WORK/refused.err")
  [[ $code == 2 ]] || fail "tensegrityd $*: exit $code, expected 2; stderr: $ERR"
  ! grep -q '^listening on' "$WORK/refused.out" || fail "tensegrityd $* listened"
}

# --- 1. A fresh start makes the token file and the header file, both 0600 -------------------------
[[ ! -e "$TOKEN_FILE" ]] || fail "the fresh folder already has $TOKEN_FILE"
umask 022  # a usual umask: the files must be 0600 all the same
start_daemon
[[ -f "$TOKEN_FILE" && ! -L "$TOKEN_FILE" ]] || fail "no token file at $TOKEN_FILE"
[[ $(mode "$TOKEN_FILE") == 600 ]] || fail "token file mode $(mode "$TOKEN_FILE"), expected 600"
[[ $(mode "$HEADER_FILE") == 600 ]] || fail "header file mode $(mode "$HEADER_FILE"), expected 600"
[[ $(stat -c '%u' "$TOKEN_FILE") == $(id -u) ]] || fail "the token file is not the daemon user's"
grep -Eqx '[0-9a-f]{64}' "$TOKEN_FILE" || fail "the token is not 64 hex digits: $(cat "$TOKEN_FILE")"
[[ $(wc -l <"$TOKEN_FILE") == 1 ]] || fail "the token file is not one line"
FIRST=$(cat "$TOKEN_FILE")
[[ $(cat "$HEADER_FILE") == "Authorization: Bearer $FIRST" ]] || fail "header file: $(cat "$HEADER_FILE")"
# The dashboard URL carries the token in its fragment (never sent to the server), with the daemon's port.
[[ "$DASHBOARD_URL" == "$URL/#token=$FIRST" ]] || fail "logged dashboard URL: $DASHBOARD_URL (expected $URL/#token=...)"
grep -q "bearer token in $TOKEN_FILE" "$WORK/daemon.err" || fail "the log does not say where the token is"

# --- 2. Without the token 401 problem+json; with the header file 200; /healthz needs none ----------
for path in /v1/jobs /v1/policies /v1/experiments /metrics /v1/events; do
  code=$(status --max-time 5 "$URL$path")
  [[ "$code" == 401 ]] || fail "GET $path without a token: $code"
done
STATUS=$(status -i "$URL/v1/jobs")
BODY=$(sed '1,/^\r$/d' "$WORK/reply")
expect_problem 401
grep -qi '^content-type: application/problem+json' "$WORK/reply" || fail "401 is not problem+json: $(cat "$WORK/reply")"
grep -qi '^www-authenticate: bearer' "$WORK/reply" || fail "401 without WWW-Authenticate: Bearer"
code=$(status -X DELETE "$URL/v1/jobs/1")
[[ "$code" == 401 ]] || fail "DELETE without a token: $code (a local user could delete every job)"
code=$(status -d '{"path": "/tmp/x.db"}' "$URL/v1/backup")
[[ "$code" == 401 ]] || fail "POST /v1/backup without a token: $code"
code=$(status -H "Authorization: Bearer ${FIRST}0" "$URL/v1/jobs")
[[ "$code" == 401 ]] || fail "a wrong token: $code"
code=$(status -H @"$HEADER_FILE" "$URL/v1/jobs")
[[ "$code" == 200 ]] || fail "GET /v1/jobs with -H @$HEADER_FILE: $code $(cat "$WORK/reply")"
code=$(status -H @"$HEADER_FILE" -d '{"name": "t", "algorithm": {"name": "random", "samples": 2},
  "episode": {"settle_s": 0.1, "duration_s": 0.2}, "budget": {"generations": 1}}' "$URL/v1/jobs")
[[ "$code" == 201 ]] || fail "POST /v1/jobs with the header file: $code $(cat "$WORK/reply")"
code=$(status "$URL/healthz")
[[ "$code" == 200 ]] || fail "/healthz without a token: $code"
code=$(status "$URL/v1/events?access_token=$FIRST" --max-time 1)
[[ "$code" == 200 ]] || fail "the event stream with ?access_token= of the default token: $code"
stop_daemon
# The token is logged once, in the dashboard URL, and nowhere else.
[[ $(grep -c -- "$FIRST" "$WORK/daemon.err") == 1 ]] || fail "the token appears in other log lines: $(grep -- "$FIRST" "$WORK/daemon.err")"

# --- 3. A restart reuses the token: the same file, unchanged; the header file is mended -------------
INODE=$(stat -c '%i %Y' "$TOKEN_FILE")
start_daemon
[[ "$TOKEN" == "$FIRST" ]] || fail "a restart changed the token"
[[ $(stat -c '%i %Y' "$TOKEN_FILE") == "$INODE" ]] || fail "a restart rewrote the token file"
code=$(status -H @"$HEADER_FILE" "$URL/v1/jobs")
[[ "$code" == 200 ]] || fail "the header file of the first start after a restart: $code"
stop_daemon
# A missing, stale or symlinked header file is written afresh (never through the link).
echo "keep me" >"$WORK/victim"
chmod 644 "$WORK/victim"
for damage in missing stale symlink; do
  case $damage in
    missing) rm -f "$HEADER_FILE" ;;
    stale) echo "Authorization: Bearer old" >"$HEADER_FILE" ;;
    symlink) rm -f "$HEADER_FILE" && ln -s "$WORK/victim" "$HEADER_FILE" ;;
  esac
  start_daemon
  [[ -f "$HEADER_FILE" && ! -L "$HEADER_FILE" && $(mode "$HEADER_FILE") == 600 ]] || fail "header file ($damage) not rewritten"
  [[ $(cat "$HEADER_FILE") == "Authorization: Bearer $FIRST" ]] || fail "header file ($damage): $(cat "$HEADER_FILE")"
  stop_daemon
done
[[ $(cat "$WORK/victim") == "keep me" && $(mode "$WORK/victim") == 644 ]] || fail "the header symlink's target was written"

# --- 4. Token files that others could have read or changed are refused, and left as they are ---------
cp "$TOKEN_FILE" "$WORK/saved.token"
chmod 640 "$TOKEN_FILE"
refused
grep -q "$TOKEN_FILE may be read or written by group or others (mode 640): chmod 600 it" <<<"$ERR" || fail "group-readable: $ERR"
[[ $(mode "$TOKEN_FILE") == 640 ]] || fail "the refused file was changed"
chmod 602 "$TOKEN_FILE"
refused
grep -q "group or others (mode 602)" <<<"$ERR" || fail "others-writable: $ERR"
chmod 600 "$TOKEN_FILE"
# A symlink, even to a private file holding a token, and a dangling one.
mv "$TOKEN_FILE" "$WORK/elsewhere.token"
ln -s "$WORK/elsewhere.token" "$TOKEN_FILE"
refused
grep -q "$TOKEN_FILE is a symbolic link" <<<"$ERR" || fail "symlink: $ERR"
rm "$TOKEN_FILE"
ln -s "$WORK/nothing-here" "$TOKEN_FILE"
refused
grep -q "is a symbolic link" <<<"$ERR" || fail "dangling symlink: $ERR"
[[ ! -e "$WORK/nothing-here" ]] || fail "the daemon created the dangling symlink's target"
rm "$TOKEN_FILE"
# Not a regular file; not a token.
mkdir "$TOKEN_FILE"
refused
grep -q "$TOKEN_FILE is not a regular file" <<<"$ERR" || fail "a folder: $ERR"
rmdir "$TOKEN_FILE"
for text in "" "two words" "$(head -c 5000 /dev/zero | tr '\0' a)"; do
  (umask 077 && printf '%s\n' "$text" >"$TOKEN_FILE")
  refused
  grep -q "$TOKEN_FILE holds no token" <<<"$ERR" || fail "token '${text:0:20}': $ERR"
done
# Another user's file (as root only: nobody else can make one).
if [[ $(id -u) == 0 ]]; then
  install -m 600 -o 65534 "$WORK/saved.token" "$TOKEN_FILE"
  refused
  grep -q "$TOKEN_FILE is owned by uid 65534, not by the daemon's user (uid 0)" <<<"$ERR" || fail "other owner: $ERR"
else
  echo "SKIP: another user's token file (needs root to make one)"
fi
install -m 600 "$WORK/saved.token" "$TOKEN_FILE"
start_daemon
[[ "$TOKEN" == "$FIRST" ]] || fail "the restored token file was not used"
stop_daemon

# --- 5. --no-token: the old behaviour (no token on loopback), files left alone ------------------------
start_daemon --no-token
code=$(status "$URL/v1/jobs")
[[ "$code" == 200 ]] || fail "--no-token: GET /v1/jobs without a token: $code"
[[ "$DASHBOARD_URL" == "$URL/" ]] || fail "--no-token: the dashboard URL is $DASHBOARD_URL"
grep -q -- "--no-token: no bearer token" "$WORK/daemon.err" || fail "--no-token: no warning in the log"
stop_daemon
[[ $(cat "$TOKEN_FILE") == "$FIRST" ]] || fail "--no-token changed the token file"
# A non-loopback address with --no-token needs --insecure; with the default token it needs nothing.
refused --no-token --listen 0.0.0.0:0
grep -q -- "--no-token" <<<"$ERR" && grep -q -- "--insecure" <<<"$ERR" || fail "listening rule message: $ERR"
refused --no-token --token-file "$TOKEN_FILE"
grep -Eq -- "--(no-token|token-file) excludes --(token-file|no-token)" <<<"$ERR" || fail "--no-token with --token-file: $ERR"
start_daemon --listen 0.0.0.0:0 --no-token --insecure
code=$(status "$URL/v1/jobs")
[[ "$code" == 200 ]] || fail "--no-token --insecure on 0.0.0.0: $code"
stop_daemon
start_daemon --listen 0.0.0.0:0
code=$(status "$URL/v1/jobs")
[[ "$code" == 401 ]] || fail "0.0.0.0 with the default token, no token sent: $code"
code=$(status -H @"$HEADER_FILE" "$URL/v1/jobs")
[[ "$code" == 200 ]] || fail "0.0.0.0 with the default token: $code"
[[ "$DASHBOARD_URL" == "http://127.0.0.1:${URL##*:}/#token=$FIRST" ]] || fail "0.0.0.0: dashboard URL $DASHBOARD_URL"
stop_daemon

# --- 6. --token-file as before: its token, and no default file made ---------------------------------
mkdir -p "$WORK/other"
echo "token-of-the-file" >"$WORK/given.token"
chmod 600 "$WORK/given.token"
DB_SAVED=$DB
DEFAULT_HEADER=$HEADER_FILE
DB="$WORK/other/t.db"
start_daemon --token-file "$WORK/given.token"
code=$(status -H "Authorization: Bearer token-of-the-file" "$URL/v1/jobs")
[[ "$code" == 200 ]] || fail "--token-file: $code"
code=$(status -H @"$DEFAULT_HEADER" "$URL/v1/jobs")
[[ "$code" == 401 ]] || fail "--token-file: the default token was accepted: $code"
[[ "$DASHBOARD_URL" == "$URL/" ]] || fail "--token-file: its token is logged: $DASHBOARD_URL"
! grep -q "token-of-the-file" "$WORK/daemon.err" || fail "--token-file: the token is in the log"
stop_daemon
[[ ! -e "$WORK/other/t.token" && ! -e "$WORK/other/t.header" ]] || fail "--token-file made default token files"
DB=$DB_SAVED
echo "PASS token"
