#!/usr/bin/env bash
# Installs every system dependency of wxroute by Debian 12 package name.
# Idempotent and quiet when everything is already present; uses sudo when not root.
# WXROUTE_SETUP=build installs only what building the server, the CLI and the web page needs
# (`cmake --preset release`, `cmake --build`, `make web`): the image's build stage sets it.
set -euo pipefail

PACKAGES=(
  # toolchain (ccache: `make build` compiles through it when it is installed, and so does the
  # image's build stage when given a cache)
  build-essential cmake ninja-build pkg-config ccache
  # core and CLI
  libabsl-dev nlohmann-json3-dev libcli11-dev
  # weather files (GRIB through ecCodes, whose CMake package also needs its tools; NetCDF; HDF5,
  # which reads the GSHHG netCDF-4 coastlines directly),
  # provenance hashes, coastlines (GSHHG c/l/i)
  libeccodes-dev libeccodes-tools libnetcdf-dev libhdf5-dev netcdf-bin libssl-dev gmt-gshhg-low
  # forecast download (wxroute weather fetch): HTTP Range requests through libcurl
  libcurl4-gnutls-dev
  # the server: gRPC (CMake's find_package(gRPC) also needs protobuf-compiler-grpc), protobuf,
  # REST (cpp-httplib), logging, the SQLite run log
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler libcpp-httplib-dev
  libspdlog-dev libsqlite3-dev
  # PostgreSQL stores (libpq)
  libpq-dev
  # the test and benchmark programs (configured by `cmake --preset release` too; python3: the
  # configure step finds it for the script tests)
  libgtest-dev libgmock-dev libbenchmark-dev python3
)
# Development and tests only (not for WXROUTE_SETUP=build).
DEV_PACKAGES=(
  # formatting; `make fuzz` (clang's libFuzzer)
  clang-format clang libclang-rt-14-dev
  # coastlines at full resolution (GSHHG h, the land tests)
  gmt-gshhg-high
  # the server the PostgreSQL store tests start (initdb, postgres)
  postgresql
  # deployment tests (tests/deploy): Debian's nginx in front of a test server, curl; PyYAML (the
  # compose files)
  nginx curl python3-yaml
  # the deployment run for real (tests/deploy/podman_compose_test.sh): podman with runc,
  # container networks with name resolution, podman-compose, debootstrap for the base images
  podman runc containernetworking-plugins golang-github-containernetworking-plugin-dnsname
  podman-compose debootstrap
  # the web front end's browser test (tests/web): headless Chromium driven by playwright-core
  chromium
)
case "${WXROUTE_SETUP:-all}" in
  all) PACKAGES+=("${DEV_PACKAGES[@]}") ;;
  build) ;;
  *) echo "setup.sh: WXROUTE_SETUP is '${WXROUTE_SETUP}'; allowed: all (the default), build" >&2; exit 2 ;;
esac
# node and npm (the deploy/k8s manifest validation; the web build): Debian's, unless a node that
# brings its own npm is installed already (Debian's npm package conflicts with such a node).
if ! command -v npm >/dev/null 2>&1; then
  PACKAGES+=(nodejs npm)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "setup.sh: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi
echo "setup.sh: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
