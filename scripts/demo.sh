#!/usr/bin/env bash
# make demo: start wxroute-server on loopback with the embedded data, wait for health, route
# Moorea -> Hiva Oa through it, print the table, write route.geojson and route.gpx, stop it.
set -euo pipefail
build=${1:-build/release}
work=$(mktemp -d)
server_pid=""
cleanup() {
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid"
    wait "$server_pid" || true
  fi
  rm -rf "$work"
}
trap cleanup EXIT

"$build/server/wxroute-server" --grpc-listen 127.0.0.1:0 --http-listen 127.0.0.1:0 \
  --db "$work/runs.db" --port-file "$work/ports" >"$work/server.log" 2>&1 &
server_pid=$!
for _ in $(seq 1 100); do
  [ -s "$work/ports" ] && break
  kill -0 "$server_pid" 2>/dev/null || { cat "$work/server.log" >&2; exit 1; }
  sleep 0.1
done
read -r grpc_port http_port <"$work/ports"
for _ in $(seq 1 100); do
  if { exec 3<>"/dev/tcp/127.0.0.1/$http_port" && printf 'GET /healthz HTTP/1.0\r\n\r\n' >&3 &&
       grep -q '"SERVING"' <&3; } 2>/dev/null; then
    break
  fi
  sleep 0.1
done
echo "wxroute-server: gRPC 127.0.0.1:$grpc_port, REST 127.0.0.1:$http_port (healthy)"
"$build/client/wxroute" route --server "127.0.0.1:$grpc_port" \
  --from -17.53,-149.83 --to -9.80,-139.03 --depart 2000-07-01T00:00Z --dn 10 \
  --polar boeck-v2 --weather tahiti-2000-07 --land i --geojson route.geojson --gpx route.gpx
echo "wrote route.geojson and route.gpx"
