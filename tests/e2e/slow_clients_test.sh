#!/usr/bin/env bash
# Slow clients (issue 7): 64 connections trickling one header byte every 2 s must not block the daemon;
# /healthz and a job read answer within 1 s meanwhile, and SIGTERM still stops it within 2 s.
source "$(dirname "$0")/common.sh"

start_daemon
submit <(echo '{"algorithm": {"name": "random", "samples": 1}, "episode": {"settle_s": 1, "duration_s": 1},
  "budget": {"generations": 1}}')
wait_state "$JOB_ID" completed
python3 "$(dirname "$0")/slow_clients.py" "$URL" "$JOB_ID" --token "$TOKEN" --connections 64 --interval 2 \
  --duration 6 --limit 1 || fail "slow clients blocked the daemon"

# Shutdown with slow clients still connected.
python3 "$(dirname "$0")/slow_clients.py" "$URL" "$JOB_ID" --token "$TOKEN" --connections 64 --interval 0.5 --duration 30 \
  --limit 5 --ready "$WORK/ready" >/dev/null 2>&1 &
TRICKLE=$!
for ((i = 0; i < 200; i++)); do
  [[ -e "$WORK/ready" ]] && break
  sleep 0.05
done
[[ -e "$WORK/ready" ]] || fail "the slow clients did not connect"
stop_daemon
kill "$TRICKLE" 2>/dev/null || true
wait "$TRICKLE" 2>/dev/null || true
echo "PASS slow_clients"
