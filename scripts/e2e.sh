#!/usr/bin/env bash
# End-to-end checks against a live `pedplan serve` on loopback:
#   sdk           the SDK round trips against one server started with an access
#                 key (--api-keys-file): the Python SDK generated from
#                 openapi/openapi.json, installed in a throwaway venv, running
#                 scripts/sdk_roundtrip.py, then the TypeScript one (ts)
#   ts            the TypeScript client generated from openapi/openapi.json
#                 (clients/typescript/build.sh: npm ci, @hey-api/openapi-ts,
#                 tsc --strict) running clients/typescript/roundtrip.ts and the
#                 README's example.ts against a server started with an access key
#   schemathesis  every schemathesis check, fixed seed (printed)
#   soak          examples/soak.rs: mixed load, RSS, SIGTERM under load
#   jupedsim      examples/jupedsim/crowd.py on the same generated SDK: a crowd
#                 planned in one world-frame batch and walked in JuPedSim
#                 against JuPedSim's own routing (JUPEDSIM_AGENTS, default 30),
#                 then examples/jupedsim/cyclists.py: a crowd planned in space
#                 and time among crossing cyclists and a cart, against plans
#                 told only the static obstacles and JuPedSim's routing
#                 (JUPEDSIM_MOVING_AGENTS, default 30); both with --check unless
#                 JUPEDSIM_CHECK=0, on a server of their own whose request
#                 timeout is JUPEDSIM_REQUEST_TIMEOUT (default 5m: a batch of
#                 optimiser queries)
#   all           sdk, schemathesis, jupedsim, soak (the default)
# Usage: scripts/e2e.sh [sdk|ts|schemathesis|soak|jupedsim|all]
# Environment: PEDPLAN_BIN (default target/debug/pedplan), E2E_VENV (.venv-e2e),
# JUPEDSIM_VENV (.venv-jupedsim), JUPEDSIM_OUT (target/jupedsim),
# SCHEMATHESIS_SEED, SCHEMATHESIS_MAX_EXAMPLES, SOAK_SECONDS, SOAK_CONCURRENCY,
# OPENAPI_DOCUMENT (the TypeScript client only: another document to generate from).
# The models are models/ when its default.onnx loads, else a random-weights
# fixture model (examples/fixture_model.rs, seed 7) written to a temp folder.
# The server is always stopped.
set -euo pipefail
cd "$(dirname "$0")/.."

what="${1:-all}"
BIN="${PEDPLAN_BIN:-target/debug/pedplan}"
VENV="${E2E_VENV:-.venv-e2e}"
JVENV="${JUPEDSIM_VENV:-.venv-jupedsim}"
JUPEDSIM_AGENTS="${JUPEDSIM_AGENTS:-30}"
JUPEDSIM_MOVING_AGENTS="${JUPEDSIM_MOVING_AGENTS:-30}"
JUPEDSIM_REQUEST_TIMEOUT="${JUPEDSIM_REQUEST_TIMEOUT:-5m}"
JUPEDSIM_OUT="${JUPEDSIM_OUT:-target/jupedsim}"
SEED="${SCHEMATHESIS_SEED:-20261214}"
MAX_EXAMPLES="${SCHEMATHESIS_MAX_EXAMPLES:-100}"
SOAK_SECONDS="${SOAK_SECONDS:-45}"
SOAK_CONCURRENCY="${SOAK_CONCURRENCY:-16}"

tmp="$(mktemp -d)"
server_pid=""
cleanup() {
    if [[ -n "$server_pid" ]] && kill -0 "$server_pid" 2>/dev/null; then
        kill -TERM "$server_pid" 2>/dev/null || true
        wait "$server_pid" 2>/dev/null || true
    fi
    rm -rf "$tmp"
}
trap cleanup EXIT INT TERM

[[ -x "$BIN" ]] || { echo "e2e: $BIN is missing; build it first (make e2e does)" >&2; exit 1; }

# The bundled model when this build can load it (a model trained for another
# observation version is refused), else the fixture.
if [[ -f models/default.onnx ]] &&
    echo '{"start":{"x":0},"goal":{"x":0}}' | "$BIN" plan --models models >/dev/null 2>"$tmp/models-check.log"; then
    MODELS="models"
else
    [[ -f models/default.onnx ]] && echo "e2e: models/ does not load here ($(tail -1 "$tmp/models-check.log")); using the fixture model" >&2
    MODELS="$tmp/models"
    "${FIXTURE_BIN:-target/debug/examples/fixture_model}" "$MODELS" default 7
fi

start_server() {
    "$BIN" serve --addr 127.0.0.1:0 --models "$MODELS" --log-format json "$@" 2>"$tmp/server.log" &
    server_pid=$!
    for _ in $(seq 1 100); do
        port="$(grep -o '"addr":"127.0.0.1:[0-9]*"' "$tmp/server.log" 2>/dev/null | head -1 | grep -o '[0-9]*"$' | tr -d '"' || true)"
        if [[ -n "$port" ]]; then
            BASE="http://127.0.0.1:$port"
            echo "e2e: server pid $server_pid at $BASE (models: $MODELS)"
            return 0
        fi
        kill -0 "$server_pid" 2>/dev/null || break
        sleep 0.1
    done
    echo "e2e: the server did not start:" >&2
    cat "$tmp/server.log" >&2
    exit 1
}

stop_server() {
    kill -TERM "$server_pid"
    wait "$server_pid"
    server_pid=""
}

# The Python SDK generated from openapi/openapi.json into $tmp/sdk (once).
generate_sdk() {
    [[ -d "$tmp/sdk" ]] && return 0
    "$VENV/bin/openapi-python-client" generate --path openapi/openapi.json \
        --output-path "$tmp/sdk" --meta setup --config openapi/python-client.yaml 2>&1 | tee "$tmp/generate.log"
    if grep -qi "warning\|error\|unable to" "$tmp/generate.log"; then
        echo "e2e: openapi-python-client complained about openapi/openapi.json (see above)" >&2
        exit 1
    fi
}

run_sdk() {
    echo "== SDK round trip (openapi-python-client) =="
    generate_sdk
    python3 -m venv "$tmp/sdk-venv"
    "$tmp/sdk-venv/bin/pip" install --quiet "$tmp/sdk"
    "$tmp/sdk-venv/bin/python" scripts/sdk_roundtrip.py "$BASE" "$API_KEY"
    "$tmp/sdk-venv/bin/python" examples/python_client.py "$BASE" "$API_KEY" >"$tmp/example-py.log" || {
        cat "$tmp/example-py.log" >&2
        echo "e2e: examples/python_client.py (the README's snippet) failed" >&2
        exit 1
    }
    echo "ok  the README's examples/python_client.py runs"
    key_not_logged
}

# The TypeScript client generated from openapi/openapi.json and compiled by
# clients/typescript/build.sh, then its round trip and the README's example.
run_ts() {
    echo "== SDK round trip (TypeScript, @hey-api/openapi-ts) =="
    clients/typescript/build.sh
    node clients/typescript/dist/roundtrip.js "$BASE" "$API_KEY"
    node clients/typescript/dist/example.js "$BASE" "$API_KEY" >"$tmp/example-ts.log" || {
        cat "$tmp/example-ts.log" >&2
        echo "e2e: clients/typescript/example.ts (the README's snippet) failed" >&2
        exit 1
    }
    echo "ok  the README's example.ts runs"
    key_not_logged
}

key_not_logged() {
    if grep -qF "$API_KEY" "$tmp/server.log"; then
        echo "e2e: the access key appears in the server log" >&2
        exit 1
    fi
}

# The SDK round trip runs against a server that requires an access key.
API_KEY="e2e-$(od -An -N16 -tx1 /dev/urandom | tr -d ' \n')"
start_keyed_server() {
    printf '# e2e access key\n%s\n' "$API_KEY" >"$tmp/api-keys"
    start_server --api-keys-file "$tmp/api-keys"
}

run_jupedsim() {
    echo "== JuPedSim: $JUPEDSIM_AGENTS pedestrians planned by pedplan, against JuPedSim's routing =="
    [[ -x "$JVENV/bin/python" ]] || { echo "e2e: $JVENV is missing (make jupedsim-venv)" >&2; exit 1; }
    generate_sdk
    "$JVENV/bin/pip" install --quiet --force-reinstall --no-deps "$tmp/sdk"
    local check="--check"
    [[ "${JUPEDSIM_CHECK:-1}" == 0 ]] && check=""
    "$JVENV/bin/python" examples/jupedsim/crowd.py "$BASE" --agents "$JUPEDSIM_AGENTS" \
        --out "$JUPEDSIM_OUT" $check
    echo "== JuPedSim: $JUPEDSIM_MOVING_AGENTS pedestrians among cyclists and a cart, planned in space and time =="
    "$JVENV/bin/python" examples/jupedsim/cyclists.py "$BASE" --agents "$JUPEDSIM_MOVING_AGENTS" \
        --out "$JUPEDSIM_OUT/cyclists" $check
}

# The JuPedSim runs plan their crowds in one batch each, optimiser queries
# included, so their server may take longer than the default 30 s a request.
start_jupedsim_server() {
    start_server --request-timeout "$JUPEDSIM_REQUEST_TIMEOUT"
}

run_schemathesis() {
    echo "== schemathesis: all checks, seed $SEED, up to $MAX_EXAMPLES examples per operation =="
    "$VENV/bin/schemathesis" --config-file schemathesis.toml run "$BASE/openapi.json" \
        --checks all --max-examples "$MAX_EXAMPLES" --seed "$SEED" --workers 2 \
        --request-timeout 60 --no-color
}

run_soak() {
    echo "== soak: ${SOAK_SECONDS} s at concurrency $SOAK_CONCURRENCY =="
    "${SOAK_BIN:-target/debug/examples/soak}" --server "$BIN" --models "$MODELS" \
        --seconds "$SOAK_SECONDS" --concurrency "$SOAK_CONCURRENCY"
}

case "$what" in
    sdk)
        start_keyed_server
        run_sdk
        run_ts
        stop_server
        ;;
    ts)
        start_keyed_server
        run_ts
        stop_server
        ;;
    schemathesis)
        start_server
        run_schemathesis
        stop_server
        ;;
    jupedsim)
        start_jupedsim_server
        run_jupedsim
        stop_server
        ;;
    soak) run_soak ;;
    all)
        start_keyed_server
        run_sdk
        run_ts
        stop_server
        start_server
        run_schemathesis
        stop_server
        start_jupedsim_server
        run_jupedsim
        stop_server
        run_soak
        ;;
    *) echo "usage: $0 [sdk|ts|schemathesis|soak|jupedsim|all]" >&2; exit 2 ;;
esac
echo "e2e: $what passed"
