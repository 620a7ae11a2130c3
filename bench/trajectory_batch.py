"""The trajectory batch bodies of the batch benchmarks (`batch_bench.sh`, `batch_pairs.py`,
`fresh_batches.py`), and the client the last two post it with.

`trajectory`: multi_boost_6dof (24 outputs, 6 DOFs: the largest fixture) patched per point
(dynamic pressure, mass, CG). multi_boost has no aero block: the base gets one so that
points can patch Q-bar (no surface uses it, but it is part of the flight condition and of
the cache key).

`sounding_rocket`: the flight of examples/rocketpy_flight.py (a gimbaled motor and four
fins, 6 outputs, 3 DOFs), whose 233 points RocketPy computed once into
`sounding_rocket_flight.json`, resampled to any number of points.

In both, `offset` shifts every dynamic pressure, so that batches with different offsets
share no flight condition.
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


FLIGHT = json.load(open("bench/sounding_rocket_flight.json"))


def sounding_rocket(points, offset):
    """The batch request of the RocketPy flight resampled to `points` points, as a document:
    each number of a patch interpolated linearly in t between the stored points around it,
    except the motor's thrust, which is 0 wherever either of them has it off (burnout stays
    a step), and Q-bar shifted by `offset` (Pa)."""
    stored = FLIGHT["points"]
    start, end = stored[0]["t"], stored[-1]["t"]

    def blend(a, b, w):
        if isinstance(a, dict):
            return {key: blend(a[key], b[key], w) for key in a}
        if isinstance(a, list):
            return [blend(x, y, w) for x, y in zip(a, b)]
        if isinstance(a, float):
            return a + (b - a) * w
        return a

    resampled = []
    for k in range(points):
        t = start + (end - start) * k / max(points - 1, 1)
        position = (len(stored) - 1) * k / max(points - 1, 1)
        index = min(int(position), len(stored) - 2)
        before, after = stored[index]["patch"], stored[index + 1]["patch"]
        patch = blend(before, after, position - index)
        thrusts = (before["engines"][0]["thrust"], after["engines"][0]["thrust"])
        if 0.0 in thrusts:
            patch["engines"][0]["thrust"] = 0.0
        patch["aero"]["dynamic_pressure"] += offset
        resampled.append({"t": round(t, 9), "patch": patch})
    return {**FLIGHT, "points": resampled}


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
