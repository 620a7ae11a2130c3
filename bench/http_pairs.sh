#!/usr/bin/env bash
# Two builds of `mixlogic serve` against each other under the same load, interleaved: both
# servers run at once on loopback (one loaded at a time), and short wrk bursts alternate
# between them, ROUNDS times: A then B in odd rounds, B then A in even ones, so that a steady
# drift within a pair favours neither build. The machine's speed drifts by tens of percent
# within minutes; a drift then falls on both sides of a pair alike, and the median of the
# per-pair ratios B/A says which build is faster far more steadily than runs minutes apart.
# Halfway through, both servers are started again with their places (start order and
# port) swapped, so that whatever one place gains falls on both builds alike; each half's
# median ratio is printed too, and their gap shows how far one run can be trusted.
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

# Starts build $1 on port $2, then build $3 on port $4, and waits until both are ready.
start_servers() {
    "$1" serve --addr "127.0.0.1:$2" --log-level warn --max-concurrent-requests 4096 &
    FIRST=$!
    "$3" serve --addr "127.0.0.1:$4" --log-level warn --max-concurrent-requests 4096 &
    SECOND=$!
    for port in "$2" "$4"; do
        for _ in $(seq 100); do
            if curl -fsS "http://127.0.0.1:${port}/readyz" >/dev/null 2>&1; then break; fi
            sleep 0.1
        done
        if ! curl -fsS "http://127.0.0.1:${port}/readyz" >/dev/null; then
            echo "the server on port ${port} never became ready" >&2
            exit 1
        fi
    done
}

stop_servers() {
    kill "${FIRST}" "${SECOND}" 2>/dev/null || true
    wait "${FIRST}" "${SECOND}" 2>/dev/null || true
}
trap stop_servers EXIT

# Requests per second of one burst at PORT.
burst() {
    MIXLOGIC_BENCH_PATH="${path}" wrk -t"${THREADS}" -c"${CONNECTIONS}" -d"${BURST}" \
        -s "${script}" "http://127.0.0.1:$1${path}" | awk '/Requests\/sec/ { print $2 }'
}

# Runs rounds $3..$4 with A on port $1 and B on port $2; appends "a b half" lines to pairs.
pairs=""
run_rounds() {
    local port_a="$1" port_b="$2" half="$5" round a b
    # A first burst of each, not counted: the hit's cache entry and remembered body, the
    # allocators' pages.
    burst "${port_a}" >/dev/null
    burst "${port_b}" >/dev/null
    for round in $(seq "$3" "$4"); do
        if [ $((round % 2)) -eq 1 ]; then
            a=$(burst "${port_a}")
            b=$(burst "${port_b}")
        else
            b=$(burst "${port_b}")
            a=$(burst "${port_a}")
        fi
        echo "pair ${round} (${half}): A ${a} req/s, B ${b} req/s"
        pairs="${pairs}${a} ${b} ${half}\n"
    done
}

HALF=$((ROUNDS / 2))
start_servers "${A}" "${PORT_A}" "${B}" "${PORT_B}"
run_rounds "${PORT_A}" "${PORT_B}" 1 "${HALF}" "A-first"
stop_servers
start_servers "${B}" "${PORT_A}" "${A}" "${PORT_B}"
run_rounds "${PORT_B}" "${PORT_A}" $((HALF + 1)) "${ROUNDS}" "B-first"
stop_servers

printf "%b" "${pairs}" | python3 -c '
import statistics, sys
rows = [line.split() for line in sys.stdin if line.strip()]
def summary(rows):
    a = statistics.median(float(r[0]) for r in rows)
    b = statistics.median(float(r[1]) for r in rows)
    ratio = statistics.median(float(r[1]) / float(r[0]) for r in rows)
    return f"A median {a:,.0f} req/s, B median {b:,.0f} req/s, median ratio B/A {ratio:.3f} over {len(rows)} pairs"
for half in ("A-first", "B-first"):
    print(f"  {half}: " + summary([r for r in rows if r[2] == half]))
print("'"${KIND}"': " + summary(rows))
'
