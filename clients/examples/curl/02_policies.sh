#!/usr/bin/env bash
# Policies, route by route: list, read, import, evaluate (an evaluation job), held-out test, trajectory for
# replay.
# Run against a daemon: TENSEGRITY_URL=http://127.0.0.1:8080 bash clients/examples/curl/02_policies.sh
source "$(dirname "$0")/common.sh"

# A short job to get a policy from: 3 generations of 6, 1 s settle + 2 s of control.
JOB=$(api -d '{"name": "curl-policies", "algorithm": {"name": "centralized", "population": 6, "survivors": 3},
              "episode": {"settle_s": 1, "duration_s": 2}, "budget": {"generations": 3}, "seed": 5}' \
        "$URL/v1/jobs" | jq -r .id)
wait_job "$JOB" completed

# GET /v1/policies?job_id=ID: the policies that job found (its best).
PID=$(api "$URL/v1/policies?job_id=$JOB" | jq -r '.policies[0].id')
echo "policy $PID"

# GET /v1/policies?sort=-fitness&limit=3: the three best policies of every job, best first.
api "$URL/v1/policies?sort=-fitness&limit=3" | jq -c '[.policies[] | {id, job_id, fitness_m}]'

# GET /v1/policies/{id}: cables (C, A, omega, phi of each of the 24), genome, fitness and provenance.
api "$URL/v1/policies/$PID" | jq -c '{id, fitness_m, job_id, generation, cable_0: .cables[0]}'

# POST /v1/policies: import a policy given only by its 24 cables (201, Location: /v1/policies/ID).
api "$URL/v1/policies/$PID" | jq '{cables, episode}' >"${TMPDIR:-/tmp}/curl-policy-$$.json"
IMPORTED=$(api -d @"${TMPDIR:-/tmp}/curl-policy-$$.json" "$URL/v1/policies" | jq -r .id)
rm -f "${TMPDIR:-/tmp}/curl-policy-$$.json"
echo "imported as policy $IMPORTED"

# An import with neither cables nor genome: 422 problem+json.
expect 422 -d '{}' "$URL/v1/policies"

# POST /v1/policies/{id}/evaluate: an evaluation job on 3 seeds under noise 0.1 (202, Location: /v1/jobs/ID).
EVAL=$(api -d '{"seeds": [1, 2, 3], "condition": {"noise": 0.1}, "episode": {"settle_s": 1, "duration_s": 2}}' \
         "$URL/v1/policies/$PID/evaluate" | jq -r .id)
wait_job "$EVAL" completed

# GET /v1/jobs/{id} of the evaluation job: one result per seed and their summary.
api "$URL/v1/jobs/$EVAL" | jq -c '{summary, distances: [.results[].distance_m]}'

# GET /v1/jobs/{id}?format=csv of the evaluation job: its results as CSV, one row per seed.
api "$URL/v1/jobs/$EVAL?format=csv" | cut -c1-160

# POST /v1/policies/{id}/evaluate with an empty body: the policy's own condition and episode, seed 0.
EVAL0=$(api -X POST "$URL/v1/policies/$IMPORTED/evaluate" | jq -r .id)
wait_job "$EVAL0" completed
api "$URL/v1/jobs/$EVAL0" | jq -c '[.results[] | {seed, distance_m, rotation_rad, airborne_fraction}]'

# The job's best carries its held-out test (10 seeds training never used, start jitter 0.05 m), shown
# beside the training fitness in GET /v1/jobs/{id} as best_test.
api "$URL/v1/jobs/$JOB" | jq -c '{best_fitness_m: .progress.best_fitness_m, test_mean_m: .best_test.mean_m,
                                  ci95_m: .best_test.ci95_m, seeds: .best_test.seeds}'

# POST /v1/policies/{id}/test: the stored test (stored: true), or, for other seeds or jitter, one computed
# while the request waits; its first 3 distances are the stored test's first 3.
api -X POST "$URL/v1/policies/$PID/test" | jq -c '{stored, mean_m: .test.mean_m}'
api -d '{"seeds": 3}' "$URL/v1/policies/$PID/test" | jq -c '{stored, distances_m: .test.distances_m}'

# GET /v1/policies/{id}/trajectory?fps=10: node and payload positions, rest lengths and tensions per frame,
# with the robot's layout (rods, cables) and the obstacles, for replay; simulated on the evaluation pool.
api -G "$URL/v1/policies/$PID/trajectory" --data-urlencode 'fps=10' \
    --data-urlencode 'episode={"settle_s": 1, "duration_s": 2}' |
  jq -c '{fps, frames: (.frames | length), rods: (.layout.rods | length), first_t_s: .frames[0].t_s}'

# ?format=csv: the same frames as CSV, one row per frame (t_s, node and payload coordinates, rest lengths, tensions).
api -G "$URL/v1/policies/$PID/trajectory" --data-urlencode 'fps=2' --data-urlencode 'format=csv' \
    --data-urlencode 'episode={"settle_s": 1, "duration_s": 2}' | cut -c1-160

# The same under a shorthand condition (noise:0.1, broken:3, obstacles) on a given seed.
api -G "$URL/v1/policies/$PID/trajectory" --data-urlencode 'fps=5' --data-urlencode 'condition=obstacles' \
    --data-urlencode 'seed=2' --data-urlencode 'episode={"settle_s": 1, "duration_s": 2}' |
  jq -c '{frames: (.frames | length), obstacles: (.obstacles | length)}'

# A bad query parameter: 422 naming it (fps must be in [1, 1000]).
expect 422 "$URL/v1/policies/$PID/trajectory?fps=0"

# An unknown policy: 404.
expect 404 "$URL/v1/policies/999999999"
