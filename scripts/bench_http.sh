#!/usr/bin/env bash
# HTTP service benchmarks (docs/benchmarks.md, section "HTTP service"), on
# loopback against a release build, with wrk (Debian: apt-get install -y wrk):
#   1. GET /healthz and POST /v1/plan (policy, default personality, no SFM),
#      64 connections, keep-alive, same server, in ROUNDS alternating rounds
#      (healthz, plan, healthz, plan, ...): the results are the rounds'
#      medians, with every round's figures beside them, so that a host whose
#      speed drifts during the run weighs on both sides of the ratio alike;
#   2. POST /v1/plan/batch with 1 000 policy queries, one connection:
#      server-side time from the server's own http_request_duration_seconds;
#   3. resident memory (VmRSS) every 5 s over a 60 s POST /v1/plan load run
#      on a fresh server, after 5 s of the same load.
# Uses models/default.onnx when present, else a random-weights fixture model.
#
#   scripts/bench_http.sh            # results in target/bench-http/results.md
#   DURATION=10 LONG=60 ROUNDS=3 PORT=18181 scripts/bench_http.sh
#   SERVER_CPUS=0 WRK_CPUS=1 scripts/bench_http.sh   # each pinned to its own core (taskset)
set -euo pipefail
cd "$(dirname "$0")/.."

PORT=${PORT:-18181}
DURATION=${DURATION:-10}   # seconds per throughput run
ROUNDS=${ROUNDS:-3}        # alternating healthz/plan rounds
LONG=${LONG:-60}           # seconds of the memory run
CONNS=${CONNS:-64}
THREADS=${THREADS:-2}
OUT=target/bench-http
BIN=target/release/pedplan
ADDR=127.0.0.1:$PORT
# Optional CPU pinning (taskset -c lists): the server and wrk on cores of
# their own, so that the load generator does not steal the server's core.
SERVER_CPUS=${SERVER_CPUS:-}
WRK_CPUS=${WRK_CPUS:-}
SERVER_PIN=(); [[ -n "$SERVER_CPUS" ]] && SERVER_PIN=(taskset -c "$SERVER_CPUS")
WRK_PIN=(); [[ -n "$WRK_CPUS" ]] && WRK_PIN=(taskset -c "$WRK_CPUS")
WRK_BIN=$(type -P wrk || true)
wrk() { "${WRK_PIN[@]}" "$WRK_BIN" "$@"; }
mkdir -p "$OUT"
export ORT_DYLIB_PATH=${ORT_DYLIB_PATH:-$PWD/.ort/libonnxruntime.so.1.31.1}

[[ -n "$WRK_BIN" ]] || { echo "wrk not found: apt-get install -y wrk" >&2; exit 1; }
cargo build --release --bin pedplan --example fixture_model

if [[ -f models/default.onnx ]]; then
    MODELS=models
    MODEL_NOTE="trained model models/default.onnx"
else
    MODELS=$OUT/models
    rm -rf "$MODELS"
    target/release/examples/fixture_model "$MODELS" default 7 128,128
    MODEL_NOTE="random-weights fixture model of the trained shape (no models/default.onnx; examples/fixture_model, seed 7, hidden 128,128)"
fi

# Request bodies.
PLAN_BODY='{"start":{"x":-1.0},"goal":{"x":-2.0},"obstacle":{"x":-1.2,"y":0.0,"radius":1.0,"danger":0.8}}'
python3 - "$OUT/batch.json" <<'PY'
import json, sys
qs = []
for i in range(1000):
    t = i / 999
    qs.append({"start": {"x": -4 + 8 * t}, "goal": {"x": 3 - 6 * t},
               "obstacle": {"x": 2 - 4 * t, "y": -2 + 4 * t, "radius": 0.5 + t, "danger": t}})
json.dump({"queries": qs}, open(sys.argv[1], "w"))
PY
lua_post() { # $1 = body file or literal, $2 = script path
    python3 - "$1" "$2" <<'PY'
import sys, os
body = open(sys.argv[1]).read() if os.path.exists(sys.argv[1]) else sys.argv[1]
open(sys.argv[2], "w").write(
    'wrk.method = "POST"\nwrk.headers["Content-Type"] = "application/json"\n'
    'wrk.body = [==[' + body + ']==]\n')
PY
}
lua_post "$PLAN_BODY" "$OUT/plan.lua"
lua_post "$OUT/batch.json" "$OUT/batch.lua"

start_server() {
    "${SERVER_PIN[@]}" "$BIN" serve --addr "$ADDR" --models "$MODELS" 2>"$OUT/server.log" &
    SERVER=$!
    for _ in $(seq 100); do
        curl -sf "http://$ADDR/readyz" >/dev/null && break
        sleep 0.1
    done
    curl -sf "http://$ADDR/readyz" >/dev/null || { echo "server not ready" >&2; cat "$OUT/server.log" >&2; exit 1; }
}
stop_server() { kill $SERVER 2>/dev/null || true; wait $SERVER 2>/dev/null || true; }
start_server
trap stop_server EXIT
# The plan request must succeed before it is measured.
curl -sf -H 'content-type: application/json' -d "$PLAN_BODY" "http://$ADDR/v1/plan" >/dev/null

rss_kib() { awk '/^VmRSS/ {print $2}' "/proc/$SERVER/status"; }
check_2xx() { if grep -q "Non-2xx" "$1"; then echo "non-2xx answers in $1" >&2; cat "$1" >&2; exit 1; fi; }

echo "== warm-up"
wrk -t"$THREADS" -c"$CONNS" -d3s -s "$OUT/plan.lua" "http://$ADDR/v1/plan" >/dev/null

for r in $(seq "$ROUNDS"); do
    echo "== round $r of $ROUNDS: GET /healthz, $CONNS connections, ${DURATION}s"
    wrk -t"$THREADS" -c"$CONNS" -d"${DURATION}s" --latency "http://$ADDR/healthz" | tee "$OUT/healthz.$r.txt"
    check_2xx "$OUT/healthz.$r.txt"
    echo "== round $r of $ROUNDS: POST /v1/plan (policy), $CONNS connections, ${DURATION}s"
    wrk -t"$THREADS" -c"$CONNS" -d"${DURATION}s" --latency -s "$OUT/plan.lua" "http://$ADDR/v1/plan" | tee "$OUT/plan.$r.txt"
    check_2xx "$OUT/plan.$r.txt"
done

echo "== POST /v1/plan/batch (1 000 policy queries), 1 connection, ${DURATION}s"
before=$(curl -s "http://$ADDR/metrics")
wrk -t1 -c1 -d"${DURATION}s" --latency -s "$OUT/batch.lua" "http://$ADDR/v1/plan/batch" | tee "$OUT/batch.txt"
check_2xx "$OUT/batch.txt"
after=$(curl -s "http://$ADDR/metrics")
metric() { # $1 = metrics text, $2 = series prefix
    echo "$1" | awk -v p="$2" 'index($0, p) == 1 {print $NF}' | head -1
}
SEL='route="/v1/plan/batch",status="200"}'
sum0=$(metric "$before" "http_request_duration_seconds_sum{method=\"POST\",$SEL"); sum0=${sum0:-0}
cnt0=$(metric "$before" "http_request_duration_seconds_count{method=\"POST\",$SEL"); cnt0=${cnt0:-0}
sum1=$(metric "$after" "http_request_duration_seconds_sum{method=\"POST\",$SEL")
cnt1=$(metric "$after" "http_request_duration_seconds_count{method=\"POST\",$SEL")
psum0=$(metric "$before" 'pedplan_planner_duration_seconds_sum{endpoint="batch",planner="batch"}'); psum0=${psum0:-0}
psum1=$(metric "$after" 'pedplan_planner_duration_seconds_sum{endpoint="batch",planner="batch"}')
BATCH_MEAN_MS=$(python3 -c "print(f'{($sum1-$sum0)/($cnt1-$cnt0)*1e3:.2f}')")
BATCH_PLAN_MS=$(python3 -c "print(f'{($psum1-$psum0)/($cnt1-$cnt0)*1e3:.2f}')")
BATCH_N=$(python3 -c "print(int($cnt1-$cnt0))")
echo "server-side mean over $BATCH_N batches: $BATCH_MEAN_MS ms (planning alone: $BATCH_PLAN_MS ms)"

echo "== memory: a fresh server, 5 s of POST /v1/plan load, then ${LONG}s more, VmRSS every 5 s"
# A fresh server, so that the memory the batch runs above used and the
# allocator hands back later does not count as a change under this load.
stop_server
start_server
RSS_IDLE=$(rss_kib)
wrk -t"$THREADS" -c"$CONNS" -d5s -s "$OUT/plan.lua" "http://$ADDR/v1/plan" >/dev/null
wrk -t"$THREADS" -c"$CONNS" -d"${LONG}s" -s "$OUT/plan.lua" "http://$ADDR/v1/plan" > "$OUT/memory_wrk.txt" &
WRK=$!
: > "$OUT/rss.txt"
for t in $(seq 5 5 "$LONG"); do
    sleep 5
    echo "$t $(rss_kib)" | tee -a "$OUT/rss.txt"
done
wait $WRK
check_2xx "$OUT/memory_wrk.txt"

python3 - "$OUT" "$CONNS" "$DURATION" "$LONG" "$BATCH_MEAN_MS" "$BATCH_PLAN_MS" "$BATCH_N" "$RSS_IDLE" "$MODEL_NOTE" "$ROUNDS" "$SERVER_CPUS" "$WRK_CPUS" <<'PY'
import re, sys, statistics
out, conns, dur, long_, bmean, bplan, bn, rss_idle, note, rounds, *pins = sys.argv[1:]
rounds = int(rounds)
def wrk(name):
    t = open(f"{out}/{name}.txt").read()
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", t).group(1))
    def lat(p):
        m = re.search(rf"^\s+{p}%\s+([\d.]+)(us|ms|s)\b", t, re.M)
        v, u = float(m.group(1)), m.group(2)
        return v * {"us": 1e-3, "ms": 1, "s": 1e3}[u]
    return rps, lat(50), lat(99)
hs = [wrk(f"healthz.{r}") for r in range(1, rounds + 1)]
ps = [wrk(f"plan.{r}") for r in range(1, rounds + 1)]
med = lambda rows: tuple(statistics.median(x[i] for x in rows) for i in range(3))
h, p, b = med(hs), med(ps), wrk("batch")
ratios = [pr[0] / hr[0] * 100 for hr, pr in zip(hs, ps)]
each = lambda rows, i, f: ", ".join(f.format(x[i]) for x in rows)
rss = [tuple(map(int, l.split())) for l in open(f"{out}/rss.txt") if l.strip()]
base = rss[0][1]
dev = max(abs(r - base) / base for _, r in rss) * 100
mem_rps = float(re.search(r"Requests/sec:\s+([\d.]+)", open(f"{out}/memory_wrk.txt").read()).group(1))
lines = [
    f"Model: {note}." + (f" Pinned: server on CPUs {pins[0]}, wrk on CPUs {pins[1]} (taskset)." if any(pins) else ""),
    "",
    "| measurement | result | target |",
    "|---|---|---|",
    f"| GET /healthz, {conns} connections, median of {rounds} rounds of {dur} s | {h[0]:,.0f} req/s, p50 {h[1]:.2f} ms, p99 {h[2]:.2f} ms (rounds: {each(hs, 0, '{:,.0f}')} req/s; p99 {each(hs, 2, '{:.2f}')} ms) | — |",
    f"| POST /v1/plan (policy), {conns} connections, median of {rounds} rounds of {dur} s | {p[0]:,.0f} req/s, p50 {p[1]:.2f} ms, p99 {p[2]:.2f} ms (rounds: {each(ps, 0, '{:,.0f}')} req/s; p99 {each(ps, 2, '{:.2f}')} ms) | ≥ half of /healthz; p99 ≤ 5 ms |",
    f"| plan / healthz throughput, median of the rounds' ratios | {statistics.median(ratios):.0f} % (rounds: {', '.join(f'{x:.0f}' for x in ratios)} %) | ≥ 50 % |",
    f"| POST /v1/plan/batch, 1 000 policy queries, server-side mean of {bn} | {bmean} ms (planning alone {bplan} ms); client p50 {b[1]:.2f} ms, p99 {b[2]:.2f} ms | ≤ 10 ms |",
    f"| VmRSS over a {long_} s POST /v1/plan run (every 5 s) | idle {int(rss_idle)/1024:.1f} MiB; {', '.join(f'{r/1024:.1f}' for _, r in rss)} MiB; max deviation from the 5 s sample {dev:.1f} % ({mem_rps:,.0f} req/s) | within 10 % |",
]
open(f"{out}/results.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
