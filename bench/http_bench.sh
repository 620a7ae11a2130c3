#!/usr/bin/env bash
# HTTP benchmark of `POST /v1/mixing` with the multi_boost_6dof fixture, on this machine:
# builds in release, starts `mixlogic serve` on a loopback port, and drives it with wrk at
# 16 connections, (a) every request a different flight condition (cache misses), (b) the
# same with `?fields=matrix` (misses answering Kmix alone) and (c) the same request (cache
# hits). Prints each run, with the server's CPU time per request (user + system, from
# /proc), and the medians of RUNS runs. The kinds run in one server process, one after the
# other: misses fill its cache before the hits run; KINDS=hit measures hits in a fresh one.
#
# Settings (environment): PORT (default 18181), RUNS (3), DURATION (10s), THREADS (wrk
# threads, 2), CONNECTIONS (16), KINDS ("miss miss-fields hit"), MIXLOGIC_BIN (a binary to
# run instead of building this tree's release, e.g. an older build to compare with).
# Installs wrk (Debian package) when missing.
# Targets on the 2-core machine: >= 15,000 req/s on misses, >= 25,000 with fields=matrix,
# >= 40,000 on hits, p99 < 5 ms.
set -euo pipefail
cd "$(dirname "$0")/.."

PORT="${PORT:-18181}"
RUNS="${RUNS:-3}"
DURATION="${DURATION:-10s}"
THREADS="${THREADS:-2}"
CONNECTIONS="${CONNECTIONS:-16}"
ADDR="127.0.0.1:${PORT}"

# shellcheck source=bench/wrk_common.sh
source bench/wrk_common.sh
ensure_wrk

KINDS="${KINDS:-miss miss-fields hit}"
BIN="${MIXLOGIC_BIN:-}"
if [ -z "${BIN}" ]; then
    echo "== cargo build --release"
    cargo build --release --locked --quiet
    BIN="${CARGO_TARGET_DIR:-target}/release/mixlogic"
fi

echo "== starting ${BIN} serve on ${ADDR}"
"${BIN}" serve --addr "${ADDR}" --log-format json --log-level warn \
    --max-concurrent-requests 4096 &
SERVER=$!
trap 'kill "${SERVER}" 2>/dev/null; wait "${SERVER}" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
    if curl -fsS "http://${ADDR}/readyz" >/dev/null 2>&1; then break; fi
    sleep 0.1
done
curl -fsS "http://${ADDR}/readyz" >/dev/null

# The server's CPU time so far, in clock ticks.
server_ticks() { awk '{ print $14 + $15 }' "/proc/${SERVER}/stat"; }

# Prints "<requests/s> <p99 ms> <non-2xx> <server CPU µs per request>" of one wrk run of KIND.
run_wrk() {
    local kind="$1" script path output before after
    wrk_kind "${kind}"
    before="$(server_ticks)"
    output="$(MIXLOGIC_BENCH_PATH="${path}" wrk -t"${THREADS}" -c"${CONNECTIONS}" \
        -d"${DURATION}" --latency -s "${script}" "http://${ADDR}/v1/mixing")"
    after="$(server_ticks)"
    echo "${output}" >&2
    awk -v ticks="$((after - before))" -v hz="$(getconf CLK_TCK)" '
        /Requests\/sec:/ { rps = $2 }
        /^ +99%/ {
            v = $2
            if (v ~ /us$/) { sub(/us$/, "", v); p99 = v / 1000 }
            else if (v ~ /ms$/) { sub(/ms$/, "", v); p99 = v }
            else if (v ~ /s$/) { sub(/s$/, "", v); p99 = v * 1000 }
        }
        /Non-2xx or 3xx responses:/ { bad = $NF }
        / requests in / { requests = $1 }
        END { printf "%s %s %d %.1f\n", rps, p99, bad, ticks / hz / requests * 1e6 }
    ' <<<"${output}"
}

median() { sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }

declare -A RPS P99 CPU
for kind in ${KINDS}; do
    rps_list=() p99_list=() cpu_list=()
    for run in $(seq "${RUNS}"); do
        echo "== ${kind} run ${run}/${RUNS}"
        read -r rps p99 bad cpu < <(run_wrk "${kind}")
        if [ "${bad}" != "0" ]; then
            echo "!! ${bad} responses were not 2xx" >&2
            exit 1
        fi
        echo "   ${rps} req/s, p99 ${p99} ms, server CPU ${cpu} µs/request"
        rps_list+=("${rps}") p99_list+=("${p99}") cpu_list+=("${cpu}")
    done
    RPS[$kind]="$(printf '%s\n' "${rps_list[@]}" | median)"
    P99[$kind]="$(printf '%s\n' "${p99_list[@]}" | median)"
    CPU[$kind]="$(printf '%s\n' "${cpu_list[@]}" | median)"
done

echo "== medians of ${RUNS} runs (${CONNECTIONS} connections, ${THREADS} wrk threads, ${DURATION})"
for kind in ${KINDS}; do
    printf '%-12s %s req/s, p99 %s ms, server CPU %s µs/request\n' "${kind}:" "${RPS[$kind]}" \
        "${P99[$kind]}" "${CPU[$kind]}"
done
curl -fsS "http://${ADDR}/metrics" | grep -E '^mixlogic_(cache|computations)' || true
