#!/usr/bin/env python3
"""Writes the soak's request mix and the answers each request gets when sent alone.

Usage: soak_prepare.py BASE_URL OUT_DIR [MASSES_PER_FIXTURE]

- OUT_DIR/requests.tsv: one request a line, `kind<TAB>content-type<TAB>body` (compact JSON
  or the faulty bytes, never a tab or newline). Valid ones are every fixture with its
  `vehicle.mass` scaled by MASSES_PER_FIXTURE factors and a `name` of its own
  (`soak-<n>`), so that the result document names the request it answers.
  Batches (`batch`, sent to `/v1/mixing/batch?fields=matrix`) are trajectories of
  multi_boost_6dof, 50 points of varied mass each, the first at a time of its own
  (`t` = 1000·n), so that the answer names the batch it answers.
- OUT_DIR/expected.tsv: `name<TAB>status<TAB>body` of each valid request's answer, with
  its `"cached"` member removed (`batch-<first t>` for a batch, with its summary's cache
  counts removed); `-<TAB>status<TAB>body` of each faulty one's.

Each answer comes from a single request to BASE_URL (standard library only), which should
be a server other than the one under soak, so that the soak starts from a cold cache.
"""

import glob
import http.client
import json
import os
import re
import sys
import urllib.parse

CACHED = re.compile(rb'"cached":(true|false)')
CACHE_COUNTS = re.compile(rb'"cache_hits":\d+,"cache_misses":\d+')
BATCH_PATH = "/v1/mixing/batch?fields=matrix"
BATCHES = 20
BATCH_POINTS = 50


def main() -> None:
    base, out = sys.argv[1], sys.argv[2]
    masses = int(sys.argv[3]) if len(sys.argv) > 3 else 40
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    fixtures = sorted(glob.glob(os.path.join(root, "fixtures", "*.request.json")))
    requests = []  # (kind, content type, body bytes)
    serial = 0
    for path in fixtures:
        with open(path, "rb") as handle:
            document = json.load(handle)
        for step in range(masses):
            variant = json.loads(json.dumps(document))
            variant["name"] = f"soak-{serial}"
            variant["vehicle"]["mass"] = document["vehicle"]["mass"] * (1.0 + 1e-3 * step)
            serial += 1
            requests.append(("valid", "application/json", compact(variant)))

    with open(os.path.join(root, "fixtures", "multi_boost_6dof.request.json"), "rb") as handle:
        boost = json.load(handle)
    wrong_type = json.loads(json.dumps(boost))
    wrong_type["vehicle"]["mass"] = "heavy"
    unknown = json.loads(json.dumps(boost))
    unknown["vehicle"]["engines"][0]["thrsut"] = 1.0
    rules = json.loads(json.dumps(boost))
    rules["vehicle"]["mass"] = -1.0
    deficient = json.loads(json.dumps(boost))
    deficient["vehicle"]["engines"] = [deficient["vehicle"]["engines"][0]]
    deficient["dofs"] = ["roll", "pitch", "yaw"]
    faulty = [
        ("malformed", "application/json", b'{"dofs": ["roll", '),
        ("not-json", "application/json", b"mass=3"),
        ("wrong-type", "application/json", compact(wrong_type)),
        ("unknown-field", "application/json", compact(unknown)),
        ("rule", "application/json", compact(rules)),
        ("rank-deficient", "application/json", compact(deficient)),
        ("oversize", "application/json", b'{"pad": "' + b" " * (80 * 1024) + b'"}'),
        ("content-type", "text/plain", compact(boost)),
    ]
    requests.extend(faulty)
    for batch in range(BATCHES):
        points = [
            {"t": 1000.0 * (batch + 1) + k, "patch": {"mass": boost["vehicle"]["mass"] * (1.0 - 1e-4 * (batch * BATCH_POINTS + k))}}
            for k in range(BATCH_POINTS)
        ]
        trajectory = {"dofs": boost["dofs"], "vehicle": boost["vehicle"], "points": points}
        requests.append(("batch", "application/json", compact(trajectory)))

    target = urllib.parse.urlsplit(base)
    connection = http.client.HTTPConnection(target.hostname, target.port, timeout=30)
    expected = []
    for kind, content_type, body in requests:
        path = BATCH_PATH if kind == "batch" else "/v1/mixing"
        connection.request("POST", path, body=body, headers={"Content-Type": content_type})
        response = connection.getresponse()
        answer = response.read()
        if kind != "valid" or response.getheader("connection", "").lower() == "close":
            # A refusal may come before the body is read, and the connection then closes.
            connection.close()
        if kind == "valid":
            if response.status != 200:
                sys.exit(f"a valid soak request got {response.status}: {answer[:300]!r}")
            name = json.loads(body)["name"]
        elif kind == "batch":
            if response.status != 200:
                sys.exit(f"a soak batch got {response.status}: {answer[:300]!r}")
            first = json.loads(answer)["results"][0]["t"]
            name = f"batch-{json.dumps(first)}"
            answer = CACHE_COUNTS.sub(b"", answer)
        else:
            if not 400 <= response.status < 500:
                sys.exit(f"the {kind} request got {response.status}: {answer[:300]!r}")
            name = "-"
        expected.append((name, response.status, CACHED.sub(b"", answer)))

    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "requests.tsv"), "wb") as handle:
        for kind, content_type, body in requests:
            assert b"\t" not in body and b"\n" not in body
            handle.write(kind.encode() + b"\t" + content_type.encode() + b"\t" + body + b"\n")
    with open(os.path.join(out, "expected.tsv"), "wb") as handle:
        for name, status, body in expected:
            assert b"\t" not in body and b"\n" not in body
            handle.write(f"{name}\t{status}\t".encode() + body + b"\n")
    valid = sum(1 for kind, _, _ in requests if kind == "valid")
    batches = sum(1 for kind, _, _ in requests if kind == "batch")
    print(f"{valid} valid requests, {batches} batches of {BATCH_POINTS} points and "
          f"{len(requests) - valid - batches} faulty requests, answers of each alone recorded")


def compact(document) -> bytes:
    return json.dumps(document, separators=(",", ":")).encode()


if __name__ == "__main__":
    main()
