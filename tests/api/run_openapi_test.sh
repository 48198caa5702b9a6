#!/usr/bin/env bash
# The REST API against its OpenAPI document: starts the real server on loopback (port 0, a
# temporary run log and study store), installs Ajv from the lockfile into WORKDIR (npm ci, again
# only when the lockfile changes) and runs validate_openapi.mjs, which calls every documented
# operation and validates each real answer.
#   usage: run_openapi_test.sh WORKDIR SERVER_BINARY
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 WORKDIR SERVER_BINARY" >&2; exit 2; }
workdir=$1
server=$2
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
# shellcheck source=../lib/test_lib.sh
source "$here/../lib/test_lib.sh"
die() { echo "run_openapi_test: $*" >&2; exit 1; }
command -v node >/dev/null && command -v npm >/dev/null || die "node and npm are needed (scripts/setup.sh)"
[ -x "$server" ] || die "$server is not an executable"

npm_ci_into "$workdir" "$here" "$here/validate_openapi.mjs"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/wxroute-openapi-test.XXXXXX")"
trap 'stop_wxroute_server; rm -rf "$tmp"' EXIT
trap 'exit 130' INT TERM
# The shipped data plus an ensemble dataset (three members keyed in one GRIB file,
# tests/data/weather/ensemble/README.md) for POST /v1/routes:solveEnsemble.
cp -r "$repo/data" "$tmp/data"
cp "$repo/tests/data/weather/ensemble/gfs_ens3_caribbean.grib2" "$tmp/data/weather/"
cat >"$tmp/data/weather/ens3-caribbean.json" <<'JSON'
{"id": "ens3-caribbean", "description": "three members made from the GFS forecast of 2017-09-06 18Z",
 "licence": "public domain (NOAA/NCEP)", "files": [{"path": "gfs_ens3_caribbean.grib2"}]}
JSON
start_wxroute_server "$server" "$tmp" 280 --data-dir "$tmp/data" || die "could not start $server"
echo "run_openapi_test: wxroute-server at $BASE_URL"
(cd "$workdir" && timeout 240 node validate_openapi.mjs "$BASE_URL" "$repo") ||
  { tail -20 "$tmp/server.log" >&2; exit 1; }
