#!/usr/bin/env bash
# The browser test of the path viewer, end to end (run by `make browser-test`):
# a models folder (the trained models/ when models/default.onnx exists and
# plans with this build, else a random-weights fixture), `pedplan serve` on a
# free loopback port, /readyz, then viewer.test.mjs in headless chromium. The server is always stopped.
# The screenshot lands in target/browser/viewer.png.
#
# Needs: target/debug/pedplan and target/debug/examples/fixture_model built,
# /usr/bin/chromium, and tests/browser/node_modules (npm ci).
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=target/browser
BIN=target/debug/pedplan
mkdir -p "$OUT"

# The trained model only when this build can load it and plan with it (a model
# of an older observation layout is refused, e.g. while it is being retrained).
policy_plans() { echo '{"start":{"x":0},"goal":{"x":0},"planner":"policy"}' | "$BIN" plan - --models models >/dev/null 2>&1; }
if [[ -f models/default.onnx ]] && policy_plans; then
  MODELS=models
  echo "browser-test: the trained models in models/"
else
  MODELS=$OUT/models
  rm -rf "$MODELS"
  target/debug/examples/fixture_model "$MODELS" default 7
  if [[ -f models/default.onnx ]]; then
    echo "browser-test: models/default.onnx does not load or plan with this build, so a random-weights fixture model (the danger check only asserts a redraw)"
  else
    echo "browser-test: no models/default.onnx, so a random-weights fixture model (the danger check only asserts a redraw)"
  fi
fi

PORT=$(node -e 'const s=require("net").createServer().listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})')
"$BIN" serve --addr "127.0.0.1:$PORT" --models "$MODELS" >"$OUT/server.log" 2>&1 &
SERVER=$!
trap 'kill "$SERVER" 2>/dev/null || true; wait "$SERVER" 2>/dev/null || true' EXIT

ready() { node -e 'fetch(process.argv[1]).then((r) => process.exit(r.ok ? 0 : 1), () => process.exit(1))' "http://127.0.0.1:$PORT/readyz"; }
for _ in $(seq 1 120); do
  if ready; then break; fi
  if ! kill -0 "$SERVER" 2>/dev/null; then
    echo "browser-test: the server exited; its log:" >&2; cat "$OUT/server.log" >&2; exit 1
  fi
  sleep 0.5
done
ready || { echo "browser-test: the server is not ready after 60 s; its log:" >&2; cat "$OUT/server.log" >&2; exit 1; }

cd tests/browser
PEDPLAN_URL="http://127.0.0.1:$PORT/" PEDPLAN_SCREENSHOT="$(pwd)/../../$OUT/viewer.png" \
  node --test --test-reporter=spec viewer.test.mjs
