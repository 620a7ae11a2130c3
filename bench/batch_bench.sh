#!/usr/bin/env bash
# Trajectory batches end to end over HTTP on this machine: a 10,000-point trajectory of
# multi_boost_6dof patched per point (dynamic pressure, mass, CG), cache cold and the same
# batch again (its cache hits are printed: once the cache is full, it admits few of a new
# batch's entries), median of 3 runs each; then 20,000 points streamed as NDJSON. The
# server's resident memory (VmRSS) is sampled every 20 ms throughout.
#
#   bench/batch_bench.sh            # builds release, picks a free port
set -euo pipefail
cd "$(dirname "$0")/.."

cargo build --release --locked --bin mixlogic >/dev/null
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"${CARGO_TARGET_DIR:-target}"/release/mixlogic serve --addr "127.0.0.1:$PORT" --log-level warn &
SERVER=$!
trap 'kill "$SERVER" 2>/dev/null || true' EXIT
for _ in $(seq 50); do
  if "${CARGO_TARGET_DIR:-target}"/release/mixlogic healthcheck --addr "127.0.0.1:$PORT" 2>/dev/null; then break; fi
  sleep 0.1
done

python3 - "$PORT" "$SERVER" <<'PY'
import http.client, json, re, statistics, sys, threading, time

port, pid = int(sys.argv[1]), int(sys.argv[2])
base = json.load(open("fixtures/multi_boost_6dof.request.json"))
vehicle = base["vehicle"]
# multi_boost has no aero block: the base gets one so that points can patch Q-bar (no surface
# uses it, but it is part of the flight condition and of the cache key).
vehicle["aero"] = {"dynamic_pressure": 650.0, "reference_area": 2000.0, "chord": 40.0, "span": 60.0}

def trajectory(points, offset):
    return {"dofs": base["dofs"], "vehicle": vehicle, "points": [
        {"t": 0.01 * k, "patch": {
            "aero": {"dynamic_pressure": 400.0 + 0.05 * k + offset},
            "mass": 101000.0 - 0.5 * k,
            "cg": [-96.0 + 1e-4 * k, 0.3, -4.5]}}
        for k in range(points)]}

def resident():
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0

peak = {"now": resident()}
baseline = peak["now"]
stop = threading.Event()
def sample():
    while not stop.is_set():
        peak["now"] = max(peak["now"], resident())
        time.sleep(0.02)
threading.Thread(target=sample, daemon=True).start()

def post(body, accept):
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    payload = json.dumps(body).encode()
    start = time.perf_counter()
    connection.request("POST", "/v1/mixing/batch", payload,
                       {"Content-Type": "application/json", "Accept": accept})
    response = connection.getresponse()
    size, tail = 0, b""
    while True:
        chunk = response.read(1 << 20)
        if not chunk:
            break
        size += len(chunk)
        tail = (tail + chunk)[-4096:]
    elapsed = time.perf_counter() - start
    assert response.status == 200, response.status
    hits = re.search(rb'"cache_hits":(\d+)', tail)
    post.hits = int(hits.group(1)) if hits else None
    return elapsed, size

def run(points, offset, accept="application/json"):
    elapsed, size = post(trajectory(points, offset), accept)
    return elapsed, size

cold, warm, warm_hits = [], [], []
for run_index in range(3):
    body = trajectory(10_000, 1000.0 * (run_index + 1))
    elapsed, size = post(body, "application/json")
    cold.append(elapsed)
    elapsed_warm, _ = post(body, "application/json")
    warm.append(elapsed_warm)
    warm_hits.append(post.hits)
print(f"10,000 points, JSON, cache cold: median {statistics.median(cold):.3f} s "
      f"({10_000 / statistics.median(cold):,.0f} points/s); runs {[round(x, 3) for x in cold]}; {size / 1e6:.1f} MB")
print(f"10,000 points, JSON, the same batch again: median {statistics.median(warm):.3f} s "
      f"({10_000 / statistics.median(warm):,.0f} points/s); runs {[round(x, 3) for x in warm]}; "
      f"cache hits {warm_hits}")
before_stream = resident()
elapsed, size = post(trajectory(20_000, 99_999.0), "application/x-ndjson")
stop.set()
print(f"20,000 points, NDJSON, cold: {elapsed:.3f} s, {size / 1e6:.1f} MB streamed")
print(f"server resident memory: at start {baseline / 2**20:.1f} MiB, before the NDJSON run "
      f"{before_stream / 2**20:.1f} MiB, peak over all runs {peak['now'] / 2**20:.1f} MiB, "
      f"after {resident() / 2**20:.1f} MiB")
PY
