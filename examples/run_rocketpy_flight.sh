#!/usr/bin/env bash
# Runs examples/rocketpy_flight.py against the real server: installs RocketPy in a virtualenv
# under target/, starts `mixlogic serve` (MIXLOGIC_BIN if set, else the debug binary of
# CARGO_TARGET_DIR, built first) on a loopback port, flies the example and stops the server.
# Writes the plot to $1 (default target/rocketpy_flight_authority.png).
set -euo pipefail
cd "$(dirname "$0")/.."
plot="${1:-target/rocketpy_flight_authority.png}"
target="${CARGO_TARGET_DIR:-target}"
port="${MIXLOGIC_EXAMPLE_PORT:-18291}"
venv="target/venv-rocketpy"
mkdir -p target "$(dirname "$plot")"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check -r examples/requirements.txt
binary="${MIXLOGIC_BIN:-}"
if [ -z "$binary" ]; then
    cargo build --locked --quiet --bin mixlogic
    binary="$target/debug/mixlogic"
fi
"$binary" serve --addr "127.0.0.1:$port" --log-level warn &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true' EXIT
"$venv/bin/python" - "$port" <<'PY'
import sys, time, urllib.request
for _ in range(100):
    try:
        urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/readyz", timeout=1)
        break
    except OSError:
        time.sleep(0.1)
else:
    sys.exit("mixlogic did not come up")
PY
"$venv/bin/python" examples/rocketpy_flight.py --url "http://127.0.0.1:$port" --plot "$plot"
