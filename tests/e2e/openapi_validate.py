#!/usr/bin/python3
"""Validates a live tensegrityd against its own /v1/openapi.json.

Drives every route (successes and the error statuses that are cheap to provoke) with real HTTP requests,
and checks each reply: its status is documented for the operation, its content type is the documented
one, and a JSON body validates against the documented schema (JSON Schema 2020-12, as OpenAPI 3.1
uses). Every problem `type` must resolve to a page. At the end every documented success status of every
operation must have been seen. Usage: openapi_validate.py URL [TOKEN]
"""
import json
import os
import re
import sys
import time
import urllib.error
import urllib.request

import jsonschema

URL = sys.argv[1].rstrip("/")
TOKEN = sys.argv[2] if len(sys.argv) > 2 else ""

failures = []
seen = set()  # (operationId, status)


def fail(message):
    failures.append(message)
    print("FAIL:", message, file=sys.stderr)


def request(method, path, body=None, raw=None, headers=None, token=True):
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    if data is None and method == "POST":
        data = b""  # Content-Length: 0, as curl sends for a POST without a body
    req = urllib.request.Request(URL + path, data=data, method=method)
    if data and (headers is None or "Content-Type" not in headers):
        req.add_header("Content-Type", "application/json")
    for key, value in (headers or {}).items():
        req.add_header(key, value)
    if TOKEN and token:
        req.add_header("Authorization", "Bearer " + TOKEN)
    try:
        with urllib.request.urlopen(req, timeout=120) as reply:
            return reply.status, reply.headers, reply.read()
    except urllib.error.HTTPError as error:
        return error.code, error.headers, error.read()


status, _, body = request("GET", "/v1/openapi.json", token=False)
assert status == 200, f"/v1/openapi.json answered {status} without a token"
DOC = json.loads(body)


def closed(node):
    """Every object schema that lists its properties and says nothing of others is validated as closed
    (additionalProperties: false): a reply member the document does not declare fails, so the response
    schemas cannot fall behind their writers. The document itself leaves them open, for clients of a
    newer daemon."""
    if isinstance(node, dict):
        if "properties" in node and "additionalProperties" not in node:
            node["additionalProperties"] = False
        for value in node.values():
            closed(value)
    elif isinstance(node, list):
        for value in node:
            closed(value)


closed(DOC)
RESOLVER = jsonschema.RefResolver(base_uri="", referrer=DOC)

OPERATIONS = []  # (regex, method, path template, operation)
for template, methods in DOC["paths"].items():
    pattern = "^" + re.sub(r"\{[a-z_]+\}", "[^/]+", template) + "$"
    for method, operation in methods.items():
        OPERATIONS.append((re.compile(pattern), method.upper(), template, operation))


def operation_of(method, path):
    bare = path.split("?")[0]
    matches = [op for op in OPERATIONS if op[1] == method and op[0].match(bare)]
    # Prefer the most specific template (fewest parameters), e.g. /v1/jobs over /v1/jobs/{id}.
    matches.sort(key=lambda op: op[2].count("{"))
    return matches[0] if matches else None


def check(method, path, expect, body=None, raw=None, headers=None, token=True):
    """Sends a request, checks the reply against the document, returns (status, parsed body)."""
    status, reply_headers, payload = request(method, path, body, raw, headers, token)
    found = operation_of(method, path)
    where = f"{method} {path} -> {status}"
    if found is None:
        fail(f"{where}: no operation in the document")
        return status, None
    _, _, template, operation = found
    if status != expect:
        fail(f"{where}: expected {expect}; body {payload[:300]!r}")
    responses = operation["responses"]
    if str(status) not in responses:
        fail(f"{where}: status not documented for {operation['operationId']} ({sorted(responses)})")
        return status, None
    seen.add((operation["operationId"], str(status)))
    response = responses[str(status)]
    media = (reply_headers.get("Content-Type") or "").split(";")[0].strip()
    content = response.get("content", {})
    if not content:
        if payload:
            fail(f"{where}: a body where the document has none")
        return status, None
    documented = {m.split(";")[0].strip(): v for m, v in content.items()}
    if media not in documented:
        fail(f"{where}: content type {media!r} not documented ({sorted(documented)})")
        return status, None
    if "location" in {h.lower() for h in response.get("headers", {})} and not reply_headers.get("Location"):
        fail(f"{where}: documented Location header missing")
    if not media.endswith("json"):
        return status, payload.decode("utf-8", "replace")
    parsed = json.loads(payload)
    schema = documented[media]["schema"]
    try:
        jsonschema.Draft202012Validator(schema, resolver=RESOLVER).validate(parsed)
    except jsonschema.ValidationError as error:
        path_text = "/".join(str(p) for p in error.absolute_path)
        fail(f"{where}: body does not match {schema}: at {path_text}: {error.message[:300]}")
    if media == "application/problem+json":
        page_status, _, _ = request("GET", parsed["type"], token=False)
        if page_status != 200:
            fail(f"{where}: problem type {parsed['type']} answers {page_status}")
    return status, parsed


def wait_state(job_id, states, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        _, job = check("GET", f"/v1/jobs/{job_id}", 200)
        if job and job["state"] in states:
            return job
        time.sleep(0.1)
    fail(f"job {job_id} did not reach {states}")
    return None


TINY = {"name": "tiny", "algorithm": {"name": "centralized", "population": 4, "survivors": 2},
        "budget": {"generations": 2}, "episode": {"settle_s": 0.2, "duration_s": 0.5}, "seed": 3}
LONG = dict(TINY, name="long", budget={"generations": 100000})

# Jobs: a dry run (the estimate, nothing created), create, read, list, history, population, best.
check("POST", "/v1/jobs?dry_run=true", 200, TINY)
check("POST", "/v1/jobs?dry_run=maybe", 422, TINY)
_, job = check("POST", "/v1/jobs", 201, TINY)
jid = job["id"]
wait_state(jid, {"completed"})
check("GET", "/v1/jobs", 200)
check("GET", "/v1/jobs?limit=1&status=completed", 200)
check("GET", f"/v1/jobs/{jid}/history", 200)
check("GET", f"/v1/jobs/{jid}/history?format=csv&after=0", 200)
check("GET", f"/v1/jobs/{jid}/events", 200)
_, page = check("GET", f"/v1/jobs/{jid}/events?limit=1", 200)
check("GET", f"/v1/jobs/{jid}/events?after={page['next_after']}", 200)
check("GET", f"/v1/jobs/{jid}/population", 200)
_, best = check("GET", f"/v1/jobs/{jid}/best", 200)
check("POST", f"/v1/jobs/{jid}/extend", 200, {"generations": 1})
wait_state(jid, {"completed"})

# Other algorithms' jobs validate too (CCEA's population has one entry per agent, wave_grid a reduced genome).
for algorithm in ({"name": "ccea", "population": 4, "survivors": 2, "samples": 2},
                  {"name": "wave_grid", "samples": 2}, {"name": "cmaes"}, {"name": "random", "samples": 3}):
    _, other = check("POST", "/v1/jobs", 201, dict(TINY, algorithm=algorithm, budget={"evaluations": 6}))
    if other:
        wait_state(other["id"], {"completed"})
        check("GET", f"/v1/jobs/{other['id']}/best", 200)
        if algorithm["name"] != "wave_grid":
            check("GET", f"/v1/jobs/{other['id']}/population", 200)

# Pause, resume, cancel, delete on a long job.
_, long_job = check("POST", "/v1/jobs", 201, LONG)
lid = long_job["id"]
wait_state(lid, {"running"})
check("POST", f"/v1/jobs/{lid}/pause", 200)
wait_state(lid, {"paused"})
check("POST", f"/v1/jobs/{lid}/resume", 200)
check("POST", f"/v1/jobs/{lid}/cancel", 200)
wait_state(lid, {"cancelled"})
check("POST", f"/v1/jobs/{lid}/pause", 409)
check("DELETE", f"/v1/jobs/{lid}", 200)

# Policies.
check("GET", "/v1/policies", 200)
check("GET", f"/v1/policies?sort=-fitness&limit=2&job_id={jid}", 200)
pid = best["id"]
check("GET", f"/v1/policies/{pid}", 200)
_, imported = check("POST", "/v1/policies", 201, {"cables": best["cables"]})
_, evaluation = check("POST", f"/v1/policies/{pid}/evaluate", 202,
                      {"seeds": [1, 2], "episode": {"settle_s": 0.2, "duration_s": 0.5}})
if evaluation:
    wait_state(evaluation["id"], {"completed"})
check("POST", f"/v1/policies/{pid}/evaluate", 202, raw=b"")
# The held-out test: the stored one (the job completed with it), one computed on 2 seeds, a bad field.
check("POST", f"/v1/policies/{pid}/test", 200, raw=b"")
check("POST", f"/v1/policies/{pid}/test", 200, {"seeds": 2, "start_jitter_m": 0.1})
check("POST", f"/v1/policies/{pid}/test", 422, {"seeds": 0})
_, sweep = check("POST", f"/v1/policies/{pid}/evaluate", 202,
                 {"count": 2, "seed": 3, "sweep": {"noise": [0, 0.1], "broken_cable": [3]},
                  "episode": {"settle_s": 0.2, "duration_s": 0.5}})
if sweep:
    wait_state(sweep["id"], {"completed"})
    check("GET", f"/v1/jobs/{sweep['id']}", 200)
    check("GET", f"/v1/jobs/{sweep['id']}?format=csv", 200)
check("POST", f"/v1/policies/{pid}/evaluate", 422, {"sweep": {"noise": [0, -1]}})
check("GET", f"/v1/policies/{pid}/trajectory?fps=5&format=csv&episode=%7B%22settle_s%22:0.2,%22duration_s%22:0.5%7D", 200)
check("GET", f"/v1/jobs/{jid}?format=csv", 422)
check("GET", f"/v1/policies/{pid}/trajectory?fps=5&seed=1&condition=noise:0.1&episode=%7B%22settle_s%22:0.2,%22duration_s%22:0.5%7D", 200)
check("GET", f"/v1/policies/{pid}/trajectory?fps=5&condition=obstacles&episode=%7B%22settle_s%22:0.2,%22duration_s%22:0.5%7D", 200)
check("GET", f"/v1/policies/{pid}/trajectory?fps=5&condition=terrain&episode=%7B%22settle_s%22:0.2,%22duration_s%22:0.5%7D", 200)

# Operations and documentation.
check("GET", "/healthz", 200, token=False)
check("GET", "/metrics", 200)
check("GET", "/v1/openapi.json", 200, token=False)
check("GET", "/docs", 200, token=False)
check("GET", "/problems/unprocessable-content", 200, token=False)
check("GET", "/problems/no-such-problem", 404, token=False)
check("GET", "/", 200, token=False)
etag_status, etag_headers, _ = request("GET", "/assets/app.js", token=False)
check("GET", "/assets/app.js", 304, headers={"If-None-Match": etag_headers.get("ETag", "")}, token=False)
check("GET", "/", 304, headers={"If-None-Match": request("GET", "/", token=False)[1].get("ETag", "")},
      token=False)


def check_stream(path):
    """The event stream stays open: read its preamble, check status and content type, and close it."""
    req = urllib.request.Request(URL + path)
    if TOKEN:
        req.add_header("Authorization", "Bearer " + TOKEN)
    found = operation_of("GET", path)
    with urllib.request.urlopen(req, timeout=20) as reply:
        media = (reply.headers.get("Content-Type") or "").split(";")[0].strip()
        documented = found[3]["responses"].get(str(reply.status), {}).get("content", {})
        if media not in documented:
            fail(f"GET {path} -> {reply.status}: content type {media!r} not documented")
        first = reply.read1(200)
        if b"retry:" not in first:
            fail(f"GET {path}: no stream preamble: {first!r}")
        seen.add((found[3]["operationId"], str(reply.status)))


check_stream("/v1/events")
check("GET", "/assets/app.js", 200, token=False)
check("GET", "/assets/style.css", 200, token=False)
check("GET", "/assets/no-such-file.js", 404, token=False)
# Experiments (docs/experiments.md): a tiny one, 4 arms x 2 runs of TINY (pairs of arms with the same
# algorithm block are real pairs with a signed-rank test, the others say why they have none).
_, experiment = check("POST", "/v1/experiments", 201,
                      {"name": "tiny", "base": TINY, "runs": 2,
                       "vary": {"algorithm.population": [4, 6], "episode.duration_s": [0.5, 0.6]}})
eid = experiment["id"]
for experiment_job in experiment["jobs"]:
    wait_state(experiment_job["job_id"], {"completed"})
check("GET", f"/v1/experiments/{eid}", 200)
check("GET", f"/v1/experiments/{eid}?format=csv", 200)
check("GET", f"/v1/experiments/{eid}?format=csv&table=runs", 200)
check("GET", f"/v1/experiments/{eid}?format=csv&table=comparisons", 200)
check("GET", "/v1/experiments", 200)
check("GET", "/v1/experiments?limit=1", 200)
check("POST", f"/v1/experiments/{eid}/pause", 200)
check("POST", f"/v1/experiments/{eid}/resume", 200)
check("POST", f"/v1/experiments/{eid}/cancel", 200)

# ?seeds=string (server/seeds.h): the same replies with every seed as its decimal digits, valid against
# the same schemas; the integer under a count of seeds stays a number, and the user's attributes stay.
SEED_KEYS, SEED_ARRAYS = {"seed", "evaluation_seed", "layout_seed"}, {"seeds", "episode_seeds"}


def seeds_of(node, where=""):
    """The seeds of a reply by where they are, the rule of server/seeds.h."""
    found = {}
    if isinstance(node, list):
        for i, item in enumerate(node):
            found.update(seeds_of(item, f"{where}/{i}"))
    elif isinstance(node, dict):
        for key, child in node.items():
            if key == "user_attrs":
                continue
            if key in SEED_KEYS and child is not None and not isinstance(child, (dict, list)):
                found[f"{where}/{key}"] = child
            elif key in SEED_ARRAYS and isinstance(child, list):
                for i, seed in enumerate(child):
                    if not isinstance(seed, (dict, list)):
                        found[f"{where}/{key}/{i}"] = seed
            found.update(seeds_of(child, f"{where}/{key}"))
    return found


def check_seeds_as_strings(method, path, expect=200, body=None):
    _, plain = check(method, path, expect, body)
    _, strings = check(method, path + ("&" if "?" in path else "?") + "seeds=string", expect, body)
    if plain is None or strings is None:
        return 0
    as_ints, as_strings = seeds_of(plain), seeds_of(strings)
    if sorted(as_ints) != sorted(as_strings):
        fail(f"{method} {path}: ?seeds=string moved seeds: {sorted(as_ints)} vs {sorted(as_strings)}")
    for where, seed in as_ints.items():
        if not isinstance(seed, int) or as_strings.get(where) != str(seed):
            fail(f"{method} {path}: seed {where} is {seed!r}, with ?seeds=string {as_strings.get(where)!r}")
    return len(as_ints)


seed_count = sum([
    check_seeds_as_strings("GET", f"/v1/jobs/{jid}"),
    check_seeds_as_strings("GET", f"/v1/policies/{pid}"),
    check_seeds_as_strings("GET", f"/v1/jobs/{jid}/best"),
    check_seeds_as_strings("GET", "/v1/jobs?limit=5"),
    check_seeds_as_strings("GET", f"/v1/experiments/{eid}"),
    check_seeds_as_strings("POST", "/v1/jobs?dry_run=true", body=TINY),
    check_seeds_as_strings("POST", f"/v1/policies/{pid}/test", body={"seeds": 2, "start_jitter_m": 0.1}),
    *([check_seeds_as_strings("GET", f"/v1/jobs/{sweep['id']}")] if sweep else []),
])
if seed_count < 20:
    fail(f"?seeds=string: only {seed_count} seeds in the replies checked")
print(f"openapi_validate: ?seeds=string wrote all {seed_count} seeds of 8 replies as their digits")
# A route whose reply holds no seed does not take it (undeclared: 422).
check("GET", f"/v1/policies/{pid}/trajectory?fps=5&seeds=string", 422)
check("GET", "/healthz?seeds=string", 422, token=False)
_, stringly = check("GET", f"/v1/policies/{pid}?seeds=string", 200)
if stringly and not isinstance(stringly.get("evaluation_seed"), str):
    fail(f"?seeds=string: the policy's evaluation_seed is {stringly.get('evaluation_seed')!r}")
# A policy read with string seeds imports as it is, and its evaluation seed is the integer again.
if stringly:
    _, reimported = check("POST", "/v1/policies", 201,
                          {k: stringly[k] for k in ("cables", "evaluation_seed", "condition", "episode")
                           if k in stringly})
    if reimported and reimported.get("evaluation_seed") != int(stringly["evaluation_seed"]):
        fail(f"import of a string evaluation_seed: {reimported.get('evaluation_seed')!r}")
check("GET", f"/v1/jobs/{jid}?seeds=strings", 422)

check("POST", "/v1/experiments", 422, {"base": TINY, "vary": {"algorithm.population": [0]}})
check("POST", "/v1/experiments", 400, raw=b"{not json")
check("GET", f"/v1/experiments/{eid}?format=csv&table=nope", 422)
check("GET", "/v1/experiments/999999", 404)
check("DELETE", f"/v1/experiments/{eid}", 200)
check("DELETE", f"/v1/experiments/{eid}", 404)
check("POST", "/v1/backup", 422, {"path": "relative.db"})
backup = f"/tmp/openapi-validate-{os.getpid()}-{time.time_ns()}.db"
check("POST", "/v1/backup", 200, {"path": backup})
if os.path.exists(backup):
    os.remove(backup)

# Errors.
check("GET", "/v1/jobs/999999", 404)
check("GET", "/v1/jobs/abc", 404)
check("GET", "/v1/jobs?limit=0", 422)
check("GET", "/v1/jobs?status=sleeping", 422)
check("GET", f"/v1/jobs/{jid}/history?format=xml", 422)
check("GET", f"/v1/jobs/{jid}/events?after=-1", 422)
check("GET", "/v1/jobs/999999/events", 404)
check("POST", "/v1/jobs", 400, raw=b"{not json")
check("POST", "/v1/jobs", 422, {"algorithm": {"name": "centralized", "population": -1}, "seed": "x"})
check("POST", "/v1/jobs", 422, [])
check("POST", f"/v1/jobs/{jid}/extend", 422, {"generations": 0})
check("DELETE", "/v1/jobs/999999", 404)
check("POST", "/v1/policies", 422, {})
check("GET", "/v1/policies/999999", 404)
check("GET", f"/v1/policies/{pid}/trajectory?fps=0", 422)
check("POST", "/v1/jobs", 400, raw=b"--x\r\n\r\n--x--\r\n", headers={"Content-Type": "multipart/form-data; boundary=x"})
check("POST", "/v1/jobs", 403, TINY, headers={"Origin": "http://evil.example"})
if TOKEN:
    check("GET", "/v1/jobs", 401, token=False)
    check("GET", "/healthz", 200, token=False)

# Every documented success of every operation was seen.
for _, method, template, operation in OPERATIONS:
    for status in operation["responses"]:
        if status.startswith("2") and (operation["operationId"], status) not in seen:
            fail(f"{method} {template}: documented {status} never exercised")

if failures:
    print(f"{len(failures)} failures", file=sys.stderr)
    sys.exit(1)
print(f"openapi_validate: {len(seen)} (operation, status) pairs checked against the document")
