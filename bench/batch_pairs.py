"""Two builds against each other on trajectory batches, interleaved.

    python3 bench/batch_pairs.py OLD_BINARY NEW_BINARY [PAIRS]

Both builds serve at once on loopback (one loaded at a time). PAIRS times (default 16), a
cold 10,000-point batch (`trajectory_batch.py`) goes to each, the order alternating from
pair to pair, first with `?fields=matrix`, then as the full document. Every batch is new
to both servers. The machine's speed drifts by tens of percent within minutes; a drift then
falls on both sides of a pair alike. Prints the median time of each build and the median
ratio NEW/OLD of the pairs.
"""
import json, os, socket, statistics, subprocess, sys

os.chdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, "bench")
from trajectory_batch import post_batch, trajectory, wait_ready  # noqa: E402

POINTS = 10_000


def free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def main():
    old, new = sys.argv[1], sys.argv[2]
    pairs = int(sys.argv[3]) if len(sys.argv) > 3 else 16
    ports = [free_port(), free_port()]
    servers = [subprocess.Popen([binary, "serve", "--addr", f"127.0.0.1:{port}",
                                 "--log-level", "warn"])
               for binary, port in zip((old, new), ports)]
    try:
        for port in ports:
            wait_ready(port)
        offset = 0.0
        for query in ("?fields=matrix", ""):
            times = []
            for k in range(pairs):
                offset += 1000.0
                payload = json.dumps(trajectory(POINTS, offset)).encode()
                if k % 2 == 0:
                    a = post_batch(ports[0], payload, query)
                    b = post_batch(ports[1], payload, query)
                else:
                    b = post_batch(ports[1], payload, query)
                    a = post_batch(ports[0], payload, query)
                times.append((a, b))
            print(f"{POINTS:,} points, {query or 'full document'}: "
                  f"OLD median {statistics.median(a for a, _ in times):.3f} s, "
                  f"NEW median {statistics.median(b for _, b in times):.3f} s, "
                  f"median ratio NEW/OLD {statistics.median(b / a for a, b in times):.3f} "
                  f"over {pairs} pairs")
    finally:
        for server in servers:
            server.terminate()
            server.wait()


if __name__ == "__main__":
    main()
