#!/usr/bin/env bash
# The browser test of the web front end: tests/web/browser_test.mjs in headless Debian Chromium.
#
#   tests/web/run_browser_test.sh SERVER_BINARY
#
# With WXROUTE_BASE_URL set (e.g. nginx in front of a server), runs the test against that URL
# only. Otherwise starts SERVER_BINARY on loopback port 0 with a temp run log and
# --web-dir client/web/dist and a data directory of its own (the shipped data and the three-member
# GRIB ensemble ens3-caribbean, WXROUTE_WEB_TEST_ENSEMBLE), waits for /healthz, runs the test and
# stops the server on exit.
# Needs the built web (`make web`: npm ci + vite build in client/web) and /usr/bin/chromium
# (scripts/setup.sh). WXROUTE_SCREENSHOT: where to save the screenshot (default a temp file);
# WXROUTE_STUDY_SCREENSHOT: the studies page with a finished study (default a temp file).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
web="$root/client/web"
server="${1:-}"

die() { echo "run_browser_test: $*" >&2; exit 1; }

command -v node >/dev/null 2>&1 || die "node is missing (scripts/setup.sh installs it)"
chromium="${WXROUTE_CHROMIUM:-/usr/bin/chromium}"
[ -x "$chromium" ] || die "$chromium is missing: apt-get install chromium (scripts/setup.sh)"
[ -f "$web/node_modules/playwright-core/package.json" ] ||
  die "client/web/node_modules is missing: run \`make web\` (npm ci in client/web)"

if [ -n "${WXROUTE_BASE_URL:-}" ]; then
  echo "run_browser_test: testing $WXROUTE_BASE_URL"
  exec timeout -k 10 260 node "$here/browser_test.mjs"
fi

[ -n "$server" ] || die "usage: $0 SERVER_BINARY (or set WXROUTE_BASE_URL)"
[ -x "$server" ] || die "$server is not an executable"
[ -f "$web/dist/index.html" ] || die "client/web/dist is not built: run \`make web\`"

tmp="$(mktemp -d "${TMPDIR:-/tmp}/wxroute-web-test.XXXXXX")"
pid=""
cleanup() {
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# The shipped data plus an ensemble dataset (three members keyed in one GRIB file made from the
# real GFS forecast, tests/data/weather/ensemble/README.md) for the page's ensemble solve.
cp -r "$root/data" "$tmp/data"
cp "$root/tests/data/weather/ensemble/gfs_ens3_caribbean.grib2" "$tmp/data/weather/"
cat >"$tmp/data/weather/ens3-caribbean.json" <<'JSON'
{"id": "ens3-caribbean", "description": "three members made from the GFS forecast of 2017-09-06 18Z",
 "licence": "public domain (NOAA/NCEP)", "attribution": "NOAA/NCEP GFS (members perturbed for tests)",
 "files": [{"path": "gfs_ens3_caribbean.grib2"}]}
JSON
export WXROUTE_WEB_TEST_ENSEMBLE=ens3-caribbean

# The server gets a bound on its life of its own, in case this script is killed hard.
timeout -k 5 290 "$server" --grpc-listen 127.0.0.1:0 --http-listen 127.0.0.1:0 \
  --port-file "$tmp/ports" --db "$tmp/runs.db" --study-db "$tmp/studies.db" --web-dir "$web/dist" \
  --data-dir "$tmp/data" --drain-ms 2000 \
  >"$tmp/server.log" 2>&1 &
pid=$!

for _ in $(seq 300); do
  [ -s "$tmp/ports" ] && break
  kill -0 "$pid" 2>/dev/null || { cat "$tmp/server.log" >&2; die "the server exited before listening"; }
  sleep 0.1
done
[ -s "$tmp/ports" ] || { cat "$tmp/server.log" >&2; die "the server wrote no port file within 30 s"; }
read -r _grpc http <"$tmp/ports"
base="http://127.0.0.1:$http"

# Health: up to 30 s, each probe bounded.
healthy=""
for _ in $(seq 60); do
  if timeout 3 node -e '
    fetch(process.argv[1], { signal: AbortSignal.timeout(2000) })
      .then((r) => process.exit(r.ok ? 0 : 1), () => process.exit(1));' "$base/healthz"; then
    healthy=1
    break
  fi
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.5
done
[ -n "$healthy" ] || { cat "$tmp/server.log" >&2; die "the server did not become healthy at $base/healthz"; }

echo "run_browser_test: wxroute-server at $base (web from $web/dist)"
status=0
WXROUTE_BASE_URL="$base" timeout -k 10 260 node "$here/browser_test.mjs" || status=$?
if [ "$status" -ne 0 ]; then
  echo "--- server log (last 40 lines) ---"
  tail -n 40 "$tmp/server.log" || true
fi
exit "$status"
