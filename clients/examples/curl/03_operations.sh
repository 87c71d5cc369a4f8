#!/usr/bin/env bash
# Operations and documentation, route by route: health, metrics, backup, the OpenAPI document, the API
# reference, the problem pages, the dashboard and the event stream.
# Run against a daemon: TENSEGRITY_URL=http://127.0.0.1:8080 bash clients/examples/curl/03_operations.sh
source "$(dirname "$0")/common.sh"

# GET /healthz: liveness, "ok" (or "degraded" while the store fails); needs no token.
api "$URL/healthz" | jq -c .

# GET /metrics: Prometheus text; here the jobs by state and the evaluations simulated so far.
api "$URL/metrics" | grep -E '^tensegrity_(jobs|evaluations_total)'

# POST /v1/backup: a consistent copy of the database while jobs run. The path is on the DAEMON's machine
# (absolute, ending in .db, not existing yet, in an existing folder within the daemon's backup folder:
# --backup-dir, by default the database's folder); this assumes the daemon runs here with
# --backup-dir /tmp (or $TMPDIR).
BACKUP_DIR=$(mktemp -d)
api -d "{\"path\": \"$BACKUP_DIR/backup.db\"}" "$URL/v1/backup" | jq -c .
rm -rf "$BACKUP_DIR"

# A relative backup path: 422 naming the field `path`.
expect 422 -d '{"path": "backup.db"}' "$URL/v1/backup"

# GET /v1/openapi.json: the OpenAPI 3.1 document of every route; here each operation's id.
api "$URL/v1/openapi.json" | jq -c '[.paths[][] | .operationId]'

# GET /docs: the same document as an HTML page.
api "$URL/docs" | grep -o '<title>[^<]*</title>'

# GET /problems/{type}: the page that explains a problem's `type` (here /problems/conflict).
api "$URL/problems/conflict" | grep -o '<title>[^<]*</title>'

# An unknown problem type: 404.
expect 404 "$URL/problems/no-such-problem" >/dev/null

# GET /: the web dashboard (docs/dashboard.md), one page; it and its files need no token.
api "$URL/" | grep -o '<title>[^<]*</title>'

# GET /assets/{name}: the dashboard's embedded files (its modules, the vendored three.js and uPlot).
api -o /dev/null -w '%{content_type}, %{size_download} bytes\n' "$URL/assets/app.js"

# GET /v1/events: live job events (server-sent events) as the dashboard reads them; here 2 seconds of it.
{ api -N --max-time 2 "$URL/v1/events" || true; } | head -n 2
