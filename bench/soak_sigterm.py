#!/usr/bin/env python3
"""SIGTERM under load: counts, per keep-alive connection, the requests sent and the answers
received, while the server is sent SIGTERM mid-way.

Usage: soak_sigterm.py HOST PORT SERVER_PID [CONNECTIONS] [SECONDS_BEFORE_SIGTERM]

Each of CONNECTIONS threads opens a connection and sends valid `POST /v1/mixing` requests
(the multi_boost fixture with varied mass, so most are computed) one after another, and
reads each answer whole (Content-Length). After SECONDS_BEFORE_SIGTERM the server gets
SIGTERM. A request counts as:

- answered: a complete response arrived;
- not accepted: the server closed the connection before any byte of the answer and no
  longer accepts connections (a keep-alive connection closed idle by the graceful shutdown
  while the request was on its way; the server never read it);
- lost: a partial answer, or the connection closed with no answer while the server still
  accepted connections. Must be zero.

Prints the counts and exits 1 when a request was lost or a connection could not be made
before the signal.
"""

import json
import os
import signal
import socket
import sys
import threading
import time

HOST, PORT, PID = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
CONNECTIONS = int(sys.argv[4]) if len(sys.argv) > 4 else 32
BEFORE = float(sys.argv[5]) if len(sys.argv) > 5 else 3.0
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")

with open(os.path.join(ROOT, "fixtures", "multi_boost_6dof.request.json"), "rb") as handle:
    BOOST = json.load(handle)

lock = threading.Lock()
counts = {"sent": 0, "answered": 0, "ok": 0, "non_200": 0, "not_accepted": 0, "lost": 0,
          "connect_failed_before_signal": 0, "connect_refused_after_signal": 0}
signalled = threading.Event()
stop = threading.Event()


def bump(key, by=1):
    with lock:
        counts[key] += by


def request_bytes(serial):
    document = json.loads(json.dumps(BOOST))
    document["vehicle"]["mass"] = BOOST["vehicle"]["mass"] * (1.0 + 1e-6 * serial)
    body = json.dumps(document, separators=(",", ":")).encode()
    head = (f"POST /v1/mixing HTTP/1.1\r\nHost: {HOST}:{PORT}\r\n"
            f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n")
    return head.encode() + body


def read_response(sock):
    """(status, complete, got_any_byte, close_after)"""
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = sock.recv(65536)
        if not chunk:
            return None, False, bool(data), True
        data += chunk
    head, _, rest = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    headers = {k.strip().lower(): v.strip() for k, v in
               (line.split(":", 1) for line in lines[1:])}
    length = int(headers.get("content-length", "0"))
    while len(rest) < length:
        chunk = sock.recv(65536)
        if not chunk:
            return status, False, True, True
        rest += chunk
    return status, True, True, headers.get("connection", "").lower() == "close"


def still_accepting():
    try:
        socket.create_connection((HOST, PORT), timeout=1).close()
        return True
    except OSError:
        return False


def worker(index):
    serial = index * 1_000_000
    while not stop.is_set():
        try:
            sock = socket.create_connection((HOST, PORT), timeout=10)
        except OSError:
            bump("connect_refused_after_signal" if signalled.is_set()
                 else "connect_failed_before_signal")
            return
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with sock:
            while not stop.is_set():
                serial += 1
                try:
                    sock.sendall(request_bytes(serial))
                except OSError:
                    bump("sent")
                    bump("not_accepted" if signalled.is_set() and not still_accepting()
                         else "lost")
                    break
                bump("sent")
                try:
                    status, complete, any_byte, close = read_response(sock)
                except OSError:
                    status, complete, any_byte, close = None, False, False, True
                if complete:
                    bump("answered")
                    bump("ok" if status == 200 else "non_200")
                elif not any_byte and signalled.is_set() and not still_accepting():
                    bump("not_accepted")
                else:
                    bump("lost")
                if close or not complete:
                    break
        if signalled.is_set():
            return


threads = [threading.Thread(target=worker, args=(i,)) for i in range(CONNECTIONS)]
for thread in threads:
    thread.start()
time.sleep(BEFORE)
with lock:
    sent_at_signal = counts["sent"]
signalled.set()
os.kill(PID, signal.SIGTERM)
for thread in threads:
    thread.join(timeout=30)
stop.set()
for thread in threads:
    thread.join(timeout=5)
hung = sum(thread.is_alive() for thread in threads)
print("SIGTERM sent after {:.1f} s and {} requests; ".format(BEFORE, sent_at_signal)
      + " ".join(f"{k}={v}" for k, v in counts.items()) + f" hung_threads={hung}")
sys.exit(1 if counts["lost"] or counts["connect_failed_before_signal"] or hung
         or counts["answered"] == 0 else 0)
