# mixlogic as a small, non-root container.
#   docker build -t mixlogic:0.1.0 .
#   docker run --rm -p 8080:8080 mixlogic:0.1.0
#
# No `syntax` directive: the builder's own frontend reads this file, so a plain `docker
# build` needs only the base images and the crates (an air-gapped mirror of both will do).
#
# Stage 1-3 build with cargo-chef so that the dependency layer is cached separately from the
# source: changing src/ rebuilds only the crate itself. The build commands here are checked by
# tests/container.rs against the repository (binary name, features, port).

ARG RUST_VERSION=1.95
FROM rust:${RUST_VERSION}-slim-bookworm AS chef
RUN cargo install cargo-chef --locked --version 0.1.78
WORKDIR /build

FROM chef AS planner
COPY . .
RUN cargo chef prepare --recipe-path recipe.json

FROM chef AS builder
COPY --from=planner /build/recipe.json recipe.json
RUN cargo chef cook --release --locked --recipe-path recipe.json --bin mixlogic
COPY . .
RUN cargo build --release --locked --bin mixlogic \
 && strip target/release/mixlogic

# The runtime image has glibc and nothing else: no shell, no package manager, no curl.
FROM gcr.io/distroless/cc-debian12:nonroot AS runtime
LABEL org.opencontainers.image.title="mixlogic" \
      org.opencontainers.image.description="Flight-vehicle mixing-logic (control-allocation) matrices as an HTTP service" \
      org.opencontainers.image.licenses="MIT" \
      org.opencontainers.image.source="https://example.invalid/mixlogic"
COPY --from=builder /build/target/release/mixlogic /usr/local/bin/mixlogic
USER nonroot:nonroot
ENV MIXLOGIC_ADDR=0.0.0.0:8080 \
    MIXLOGIC_LOG_FORMAT=json
EXPOSE 8080
# `mixlogic healthcheck` sends GET /healthz to MIXLOGIC_ADDR and exits 0 on a 200.
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
  CMD ["/usr/local/bin/mixlogic", "healthcheck"]
ENTRYPOINT ["/usr/local/bin/mixlogic"]
CMD ["serve"]
