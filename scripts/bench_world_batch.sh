#!/usr/bin/env bash
# Server-side time of one POST /v1/plan/batch of 1 000 policy queries in a
# world frame (docs/model.md §10: the corridor at 35°, three obstacles, mixed presets
# and walking sides), against the same 1 000 queries in the corridor frame.
# Release build on loopback; the time is the server's own
# http_request_duration_seconds (mean over the requests sent), so the client
# and the wire do not count. models/ when it loads, else the fixture model of
# the trained shape (as scripts/bench_http.sh).
#
#   scripts/bench_world_batch.sh            # REQUESTS=50 PORT=18182
set -euo pipefail
cd "$(dirname "$0")/.."
PORT=${PORT:-18182}
REQUESTS=${REQUESTS:-50}
OUT=target/bench-world
ADDR=127.0.0.1:$PORT
# PEDPLAN_BIN / FIXTURE_BIN: measure other builds (default: release, built here).
BIN=${PEDPLAN_BIN:-target/release/pedplan}
FIXTURE=${FIXTURE_BIN:-target/release/examples/fixture_model}
mkdir -p "$OUT"
export ORT_DYLIB_PATH=${ORT_DYLIB_PATH:-$PWD/.ort/libonnxruntime.so.1.31.1}
[[ -n "${PEDPLAN_BIN:-}" ]] || cargo build --release --bin pedplan --example fixture_model

if [[ -f models/default.onnx ]] &&
    echo '{"start":{"x":0},"goal":{"x":0}}' | "$BIN" plan --models models >/dev/null 2>&1; then
    MODELS=models; NOTE="trained model models/default.onnx"
else
    MODELS=$OUT/models; rm -rf "$MODELS"
    "$FIXTURE" "$MODELS" default 7 128,128
    NOTE="random-weights fixture model of the trained shape (seed 7, hidden 128,128)"
fi
"$BIN" serve --addr "$ADDR" --models "$MODELS" 2>"$OUT/server.log" &
SERVER=$!
trap 'kill $SERVER 2>/dev/null || true; wait $SERVER 2>/dev/null || true' EXIT
for _ in $(seq 100); do curl -sf "http://$ADDR/readyz" >/dev/null && break; sleep 0.1; done

python3 - "$ADDR" "$REQUESTS" "$NOTE" <<'PY'
import http.client, json, math, random, re, sys
addr, n, note = sys.argv[1], int(sys.argv[2]), sys.argv[3]
host, port = addr.split(":")
O, H = (40.0, 15.0), 35.0
f = (math.cos(math.radians(H)), math.sin(math.radians(H)))
r = (f[1], -f[0])
def world(x, y):
    a = y + 12
    return {"x": O[0] + x * r[0] + a * f[0], "y": O[1] + x * r[1] + a * f[1]}
obst = [(-2.4, -4.0, 1.5, 0.95), (2.4, 1.0, 1.4, 0.6), (-1.5, 5.5, 1.0, 0.15)]
rng = random.Random(1)
presets = ["default", "law_abiding", "cautious", "hurried", "keep_right"]
corridor, worldq = [], []
for i in range(1000):
    side = rng.choice(["left", "right"])
    s = -1 if side == "left" else 1
    sx, gx = round(s * rng.uniform(0.6, 4.2), 3), round(s * rng.uniform(0.6, 4.2), 3)
    pers = {"preset": presets[i % 5], "walking_side": side}
    corridor.append({"start": {"x": sx}, "goal": {"x": gx}, "personality": pers,
                     "obstacles": [{"x": x, "y": y, "radius": rr, "danger": d} for x, y, rr, d in obst]})
    worldq.append({"frame": {"origin": {"x": O[0], "y": O[1]}, "heading_deg": H},
                   "start": world(sx, -12.0), "goal": world(gx, 10.0), "personality": pers,
                   "obstacles": [{**world(x, y), "radius": rr, "danger": d} for x, y, rr, d in obst]})
conn = http.client.HTTPConnection(host, int(port), timeout=60)
def metrics():
    conn.request("GET", "/metrics"); body = conn.getresponse().read().decode()
    want = ('method="POST"', 'route="/v1/plan/batch"', 'status="200"')
    def get(k):
        for l in body.splitlines():
            if l.startswith(f"http_request_duration_seconds_{k}{{") and all(w in l for w in want):
                return float(l.split()[-1])
        return 0.0
    return get("sum"), get("count")
def run(queries, label):
    body = json.dumps({"queries": queries})
    for _ in range(5):  # warm-up
        conn.request("POST", "/v1/plan/batch", body, {"content-type": "application/json"})
        resp = conn.getresponse(); data = resp.read(); assert resp.status == 200, data[:300]
    s0, c0 = metrics()
    for _ in range(n):
        conn.request("POST", "/v1/plan/batch", body, {"content-type": "application/json"})
        resp = conn.getresponse(); resp.read(); assert resp.status == 200
    s1, c1 = metrics()
    ms = (s1 - s0) / (c1 - c0) * 1e3
    print(f"| {label} | {int(c1 - c0)} | {ms:.2f} ms | {len(body) / 1e6:.2f} MB in, {len(data) / 1e6:.2f} MB out |")
    return ms
print(f"Model: {note}.\n")
print("| batch of 1 000 policy queries, 3 obstacles | requests | server-side mean | sizes |")
print("|---|---|---|---|")
run(corridor, "corridor frame")
run(worldq, "world frame (35°)")
run(corridor, "corridor frame (again)")
run(worldq, "world frame (again)")
PY
