#!/usr/bin/env bash
# The clients teams generate from the committed spec, generated here with pinned generators
# and run against the real server: openapi-python-client (Python) and openapi-typescript
# with openapi-fetch, compiled by tsc --strict (TypeScript). Each smoke script calls every
# operation in every representation and reads each answer as its declared type; a spec
# change that breaks a generated client fails here.
#
# Needs the debug binary (`cargo test` or `cargo build` first), python3 and npm; installs
# the generators from PyPI and npm into target/clients.
set -euo pipefail
cd "$(dirname "$0")/../.."

OPENAPI_PYTHON_CLIENT_VERSION=0.29.1
BINARY="${CARGO_TARGET_DIR:-target}/debug/mixlogic"
OUT=target/clients
rm -rf "${OUT}/python" "${OUT}/typescript/src" "${OUT}/typescript/out"
mkdir -p "${OUT}/typescript/src"

echo "== Python client (openapi-python-client ${OPENAPI_PYTHON_CLIENT_VERSION})"
[ -x "${OUT}/venv/bin/pip" ] || python3 -m venv "${OUT}/venv"
"${OUT}/venv/bin/pip" install -q --disable-pip-version-check \
    "openapi-python-client==${OPENAPI_PYTHON_CLIENT_VERSION}"
"${OUT}/venv/bin/openapi-python-client" generate --path openapi/openapi.json \
    --output-path "${OUT}/python" --config tests/clients/openapi-python-client.yaml \
    --fail-on-warning
"${OUT}/venv/bin/pip" install -q --disable-pip-version-check --force-reinstall --no-deps "${OUT}/python"
"${OUT}/venv/bin/pip" install -q --disable-pip-version-check "${OUT}/python"

echo "== TypeScript client (versions in tests/clients/package.json)"
cp tests/clients/package.json tests/clients/tsconfig.json "${OUT}/typescript/"
(cd "${OUT}/typescript" && npm install --no-audit --no-fund --silent)
"${OUT}/typescript/node_modules/.bin/openapi-typescript" openapi/openapi.json \
    -o "${OUT}/typescript/src/schema.d.ts" --silent
cp tests/clients/typescript_smoke.ts "${OUT}/typescript/src/"
"${OUT}/typescript/node_modules/.bin/tsc" -p "${OUT}/typescript/tsconfig.json"

PORT="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
"${BINARY}" serve --addr "127.0.0.1:${PORT}" --log-level warn >"${OUT}/server.log" 2>&1 &
SERVER=$!
trap 'kill -TERM "${SERVER}" 2>/dev/null; wait "${SERVER}" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
    if python3 -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:${PORT}/readyz')" 2>/dev/null; then
        break
    fi
    sleep 0.1
done

echo "== smoke: Python"
"${OUT}/venv/bin/python" tests/clients/python_smoke.py "http://127.0.0.1:${PORT}"
echo "== smoke: TypeScript"
node "${OUT}/typescript/out/typescript_smoke.js" "http://127.0.0.1:${PORT}" "$(pwd)"
