#!/usr/bin/env bash
# CPU time per request of the server and of wrk (docs/benchmarks.md, "HTTP
# service"): one release server on the bundled model, ROUNDS alternating
# rounds of `wrk -t2 -c64 -dDURATION` on GET /healthz and POST /v1/plan; the
# server's user+system time from /proc/<pid>/stat, wrk's from /usr/bin/time,
# each over the requests of the round. Needs wrk (apt-get install -y wrk).
#
#   scripts/cpu_per_request.sh                # ROUNDS=2 DURATION=5
set -euo pipefail
cd "$(dirname "$0")/.."

PORT=${PORT:-18342}
ROUNDS=${ROUNDS:-2}
DURATION=${DURATION:-5}
OUT=target/cpu-per-request
mkdir -p "$OUT"
export ORT_DYLIB_PATH=${ORT_DYLIB_PATH:-$PWD/.ort/libonnxruntime.so.1.31.1}
WRK=$(type -P wrk) || { echo "wrk not found: apt-get install -y wrk" >&2; exit 1; }
cargo build --release --bin pedplan

PLAN_BODY='{"start":{"x":-1.0},"goal":{"x":-2.0},"obstacle":{"x":-1.2,"y":0.0,"radius":1.0,"danger":0.8}}'
printf 'wrk.method = "POST"\nwrk.headers["Content-Type"] = "application/json"\nwrk.body = [==[%s]==]\n' \
    "$PLAN_BODY" > "$OUT/plan.lua"
URL=http://127.0.0.1:$PORT

target/release/pedplan serve --addr "127.0.0.1:$PORT" --models models 2>"$OUT/server.log" &
SERVER=$!
trap 'kill $SERVER 2>/dev/null || true' EXIT
for _ in $(seq 100); do curl -sf "$URL/healthz" >/dev/null && break; sleep 0.1; done
"$WRK" -t2 -c64 -d2s -s "$OUT/plan.lua" "$URL/v1/plan" >/dev/null
ticks() { awk '{print $14 + $15}' "/proc/$SERVER/stat"; }
hz=$(getconf CLK_TCK)

for round in $(seq "$ROUNDS"); do
    for what in healthz plan; do
        if [[ $what == plan ]]; then args=(-s "$OUT/plan.lua" "$URL/v1/plan"); else args=("$URL/healthz"); fi
        t0=$(ticks)
        /usr/bin/time -f "%U %S" -o "$OUT/wrk-time.txt" "$WRK" -t2 -c64 -d"${DURATION}s" "${args[@]}" > "$OUT/wrk.txt"
        t1=$(ticks)
        n=$(awk '/requests in/ {print $1}' "$OUT/wrk.txt")
        read -r wu ws < "$OUT/wrk-time.txt"
        awk -v r="$round" -v w="$what" -v n="$n" -v d="$DURATION" -v t="$((t1 - t0))" -v hz="$hz" -v wu="$wu" -v ws="$ws" \
            'BEGIN { printf "round %d %-7s %6.0f req/s  server %5.1f us/req  wrk %5.1f us/req\n", r, w, n / d, t / hz * 1e6 / n, (wu + ws) * 1e6 / n }'
    done
done
