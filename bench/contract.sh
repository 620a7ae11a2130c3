#!/usr/bin/env bash
# Contract test: schemathesis (from PyPI, in a venv under target/) against the spec the
# running service serves at /openapi.json, every check (schemathesis 4's default: no
# `--checks all`, which would override the per-operation settings of
# bench/schemathesis.toml), a bounded number of examples per operation. Passes with no
# failure: no 5xx, no response that breaks the spec. Settings of the checks:
# bench/schemathesis.toml.
#
# Settings (environment): MAX_EXAMPLES (50), SEED (1), WORKERS (1), SCHEMATHESIS_VERSION
# (empty: the newest 4.x). Loopback only.
set -euo pipefail
cd "$(dirname "$0")/.."

MAX_EXAMPLES="${MAX_EXAMPLES:-50}"
# One worker: with two, schemathesis 4.32.5 on CPython 3.11.7 compiles its generators in two
# threads at once and stops some operations with "AST constructor recursion depth mismatch"
# (a CPython fault in concurrent compile(), no finding about the service).
WORKERS="${WORKERS:-1}"
SEED="${SEED:-1}"
VENV=target/contract-venv
REPORT=target/contract
mkdir -p "${REPORT}"

if [ ! -x "${VENV}/bin/schemathesis" ]; then
    echo "== installing schemathesis into ${VENV}"
    python3 -m venv "${VENV}"
    "${VENV}/bin/pip" install -q "schemathesis${SCHEMATHESIS_VERSION:+==${SCHEMATHESIS_VERSION}}"
    "${VENV}/bin/schemathesis" --version | grep -q 'version 4\.' \
        || { echo "!! expected schemathesis 4.x" >&2; exit 1; }
fi
"${VENV}/bin/schemathesis" --version

echo "== cargo build --release --locked"
cargo build --release --locked --quiet
PORT="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
"${CARGO_TARGET_DIR:-target}"/release/mixlogic serve --addr "127.0.0.1:${PORT}" --log-format json --log-level warn \
    >"${REPORT}/server.log" 2>&1 &
SERVER=$!
trap 'kill -TERM "${SERVER}" 2>/dev/null; wait "${SERVER}" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
    if curl -fsS "http://127.0.0.1:${PORT}/readyz" >/dev/null 2>&1; then break; fi
    sleep 0.1
done

echo "== schemathesis run: all checks, ${MAX_EXAMPLES} examples per operation, seed ${SEED}"
STATUS=0
"${VENV}/bin/schemathesis" --config-file bench/schemathesis.toml \
    run "http://127.0.0.1:${PORT}/openapi.json" \
    --max-examples "${MAX_EXAMPLES}" \
    --seed "${SEED}" \
    --workers "${WORKERS}" \
    --request-timeout 10 \
    --generation-database none \
    --no-color \
    --report junit --report-dir "${REPORT}" || STATUS=$?
if grep -q '"level":"ERROR"' "${REPORT}/server.log"; then
    echo "!! the server logged errors:" >&2
    grep '"level":"ERROR"' "${REPORT}/server.log" | head -5 >&2
    STATUS=1
fi
exit "${STATUS}"
