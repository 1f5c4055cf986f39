#!/usr/bin/env bash
# The TypeScript client, from nothing: `npm ci` (the exact versions of
# package-lock.json), the client generated from openapi/openapi.json into
# generated/ by @hey-api/openapi-ts (fails when the generator prints any
# warning or error about the document), then tsc --strict over the generated
# code, roundtrip.ts and example.ts, compiled to dist/ only when there is no
# error. Run by `make ts-client` and `scripts/e2e.sh ts`.
# Environment: OPENAPI_DOCUMENT, another document to generate from (a path).
set -euo pipefail
if [[ -n "${OPENAPI_DOCUMENT:-}" ]]; then export OPENAPI_DOCUMENT="$(realpath "$OPENAPI_DOCUMENT")"; fi
cd "$(dirname "$0")"
command -v npm >/dev/null || { echo "ts-client: npm is missing (Node.js >= 20.19 with npm)" >&2; exit 1; }

npm ci --no-audit --no-fund --loglevel=error

log="$(mktemp)"
trap 'rm -f "$log"' EXIT
npm run --silent generate 2>&1 | tee "$log"
if grep -qiE "warn|error|unable|skipping|unsupported|🚨|⚠" "$log"; then
    echo "ts-client: @hey-api/openapi-ts complained about ${OPENAPI_DOCUMENT:-openapi/openapi.json} (see above)" >&2
    exit 1
fi

rm -rf dist
npm run --silent build
echo "ts-client: generated/ type-checks (tsc --strict); compiled to clients/typescript/dist/"
