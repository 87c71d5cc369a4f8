#!/usr/bin/env python3
"""Raw-socket checks of tensegrityd's HTTP framing (issue 18, findings 8 and 11), each bounded in time:

- a client that half-closes (shutdown(SHUT_WR)) after its request still gets the whole reply;
- two conflicting Content-Length headers, a Transfer-Encoding that does not end in chunked, and both
  Content-Length and Transfer-Encoding are 400 at once, without waiting for a body;
- a POST without a length to a path no route has is answered at once (RFC 9112 §6.3: no body);
- a pipelined pair of requests on one connection gets both replies, in order.

Usage: http_wire.py URL [--token TOKEN]. Prints one line per check; exit 1 when one fails.
"""
import argparse
import re
import socket
import sys
import time
import urllib.parse

# A reply that takes longer than this was waiting for something (a body, a timeout): the daemon's read
# timeout is 10 s, so anything near it is a failure.
PROMPT_S = 2.0


def exchange(host, port, request, half_close=False, read_s=5.0):
    """Sends `request`, optionally half-closes, reads until the server closes or `read_s` passes.
    Returns (bytes received, seconds until the first byte)."""
    with socket.create_connection((host, port), timeout=read_s) as sock:
        start = time.monotonic()
        sock.sendall(request)
        if half_close:
            sock.shutdown(socket.SHUT_WR)
        received = b""
        first = None
        deadline = start + read_s
        while time.monotonic() < deadline:
            try:
                chunk = sock.recv(65536)
            except socket.timeout:
                break
            if not chunk:
                break
            if first is None:
                first = time.monotonic() - start
            received += chunk
            if not half_close and b"\r\n\r\n" in received and b"Connection: close" not in received:
                # A keep-alive reply: stop once its declared body is in.
                head, _, body = received.partition(b"\r\n\r\n")
                length = [line.split(b":", 1)[1].strip() for line in head.split(b"\r\n")
                          if line.lower().startswith(b"content-length:")]
                if length and len(body) >= int(length[0]):
                    break
        return received, (first if first is not None else float("inf"))


def status_of(reply):
    line = reply.split(b"\r\n", 1)[0]
    parts = line.split(b" ")
    return int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("url")
    parser.add_argument("--token", default="")
    args = parser.parse_args()
    url = urllib.parse.urlsplit(args.url)
    host, port = url.hostname, url.port
    auth = f"Authorization: Bearer {args.token}\r\n".encode() if args.token else b""
    head = f"Host: {url.netloc}\r\n".encode() + auth
    failures = []

    def check(name, ok, detail):
        print(f"{'ok' if ok else 'FAIL'}: {name}: {detail}")
        if not ok:
            failures.append(name)

    # Half-close after the request: the reply still comes (it was empty with httplib).
    reply, first = exchange(host, port, b"GET /healthz HTTP/1.1\r\n" + head + b"\r\n", half_close=True)
    check("half-closed client gets its reply", status_of(reply) == 200 and b'"status":"ok"' in reply,
          f"{status_of(reply)} after {first * 1000:.0f} ms, {len(reply)} bytes")
    reply, first = exchange(host, port, b"GET /v1/jobs HTTP/1.1\r\n" + head + b"\r\n", half_close=True)
    check("half-closed client gets an API reply", status_of(reply) == 200 and b'"jobs"' in reply,
          f"{status_of(reply)} after {first * 1000:.0f} ms")

    # Ambiguous framing: 400 at once, the body never awaited.
    for name, headers in [
        ("conflicting Content-Length", b"Content-Length: 5\r\nContent-Length: 6\r\n"),
        ("Transfer-Encoding: xchunked", b"Transfer-Encoding: xchunked\r\n"),
        ("Transfer-Encoding: chunked, gzip", b"Transfer-Encoding: chunked, gzip\r\n"),
        ("Content-Length with Transfer-Encoding", b"Content-Length: 4\r\nTransfer-Encoding: chunked\r\n"),
    ]:
        reply, first = exchange(host, port, b"POST /v1/jobs HTTP/1.1\r\n" + head + headers + b"\r\n")
        check(name, status_of(reply) == 400 and first < PROMPT_S,
              f"{status_of(reply)} after {first * 1000:.0f} ms")

    # No length: no body. A path no route has is a 404 at once (it waited 10 s for a body).
    reply, first = exchange(host, port, b"POST /v1/experiments//pause HTTP/1.1\r\n" + head + b"\r\n")
    check("POST without a length to an unknown path", status_of(reply) == 404 and first < PROMPT_S,
          f"{status_of(reply)} after {first * 1000:.0f} ms")
    reply, first = exchange(host, port, b"POST /v1/jobs HTTP/1.1\r\n" + head + b"\r\n")
    check("POST without a length to a route that needs a body", status_of(reply) == 400 and first < PROMPT_S,
          f"{status_of(reply)} after {first * 1000:.0f} ms")

    # Two requests in one write: two replies, in order.
    pair = b"GET /healthz HTTP/1.1\r\n" + head + b"\r\nGET /v1/nothing HTTP/1.1\r\n" + head + b"\r\n"
    reply, _ = exchange(host, port, pair, half_close=True)
    statuses = [int(code) for code in re.findall(rb"HTTP/1\.1 (\d{3}) ", reply)]
    check("pipelined requests", statuses == [200, 404], f"statuses {statuses}")

    if failures:
        print(f"FAIL: {len(failures)} wire checks: {', '.join(failures)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
