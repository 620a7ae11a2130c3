#!/usr/bin/env bash
# Soak, fault and overload run of `mixlogic serve` (release build, loopback only):
#
# 1. Records the answer of every request of the mix sent alone, to a separate server
#    (bench/soak_prepare.py), so that the soak starts cold.
# 2. Soak: DURATION at saturation (wrk, THREADS threads, CONNECTIONS connections) with valid
#    requests (every fixture, vehicle mass varied, a small cache so most are misses),
#    trajectory batches (2 % of requests, 50 points each, `?fields=matrix`) and
#    faulty ones (malformed, not JSON, wrong type, unknown field, rule, rank deficient,
#    oversize, wrong content type); bench/soak.lua compares every answer with the one its
#    request got alone. VmRSS is sampled every second.
#    Passes with zero 5xx, zero socket errors, zero mismatches, zero unexpected refusals
#    and RSS bounded (max <= RSS_BOUND_MB).
# 3. SIGTERM under load (bench/soak_sigterm.py): no accepted request lost, exit status 0.
# 4. Overload and slowloris (bench/soak_overload.py).
#
# Settings (environment): DURATION (60s), THREADS (2), CONNECTIONS (64), CACHE_MAX_BYTES
# (4 MiB), CACHE_MAX_ENTRIES (200), RSS_BOUND_MB (96), TIMEOUT_MS (request timeout for the
# overload server, 3000), MIXLOGIC_BIN (a binary to run instead of building this tree's
# release). Installs wrk (Debian package) when missing.
set -euo pipefail
cd "$(dirname "$0")/.."

DURATION="${DURATION:-60s}"
THREADS="${THREADS:-2}"
CONNECTIONS="${CONNECTIONS:-64}"
CACHE_MAX_BYTES="${CACHE_MAX_BYTES:-4194304}"
CACHE_MAX_ENTRIES="${CACHE_MAX_ENTRIES:-200}"
# With batches in the mix (each answer up to 160 kB, 64 connections) the server's resident
# memory levelled off between 57 and 77 MiB in runs on the 2-core machine over huge pages,
# 25 MiB without batches; over 4 KiB pages (the default since) it stays below that and
# rises slowly as the allocator's segments are touched: 37 MiB after 15 s, 45 MiB at 180 s.
RSS_BOUND_MB="${RSS_BOUND_MB:-96}"
TIMEOUT_MS="${TIMEOUT_MS:-3000}"
BODY_LIMIT=65536
export SOAK_DIR="target/soak"
mkdir -p "${SOAK_DIR}"
# The servers of this run append their logs here; the last step reports what they logged.
: >"${SOAK_DIR}/server.log"
FAILED=()

# shellcheck source=bench/wrk_common.sh
source bench/wrk_common.sh
ensure_wrk
BIN="${MIXLOGIC_BIN:-}"
if [ -z "${BIN}" ]; then
    echo "== cargo build --release --locked"
    cargo build --release --locked --quiet
    BIN="${CARGO_TARGET_DIR:-target}/release/mixlogic"
fi

free_port() {
    python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

SERVER=""
stop_server() {
    if [ -n "${SERVER}" ] && kill -0 "${SERVER}" 2>/dev/null; then
        kill -TERM "${SERVER}" 2>/dev/null || true
        wait "${SERVER}" 2>/dev/null || true
    fi
    SERVER=""
}
trap stop_server EXIT

# start_server PORT ARGS...: starts the server in the background (PID in SERVER), waits for
# /readyz.
start_server() {
    local port="$1"
    shift
    "${BIN}" serve --addr "127.0.0.1:${port}" --log-format json --log-level "${LOG_LEVEL:-warn}" \
        "$@" >>"${LOG_FILE:-${SOAK_DIR}/server.log}" 2>&1 &
    SERVER=$!
    for _ in $(seq 100); do
        if curl -fsS "http://127.0.0.1:${port}/readyz" >/dev/null 2>&1; then return 0; fi
        sleep 0.1
    done
    echo "!! the server did not become ready" >&2
    exit 1
}

rss_kb() { awk '/^VmRSS:/ { print $2 }' "/proc/$1/status" 2>/dev/null || true; }

echo "== 1. the answers of the mix, one request at a time (separate server)"
PORT="$(free_port)"
start_server "${PORT}" --body-limit-bytes "${BODY_LIMIT}"
python3 bench/soak_prepare.py "http://127.0.0.1:${PORT}" "${SOAK_DIR}" 150
stop_server

echo "== 2. soak: ${DURATION}, ${THREADS} threads, ${CONNECTIONS} connections"
PORT="$(free_port)"
start_server "${PORT}" --body-limit-bytes "${BODY_LIMIT}" \
    --cache-max-bytes "${CACHE_MAX_BYTES}" --cache-max-entries "${CACHE_MAX_ENTRIES}" \
    --max-concurrent-requests 4096
: >"${SOAK_DIR}/rss.txt"
(
    # One sample a second while the server lives, at most 10 minutes.
    for _ in $(seq 600); do
        value="$(rss_kb "${SERVER}")"
        [ -n "${value}" ] || break
        echo "${value}" >>"${SOAK_DIR}/rss.txt"
        sleep 1
    done
) &
SAMPLER=$!
wrk -t"${THREADS}" -c"${CONNECTIONS}" -d"${DURATION}" --timeout 5s -s bench/soak.lua \
    "http://127.0.0.1:${PORT}/v1/mixing" | tee "${SOAK_DIR}/wrk.txt"
curl -fsS "http://127.0.0.1:${PORT}/metrics" \
    | grep -E '^mixlogic_(cache_(hits|misses|evictions)_total|cache_(entries|bytes)|computations_total) ' \
    | tee "${SOAK_DIR}/metrics.txt" || true
stop_server
wait "${SAMPLER}" 2>/dev/null || true
read -r RSS_FIRST RSS_MAX RSS_LAST SAMPLES < <(awk '
    NR == 1 { first = $1 } { if ($1 > max) max = $1; last = $1 }
    END { printf "%d %d %d %d\n", first, max, last, NR }' "${SOAK_DIR}/rss.txt")
# The first sample is taken at start; the bound is on the whole run.
printf 'SOAK rss_kb first=%s max=%s last=%s samples=%s (bound %s MB)\n' \
    "${RSS_FIRST}" "${RSS_MAX}" "${RSS_LAST}" "${SAMPLES}" "${RSS_BOUND_MB}"
if [ "${RSS_MAX}" -gt $((RSS_BOUND_MB * 1024)) ]; then FAILED+=("rss"); fi
grep -q 'socket_errors connect=0 read=0 write=0 timeout=0 ' "${SOAK_DIR}/wrk.txt" || FAILED+=("socket-errors")
grep -q 'valid_mismatched=0 refusals_matched=[0-9]* refusals_unexpected=0 5xx=0$' "${SOAK_DIR}/wrk.txt" \
    || FAILED+=("answers")

echo "== 3. SIGTERM under load"
# Logged at info, so that the server's own count of the answers it finished can be set
# against the client's count of the answers it received.
PORT="$(free_port)"
: >"${SOAK_DIR}/sigterm.log"
LOG_LEVEL=info LOG_FILE="${SOAK_DIR}/sigterm.log" start_server "${PORT}" \
    --cache-max-bytes "${CACHE_MAX_BYTES}" --max-concurrent-requests 4096
python3 bench/soak_sigterm.py 127.0.0.1 "${PORT}" "${SERVER}" 32 3 | tee "${SOAK_DIR}/sigterm.txt" \
    || FAILED+=("sigterm-lost")
STATUS=0
wait "${SERVER}" || STATUS=$?
SERVER=""
SERVED="$(grep '"finished processing request"' "${SOAK_DIR}/sigterm.log" | grep -c '"uri":"/v1/mixing"' || true)"
ANSWERED="$(grep -o 'answered=[0-9]*' "${SOAK_DIR}/sigterm.txt" | cut -d= -f2)"
echo "SIGTERM: the server exited with status ${STATUS}; it finished ${SERVED} POST /v1/mixing" \
    "answers, the client received ${ANSWERED}"
[ "${STATUS}" = 0 ] || FAILED+=("sigterm-exit")
[ "${SERVED}" = "${ANSWERED}" ] || FAILED+=("sigterm-served-not-received")

echo "== 4. overload and slowloris"
PORT="$(free_port)"
start_server "${PORT}" --max-concurrent-requests 64 --request-timeout-ms "${TIMEOUT_MS}"
python3 bench/soak_overload.py 127.0.0.1 "${PORT}" 64 "$(awk "BEGIN { print ${TIMEOUT_MS} / 1000 }")" \
    || FAILED+=("overload")
stop_server

if [ -s "${SOAK_DIR}/server.log" ]; then
    echo "== server warnings and errors (${SOAK_DIR}/server.log)"
    sed -E 's/"timestamp":"[^"]*",//; s/"latency":"[^"]*"//; s/"request_id":"[^"]*"//' \
        "${SOAK_DIR}/server.log" | cut -c1-250 | sort | uniq -c | sort -rn | head -5
fi
if [ "${#FAILED[@]}" -gt 0 ]; then
    echo "!! soak FAILED: ${FAILED[*]}"
    exit 1
fi
echo "== soak passed"
