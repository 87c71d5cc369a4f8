#!/usr/bin/env python3
"""Slow clients against a live tensegrityd (issue 7): N connections each trickle one header byte every
INTERVAL seconds and never finish their request; meanwhile /healthz and GET /v1/jobs/ID must each answer
within LIMIT seconds. Prints the worst latencies; exit 1 past the limit. Bounded in time: the trickle
runs for DURATION seconds, every client socket has a timeout.

Usage: slow_clients.py URL JOB_ID [--connections 64] [--interval 2] [--duration 6] [--limit 1] [--ready F]
"""
import argparse
import http.client
import socket
import sys
import threading
import time
import urllib.parse


def trickle(host, port, interval_s, stop, opened):
    """One slow client: a request line, then one header byte per interval, until told to stop."""
    try:
        sock = socket.create_connection((host, port), timeout=5)
    except OSError as error:
        print(f"slow client could not connect: {error}", file=sys.stderr)
        opened.append(False)
        return
    opened.append(True)
    try:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ")
        while not stop.wait(interval_s):
            sock.sendall(b"a")
    except OSError:
        pass  # the server may drop a slow client; that is allowed
    finally:
        sock.close()


def timed_get(host, port, path, token):
    """Seconds for one GET on a fresh connection (inf on failure), and its status."""
    start = time.monotonic()
    try:
        conn = http.client.HTTPConnection(host, port, timeout=5)
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        conn.request("GET", path, headers=headers)
        status = conn.getresponse().status
        conn.close()
    except OSError:
        return float("inf"), 0
    return time.monotonic() - start, status


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("url")
    parser.add_argument("job_id")
    parser.add_argument("--connections", type=int, default=64)
    parser.add_argument("--interval", type=float, default=2.0)
    parser.add_argument("--duration", type=float, default=6.0)
    parser.add_argument("--limit", type=float, default=1.0)
    parser.add_argument("--token", default="")
    parser.add_argument("--ready", default="", help="a file created once every slow client is connected")
    args = parser.parse_args()
    url = urllib.parse.urlsplit(args.url)
    host, port = url.hostname, url.port

    stop = threading.Event()
    opened = []
    clients = [threading.Thread(target=trickle, args=(host, port, args.interval, stop, opened))
               for _ in range(args.connections)]
    for client in clients:
        client.start()
    while len(opened) < args.connections:
        time.sleep(0.01)
    # Let every slow client send its first bytes and be handed to a server thread.
    time.sleep(min(1.0, args.interval))
    if args.ready:
        open(args.ready, "w").close()

    worst = {"/healthz": 0.0, f"/v1/jobs/{args.job_id}": 0.0}
    failures = []
    deadline = time.monotonic() + args.duration
    rounds = 0
    while time.monotonic() < deadline:
        for path in worst:
            seconds, status = timed_get(host, port, path, args.token)
            worst[path] = max(worst[path], seconds)
            if status != 200 or seconds >= args.limit:
                failures.append(f"GET {path}: status {status} after {seconds:.3f} s")
        rounds += 1
        time.sleep(0.2)
    stop.set()
    for client in clients:
        client.join()

    print(f"{args.connections} slow clients ({sum(opened)} connected), {rounds} rounds: worst " +
          ", ".join(f"{path} {seconds * 1000:.1f} ms" for path, seconds in worst.items()))
    if failures:
        print("FAIL: " + "; ".join(failures[:5]), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
