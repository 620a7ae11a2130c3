"""The first batches of fresh processes: each round starts a server of each build given, posts
two cold 10,000-point batches (full document) and then one with `?fields=matrix` to it, and
stops it; the builds' order alternates between rounds. Prints each process's batches (wall
time, the server's user and system CPU, its minor page faults, read from /proc) and the
medians per build.

    python3 bench/fresh_batches.py BUILD [OTHER_BUILD] [ROUNDS]   # ROUNDS: 8

A build is a binary, or a binary after `VARIABLE=value` words that set its environment:
`python3 bench/fresh_batches.py target/release/mixlogic "MIMALLOC_ALLOW_THP=1
target/release/mixlogic"` sets one build's allocator against itself with huge pages.

The batch body is trajectory_batch.py's, as in batch_bench.sh, each batch with flight
conditions of its own. A fresh process's first batch pays for memory the process has never
had (the cache's entries, the written chunks): this is where that shows. Run one round
after the machine has been idle (`sleep 25; python3 bench/fresh_batches.py BUILD 1`) to see
what the first touch of memory that the host took back costs (README, Configuration).
"""
import json
import os
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
os.chdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from trajectory_batch import post_batch, trajectory, wait_ready  # noqa: E402

TICKS = os.sysconf("SC_CLK_TCK")
# The query of each batch a process is sent, in order.
QUERIES = ("", "", "?fields=matrix")


def usage():
    """The usage line, on standard error, and exit status 2."""
    print(__doc__.split("\n\n")[1], file=sys.stderr)
    sys.exit(2)


def build_of(argument):
    """(binary, environment settings) of a build argument."""
    words = argument.split()
    settings = dict(word.split("=", 1) for word in words[:-1] if "=" in word)
    if not words or len(settings) != len(words) - 1:
        usage()
    return os.path.abspath(words[-1]), settings


def counters(pid):
    """Minor faults, user and system CPU seconds of process `pid` so far."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return int(fields[7]), int(fields[11]) / TICKS, int(fields[12]) / TICKS


def one_process(build, port, offset):
    """The batches of one fresh server process: (wall, user, system, faults) each."""
    binary, settings = build
    server = subprocess.Popen([binary, "serve", "--addr", f"127.0.0.1:{port}",
                               "--log-level", "warn"], env={**os.environ, **settings})
    try:
        wait_ready(port)
        batches = []
        for index, query in enumerate(QUERIES):
            body = json.dumps(trajectory(10_000, offset + 1000.0 * index)).encode()
            faults, user, system = counters(server.pid)
            wall = post_batch(port, body, query)
            faults_after, user_after, system_after = counters(server.pid)
            batches.append((wall, user_after - user, system_after - system,
                            faults_after - faults))
        return batches
    finally:
        server.terminate()
        server.wait()


def main():
    arguments = sys.argv[1:]
    rounds = 8
    if arguments and arguments[-1].isdigit():
        rounds = int(arguments.pop())
    if not 1 <= len(arguments) <= 2:
        usage()
    builds = [build_of(argument) for argument in arguments]
    runs = {argument: [] for argument in arguments}
    port = 18990
    for round_index in range(rounds):
        order = arguments if round_index % 2 == 0 else arguments[::-1]
        for argument in order:
            port += 1
            offset = 7000.0 * (round_index * 2 + order.index(argument))
            batches = one_process(builds[arguments.index(argument)], port, offset)
            runs[argument].append(batches)
            print(f"round {round_index + 1} {argument}: " + " | ".join(
                f"wall {wall:.3f} s, user {user:.2f} s, sys {system:.2f} s, faults {faults}"
                for wall, user, system, faults in batches), flush=True)
    for argument, processes in runs.items():
        first, second, selected = ([process[k] for process in processes] for k in range(3))
        print(f"{argument}: first batch median {statistics.median(b[0] for b in first):.3f} s "
              f"(system CPU {statistics.median(b[2] for b in first):.2f} s), second "
              f"{statistics.median(b[0] for b in second):.3f} s, then fields=matrix "
              f"{statistics.median(b[0] for b in selected):.3f} s, over {len(processes)} "
              f"processes")


if __name__ == "__main__":
    main()
