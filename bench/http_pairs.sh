#!/usr/bin/env bash
# Two builds of `mixlogic serve` against each other under the same load, interleaved: both
# servers run at once on loopback (one loaded at a time), and short wrk bursts alternate
# between them, ROUNDS times: A then B in odd rounds, B then A in even ones, so that a steady
# drift within a pair favours neither build. The machine's speed drifts by tens of percent
# within minutes; a drift then falls on both sides of a pair alike, and the median of the
# per-pair ratios B/A says which build is faster far more steadily than runs minutes apart.
#
#   bench/http_pairs.sh OLD_BINARY NEW_BINARY
#
# Settings (environment): KIND (`hit`, `miss` or `miss-fields`; default hit), ROUNDS (20),
# BURST (wrk duration of one burst, 2s), CONNECTIONS (16), THREADS (2), PORT_A (18911),
# PORT_B (18912). Prints every pair, then the median rate of each build and the median
# ratio. Installs wrk (Debian package) when missing.
set -euo pipefail
cd "$(dirname "$0")/.."

A="${1:?usage: bench/http_pairs.sh OLD_BINARY NEW_BINARY}"
B="${2:?usage: bench/http_pairs.sh OLD_BINARY NEW_BINARY}"
KIND="${KIND:-hit}"
ROUNDS="${ROUNDS:-20}"
BURST="${BURST:-2s}"
CONNECTIONS="${CONNECTIONS:-16}"
THREADS="${THREADS:-2}"
PORT_A="${PORT_A:-18911}"
PORT_B="${PORT_B:-18912}"

# shellcheck source=bench/wrk_common.sh
source bench/wrk_common.sh
ensure_wrk
wrk_kind "${KIND}"

"${A}" serve --addr "127.0.0.1:${PORT_A}" --log-level warn --max-concurrent-requests 4096 &
SERVER_A=$!
"${B}" serve --addr "127.0.0.1:${PORT_B}" --log-level warn --max-concurrent-requests 4096 &
SERVER_B=$!
trap 'kill "${SERVER_A}" "${SERVER_B}" 2>/dev/null || true' EXIT
for port in "${PORT_A}" "${PORT_B}"; do
    for _ in $(seq 100); do
        if curl -fsS "http://127.0.0.1:${port}/readyz" >/dev/null 2>&1; then break; fi
        sleep 0.1
    done
    if ! curl -fsS "http://127.0.0.1:${port}/readyz" >/dev/null; then
        echo "the server on port ${port} never became ready" >&2
        exit 1
    fi
done

# Requests per second of one burst at PORT.
burst() {
    MIXLOGIC_BENCH_PATH="${path}" wrk -t"${THREADS}" -c"${CONNECTIONS}" -d"${BURST}" \
        -s "${script}" "http://127.0.0.1:$1${path}" | awk '/Requests\/sec/ { print $2 }'
}

# A first burst of each, not counted: the hit's cache entry and remembered body, the
# allocators' pages.
burst "${PORT_A}" >/dev/null
burst "${PORT_B}" >/dev/null
pairs=""
for round in $(seq "${ROUNDS}"); do
    if [ $((round % 2)) -eq 1 ]; then
        a=$(burst "${PORT_A}")
        b=$(burst "${PORT_B}")
    else
        b=$(burst "${PORT_B}")
        a=$(burst "${PORT_A}")
    fi
    echo "pair ${round}: A ${a} req/s, B ${b} req/s"
    pairs="${pairs}${a} ${b}\n"
done
printf "%b" "${pairs}" | python3 -c '
import statistics, sys
rows = [tuple(map(float, line.split())) for line in sys.stdin if line.strip()]
a = statistics.median(r[0] for r in rows)
b = statistics.median(r[1] for r in rows)
ratio = statistics.median(r[1] / r[0] for r in rows)
print(f"'"${KIND}"': A median {a:,.0f} req/s, B median {b:,.0f} req/s, "
      f"median ratio B/A {ratio:.3f} over {len(rows)} pairs")
'
