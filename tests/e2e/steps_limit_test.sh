#!/usr/bin/env bash
# Physics-step limits (issue 7, docs/jobs.md): an episode of more than 2e6 steps, or a job of more than
# 1e11, is a 422 naming the field, on every route that simulates (jobs, extend, evaluate, trajectory);
# at the edge it is accepted.
source "$(dirname "$0")/common.sh"

start_daemon
# The issue's request: 3600 s at dt 1e-5 (3.6e8 steps) was accepted.
HUGE='{"duration_s": 3600, "dt_s": 1e-5}'
req POST /v1/jobs -d "{\"algorithm\": {\"name\": \"random\"}, \"episode\": $HUGE}"
expect_problem 422 episode
# At the edge (1 + 1999 s at 1 ms = 2e6 steps) a job is accepted; cancel it at once.
# random_job SAMPLES DURATION_S GENERATIONS: a job spec of 1 s settle plus DURATION_S at 1 ms.
random_job() {
  echo "{\"algorithm\": {\"name\": \"random\", \"samples\": $1}, \"episode\": {\"settle_s\": 1,
    \"duration_s\": $2}, \"budget\": {\"generations\": $3}}"
}
random_job 2 1999 1 >"$WORK/edge.json"
submit "$WORK/edge.json"
req POST "/v1/jobs/$JOB_ID/pause"
expect_status 200 "pause edge job"
# Steps per job: 1e4-step episodes, 10 per generation: 1e6 generations are the limit, extend past it.
req POST /v1/jobs -d "$(random_job 10 9 1000001)"
expect_problem 422 budget
random_job 10 9 999999 >"$WORK/big.json"
submit "$WORK/big.json"
BIG=$JOB_ID
req POST "/v1/jobs/$BIG/pause"
req POST "/v1/jobs/$BIG/extend" -d '{"generations": 2}'
expect_problem 422 generations
req POST "/v1/jobs/$BIG/extend" -d '{"generations": 1}'
expect_status 200 "extend to the edge"
req POST "/v1/jobs/$BIG/cancel"

# Evaluations and trajectories of a stored policy.
req POST /v1/policies -d @../fixtures/handcoded_policy.json
expect_status 201 "import policy"
POLICY=$(json /id <<<"$BODY")
req POST "/v1/policies/$POLICY/evaluate" -d "{\"episode\": $HUGE}"
expect_problem 422 episode
ENCODED='%7B%22duration_s%22%3A3600%2C%22dt_s%22%3A1e-5%7D'
req GET "/v1/policies/$POLICY/trajectory?fps=1&episode=$ENCODED"
expect_problem 422 episode
# A trajectory within the limit still works.
req GET "/v1/policies/$POLICY/trajectory?fps=2&episode=%7B%22settle_s%22%3A1%2C%22duration_s%22%3A1%7D"
expect_status 200 "short trajectory"
stop_daemon
echo "steps_limit: ok"
