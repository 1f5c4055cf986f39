#!/usr/bin/env bash
# User-space instructions per request of `pedplan serve` (docs/benchmarks.md,
# "HTTP service"), counted by callgrind: a release server under valgrind on
# the bundled model, instrumentation off while it starts and warms up (3 s of
# wrk), on for SECONDS of `wrk -t1 -c8`, then the whole program's count over
# the requests wrk made. Deterministic to about 1 %, where wall-clock figures
# on a shared host are not; it leaves out the kernel.
# Needs valgrind and wrk (Debian: apt-get install -y valgrind wrk).
#
#   scripts/callgrind_http.sh                 # /healthz and POST /v1/plan
#   SECONDS_ON=10 scripts/callgrind_http.sh plan
set -euo pipefail
cd "$(dirname "$0")/.."

PORT=${PORT:-18360}
SECONDS_ON=${SECONDS_ON:-5}
BIN=${BIN:-target/release/pedplan}
OUT=target/callgrind
mkdir -p "$OUT"
export ORT_DYLIB_PATH=${ORT_DYLIB_PATH:-$PWD/.ort/libonnxruntime.so.1.31.1}
for tool in valgrind callgrind_control callgrind_annotate wrk; do
    type -P "$tool" >/dev/null || { echo "$tool not found: apt-get install -y valgrind wrk" >&2; exit 1; }
done
cargo build --release --bin pedplan

PLAN_BODY='{"start":{"x":-1.0},"goal":{"x":-2.0},"obstacle":{"x":-1.2,"y":0.0,"radius":1.0,"danger":0.8}}'
printf 'wrk.method = "POST"\nwrk.headers["Content-Type"] = "application/json"\nwrk.body = [==[%s]==]\n' \
    "$PLAN_BODY" > "$OUT/plan.lua"

one() { # $1 = healthz | plan
    local what=$1 url args data pid n total
    url=http://127.0.0.1:$PORT
    if [[ $what == plan ]]; then args=(-s "$OUT/plan.lua" "$url/v1/plan"); else args=("$url/healthz"); fi
    data=$OUT/$what.callgrind.out
    valgrind --tool=callgrind --instr-atstart=no --callgrind-out-file="$data" \
        "$BIN" serve --addr "127.0.0.1:$PORT" --models models 2>"$OUT/$what.valgrind.log" &
    pid=$!
    for _ in $(seq 120); do curl -sf "$url/healthz" >/dev/null && break; sleep 0.5; done
    wrk -t1 -c8 -d3s "${args[@]}" >/dev/null
    callgrind_control -i on "$pid" >/dev/null 2>&1
    wrk -t1 -c8 -d"${SECONDS_ON}s" "${args[@]}" > "$OUT/$what.wrk.txt"
    callgrind_control -i off "$pid" >/dev/null 2>&1
    n=$(awk '/requests in/ {print $1}' "$OUT/$what.wrk.txt")
    kill -INT "$pid"; wait "$pid" 2>/dev/null || true
    total=$(callgrind_annotate "$data" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}')
    echo "$what: $n requests, $((total / n)) instructions per request ($data)"
}

for what in "${@:-healthz plan}"; do
    for w in $what; do one "$w"; done
done
