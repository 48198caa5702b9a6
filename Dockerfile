# wxroute: multi-stage image on Debian 12.
#
#   docker build -t wxroute .                  # the server (and the CLI): the last stage, `runtime`
#   docker build --target web -t wxroute-web . # nginx front end: the web page, /v1/ and gRPC
#   behind a TLS-inspecting proxy, add: --secret id=ca_bundle,src=/etc/ssl/certs/ca-certificates.crt
#
# The build stage installs the build dependencies with scripts/setup.sh and runs the commands
# `make build` runs (cmake --preset release; cmake --build build/release) and `make web`;
# tests/deploy/dockerfile_test.sh checks that they stay the same as the Makefile's.
# See deploy/README.md for compose and Kubernetes.

# Build arguments, both optional: the CMake preset the build stage builds with, release (make
# build's) or ci (the same build with warnings as errors, make build's with CI=true); and where
# the build stage puts the source tree. The compiler cache below hits only when both are those of
# the tree that filled it: the binaries' built-in data and web directories are its paths (the
# runtime stage points them at /opt/wxroute instead).
ARG WXROUTE_PRESET=release
ARG WXROUTE_SRC=/src

# ---- build: toolchain and -dev packages, the C++ build, the web build
FROM debian:bookworm AS build
ARG WXROUTE_PRESET
ARG WXROUTE_SRC
# WXROUTE_SETUP=build: setup.sh (and `make web`, which runs it) installs the build dependencies
# only, not the test, browser and container tools.
ENV DEBIAN_FRONTEND=noninteractive WXROUTE_SETUP=build
WORKDIR $WXROUTE_SRC
COPY scripts/setup.sh scripts/setup.sh
RUN bash scripts/setup.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# A compiler cache, used only when given: a ccache directory mounted at /ccache (for instance
# `podman build -v ~/.cache/ccache:/ccache`, as tests/deploy/podman_compose_test.sh does with
# the one `make build` fills, the same commands and flags); this build's hits and misses are
# shown after it. Without it, the plain build.
RUN if [ -d /ccache ]; then export CCACHE_DIR=/ccache CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1 \
      CCACHE_STATSLOG=/tmp/ccache-stats.log \
      CMAKE_C_COMPILER_LAUNCHER=ccache CMAKE_CXX_COMPILER_LAUNCHER=ccache; fi \
 && cmake --preset "$WXROUTE_PRESET" \
 && cmake --build "build/$WXROUTE_PRESET" -j "$(nproc)" --target wxroute-server wxroute \
 && if [ -s /tmp/ccache-stats.log ]; then ccache --show-log-stats && rm /tmp/ccache-stats.log; fi
# Behind a TLS-inspecting proxy npm needs the proxy's CA: pass the trust store as the build secret
# ca_bundle (`--secret id=ca_bundle,src=/etc/ssl/certs/ca-certificates.crt`). Used only when given
# (node then trusts it besides its own CAs); never stored in a layer.
RUN --mount=type=secret,id=ca_bundle \
    if [ -s /run/secrets/ca_bundle ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca_bundle; fi \
 && make web

# ---- web: Debian's nginx (1.22, the one tests/deploy/nginx_test.sh runs) with the built page and
# deploy/nginx/wxroute.conf.template, rendered from the environment at start; runs as www-data.
FROM debian:bookworm-slim AS web
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends nginx curl \
 && rm -rf /var/lib/apt/lists/* /etc/nginx/sites-enabled/default
COPY deploy/nginx/ /etc/wxroute-nginx/
ARG WXROUTE_SRC
COPY --from=build ${WXROUTE_SRC}/client/web/dist /usr/share/wxroute/web
ENV WXROUTE_REST_UPSTREAM=wxroute-server-1:8080,wxroute-server-2:8080 \
    WXROUTE_GRPC_UPSTREAM=wxroute-server-1:50051,wxroute-server-2:50051 \
    NGINX_HTTP_LISTEN=8080 \
    NGINX_GRPC_LISTEN=50051 \
    WXROUTE_WEB_ROOT=/usr/share/wxroute/web
USER www-data
EXPOSE 8080 50051
HEALTHCHECK --interval=10s --timeout=5s --start-period=5s --retries=3 \
  CMD ["sh", "-c", "curl -fsS --max-time 3 -o /dev/null http://127.0.0.1:${NGINX_HTTP_LISTEN##*:}/"]
ENTRYPOINT ["/etc/wxroute-nginx/container-entrypoint.sh"]

# ---- runtime: the server, the CLI, runtime libraries only, the embedded data, GSHHG (c, l, i)
FROM debian:bookworm-slim AS runtime
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends \
      libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libspdlog1.10 libfmt9 \
      libsqlite3-0 libeccodes0 libnetcdf19 libhdf5-103-1 libssl3 libcpp-httplib0.11 \
      libpq5 libcurl3-gnutls gmt-gshhg-low curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 wxroute \
 && useradd --system --uid 10001 --gid wxroute --home-dir /var/lib/wxroute \
      --shell /usr/sbin/nologin wxroute \
 && install -d -o wxroute -g wxroute /var/lib/wxroute /var/lib/wxroute/runs \
      /var/lib/wxroute/data /var/lib/wxroute/studies \
      /var/lib/wxroute/polars
ARG WXROUTE_PRESET
ARG WXROUTE_SRC
COPY --from=build ${WXROUTE_SRC}/build/${WXROUTE_PRESET}/server/wxroute-server \
     ${WXROUTE_SRC}/build/${WXROUTE_PRESET}/client/wxroute \
     /usr/local/bin/
COPY --from=build ${WXROUTE_SRC}/data /opt/wxroute/data
COPY --from=build ${WXROUTE_SRC}/client/web/dist /opt/wxroute/web
# The binaries' built-in data directory is the build stage's (/src/data); point them here instead.
ENV WXROUTE_DATA_DIR=/opt/wxroute/data
USER wxroute:wxroute
WORKDIR /var/lib/wxroute
EXPOSE 50051 8080
HEALTHCHECK --interval=10s --timeout=5s --start-period=10s --retries=3 \
  CMD ["curl", "-fsS", "--max-time", "3", "http://127.0.0.1:8080/healthz"]
# All interfaces inside the container only; publish the ports (or put the `web` front in front).
ENTRYPOINT ["wxroute-server"]
CMD ["--grpc-listen", "0.0.0.0:50051", "--http-listen", "0.0.0.0:8080", \
     "--db", "/var/lib/wxroute/runs/runs.db", "--data-dir", "/opt/wxroute/data", \
     "--web-dir", "/opt/wxroute/web"]
