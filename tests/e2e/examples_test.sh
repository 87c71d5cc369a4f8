#!/usr/bin/env bash
# The curl walk-throughs of clients/examples/curl/, run as a user would (TENSEGRITY_URL set, nothing else:
# not the harness's token; in the folder of the daemon's data/, where they find its default token
# data/tensegrity.token) against a live daemon on a fresh database: any unexpected HTTP status fails its
# script (curl --fail-with-body; the errors shown on purpose must have their status). Every curl they
# run is logged through a shim on PATH, and every route of the route table (server/routes.cc) must have
# been called.
# 04_experiments.sh is skipped, with a message, while POST /v1/experiments answers 501.
source "$(dirname "$0")/common.sh"

REPO=$(cd "$(dirname "$0")/../.." && pwd)
EXAMPLES=$REPO/clients/examples/curl
REAL_CURL=$(command -v curl)

# The shim: each call's arguments, NUL-separated, in a file of its own; then the real curl.
mkdir -p "$WORK/bin" "$WORK/calls" "$WORK/user"
cat >"$WORK/bin/curl" <<SHIM
#!/usr/bin/env bash
printf '%s\0' "\$@" >"\$(mktemp "$WORK/calls/call.XXXXXXXX")"
exec "$REAL_CURL" "\$@"
SHIM
chmod +x "$WORK/bin/curl"

# 03_operations.sh writes its backup in a mktemp -d folder: let the daemon write there.
start_daemon --backup-dir "${TMPDIR:-/tmp}"

req POST /v1/experiments -d '{}'
SKIP_EXPERIMENTS=0
if [[ "$STATUS" == 501 ]]; then
  echo "SKIP 04_experiments.sh: POST /v1/experiments answers 501 (experiments not implemented in this daemon)"
  SKIP_EXPERIMENTS=1
fi

SCRIPTS=("$EXAMPLES"/[0-9][0-9]_*.sh)
((${#SCRIPTS[@]} >= 4)) || fail "expected at least 4 walk-throughs in $EXAMPLES, found ${#SCRIPTS[@]}"
for script in "${SCRIPTS[@]}"; do
  name=$(basename "$script")
  if [[ "$name" == *experiments* && $SKIP_EXPERIMENTS == 1 ]]; then continue; fi
  start=$SECONDS
  (cd "$WORK" && env -u TENSEGRITY_TOKEN CURL_HOME="$WORK/user" TENSEGRITY_URL="$URL" PATH="$WORK/bin:$PATH" \
    timeout 240 bash "$script") \
    >"$WORK/$name.out" 2>"$WORK/$name.err" || {
    echo "--- $name output (tail)" >&2
    tail -n 30 "$WORK/$name.out" >&2
    echo "--- $name stderr (tail)" >&2
    tail -n 30 "$WORK/$name.err" >&2
    fail "$name failed"
  }
  echo "$name: ok in $((SECONDS - start)) s ($(wc -l <"$WORK/$name.out") lines of output)"
done

# Every route of the table was called by some walk-through (the experiments routes only when they ran).
python3 - "$REPO/server/routes.cc" "$WORK/calls" "$SKIP_EXPERIMENTS" <<'PY' || fail "a route has no curl walk-through"
import os, re, sys, urllib.parse
routes_cc, calls_dir, skip_experiments = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
routes = re.findall(r'^\s*\{"(GET|POST|PUT|PATCH|DELETE)", "(/[^"]*)"', open(routes_cc).read(), re.M)
assert len(routes) >= 20, f"only {len(routes)} routes found in {routes_cc}"
called = []
for name in os.listdir(calls_dir):
    args = open(os.path.join(calls_dir, name), "rb").read().decode().split("\0")[:-1]
    url = next((a for a in args if a.startswith("http")), None)
    if url is None:
        continue
    method = None
    for i, arg in enumerate(args):
        if arg in ("-X", "--request") and i + 1 < len(args):
            method = args[i + 1]
    if method is None:
        has_data = any(a in ("-d", "--data", "--data-raw", "--data-binary", "--json") for a in args)
        method = "POST" if has_data and "-G" not in args and "--get" not in args else "GET"
    called.append((method, urllib.parse.urlsplit(url).path))
missing, skipped = [], 0
for method, template in routes:
    if skip_experiments and template.startswith("/v1/experiments"):
        skipped += 1
        continue
    pattern = re.compile("^" + re.sub(r"\{[a-z_]+\}", "[^/]+", template) + "$")
    if not any(m == method and pattern.match(path) for m, path in called):
        missing.append(f"{method} {template}")
for route in missing:
    print(f"no walk-through calls {route} (add it to clients/examples/curl/)", file=sys.stderr)
print(f"{len(called)} curl calls cover {len(routes) - skipped - len(missing)} of {len(routes)} routes"
      + (f" ({skipped} experiments routes not checked)" if skipped else ""))
sys.exit(1 if missing else 0)
PY

stop_daemon
echo "PASS examples"
