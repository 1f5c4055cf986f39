# pedplan — the two commands of the README are `make run` and `make test`.
# Everything they need is fetched here from package registries only.

SHELL := /bin/bash
ORT_VERSION := 1.31.1
ORT_DIR := .ort
ORT_LIB := $(ORT_DIR)/libonnxruntime.so.$(ORT_VERSION)
PYTHON ?= python3
CARGO ?= cargo

export ORT_DYLIB_PATH ?= $(abspath $(ORT_LIB))

VENV := .venv
PY := $(VENV)/bin/python

.PHONY: run test ort build lint fmt clippy unit browser-test bench clean-ort venv \
	openapi lint-openapi lint-docker lint-k8s lint-deploy bench-http \
	e2e e2e-venv e2e-build sdk-test ts-client ts-test schemathesis soak-short soak flood \
	jupedsim jupedsim-venv

## The ONNX Runtime shared library, from the PyPI wheel (no other download).
ort: $(ORT_LIB)

$(ORT_LIB):
	@mkdir -p $(ORT_DIR)/wheel
	$(PYTHON) -m pip download --quiet --no-deps --only-binary=:all: \
	    --platform manylinux_2_28_x86_64 --python-version 311 \
	    onnxruntime==$(ORT_VERSION) -d $(ORT_DIR)/wheel
	cd $(ORT_DIR) && $(PYTHON) -c "import zipfile,glob; \
	    z=zipfile.ZipFile(glob.glob('wheel/onnxruntime-$(ORT_VERSION)-*.whl')[0]); \
	    open('libonnxruntime.so.$(ORT_VERSION)','wb').write(z.read('onnxruntime/capi/libonnxruntime.so.$(ORT_VERSION)'))"
	@test -s $(ORT_LIB) && echo "ONNX Runtime $(ORT_VERSION) at $(ORT_LIB)"

## Python tools for the checks (onnx.checker, spec and Dockerfile linters).
venv: $(VENV)/.done

$(VENV)/.done: requirements-dev.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements-dev.txt
	@touch $@

## The release binary with every subcommand (target/release/pedplan).
build: ort
	$(CARGO) build --release

## Run the service on the bundled model. Built without the trainer (cargo
## feature `train`: candle and its gemm kernels, which only `pedplan train`
## needs), so a fresh clone serves in minutes; in a target folder of its own,
## so it never replaces the full target/release/pedplan of `make build`.
SERVE_TARGET := target/serve

run: ort
	$(CARGO) build --release --no-default-features --target-dir $(SERVE_TARGET)
	$(SERVE_TARGET)/release/pedplan serve

## Everything CI checks.
test: ort venv fmt clippy lint-deploy unit browser-test e2e

fmt:
	$(CARGO) fmt --all -- --check

clippy:
	$(CARGO) clippy --all-targets -- -D warnings
	$(CARGO) clippy --no-default-features --lib --bins -- -D warnings

unit:
	PEDPLAN_REQUIRE_ONNX_CHECKER=1 PATH="$(abspath $(VENV))/bin:$$PATH" $(CARGO) test

## The path viewer (GET /) in headless chromium against a live server; the
## screenshot is saved as target/browser/viewer.png. Installs Debian's chromium
## (and a font for the text) only when /usr/bin/chromium is missing.
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

browser-test: ort
	$(CARGO) build --bin pedplan --example fixture_model
	@test -x /usr/bin/chromium || { $(SUDO) apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends chromium fonts-liberation; }
	cd tests/browser && npm ci --no-audit --no-fund --loglevel=error
	tests/browser/run.sh

## End-to-end checks against a live server (scripts/e2e.sh): the generated
## Python SDK, schemathesis, and a 45 s load-and-soak run. After `unit`, whose
## build they reuse: `cargo test --no-run` leaves target/debug/pedplan (test
## profile, opt-level 1) and target/debug/examples/soak.
E2E_VENV := .venv-e2e

e2e-venv: $(E2E_VENV)/.done

$(E2E_VENV)/.done: requirements-e2e.txt
	$(PYTHON) -m venv $(E2E_VENV)
	$(E2E_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(E2E_VENV)/bin/python -m pip install --quiet -r requirements-e2e.txt
	@touch $@

e2e-build: ort
	$(CARGO) test --no-run --quiet

e2e: e2e-build e2e-venv jupedsim-venv
	scripts/e2e.sh all

## Both SDK round trips (Python, then TypeScript) against one keyed server.
sdk-test: e2e-build e2e-venv
	scripts/e2e.sh sdk

## The TypeScript client (clients/typescript/README.md): npm ci, generated from
## openapi/openapi.json into clients/typescript/generated/ by @hey-api/openapi-ts,
## tsc --strict, compiled to clients/typescript/dist/ (no server, no cargo).
ts-client:
	clients/typescript/build.sh

## The TypeScript client's round trip alone against a keyed server.
ts-test: e2e-build
	scripts/e2e.sh ts

schemathesis: e2e-build e2e-venv
	scripts/e2e.sh schemathesis

soak-short: e2e-build
	SOAK_SECONDS=45 scripts/e2e.sh soak

## The long soak of docs/benchmarks.md (release build, 60 s).
soak: build
	$(CARGO) build --release --example soak --example fixture_model
	PEDPLAN_BIN=target/release/pedplan SOAK_BIN=target/release/examples/soak \
	    FIXTURE_BIN=target/release/examples/fixture_model SOAK_SECONDS=60 scripts/e2e.sh soak

## The JuPedSim example (examples/jupedsim/README.md): 120 pedestrians planned
## by pedplan in one world-frame batch and walked in JuPedSim, against
## JuPedSim's own routing; trajectories, picture and table in target/jupedsim/.
## Then the scene that moves (cyclists.py): 120 pedestrians planned in space and
## time among crossing cyclists and a cart, against plans told only the static
## obstacles and JuPedSim's routing, in target/jupedsim/cyclists/.
## Its Python packages go into an ignored venv; the SDK is generated from
## openapi/openapi.json as for the SDK round trip.
JUPEDSIM_VENV := .venv-jupedsim

jupedsim-venv: $(JUPEDSIM_VENV)/.done

$(JUPEDSIM_VENV)/.done: examples/jupedsim/requirements.txt
	$(PYTHON) -m venv $(JUPEDSIM_VENV)
	$(JUPEDSIM_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(JUPEDSIM_VENV)/bin/python -m pip install --quiet -r examples/jupedsim/requirements.txt
	@touch $@

jupedsim: ort e2e-venv jupedsim-venv
	$(CARGO) build --release --bin pedplan --example fixture_model
	PEDPLAN_BIN=target/release/pedplan FIXTURE_BIN=target/release/examples/fixture_model \
	    JUPEDSIM_AGENTS=$${JUPEDSIM_AGENTS:-120} \
	    JUPEDSIM_MOVING_AGENTS=$${JUPEDSIM_MOVING_AGENTS:-120} scripts/e2e.sh jupedsim

bench: ort
	$(CARGO) bench

## The committed OpenAPI document, regenerated from the code.
openapi:
	$(CARGO) run --quiet -- openapi > openapi/openapi.json

## Deployment checks: the OpenAPI document, the Dockerfile, the Kubernetes manifests.
lint-deploy: lint-openapi lint-docker lint-k8s

lint-openapi: venv
	$(VENV)/bin/openapi-spec-validator openapi/openapi.json

lint-docker: venv
	$(VENV)/bin/hadolint Dockerfile

lint-k8s: venv
	$(VENV)/bin/yamllint -s deploy/k8s
	$(VENV)/bin/kubernetes-validate --strict --quiet -k 1.30.0 \
	    deploy/k8s/deployment.yaml deploy/k8s/service.yaml deploy/k8s/hpa.yaml \
	    deploy/k8s/secret.yaml deploy/k8s/networkpolicy.yaml

## The flood of docs/model.md §11.6 at full length on the release build, with its bounds
## (policy p99 and refusals within 10 ms); `make test` runs it for 4 s with
## looser bounds. Figures: docs/benchmarks.md, "Flood".
flood: ort
	FLOOD_SECONDS=20 FLOOD_P99_MS=10 FLOOD_REFUSAL_MS=10 \
	    FLOOD_OPTIMIZER_LIMIT=256 FLOOD_BATCH_LIMIT=10000 \
	    $(CARGO) test --release --test load a_flood -- --nocapture

## HTTP load benchmarks with wrk (docs/benchmarks.md, "HTTP service").
bench-http: ort
	scripts/bench_http.sh

clean-ort:
	rm -rf $(ORT_DIR)
