# Shell helpers shared by the script tests (source it; bash, set -euo pipefail in the caller).

# npm_ci_into WORKDIR SRC_DIR FILE...: copies SRC_DIR's package.json, package-lock.json and the
# FILEs into WORKDIR and runs `npm ci` there when the lockfile changed since the last install
# (the npm cache makes later installs offline).
npm_ci_into() {
  local workdir=$1 src=$2
  shift 2
  mkdir -p "$workdir"
  cp "$src/package.json" "$src/package-lock.json" "$@" "$workdir/"
  if ! cmp -s "$src/package-lock.json" "$workdir/node_modules/.wxroute-lock" 2>/dev/null; then
    echo "npm ci in $workdir"
    (cd "$workdir" && timeout 300 npm ci --prefer-offline --no-audit --no-fund --loglevel=error)
    cp "$src/package-lock.json" "$workdir/node_modules/.wxroute-lock"
  fi
}

# start_wxroute_server SERVER TMPDIR LIFE_SECONDS [ARG...]: starts SERVER on loopback ports 0
# with a run log and study store in TMPDIR (log in TMPDIR/server.log), waits for its port file and
# for /healthz (30 s each), and sets SERVER_PID and BASE_URL. The caller's EXIT trap should call
# stop_wxroute_server.
start_wxroute_server() {
  local server=$1 tmp=$2 life=$3
  shift 3
  timeout -k 5 "$life" "$server" --grpc-listen 127.0.0.1:0 --http-listen 127.0.0.1:0 \
    --port-file "$tmp/ports" --db "$tmp/runs.db" --study-db "$tmp/studies.db" --drain-ms 2000 \
    "$@" >"$tmp/server.log" 2>&1 &
  SERVER_PID=$!
  local _ http
  for _ in $(seq 300); do
    [ -s "$tmp/ports" ] && break
    kill -0 "$SERVER_PID" 2>/dev/null || { cat "$tmp/server.log" >&2; echo "the server exited before listening" >&2; return 1; }
    sleep 0.1
  done
  [ -s "$tmp/ports" ] || { cat "$tmp/server.log" >&2; echo "the server wrote no port file within 30 s" >&2; return 1; }
  read -r _ http <"$tmp/ports"
  BASE_URL="http://127.0.0.1:$http"
  for _ in $(seq 60); do
    if timeout 3 node -e '
      fetch(process.argv[1], { signal: AbortSignal.timeout(2000) })
        .then((r) => process.exit(r.ok ? 0 : 1), () => process.exit(1));' "$BASE_URL/healthz"; then
      return 0
    fi
    kill -0 "$SERVER_PID" 2>/dev/null || break
    sleep 0.5
  done
  cat "$tmp/server.log" >&2
  echo "the server did not become healthy at $BASE_URL/healthz" >&2
  return 1
}

# stop_wxroute_server: SIGTERM, up to 5 s, then SIGKILL.
stop_wxroute_server() {
  if [ -n "${SERVER_PID:-}" ] && kill -0 "$SERVER_PID" 2>/dev/null; then
    kill -TERM "$SERVER_PID" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$SERVER_PID" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$SERVER_PID" 2>/dev/null || true
    wait "$SERVER_PID" 2>/dev/null || true
  fi
}
