#!/usr/bin/env python3
"""HTTP fuzz test (issue 7): sends COUNT malformed requests over raw TCP to a live tensegrityd, with a
fixed seed, and checks after each one that /healthz still answers (on a keep-alive connection, so the
check costs one round trip). Malformations: random bytes in method, path, query, headers and body;
invalid UTF-8; percent-encoded nulls; truncated and oversized parts; bad Content-Length; chunked
garbage; many ranges; foreign origins; mutated job specs. Before them, the nesting cases (issue 18):
bodies and JSON query values nested 63 to 100000 levels deep through every route that reads JSON, each
reply checked (400 naming the depth bound past 64 levels; never that error within it).

Every input in REGRESSIONS (a folder of *.bin files, each one raw request) is replayed first. When the
daemon dies or stops answering, the request that did it is written to FOUND (default: the current
folder) as a new regression case (without the token, which each replay adds: see TOKEN), and the exit
status is 1.

Usage: http_fuzz.py URL [--count 10000] [--seed 7] [--regressions DIR] [--found DIR] [--pid PID]

With --mode concurrency it instead storms three jobs (one running, one paused, one queued; start the
daemon with --concurrent-jobs 1) with parallel, valid requests (issue 18): rounds of --workers requests
at once, mixing POST /extend {"generations": 1} with pause, resume, status and, once, cancel of the third
job. It then checks that each job's budget is its initial budget plus the extends that answered 200,
that each 200 left one "extend" event, and that no extend of a job that could only be queued, running
or paused got a 409. Exit status 1 on any mismatch.
"""
import argparse
import http.client
import json
import os
import random
import re
import socket
import sys
import threading
import time
import urllib.parse

# The routes and query parameters to fuzz come from the daemon's own API document (read in main), so a
# new route is fuzzed as soon as it is declared. Streams (text/event-stream) stay open by design and are
# left out.
ROUTES = []
QUERY_KEYS = []
# The Host header of most requests: the daemon's own address (set in main), so that they reach the
# routes; a few carry a foreign or a nasty one (the daemon refuses hosts it does not serve: issue 18).
HOST = b"127.0.0.1"
HEADERS = ["Content-Type", "Content-Length", "Transfer-Encoding", "Range", "Origin", "Authorization",
           "Connection", "Expect", "Accept-Encoding", "Host", "Cookie", "X-Forwarded-For"]
METHODS = ["GET", "POST", "DELETE", "PUT", "PATCH", "OPTIONS", "HEAD", "TRACE", "CONNECT", "get", "PRI"]
# A small valid spec (one 1 s episode) whose mutations exercise the validators; when one stays valid
# it costs one short evaluation.
SPEC = (b'{"algorithm": {"name": "random", "samples": 1}, "episode": {"settle_s": 0.5, "duration_s": 0.5},'
        b' "budget": {"generations": 1}, "seed": 3, "condition": {"noise": 0.1}, "name": "fuzz"}')
# The daemon's bearer token ($TENSEGRITY_TOKEN, set by the e2e harness), given to 90 % of the requests
# (decided by a second RNG, so that the requests themselves stay those of the seed) and to every kept
# regression case: the fuzz then reaches the handlers behind the token check, and the check itself.
TOKEN = os.environ.get("TENSEGRITY_TOKEN", "").encode()
NASTY = [b"%FF", b"%00", b"%C3%28", b"%ED%A0%80", b"\xff", b"\xc3\x28", b"\x00", b"%", b"%%", b"%2", b"..",
         b"%2e%2e%2f", b"\r", b"\n", b" ", b"?", b"#", b"&", b"=", b";", b"\\", b"\xf0\x9f\x92\xa9", b"'",
         b'"', b"{", b"}", b"-1", b"99999999999999999999", b"1e309", b"NaN", b"\t"]


def nasty_text(rng, max_parts=6):
    parts = []
    for _ in range(rng.randint(0, max_parts)):
        choice = rng.random()
        if choice < 0.4:
            parts.append(rng.choice(NASTY))
        elif choice < 0.7:
            parts.append(bytes(rng.randrange(256) for _ in range(rng.randint(1, 8))))
        else:
            parts.append(str(rng.randint(-5, 100)).encode())
    return b"".join(parts)


def mutate(rng, data):
    data = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        op = rng.random()
        pos = rng.randrange(len(data) + 1)
        if op < 0.3 and data:
            data[min(pos, len(data) - 1)] = rng.randrange(256)
        elif op < 0.5:
            data[pos:pos] = rng.choice(NASTY)
        elif op < 0.7 and data:
            del data[pos:pos + rng.randint(1, 10)]
        elif op < 0.8:
            data[pos:pos] = data[:rng.randint(0, len(data))]  # duplicate a prefix
        else:
            data[pos:pos] = b'"k%d": %d,' % (rng.randrange(1000), rng.randrange(10))
    return bytes(data)


def make_body(rng):
    choice = rng.random()
    if choice < 0.35:
        return mutate(rng, SPEC)
    if choice < 0.5:
        return bytes(rng.randrange(256) for _ in range(rng.randint(0, 300)))
    if choice < 0.6:
        return b"{" + b",".join(b'"k%d":1' % i for i in range(rng.randint(1, 3000))) + b"}"
    if choice < 0.7:
        return b"[" * rng.randint(1, 5000)  # deep nesting
    if choice < 0.8:
        return b'{"algorithm": {"name": "' + nasty_text(rng) + b'"}}'
    return b""


def make_request(rng):
    """One malformed request as raw bytes."""
    method, path = rng.choice(ROUTES)
    if rng.random() < 0.15:
        method = rng.choice(METHODS)
    if rng.random() < 0.05:
        method = nasty_text(rng, 3).decode("latin-1") or "X"
    ident = rng.choice([b"1", b"2", b"0", b"-1", b"abc", nasty_text(rng)]) or b"1"
    raw_path = re.sub(rb"\{[a-z_]+\}", lambda _: ident, path.encode())
    if rng.random() < 0.3:
        raw_path += b"/" + nasty_text(rng)
    if rng.random() < 0.03:
        raw_path += b"a" * rng.choice([3000, 9000, 70000])  # oversized request line
    query = b"&".join(rng.choice(QUERY_KEYS).encode() + b"=" + nasty_text(rng)
                      for _ in range(rng.randint(0, 4)))
    target = raw_path + (b"?" + query if query else b"")
    version = rng.choice([b"HTTP/1.1"] * 8 + [b"HTTP/1.0", b"HTTP/2", b"HTTP/1.1 x", b""])
    lines = [method.encode("latin-1") + b" " + target + b" " + version]

    body = make_body(rng) if rng.random() < 0.6 else b""
    host = HOST if rng.random() < 0.9 else rng.choice([b"fuzz", b"evil.example:80", nasty_text(rng, 2)])
    headers = [(b"Host", host)]
    length = rng.random()
    chunked = False
    if length < 0.55:
        headers.append((b"Content-Length", str(len(body)).encode()))
    elif length < 0.65:
        headers.append((b"Content-Length",
                        rng.choice([b"-1", b"abc", b"99999999999999999999", b"1e3", b"", b" 5", b"0x10",
                                    str(len(body) + rng.randint(1, 100)).encode(),
                                    str(max(0, len(body) - rng.randint(1, 10))).encode()])))
    elif length < 0.8:
        headers.append((b"Transfer-Encoding", rng.choice([b"chunked", b"gzip, chunked", b"identity", b"x"])))
        chunked = True
    for _ in range(rng.randint(0, 4)):
        name = rng.choice(HEADERS).encode()
        if rng.random() < 0.2:
            name = nasty_text(rng, 2) or b"X"
        value = rng.choice([
            nasty_text(rng),
            b"bytes=" + b",".join(b"0-" for _ in range(rng.randint(1, 2660))),
            b"http://evil.example", b"Bearer " + nasty_text(rng), b"bearer", b"100-continue", b"close",
        ])
        headers.append((name, value))
    if rng.random() < 0.02:
        headers.append((b"X-Big", b"v" * rng.choice([9000, 20000])))  # oversized header
    if rng.random() < 0.02:
        headers.extend((b"X-%d" % i, b"v") for i in range(rng.choice([200, 2000])))  # many headers
    for name, value in headers:
        lines.append(name + b": " + value)
    head = b"\r\n".join(lines) + b"\r\n\r\n"

    if chunked:
        pieces = []
        rest = body
        while rest:
            n = rng.randint(1, 64)
            size = rng.choice([b"%x" % n, b"%x" % (n + 3), b"zz", b"-1", b"ffffffffffffffff", b"%x;ext" % n])
            pieces.append(size + b"\r\n" + rest[:n] + rng.choice([b"\r\n", b"", b"\n"]))
            rest = rest[n:]
        if rng.random() < 0.7:
            pieces.append(b"0\r\n\r\n")
        body = b"".join(pieces)
    request = head + body
    if rng.random() < 0.1:
        request = request[:rng.randrange(len(request) + 1)]  # truncated anywhere
    return request


def authorize(request):
    """The request with an Authorization header of TOKEN after its first line (as it is without one)."""
    end = request.find(b"\n")
    if not TOKEN or end < 0:
        return request
    return request[:end + 1] + b"Authorization: Bearer " + TOKEN + b"\r\n" + request[end + 1:]


def send(host, port, request, read_reply):
    """Sends one raw request; returns its status code when read_reply (0 if none came)."""
    try:
        with socket.create_connection((host, port), timeout=2) as sock:
            sock.sendall(request)
            if not read_reply:
                return 0
            sock.shutdown(socket.SHUT_WR)
            sock.settimeout(0.5)
            head = sock.recv(64)
            parts = head.split(b" ")
            return int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0
    except (OSError, ValueError):
        return 0


class Health:
    """/healthz on a keep-alive connection, reconnecting when the server closed it."""

    def __init__(self, host, port):
        self.host, self.port, self.conn = host, port, None

    def ok(self):
        for _ in range(2):  # one retry: the server may have closed an idle keep-alive connection
            try:
                if self.conn is None:
                    self.conn = http.client.HTTPConnection(self.host, self.port, timeout=5)
                self.conn.request("GET", "/healthz")
                reply = self.conn.getresponse()
                reply.read()
                if reply.status == 200:
                    return True
            except (OSError, http.client.HTTPException):
                pass
            if self.conn is not None:
                self.conn.close()
            self.conn = None
        return False


def load_routes(host, port):
    """ROUTES and QUERY_KEYS from GET /v1/openapi.json (which needs no token)."""
    connection = http.client.HTTPConnection(host, port, timeout=30)
    connection.request("GET", "/v1/openapi.json")
    document = json.loads(connection.getresponse().read())
    connection.close()
    keys = set()
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            media = {m for reply in operation.get("responses", {}).values() for m in reply.get("content", {})}
            if "text/event-stream" in media:
                continue
            ROUTES.append((method.upper(), path))
            keys.update(p["name"] for p in operation.get("parameters", []) if p.get("in") == "query")
    QUERY_KEYS.extend(sorted(keys))
    assert len(ROUTES) >= 20 and "after" in QUERY_KEYS, f"too few routes in the API document: {ROUTES}"


# ---- Concurrency mode (issue 18): parallel extends and job control on live jobs ----------------------

# A job that runs for as long as the storm lasts (generations of one 1 s episode).
CONCURRENCY_SPEC = {"algorithm": {"name": "random", "samples": 1}, "episode": {"settle_s": 0.5, "duration_s": 0.5},
                    "budget": {"generations": 100000}, "seed": 3, "name": "storm"}


def call(host, port, method, path, body=None):
    """One request on a new connection; returns (status, parsed JSON body or None)."""
    connection = http.client.HTTPConnection(host, port, timeout=60)
    try:
        data = json.dumps(body).encode() if body is not None else None
        headers = {"Content-Type": "application/json"} if data else {}
        if TOKEN:
            headers["Authorization"] = "Bearer " + TOKEN.decode()
        connection.request(method, path, body=data, headers=headers)
        reply = connection.getresponse()
        text = reply.read()
        try:
            return reply.status, json.loads(text) if text else None
        except ValueError:
            return reply.status, None
    finally:
        connection.close()


def storm_plan(rng, rounds, workers):
    """The requests of each round: (job index, verb). Job 0 starts running, job 1 paused, job 2 queued;
    job 2 is cancelled once, in the middle round."""
    plan = []
    for r in range(rounds):
        batch = []
        for w in range(workers):
            job = rng.randrange(3)
            verb = rng.choices(["extend", "status", "pause", "resume"], weights=[6, 2, 1, 1])[0]
            if job == 2 and verb in ("pause", "resume"):
                verb = "extend"  # job 2 stays queued until its cancel: its extends are valid until then
            batch.append((job, verb))
        if r == rounds // 2:
            batch[0] = (2, "cancel")
        plan.append(batch)
    return plan


def run_concurrency(host, port, rounds, workers, seed):
    """Runs the storm; returns the exit status (0: every count holds)."""
    # The three jobs: 0 running, 1 paused, 2 queued behind them (--concurrent-jobs 1).
    ids = []
    for _ in range(3):
        status, job = call(host, port, "POST", "/v1/jobs", CONCURRENCY_SPEC)
        assert status == 201, f"POST /v1/jobs: {status} {job}"
        ids.append(job["id"])
    status, _ = call(host, port, "POST", f"/v1/jobs/{ids[1]}/pause")
    assert status == 200, f"pause: {status}"
    deadline = time.monotonic() + 30
    while call(host, port, "GET", f"/v1/jobs/{ids[0]}")[1]["state"] != "running":
        assert time.monotonic() < deadline, "the first job did not start"
        time.sleep(0.02)
    initial = [call(host, port, "GET", f"/v1/jobs/{i}")[1]["spec"]["budget"]["generations"] for i in ids]
    events_before = [extend_events(host, port, i) for i in ids]

    # The rounds: `workers` requests at once, released together.
    acknowledged = [0, 0, 0]
    spurious = []
    statuses = {}
    lock = threading.Lock()

    def one(job, verb, barrier):
        barrier.wait()
        path = f"/v1/jobs/{ids[job]}" + ("" if verb == "status" else "/" + verb)
        status, body = call(host, port, "GET" if verb == "status" else "POST", path,
                            {"generations": 1} if verb == "extend" else None)
        with lock:
            statuses[(verb, status)] = statuses.get((verb, status), 0) + 1
            if verb == "extend" and status == 200:
                acknowledged[job] += 1
            # Jobs 0 and 1 are only ever queued, running or paused, where an extend is valid: anything but
            # 200 is spurious. Job 2's extends may meet its cancel (409); nothing else.
            if verb == "extend" and status != 200 and (job < 2 or status != 409):
                spurious.append((ids[job], status, body.get("detail") if isinstance(body, dict) else None))

    for batch in storm_plan(random.Random(seed), rounds, workers):
        barrier = threading.Barrier(len(batch))
        threads = [threading.Thread(target=one, args=(job, verb, barrier)) for job, verb in batch]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()

    # The counts: budget = initial + acknowledged extends, one event per acknowledged extend.
    failures = list(f"spurious reply to a valid extend: {s}" for s in spurious)
    for k, job_id in enumerate(ids):
        budget = call(host, port, "GET", f"/v1/jobs/{job_id}")[1]["spec"]["budget"]["generations"]
        events = extend_events(host, port, job_id) - events_before[k]
        print(f"job {job_id}: {acknowledged[k]} extends acknowledged, budget {initial[k]} -> {budget} "
              f"(+{budget - initial[k]}), {events} extend events")
        if budget != initial[k] + acknowledged[k]:
            failures.append(f"job {job_id}: budget rose by {budget - initial[k]}, "
                            f"but {acknowledged[k]} extends were acknowledged")
        if events != acknowledged[k]:
            failures.append(f"job {job_id}: {events} extend events for {acknowledged[k]} acknowledged extends")
    print("replies: " + ", ".join(f"{verb} {status}: {n}" for (verb, status), n in sorted(statuses.items())))
    for failure in failures:
        print("FAIL: " + failure, file=sys.stderr)
    return 1 if failures else 0


def extend_events(host, port, job_id):
    """How many "extend" events job `job_id` has."""
    count, after = 0, 0
    while True:
        status, page = call(host, port, "GET", f"/v1/jobs/{job_id}/events?limit=1000&after={after}")
        assert status == 200, f"events: {status}"
        count += sum(1 for e in page["events"] if e["kind"] == "extend")
        if page["next_after"] is None:
            return count
        after = page["next_after"]


# ---- nesting (issue 18) ------------------------------------------------------------------------------
# Bodies and JSON query values nested 63, 64, 65, 1000 and 100000 levels deep through every route that
# reads JSON: up to 64 levels the parser reads them (the route answers what it answers, never the depth
# error); past 64 every body gets a 400 naming the bound, while parsing (the 60000-deep bodies of issue 18
# killed the daemon with SIGSEGV). /healthz is checked after each.
NESTING_DEPTHS = [63, 64, 65, 1000, 100000]
DEPTH_LIMIT = 64
DEPTH_MESSAGE = b"nests deeper than 64 levels"
JSON_QUERY_KEYS = ["condition", "episode"]


def nested(depth):
    """A JSON document `depth` levels deep, objects and arrays in turn: {"a": [{"a": [... 1 ...]}]}."""
    opens, closes = [], []
    for level in range(depth):
        opens.append(b'{"a":' if level % 2 == 0 else b"[")
        closes.append(b"}" if level % 2 == 0 else b"]")
    return b"".join(opens) + b"1" + b"".join(reversed(closes))


def json_routes(host, port):
    """The routes whose operation takes a JSON body, and the GET routes with a JSON-valued query parameter,
    from the daemon's API document."""
    connection = http.client.HTTPConnection(host, port, timeout=30)
    connection.request("GET", "/v1/openapi.json")
    document = json.loads(connection.getresponse().read())
    connection.close()
    bodies, queries = [], []
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            target = re.sub(r"\{[a-z_]+\}", "1", path)
            if "application/json" in operation.get("requestBody", {}).get("content", {}):
                bodies.append((method.upper(), target))
            for parameter in operation.get("parameters", []):
                if parameter.get("in") == "query" and parameter["name"] in JSON_QUERY_KEYS:
                    queries.append((method.upper(), target, parameter["name"]))
    assert ("POST", "/v1/jobs") in bodies and ("POST", "/v1/experiments") in bodies, bodies
    assert queries, "no route with a JSON query parameter in the API document"
    return bodies, queries


def nesting_requests(bodies, queries):
    """(name, raw request, depth, is_body) for every JSON route and depth: the body nested as a whole and
    inside a field ({"algorithm": ...}, as the spec readers see it), and each JSON query value nested."""
    cases = []
    for depth in NESTING_DEPTHS:
        for method, target in bodies:
            for form, body in (("whole", nested(depth)), ("field", b'{"algorithm":' + nested(depth - 1) + b"}")):
                head = (f"{method} {target} HTTP/1.1\r\nHost: {HOST.decode()}\r\nContent-Type: application/json\r\n"
                        f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n").encode()
                cases.append((f"{method} {target} body {form} depth {depth}", authorize(head + body), depth, True))
        for method, target, key in queries:
            value = urllib.parse.quote_from_bytes(nested(depth)).encode()
            request = (method.encode() + b" " + target.encode() + b"?" + key.encode() + b"=" + value +
                       b" HTTP/1.1\r\nHost: " + HOST + b"\r\nConnection: close\r\n\r\n")
            cases.append((f"{method} {target}?{key} depth {depth}", authorize(request), depth, False))
    return cases


def exchange(host, port, request):
    """Sends one raw request and reads its whole reply: (status, body); (0, b"") when none came."""
    try:
        with socket.create_connection((host, port), timeout=10) as sock:
            sock.sendall(request)
            reply = b""
            while True:
                chunk = sock.recv(65536)
                if not chunk:
                    break
                reply += chunk
    except OSError:
        return 0, b""
    head, _, body = reply.partition(b"\r\n\r\n")
    parts = head.split(b" ")
    return (int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0), body


def run_nesting(host, port, health, pid, found):
    """Sends every nesting case and checks its reply; returns the number of failures (each printed, and the
    request saved in `found` when the daemon died or stopped answering)."""
    bodies, queries = json_routes(host, port)
    cases = nesting_requests(bodies, queries)
    failures = 0
    for index, (name, request, depth, is_body) in enumerate(cases):
        status, body = exchange(host, port, request)
        alive = pid == 0 or os.path.exists(f"/proc/{pid}")
        if not alive or not health.ok():
            path = os.path.join(found, f"http_fuzz_nesting_{index}.bin")
            with open(path, "wb") as f:
                f.write(request)
            print(f"FAIL: after {name} the daemon {'died' if not alive else 'stopped answering /healthz'}; "
                  f"the request is saved as {path}", file=sys.stderr)
            return failures + 1
        # A query value nested thousands of levels deep makes the request target itself too long: 414.
        refused_for_depth = (status == 400 and DEPTH_MESSAGE in body) or (not is_body and status == 414)
        if not 400 <= status < 500:
            problem = f"answered {status}, not a 4xx"
        elif depth > DEPTH_LIMIT and not refused_for_depth:
            problem = f"answered {status} without the depth error: {body[:200]!r}"
        elif depth <= DEPTH_LIMIT and DEPTH_MESSAGE in body:
            problem = f"refused a document within the bound: {body[:200]!r}"
        else:
            continue
        failures += 1
        print(f"FAIL: {name}: {problem}", file=sys.stderr)
    print(f"nesting: {len(cases)} requests ({len(bodies)} routes with JSON bodies, {len(queries)} JSON query "
          f"parameters, depths {NESTING_DEPTHS}), /healthz answered after each; {failures} failures")
    return failures


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("url")
    parser.add_argument("--count", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--regressions", default="")
    parser.add_argument("--found", default=".")
    parser.add_argument("--pid", type=int, default=0)
    parser.add_argument("--mode", choices=["malformed", "concurrency"], default="malformed")
    parser.add_argument("--rounds", type=int, default=25, help="concurrency mode: rounds of requests")
    parser.add_argument("--workers", type=int, default=8, help="concurrency mode: requests at once")
    args = parser.parse_args()
    url = urllib.parse.urlsplit(args.url)
    host, port = url.hostname, url.port
    global HOST
    HOST = url.netloc.encode()
    if args.mode == "concurrency":
        return run_concurrency(host, port, args.rounds, args.workers, args.seed)
    health = Health(host, port)
    load_routes(host, port)
    if run_nesting(host, port, health, args.pid, args.found):
        return 1

    cases = []
    if args.regressions and os.path.isdir(args.regressions):
        for name in sorted(os.listdir(args.regressions)):
            if name.endswith(".bin"):
                with open(os.path.join(args.regressions, name), "rb") as f:
                    cases.append((name, f.read()))
    rng = random.Random(args.seed)
    token_rng = random.Random(args.seed + 1)
    cases.extend((f"seed {args.seed} request {i}", None) for i in range(args.count))

    start = time.monotonic()
    statuses = {}
    for index, (name, request) in enumerate(cases):
        generated = request is None
        if generated:
            request = make_request(rng)
        sent = authorize(request) if not generated or token_rng.random() < 0.9 else request
        status = send(host, port, sent, read_reply=index % 10 == 0)
        statuses[status] = statuses.get(status, 0) + 1
        alive = args.pid == 0 or os.path.exists(f"/proc/{args.pid}")
        if not alive or not health.ok():
            path = os.path.join(args.found, f"http_fuzz_{args.seed}_{index}.bin")
            with open(path, "wb") as f:
                f.write(request)
            print(f"FAIL: after {name} the daemon {'died' if not alive else 'stopped answering /healthz'}; "
                  f"the request is saved as {path}", file=sys.stderr)
            return 1
    elapsed = time.monotonic() - start
    sampled = ", ".join(f"{k}: {v}" for k, v in sorted(statuses.items()) if k)
    print(f"{len(cases)} malformed requests in {elapsed:.1f} s, /healthz answered after each; "
          f"statuses of the sampled replies: {sampled}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
