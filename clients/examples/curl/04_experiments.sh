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

# GET /v1/experiments/{id}: its state, progress and jobs; poll until it has ended (completed, failed or cancelled).
until api "$URL/v1/experiments/$EXP" | jq -e '.state | IN("completed", "failed", "cancelled")' >/dev/null; do
  api "$URL/v1/experiments/$EXP" | jq -c '{state, progress: .progress.fraction}'
  sleep 1
done
until api "$URL/v1/experiments/$ARMS" | jq -e '.state | IN("completed", "failed", "cancelled")' >/dev/null; do
  sleep 0.5
done

# Each job of it: arm, run, seed, state and final fitness (each is also at GET /v1/jobs/{job_id}).
api "$URL/v1/experiments/$EXP" | jq -c '.jobs[] | {job_id, arm, run, seed, state, best_fitness_m}'

# The summary per arm: final fitness mean, sd, 95 % CI, median, over the completed runs.
api "$URL/v1/experiments/$EXP" | jq -c '.summary.arms[] | {arm, completed, final_mean_m, final_sd_m, ci95_m, final_median_m}'

# The mean learning curve of the first arm at equal evaluation counts, with its standard error.
api "$URL/v1/experiments/$EXP" | jq -c '.summary.arms[0].curve.evaluations'

# Between arms: Welch's t-test and the Mann-Whitney U test with their p-values beside the Holm-adjusted
# ones (over all pairs of arms), the effect sizes, the runs per arm for 80 % power, and why the
# signed-rank test is absent (the two arms' algorithms share no random stream to pair runs on).
api "$URL/v1/experiments/$EXP" | jq -c '.summary.comparisons[] | {a, b, t, df, p_value, p_value_holm, mann_whitney_u, mann_whitney_p, mann_whitney_p_holm, effect_size, runs_for_80_power, wilcoxon_absent}'

# The same comparisons as a CSV table, one row per pair of arms.
api "$URL/v1/experiments/$EXP?format=csv&table=comparisons"

# GET /v1/experiments/{id}?format=csv: the tidy curves table (one row per arm, run and generation).
api "$URL/v1/experiments/$EXP?format=csv"

# ?format=csv&table=runs: one row per arm and run, with its final fitness.
api "$URL/v1/experiments/$ARMS?format=csv&table=runs"

# A long experiment to control: one arm, one run of 100,000 generations.
LONG=$(api -d '{"name": "curl-long-experiment", "runs": 1, "arms": [{"name": "only", "set": {}}],
               "base": {"algorithm": {"name": "centralized", "population": 6, "survivors": 3},
                        "episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 100000}}}' \
         "$URL/v1/experiments" | jq -r .id)
until api "$URL/v1/experiments/$LONG" | jq -e '.state == "running"' >/dev/null; do sleep 0.2; done

# DELETE /v1/experiments/{id} while one of its jobs runs: refused, 409 (pause or cancel it first).
expect 409 -X DELETE "$URL/v1/experiments/$LONG"

# POST /v1/experiments/{id}/pause: pauses every job of it that can be paused.
api -X POST "$URL/v1/experiments/$LONG/pause" | jq -r .state

# POST /v1/experiments/{id}/resume: queues its paused jobs again.
api -X POST "$URL/v1/experiments/$LONG/resume" | jq -r .state

# POST /v1/experiments/{id}/cancel: cancels its unfinished jobs; what they committed stays.
api -X POST "$URL/v1/experiments/$LONG/cancel" | jq -r .state

# DELETE /v1/experiments/{id}: deletes the experiment and its jobs.
api -X DELETE "$URL/v1/experiments/$LONG" | jq -c .
api -X DELETE "$URL/v1/experiments/$ARMS" | jq -c .

# An unknown experiment: 404.
expect 404 "$URL/v1/experiments/$ARMS"
