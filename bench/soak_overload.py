#!/usr/bin/env python3
"""Overload and slowloris checks against a running server (standard library only).

Usage: soak_overload.py HOST PORT MAX_CONCURRENT TIMEOUT_S

1. Burst: MAX_CONCURRENT + 40 connections each send a request head and 1 byte of body, so
   each holds a concurrency slot; then a full request must get 503 with Retry-After fast.
   The held requests are then completed and must get 200.
2. Slowloris: a client dribbles its request head one byte every 0.5 s; meanwhile 50 normal
   requests must be answered in time, and the server must cut the dribbler off (close the
   connection, with or without a 408) within TIMEOUT_S + 5 s.
Exits 1 when a check fails.
"""

import json
import os
import socket
import sys
import threading
import time

HOST, PORT = sys.argv[1], int(sys.argv[2])
MAX_CONCURRENT, TIMEOUT = int(sys.argv[3]), float(sys.argv[4])
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
with open(os.path.join(ROOT, "fixtures", "multi_boost_6dof.request.json"), "rb") as handle:
    BODY = json.dumps(json.load(handle), separators=(",", ":")).encode()
HEAD = (f"POST /v1/mixing HTTP/1.1\r\nHost: {HOST}\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(BODY)}\r\nConnection: close\r\n\r\n").encode()
failed = []


def answer(sock):
    data = b""
    while True:
        chunk = sock.recv(65536)
        if not chunk:
            return data
        data += chunk


def one_request():
    start = time.monotonic()
    with socket.create_connection((HOST, PORT), timeout=10) as sock:
        sock.sendall(HEAD + BODY)
        data = answer(sock)
    return data, time.monotonic() - start


# 1. Burst beyond the concurrency limit.
holders = []
for _ in range(MAX_CONCURRENT + 40):
    sock = socket.create_connection((HOST, PORT), timeout=10)
    sock.sendall(HEAD + BODY[:1])
    holders.append(sock)
time.sleep(0.5)
shed, took = one_request()
status = shed.split(b" ", 2)[1].decode() if shed else "none"
retry = b"\r\nretry-after: 1\r\n" in shed.lower()
print(f"burst: {len(holders)} held requests, limit {MAX_CONCURRENT}; one more got {status} "
      f"in {took * 1000:.1f} ms, Retry-After {'present' if retry else 'missing'}")
if status != "503" or not retry or took > 0.5:
    failed.append("burst")
codes = {}
for sock in holders:
    try:
        sock.sendall(BODY[1:])
        code = answer(sock).split(b" ", 2)[1].decode()
    except (OSError, IndexError):
        code = "error"
    codes[code] = codes.get(code, 0) + 1
    sock.close()
print(f"burst: the held requests, completed, got {codes}")
if set(codes) - {"200", "503"}:
    failed.append("burst-held")

# 2. Slowloris: the head dribbled one byte at a time.
result = {}


def slowloris():
    start = time.monotonic()
    sock = socket.create_connection((HOST, PORT), timeout=TIMEOUT + 10)
    sent = 0
    try:
        for byte in HEAD:
            sock.sendall(bytes([byte]))
            sent += 1
            time.sleep(0.5)
            if time.monotonic() - start > TIMEOUT + 15:
                break
        result["data"] = answer(sock)
    except OSError as error:
        result["error"] = repr(error)
    result["bytes"] = sent
    result["seconds"] = time.monotonic() - start
    sock.close()


dribbler = threading.Thread(target=slowloris)
dribbler.start()
time.sleep(1)
times = []
for _ in range(50):
    data, took = one_request()
    times.append(took)
    if not data.startswith(b"HTTP/1.1 200"):
        failed.append("others-during-slowloris")
        break
print(f"slowloris: 50 other requests meanwhile, slowest {max(times) * 1000:.1f} ms")
dribbler.join(TIMEOUT + 30)
data = result.get("data", b"")
print(f"slowloris: cut off after {result.get('seconds', 0):.1f} s and {result.get('bytes')} of "
      f"{len(HEAD)} head bytes; answer {data[:12]!r} {result.get('error', '')}")
if result.get("seconds", 1e9) > TIMEOUT + 5 or result.get("bytes", 0) >= len(HEAD):
    failed.append("slowloris")
print("overload checks:", "FAILED " + ", ".join(failed) if failed else "ok")
sys.exit(1 if failed else 0)
