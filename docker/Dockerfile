# twinmorph + CalculiX (Debian calculix-ccx) from the public base images: the build stage
# compiles twinmorph, the runtime stage is that of docker/Dockerfile.runtime.
#
#   docker build -f docker/Dockerfile -t twinmorph-ccx .      (or: podman build …)
#   docker run --rm -u "$(id -u):$(id -g)" -v "$PWD:/data" twinmorph-ccx twinmorph solvers
#
# Without registry access, build docker/Dockerfile.runtime from a local base instead (docker/README.md).

FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin twinmorph

FROM debian:bookworm-slim
# calculix-ccx: the solver (2.20 in bookworm). tini: PID 1, which forwards SIGTERM to the
# whole child group (-g) and reaps the solver's orphans at once.
RUN apt-get update \
 && apt-get install -y --no-install-recommends calculix-ccx tini \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --create-home --uid 1000 --user-group twinmorph \
 && mkdir -p /data && chown twinmorph:twinmorph /data
COPY --from=build /src/target/release/twinmorph /usr/local/bin/twinmorph
# No OMP_NUM_THREADS here: twinmorph's default thread count is the container's CPU quota, and
# it sets OMP_NUM_THREADS for ccx from that (or from --threads).
USER twinmorph
WORKDIR /data
ENTRYPOINT ["/usr/bin/tini", "-g", "--"]
CMD ["twinmorph", "--help"]
