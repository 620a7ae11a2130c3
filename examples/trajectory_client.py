#!/usr/bin/env python3
"""Compute a mixing-logic matrix at every point of a trajectory with one request.

Reads a base request (a mixlogic v1 request: vehicle and dofs) and a CSV trajectory whose
first column is the time ``t`` and whose other columns patch the vehicle at that time:

    dynamic_pressure             -> vehicle.aero.dynamic_pressure
    mass                         -> vehicle.mass
    cg_x, cg_y, cg_z             -> vehicle.cg (missing components keep the base value)
    ixx, iyy, izz, ixy, ixz, iyz -> vehicle.inertia.*

It posts them to ``POST /v1/mixing/batch`` as RFC 7386 merge patches, streams the answer as
NDJSON (one line per point, in order, so memory stays flat for long trajectories) and writes
one Kmix per time point to the output CSV: one row per output (effector command), one column
per controlled direction. Points the service refuses are reported on stderr.

Standard library only:

    python3 examples/trajectory_client.py fixtures/multi_boost_6dof.request.json \
        examples/multi_boost_trajectory.csv kmix.csv --url http://127.0.0.1:8080
"""

import argparse
import csv
import json
import sys
import urllib.error
import urllib.request

INERTIA_COLUMNS = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
CG_COLUMNS = ("cg_x", "cg_y", "cg_z")


def patch_for(row, base_vehicle):
    """The merge patch of the vehicle for one CSV row (a dict of column -> text)."""
    patch = {}
    for column, text in row.items():
        if column == "t" or text is None or text.strip() == "":
            continue
        value = float(text)
        if column == "dynamic_pressure":
            patch.setdefault("aero", {})["dynamic_pressure"] = value
        elif column == "mass":
            patch["mass"] = value
        elif column in CG_COLUMNS:
            # Arrays are replaced whole by a merge patch: start from the base CG.
            cg = patch.setdefault("cg", list(base_vehicle["cg"]))
            cg[CG_COLUMNS.index(column)] = value
        elif column in INERTIA_COLUMNS:
            patch.setdefault("inertia", {})[column] = value
        else:
            raise SystemExit(f"unknown trajectory column {column!r}")
    return patch


def batch_request(base, trajectory_rows):
    """The batch document: the base request's vehicle and dofs, one point per row."""
    request = {
        "dofs": base["dofs"],
        "vehicle": base["vehicle"],
        "points": [
            {"t": float(row["t"]), "patch": patch_for(row, base["vehicle"])}
            for row in trajectory_rows
        ],
    }
    for optional in ("name", "title", "options"):
        if optional in base:
            request[optional] = base[optional]
    return request


def stream_points(url, request):
    """Yields each point's result as the service streams it."""
    body = json.dumps(request).encode()
    http_request = urllib.request.Request(
        url.rstrip("/") + "/v1/mixing/batch",
        data=body,
        headers={"Content-Type": "application/json", "Accept": "application/x-ndjson"},
        method="POST",
    )
    try:
        with urllib.request.urlopen(http_request) as response:
            for line in response:
                if line.strip():
                    yield json.loads(line)
    except urllib.error.HTTPError as error:
        problem = error.read().decode(errors="replace")
        raise SystemExit(f"the service refused the batch ({error.code}): {problem}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("base_request", help="a mixlogic v1 request (JSON)")
    parser.add_argument("trajectory", help="CSV with a t column and vehicle columns")
    parser.add_argument("output", help="CSV to write: t, output, effector, kind, <dof>...")
    parser.add_argument("--url", default="http://127.0.0.1:8080", help="the service")
    arguments = parser.parse_args()

    with open(arguments.base_request) as handle:
        base = json.load(handle)
    with open(arguments.trajectory, newline="") as handle:
        rows = list(csv.DictReader(handle))
    request = batch_request(base, rows)

    refused = 0
    written = 0
    outputs = None  # given on the first point and wherever the effectors change
    with open(arguments.output, "w", newline="") as handle:
        writer = None
        for point in stream_points(arguments.url, request):
            if "summary" in point:
                continue
            if "error" in point:
                refused += 1
                problem = point["error"]
                faults = "; ".join(f"{e['pointer']}: {e['message']}" for e in problem.get("errors", []))
                print(f"t={point['t']}: {problem.get('detail', problem.get('title'))} {faults}", file=sys.stderr)
                continue
            dofs = point["dofs"]
            outputs = point.get("outputs", outputs)
            if writer is None:
                writer = csv.writer(handle)
                writer.writerow(["t", "output", "effector", "kind", *dofs])
            for output, gains in zip(outputs, point["matrix"]):
                writer.writerow([point["t"], output["label"], output["effector"], output["kind"], *gains])
            written += 1
    print(f"{written} matrices written to {arguments.output}, {refused} points refused", file=sys.stderr)
    return 1 if refused else 0


if __name__ == "__main__":
    sys.exit(main())
