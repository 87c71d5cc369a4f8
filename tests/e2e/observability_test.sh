#!/usr/bin/env bash
# HTTP semantics and observability against the real daemon with real curl (docs/http.md, docs/operations.md):
# - a wrong method is 405 problem+json with Allow listing the route table's methods of the path (each of
#   which then answers something else than 405), an unknown path 404;
# - a query parameter a route does not declare is 422 naming it and the ones the route takes; declared
#   ones still work;
# - --log-format json: every line of stderr is a JSON object with ts, level, msg, and one access line per
#   request carries method, route (the template, never the raw path), status, duration_ms, bytes (what
#   curl received) and peer; text lines carry the same as key=value; --log-level warn drops info lines;
#   bad values of both flags exit 2 naming the flag;
# - /metrics: tensegrity_build_info (the version of /healthz), the process_* figures (checked against
#   /proc of the daemon's pid), and http_request_duration_seconds, whose /healthz count grows by exactly
#   the requests sent, with cumulative buckets;
# - /healthz has version and uptime_s, which grows.
source "$(dirname "$0")/common.sh"
PY=/usr/bin/python3

# ---- 405 and Allow; 404 ---------------------------------------------------------------------------
DB="$WORK/json.db"
start_daemon --no-token --log-format json
# expect_405 METHOD PATH ALLOW: the reply and its Allow header; every allowed method but OPTIONS is no 405.
expect_405() {
  local method=$1 path=$2 allow=$3 headers status other
  headers=$(curl -s -o "$WORK/body" -D - -X "$method" "$URL$path" | tr -d '\r')
  status=$(head -n1 <<<"$headers" | cut -d' ' -f2)
  [[ $status == 405 ]] || fail "$method $path: expected 405, got $status"
  grep -qi '^Content-Type: application/problem+json' <<<"$headers" || fail "$method $path: 405 is not problem+json"
  [[ $(json /status <"$WORK/body") == 405 ]] || fail "$method $path: problem status $(cat "$WORK/body")"
  grep -qx "Allow: $allow" <<<"$headers" || fail "$method $path: Allow is not '$allow': $headers"
  IFS=', ' read -ra methods <<<"$allow"
  for other in "${methods[@]}"; do
    [[ $other == OPTIONS ]] && continue
    # A malformed body: a route that takes one refuses it (400) before doing anything.
    if [[ $other == HEAD ]]; then
      status=$(curl -s -o /dev/null -w '%{http_code}' -I "$URL$path")
    else
      status=$(curl -s -o /dev/null -w '%{http_code}' -X "$other" "$URL$path" -H 'Content-Type: application/json' -d '{x')
    fi
    [[ $status != 405 ]] || fail "$other $path is in Allow but answers 405"
  done
}
expect_405 DELETE /v1/jobs "POST, GET, HEAD, OPTIONS"
expect_405 PUT /v1/jobs/1 "GET, HEAD, DELETE, OPTIONS"
expect_405 GET /v1/jobs/1/pause "POST, OPTIONS"
expect_405 POST /healthz "GET, HEAD, OPTIONS"
[[ $(curl -s -o /dev/null -w '%{http_code}' -X PUT "$URL/v1/no-such-route") == 404 ]] || fail "an unknown path is not 404"
[[ $(curl -s -o /dev/null -w '%{http_code}' -X OPTIONS "$URL/v1/jobs") == 204 ]] || fail "OPTIONS is not 204"

# ---- unknown query parameters -------------------------------------------------------------------
req GET "/v1/jobs?named=x"
expect_problem 422
[[ $(json /errors/0/field <<<"$BODY") == named ]] || fail "the 422 does not name the parameter: $BODY"
json /errors/0/message <<<"$BODY" | grep -q "status, limit, page_token" || fail "the 422 does not list the known parameters: $BODY"
req GET "/v1/jobs?limit=1&bogus=1&other=2&limit=2"
expect_problem 422
[[ "$(json /errors/0/field <<<"$BODY") $(json /errors/1/field <<<"$BODY")" == "bogus other" ]] || fail "not each unknown named: $BODY"
req GET "/healthz?verbose=1"
expect_problem 422
json /errors/0/message <<<"$BODY" | grep -q "it takes none" || fail "a route without parameters: $BODY"
req GET "/v1/jobs?limit=1&status=queued"
expect_status 200 "declared parameters"
req GET "/v1/jobs?limit=0"
expect_problem 422  # a declared parameter is still checked

# ---- JSON log lines and the access log ----------------------------------------------------------
size=$(curl -s -o /dev/null -w '%{size_download}' "$URL/v1/policies/12345")  # a 404 problem body
for ((i = 0; i < 100; i++)); do
  grep -q '"route":"/v1/policies/{id}"' "$WORK/daemon.err" && break
  sleep 0.05
done
"$PY" - "$WORK/daemon.err" "$size" <<'EOF' || fail "JSON log lines"
import json, sys
lines = open(sys.argv[1], encoding="utf-8").read().splitlines()
assert lines, "no log lines"
access = []
for line in lines:
    entry = json.loads(line)  # every line is one object
    assert isinstance(entry, dict), line
    for key in ("ts", "level", "msg"):
        assert key in entry, f"no {key}: {line}"
    assert entry["ts"].endswith("Z") and "T" in entry["ts"], line
    if entry["msg"] == "request":
        access.append(entry)
assert any(e["level"] == "warn" for e in [json.loads(l) for l in lines]), "the --no-token warning is missing"
for entry in access:
    for key in ("method", "route", "status", "duration_ms", "bytes", "peer"):
        assert key in entry, f"access line without {key}: {entry}"
    assert entry["duration_ms"] >= 0 and entry["peer"] == "127.0.0.1", entry
    assert "12345" not in entry["route"] and "?" not in entry["route"], f"a raw path as route: {entry}"
get = [e for e in access if e["route"] == "/v1/policies/{id}"]
assert len(get) == 1 and get[0]["method"] == "GET" and get[0]["status"] == 404, f"GET /v1/policies/12345: {get}"
assert get[0]["bytes"] == int(sys.argv[2]), f"bytes {get[0]['bytes']}, curl received {sys.argv[2]}"
assert any(e["route"] == "unmatched" and e["status"] == 404 for e in access), "no unmatched 404 logged"
assert any(e["status"] == 405 and e["route"] == "unmatched" for e in access), "no 405 logged"
print(f"{len(lines)} JSON log lines, {len(access)} access lines")
EOF

# ---- /healthz -------------------------------------------------------------------------------------
first=$(curl -sf "$URL/healthz")
version=$(json /version <<<"$first")
[[ $("$TENSEGRITYD" --version) == "tensegrityd $version" ]] || fail "tensegrityd --version: $("$TENSEGRITYD" --version 2>&1)"
[[ -n $version ]] || fail "/healthz has no version: $first"
[[ $version == $(head -n 1 "$(dirname "$0")/../../clients/python/tensegrity_client/VERSION") ]] ||
  fail "/healthz version $version is not CMakeLists.txt's"
sleep 0.2
second=$(curl -sf "$URL/healthz")
"$PY" -c 'import json,sys; a,b=(json.loads(x)["uptime_s"] for x in sys.argv[1:]); assert 0 <= a < b, (a, b)' \
  "$first" "$second" || fail "uptime_s does not grow: $first then $second"
[[ $(json /status <<<"$second") == ok ]] || fail "/healthz: $second"

# ---- /metrics -------------------------------------------------------------------------------------
curl -sf "$URL/metrics" >"$WORK/before.prom"
for ((i = 0; i < 5; i++)); do curl -sf "$URL/healthz" >/dev/null; done
curl -sf "$URL/metrics" >"$WORK/after.prom"
# procps' view of the daemon, an independent reader of the same figures: elapsed s, RSS KiB, CPU s.
read -r ps_elapsed_s ps_rss_kib ps_cpu_s < <(ps -o etimes=,rss=,times= -p "$DAEMON_PID")
ps_start_s=$(($(date +%s) - ps_elapsed_s))
"$PY" - "$WORK/before.prom" "$WORK/after.prom" "$version" "$DAEMON_PID" "$ps_start_s" "$ps_rss_kib" "$ps_cpu_s" <<'EOF' || fail "/metrics"
import os, re, sys, time
SAMPLE = re.compile(r'^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{(.*)\})? (\S+)$')
LABEL = re.compile(r'([a-zA-Z_][a-zA-Z0-9_]*)="((?:[^"\\]|\\.)*)"')
def parse(path):
    """Prometheus text format 0.0.4: {(name, frozenset(labels)): value}; every family has a TYPE."""
    samples, types = {}, {}
    for line in open(path).read().splitlines():
        if line.startswith("# TYPE "):
            _, _, name, kind = line.split(" ")
            types[name] = kind
            continue
        if line.startswith("#") or not line:
            continue
        m = SAMPLE.match(line)
        assert m, f"not a sample line: {line!r}"
        name, _, labels, value = m.groups()
        family = re.sub(r'_(bucket|sum|count)$', '', name) if name not in types else name
        assert family in types or name in types, f"{name} without TYPE"
        samples[(name, frozenset(LABEL.findall(labels or "")))] = float(value)
    return samples, types
before, _ = parse(sys.argv[1])
after, types = parse(sys.argv[2])
version, pid = sys.argv[3], int(sys.argv[4])
ps_start_s, ps_rss_kib, ps_cpu_s = (float(x) for x in sys.argv[5:8])

info = [k for k in after if k[0] == "tensegrity_build_info"]
assert len(info) == 1 and after[info[0]] == 1, info
labels = dict(info[0][1])
assert labels["version"] == version and labels["commit"], labels

for name, kind in (("process_cpu_seconds_total", "counter"), ("process_resident_memory_bytes", "gauge"),
                   ("process_start_time_seconds", "gauge"), ("process_open_fds", "gauge")):
    assert types.get(name) == kind, f"{name}: {types.get(name)}"
# Against ps and /proc/PID/fd read from here. Tolerances: ps's start (the clock when ps ran minus the
# elapsed time) is in whole seconds, rounded both ways, and ours has clock-tick (10 ms) resolution, so 2 s; RSS moves between the two reads
# (a few MiB while curl talks to it), so a factor of 2; ps's CPU time is whole seconds, so 1 s; a file
# descriptor or two open and close between the reads (connections), so 4.
value = lambda name: after[(name, frozenset())]
assert abs(value("process_start_time_seconds") - ps_start_s) < 2, (value("process_start_time_seconds"), ps_start_s)
rss_bytes = ps_rss_kib * 1024
assert rss_bytes / 2 < value("process_resident_memory_bytes") < rss_bytes * 2, (value("process_resident_memory_bytes"), rss_bytes)
assert abs(value("process_cpu_seconds_total") - ps_cpu_s) <= 1, (value("process_cpu_seconds_total"), ps_cpu_s)
assert before[("process_cpu_seconds_total", frozenset())] <= value("process_cpu_seconds_total")
assert abs(value("process_open_fds") - len(os.listdir(f"/proc/{pid}/fd"))) <= 4, value("process_open_fds")

assert types.get("http_request_duration_seconds") == "histogram"
def series(samples, name, route):
    return {dict(k[1]).get("le"): v for k, v in samples.items() if k[0] == name and dict(k[1]).get("route") == route}
count = lambda s: series(s, "http_request_duration_seconds_count", "/healthz")[None]
assert count(after) == count(before) + 5, f"/healthz count {count(before)} -> {count(after)}"
buckets = series(after, "http_request_duration_seconds_bucket", "/healthz")
bounds = sorted((float(le), v) for le, v in buckets.items())
assert bounds[-1][0] == float("inf") and bounds[-1][1] == count(after), bounds
assert all(a[1] <= b[1] for a, b in zip(bounds, bounds[1:])), f"buckets not cumulative: {bounds}"
assert series(after, "http_request_duration_seconds_sum", "/healthz")[None] > 0
routes = {dict(k[1])["route"] for k in after if k[0] == "http_request_duration_seconds_count"}
assert "unmatched" in routes and "/v1/policies/{id}" in routes and not any("12345" in r for r in routes), routes
print(f"metrics: {len(after)} samples; /healthz count {count(before):.0f} -> {count(after):.0f}")
EOF
stop_daemon

# ---- text lines, --log-level ----------------------------------------------------------------------
: >"$WORK/daemon.err"
DB="$WORK/text.db"
start_daemon --no-token
curl -s -o /dev/null "$URL/v1/jobs/7"
for ((i = 0; i < 100; i++)); do
  grep -q 'route=/v1/jobs/{id}' "$WORK/daemon.err" && break
  sleep 0.05
done
grep -Eq '\[info\] request method=GET route=/v1/jobs/\{id\} status=404 duration_ms=[0-9.e-]+ bytes=[0-9]+ peer=127\.0\.0\.1$' \
  "$WORK/daemon.err" || fail "no text access line: $(grep request "$WORK/daemon.err" | tail -n 3)"
stop_daemon

# (By hand: start_daemon waits for the dashboard line, an info line.)
: >"$WORK/daemon.err"
"$TENSEGRITYD" --db "$WORK/warn.db" --listen 127.0.0.1:0 --threads 1 --no-token --log-level warn \
  >"$WORK/warn.out" 2>"$WORK/daemon.err" &
DAEMON_PID=$!
DAEMON_PIDS+=("$DAEMON_PID")
for ((i = 0; i < 200; i++)); do
  port=$(sed -n 's/^listening on .*:\([0-9][0-9]*\)$/\1/p' "$WORK/warn.out")
  [[ -n $port ]] && curl -sf "http://127.0.0.1:$port/healthz" >/dev/null && break
  sleep 0.05
done
curl -sf -o /dev/null "http://127.0.0.1:$port/v1/jobs" || fail "--log-level warn: the daemon does not serve"
curl -s -o /dev/null "http://127.0.0.1:$port/v1/no-such-route"
stop_daemon
grep -q -- '--no-token' "$WORK/daemon.err" || fail "--log-level warn dropped a warning"
! grep -q '\[info\]' "$WORK/daemon.err" || fail "--log-level warn logged info lines: $(grep '\[info\]' "$WORK/daemon.err" | head -n 3)"

# ---- bad flag values --------------------------------------------------------------------------------
for flags in "--log-format xml" "--log-level verbose" "--log-level"; do
  set +e
  # shellcheck disable=SC2086
  "$TENSEGRITYD" --db "$WORK/bad.db" --listen 127.0.0.1:0 --no-token $flags >/dev/null 2>"$WORK/bad.err"
  code=$?
  set -e
  [[ $code == 2 ]] || fail "$flags: exit $code, expected 2"
  grep -q -- "${flags%% *}" "$WORK/bad.err" || fail "$flags: the message does not name the flag: $(cat "$WORK/bad.err")"
done
echo "e2e_observability: 405/Allow, unknown query parameters, JSON and text logs, levels, metrics, healthz: ok"
