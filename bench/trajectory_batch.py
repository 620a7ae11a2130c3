"""The trajectory batch body of the batch benchmarks (`batch_bench.sh`, `batch_pairs.py`,
`fresh_batches.py`), and the client the last two post it with.

multi_boost_6dof patched per point (dynamic pressure, mass, CG). multi_boost has no aero
block: the base gets one so that points can patch Q-bar (no surface uses it, but it is part
of the flight condition and of the cache key). `offset` shifts every dynamic pressure, so
that batches with different offsets share no flight condition.
"""
import http.client
import json
import time

BASE = json.load(open("fixtures/multi_boost_6dof.request.json"))
VEHICLE = dict(BASE["vehicle"])
VEHICLE["aero"] = {"dynamic_pressure": 650.0, "reference_area": 2000.0, "chord": 40.0,
                   "span": 60.0}


def trajectory(points, offset):
    """The batch request of `points` points, as a document."""
    return {"dofs": BASE["dofs"], "vehicle": VEHICLE, "points": [
        {"t": 0.01 * k, "patch": {
            "aero": {"dynamic_pressure": 400.0 + 0.05 * k + offset},
            "mass": 101000.0 - 0.5 * k,
            "cg": [-96.0 + 1e-4 * k, 0.3, -4.5]}}
        for k in range(points)]}


def post_batch(port, payload, query=""):
    """Seconds from sending the batch `payload` (bytes) to the server on `port` to the last
    byte of its answer, which must be a 200."""
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    start = time.perf_counter()
    connection.request("POST", "/v1/mixing/batch" + query, payload,
                       {"Content-Type": "application/json"})
    response = connection.getresponse()
    while response.read(1 << 20):
        pass
    if response.status != 200:
        raise SystemExit(f"the batch was answered {response.status}")
    return time.perf_counter() - start


def wait_ready(port):
    """Returns once the server on `port` is ready; exits when it never is."""
    for _ in range(200):
        try:
            connection = http.client.HTTPConnection("127.0.0.1", port, timeout=1)
            connection.request("GET", "/readyz")
            if connection.getresponse().status == 200:
                return
        except OSError:
            pass
        time.sleep(0.05)
    raise SystemExit(f"the server on port {port} never became ready")
