# pedplan: the HTTP service on the bundled models.
#   docker build -t pedplan . && docker run --rm -p 8080:8080 pedplan
# Linted by hadolint (`make lint-docker`).

# --- build: the release binary and ONNX Runtime, fetched exactly as `make build` does
FROM rust:1.95-slim-bookworm AS builder
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        make python3 python3-pip pkg-config libfontconfig1-dev libfreetype-dev \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# `make build` = `make ort` (pip download of the onnxruntime==1.31.1 wheel,
# unzip libonnxruntime.so) + `cargo build --release`.
RUN make build \
    && mkdir -p models \
    && strip target/release/pedplan

# --- runtime: slim Debian, non-root, no compiler, no Python
FROM debian:bookworm-slim
RUN apt-get update \
    && apt-get install -y --no-install-recommends libfontconfig1 libfreetype6 libstdc++6 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --user-group --no-create-home --shell /usr/sbin/nologin pedplan
COPY --from=builder /src/target/release/pedplan /usr/local/bin/pedplan
COPY --from=builder /src/.ort/libonnxruntime.so.1.31.1 /usr/local/lib/libonnxruntime.so.1.31.1
COPY --from=builder --chown=root:root /src/models /app/models
WORKDIR /app
ENV ORT_DYLIB_PATH=/usr/local/lib/libonnxruntime.so.1.31.1 \
    PEDPLAN_ADDR=0.0.0.0:8080 \
    PEDPLAN_MODELS=/app/models \
    PEDPLAN_LOG_FORMAT=json
USER 10001:10001
EXPOSE 8080
# `pedplan healthcheck` asks GET /healthz on PEDPLAN_ADDR (no curl in the image).
HEALTHCHECK --interval=10s --timeout=3s --start-period=15s --retries=3 \
    CMD ["pedplan", "healthcheck"]
ENTRYPOINT ["pedplan"]
CMD ["serve", "--addr", "0.0.0.0:8080"]
