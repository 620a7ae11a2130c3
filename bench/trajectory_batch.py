"""The trajectory batch body of the batch benchmarks (`batch_bench.sh`, `batch_pairs.py`).

multi_boost_6dof patched per point (dynamic pressure, mass, CG). multi_boost has no aero
block: the base gets one so that points can patch Q-bar (no surface uses it, but it is part
of the flight condition and of the cache key). `offset` shifts every dynamic pressure, so
that batches with different offsets share no flight condition.
"""
import json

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
