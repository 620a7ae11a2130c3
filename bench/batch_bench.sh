#!/usr/bin/env bash
# Trajectory batches end to end over HTTP on this machine: a 10,000-point trajectory of
# multi_boost_6dof patched per point (dynamic pressure, mass, CG), cache cold (the first
# run is the first batch of the fresh process) and the same batch again (its cache hits
# are printed: once the cache is full, it admits few of a new batch's entries), median of 3
# runs each; the same cold with `?fields=matrix`; the RocketPy flight of examples/ (burnout,
# fins about a moment reference) resampled to 10,000 points, cold, with `?fields=matrix`
# and with `?fields=matrix,diagnostics` (what the example asks); then 20,000 points
# streamed as NDJSON and a body of 600,000 points, refused. The server's resident memory (VmRSS) is sampled every
# 20 ms throughout.
#
#   bench/batch_bench.sh            # builds release, picks a free port
#   MIXLOGIC_BIN=path/to/mixlogic bench/batch_bench.sh   # another build, to compare
set -euo pipefail
cd "$(dirname "$0")/.."

BIN="${MIXLOGIC_BIN:-}"
if [ -z "$BIN" ]; then
  cargo build --release --locked --bin mixlogic >/dev/null
  BIN="${CARGO_TARGET_DIR:-target}"/release/mixlogic
fi
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$BIN" serve --addr "127.0.0.1:$PORT" --log-level warn &
SERVER=$!
trap 'kill "$SERVER" 2>/dev/null || true' EXIT
for _ in $(seq 50); do
  if "$BIN" healthcheck --addr "127.0.0.1:$PORT" 2>/dev/null; then break; fi
  sleep 0.1
done

python3 - "$PORT" "$SERVER" <<'PY'
import http.client, json, re, statistics, sys, threading, time
sys.path.insert(0, "bench")
from trajectory_batch import BASE as base, VEHICLE as vehicle, sounding_rocket, trajectory

port, pid = int(sys.argv[1]), int(sys.argv[2])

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

def post(body, accept, query=""):
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    payload = body if isinstance(body, bytes) else json.dumps(body).encode()
    start = time.perf_counter()
    connection.request("POST", "/v1/mixing/batch" + query, payload,
                       {"Content-Type": "application/json", "Accept": accept})
    response = connection.getresponse()
    size, tail = 0, b""
    while True:
        chunk = response.read(1 << 20)
        if not chunk:
            break
        size += len(chunk)
        # The last 4 kB (where the summary is), without copying each megabyte read.
        tail = (tail + chunk[-4096:])[-4096:]
    elapsed = time.perf_counter() - start
    post.status = response.status
    hits = re.search(rb'"cache_hits":(\d+)', tail)
    post.hits = int(hits.group(1)) if hits else None
    return elapsed, size

cold, warm, warm_hits = [], [], []
for run_index in range(3):
    body = trajectory(10_000, 1000.0 * (run_index + 1))
    elapsed, size = post(body, "application/json")
    assert post.status == 200, post.status
    cold.append(elapsed)
    elapsed_warm, _ = post(body, "application/json")
    warm.append(elapsed_warm)
    warm_hits.append(post.hits)
print(f"10,000 points, JSON, cache cold: median {statistics.median(cold):.3f} s "
      f"({10_000 / statistics.median(cold):,.0f} points/s); runs {[round(x, 3) for x in cold]} "
      f"(the first is the fresh process's first batch); {size / 1e6:.1f} MB")
print(f"10,000 points, JSON, the same batch again: median {statistics.median(warm):.3f} s "
      f"({10_000 / statistics.median(warm):,.0f} points/s); runs {[round(x, 3) for x in warm]}; "
      f"cache hits {warm_hits}")
selected = []
for run_index in range(3):
    elapsed, size = post(trajectory(10_000, 50_000.0 + 1000.0 * run_index), "application/json",
                         "?fields=matrix")
    if post.status != 200:
        print(f"10,000 points with ?fields=matrix: status {post.status} (this build has no fields)")
        break
    selected.append(elapsed)
else:
    print(f"10,000 points, JSON, ?fields=matrix, cache cold: median {statistics.median(selected):.3f} s "
          f"({10_000 / statistics.median(selected):,.0f} points/s); runs "
          f"{[round(x, 3) for x in selected]}; {size / 1e6:.1f} MB")
for query in ("?fields=matrix", "?fields=matrix,diagnostics"):
    rocket = []
    for run_index in range(3):
        elapsed, size = post(sounding_rocket(10_000, 70_000.0 + 1000.0 * run_index
                                             + (500.0 if "diagnostics" in query else 0.0)),
                             "application/json", query)
        assert post.status == 200, post.status
        rocket.append(elapsed)
    print(f"10,000 points of the sounding rocket (6 outputs, 3 DOFs), {query}, cache cold: "
          f"median {statistics.median(rocket):.3f} s ({10_000 / statistics.median(rocket):,.0f} "
          f"points/s); runs {[round(x, 3) for x in rocket]}; {size / 1e6:.1f} MB")
before_stream = resident()
elapsed, size = post(trajectory(20_000, 99_999.0), "application/x-ndjson")
print(f"20,000 points, NDJSON, cold: {elapsed:.3f} s, {size / 1e6:.1f} MB streamed")
after_stream = resident()
# Points patching the mass alone, so that 600,000 of them stay within the 64 MiB body limit.
too_many = json.dumps({"dofs": base["dofs"], "vehicle": vehicle, "points": [
    {"t": 0.01 * k, "patch": {"mass": 90000.0 + k}} for k in range(600_000)]}).encode()
before_refusal = resident()
elapsed, size = post(too_many, "application/json")
stop.set()
print(f"600,000 points ({len(too_many) / 1e6:.1f} MB body): status {post.status} in {elapsed:.3f} s; "
      f"server RSS {before_refusal / 2**20:.1f} MiB before, {resident() / 2**20:.1f} MiB after")
print(f"server resident memory: at start {baseline / 2**20:.1f} MiB, before the NDJSON run "
      f"{before_stream / 2**20:.1f} MiB, after it {after_stream / 2**20:.1f} MiB, peak over all "
      f"runs {peak['now'] / 2**20:.1f} MiB, after {resident() / 2**20:.1f} MiB")
PY
