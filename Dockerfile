# mtsp: min-max multi-depot mTSP solver, HTTP service image.
#
#   docker build -t mtsp:latest .
#   docker run --rm -p 8080:8080 mtsp:latest
#
# Build stage: official Rust image. Dependencies are compiled in their own
# layer from Cargo.toml/Cargo.lock alone, so editing src/ does not rebuild them.
FROM rust:1-bookworm AS build

WORKDIR /build

# Release builds keep `debug = 1` in Cargo.toml for profiling; the image does
# not need the debug info.
ENV CARGO_PROFILE_RELEASE_DEBUG=0 \
    CARGO_TERM_COLOR=never

# 1. Dependencies only: a dummy crate with the real manifest and lockfile.
COPY Cargo.toml Cargo.lock ./
COPY crates/mtsp-solver/Cargo.toml crates/mtsp-solver/
RUN mkdir -p src benches crates/mtsp-solver/src \
 && echo 'fn main() {}' > src/main.rs \
 && touch src/lib.rs crates/mtsp-solver/src/lib.rs \
 && echo 'fn main() {}' > benches/solve.rs \
 && cargo build --release --locked --bin mtsp \
 && rm -rf src benches target/release/mtsp target/release/deps/mtsp-* \
           target/release/deps/libmtsp-* target/release/deps/libmtsp_solver-* \
           target/release/.fingerprint/mtsp-*

# 2. The real sources (the .dockerignore keeps target/ and .git out).
COPY . .
RUN touch src/main.rs src/lib.rs crates/mtsp-solver/src/lib.rs \
 && cargo build --release --locked --bin mtsp \
 && install -m 0755 target/release/mtsp /usr/local/bin/mtsp \
 && /usr/local/bin/mtsp --version

# Runtime stage: distroless with glibc and libgcc, no shell, no package
# manager, running as the image's non-root user (uid/gid 65532).
FROM gcr.io/distroless/cc-debian12:nonroot

COPY --from=build /usr/local/bin/mtsp /usr/local/bin/mtsp

# Inside the container the server listens on every interface; everything else
# keeps the binary's defaults and can be set through MTSP_* variables.
ENV MTSP_LISTEN=0.0.0.0:8080

USER 65532:65532
EXPOSE 8080

# `mtsp serve` drains in-flight work on SIGTERM (MTSP_SHUTDOWN_GRACE_S, 10 s by
# default); give `docker stop` a longer timeout than that (compose does).
STOPSIGNAL SIGTERM

# The binary checks itself: GET /healthz on 127.0.0.1 at the port of MTSP_LISTEN
# (MTSP_HEALTHCHECK_URL overrides the URL), exit 0 on 200.
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
    CMD ["/usr/local/bin/mtsp", "healthcheck"]

ENTRYPOINT ["/usr/local/bin/mtsp"]
CMD ["serve"]
