#!/usr/bin/env bash
# Experiments, route by route: create one (a base job spec, what to vary, how many runs), list, follow it,
# read its statistics, export its tidy CSV, delete it. Its jobs are ordinary jobs (docs/DESIGN.md §11).
# Run against a daemon: TENSEGRITY_URL=http://127.0.0.1:8080 bash clients/examples/curl/04_experiments.sh
source "$(dirname "$0")/common.sh"

# A tiny base job (3 generations, 1 s settle + 2 s of control) and two arms: population 6 and 8, 3 runs each.
REQUEST='{"name": "curl-experiment",
          "base": {"algorithm": {"name": "centralized", "population": 6, "survivors": 3},
                   "episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 3}, "seed": 1},
          "vary": {"algorithm.population": [6, 8]},
          "runs": 3}'

# POST /v1/experiments: creates the experiment and its 2 x 3 jobs (201, Location: /v1/experiments/ID).
EXP=$(api -d "$REQUEST" "$URL/v1/experiments" | jq -r .id)
echo "experiment $EXP"

# The same with named arms instead of a cartesian product: {"arms": [{"name", "set": {field: value}}]}.
ARMS=$(api -d '{"name": "curl-arms",
                "base": {"algorithm": {"name": "centralized", "population": 6, "survivors": 3},
                         "episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 2}},
                "arms": [{"name": "nominal", "set": {}}, {"name": "noisy", "set": {"condition.noise": 0.1}}],
                "runs": 2}' "$URL/v1/experiments" | jq -r .id)
echo "experiment $ARMS"

# A bad field in the request: 422 naming where it is (here inside vary).
expect 422 -d '{"base": {"algorithm": {"name": "centralized"}}, "vary": {"algorithm.population": [1]}, "runs": 2}' \
  "$URL/v1/experiments"

# GET /v1/experiments: the experiments, newest first, one page at a time.
api "$URL/v1/experiments?limit=10" | jq -c '[.experiments[] | {id, name}]'

# GET /v1/experiments/{id}: its jobs with their states; poll until every job has ended.
until api "$URL/v1/experiments/$EXP" |
    jq -e '[.jobs[].state] | all(. == "completed" or . == "failed" or . == "cancelled")' >/dev/null; do
  sleep 0.5
done
until api "$URL/v1/experiments/$ARMS" |
    jq -e '[.jobs[].state] | all(. == "completed" or . == "failed" or . == "cancelled")' >/dev/null; do
  sleep 0.5
done

# The summary per arm (final fitness mean, sd, 95 % CI) and between arms (Welch's t, Mann-Whitney U).
api "$URL/v1/experiments/$EXP" | jq '.summary // . | {arms: [.arms[] | {arm, runs, final_mean_m, final_sd_m, ci95_m}],
                                                     comparisons}'

# GET /v1/experiments/{id}?format=csv: the tidy CSV (one row per arm, run and evaluation count).
api "$URL/v1/experiments/$EXP?format=csv"

# ?format=csv&table=runs: one row per run (its arm and final fitness).
api "$URL/v1/experiments/$ARMS?format=csv&table=runs"

# DELETE /v1/experiments/{id}: deletes the experiment (not while one of its jobs runs: 409).
api -X DELETE "$URL/v1/experiments/$ARMS" | jq -c .

# An unknown experiment: 404.
expect 404 "$URL/v1/experiments/$ARMS"
