#!/usr/bin/env bash
# Jobs, route by route: submit, read, list (with paging), history (JSON and CSV), population, best,
# extend, pause, resume, cancel, delete, and the errors they answer with.
# Run against a daemon: TENSEGRITY_URL=http://127.0.0.1:8080 bash clients/examples/curl/01_jobs.sh
source "$(dirname "$0")/common.sh"

# A short job: 6 candidates, 1 s settle + 2 s of control per episode, 4 generations.
SPEC='{"name": "curl-jobs", "algorithm": {"name": "centralized", "population": 6, "survivors": 3},
       "episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 4}, "seed": 11}'

# POST /v1/jobs: submit it (201, Location: /v1/jobs/ID); the reply is the job with every default filled in.
ID=$(api -d "$SPEC" "$URL/v1/jobs" | jq -r .id)
echo "job $ID"

# GET /v1/jobs/{id}: state and progress (generation, evaluations, best_fitness_m, eta_s).
api "$URL/v1/jobs/$ID" | jq '{id, state, progress}'

# Poll it until it completes (tensegrity wait ID does the same with a progress bar).
wait_job "$ID" completed

# GET /v1/jobs/{id}/history: one row per generation (best, mean, median, worst, evaluations, wall time).
api "$URL/v1/jobs/$ID/history" | jq -c '.history[] | {generation, evaluations, best_so_far_m}'

# GET /v1/jobs/{id}/history?after=2: only the generations after the 2nd (for incremental polling).
api "$URL/v1/jobs/$ID/history?after=2" | jq -c '[.history[].generation]'

# GET /v1/jobs/{id}/history?format=csv: the same rows as CSV with a header row (pandas.read_csv reads it).
api "$URL/v1/jobs/$ID/history?format=csv"

# GET /v1/jobs/{id}/events: the job's event log, oldest first (its creation, every state change).
api "$URL/v1/jobs/$ID/events" | jq -r '.events[] | "\(.at) \(.message)"'

# GET /v1/jobs/{id}/population: the current population with each member's fitness.
api "$URL/v1/jobs/$ID/population" | jq -c '[.populations[0].members[].fitness_m]'

# GET /v1/jobs/{id}/best: the best policy so far (24 cables, 96 genes, fitness, provenance).
api "$URL/v1/jobs/$ID/best" | jq '{id, fitness_m, generation, job_id}'

# POST /v1/jobs/{id}/extend: ADD 2 generations; the completed job is queued again and runs to 6.
api -d '{"generations": 2}' "$URL/v1/jobs/$ID/extend" | jq -c '{state, budget: .spec.budget}'
wait_job "$ID" completed
api "$URL/v1/jobs/$ID" | jq .progress.generation

# GET /v1/jobs?status=completed&limit=1: one page of the list, newest first, with next_page_token.
PAGE=$(api "$URL/v1/jobs?status=completed&limit=1")
jq -c '{ids: [.jobs[].id], next_page_token}' <<<"$PAGE"

# GET /v1/jobs?limit=1&page_token=...: the next page (no token on the last page: null).
TOKEN=$(jq -r .next_page_token <<<"$PAGE")
if [[ "$TOKEN" != null ]]; then
  api -G --data-urlencode "page_token=$TOKEN" "$URL/v1/jobs?status=completed&limit=1" | jq -c '[.jobs[].id]'
fi

# A long job, to control while it runs: 100,000 generations.
LONG=$(api -d '{"name": "curl-long", "algorithm": {"name": "centralized", "population": 6, "survivors": 3},
               "episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 100000}}' \
         "$URL/v1/jobs" | jq -r .id)
until api "$URL/v1/jobs/$LONG" | jq -e '.progress.generation >= 1' >/dev/null; do sleep 0.2; done

# DELETE /v1/jobs/{id} of a running job: refused, 409 problem+json (pause or cancel it first).
expect 409 -X DELETE "$URL/v1/jobs/$LONG"

# POST /v1/jobs/{id}/pause: it stops within milliseconds, keeping its last committed generation.
api -X POST "$URL/v1/jobs/$LONG/pause" | jq -c '{state, generation: .progress.generation}'

# POST /v1/jobs/{id}/resume: queued again; it continues from its last checkpoint, bit-identically.
api -X POST "$URL/v1/jobs/$LONG/resume" | jq -r .state

# POST /v1/jobs/{id}/cancel: ends it for good; its history and best stay readable.
api -X POST "$URL/v1/jobs/$LONG/cancel" | jq -r .state

# Pausing a cancelled job is a state error: 409.
expect 409 -X POST "$URL/v1/jobs/$LONG/pause"

# DELETE /v1/jobs/{id}: removes the job, its history and checkpoints (its policies stay).
api -X DELETE "$URL/v1/jobs/$LONG" | jq -c .

# An unknown id: 404 problem+json.
expect 404 "$URL/v1/jobs/$LONG"

# An invalid spec: 422 naming every bad field (here algorithm.population and seed).
expect 422 -d '{"algorithm": {"name": "centralized", "population": 1}, "seed": -1}' "$URL/v1/jobs"

# Malformed JSON: 400.
expect 400 -d '{"algorithm": ' "$URL/v1/jobs"
