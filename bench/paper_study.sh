#!/usr/bin/env bash
# The paper-scale study (issue 5): Upolu -> Moorea, departures every 6 h through 1985 (1457),
# 21 performance factors, grids 10/15/20 nm, the Boeck canoe, land at GSHHG i, on a synthetic
# 1985 field written by `wxroute weather synth` (wind and waves, 0.5 deg, 6-hourly).
#
# Usage: bench/paper_study.sh BUILD_DIR [local|server] [WORK_DIR]
#   local:  `wxroute study --local --parallel 2` (the solver in the CLI's process, 2 threads)
#   server: one wxroute-server on loopback with 2 workers and `wxroute study --server`
# Prints the wall time, solves per second and the study's statistics; the figures and CSV
# tables go to WORK_DIR/out-MODE.
set -euo pipefail
build=${1:-build/release}
mode=${2:-local}
work=${3:-$(mktemp -d /tmp/wxroute-paper.XXXXXX)}
cli="$build/client/wxroute"
server_bin="$build/server/wxroute-server"
mkdir -p "$work"
field="$work/synthetic-1985.nc"

echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "date: $(date -u +%Y-%m-%dT%H:%MZ)  mode: $mode  work: $work"
if [[ ! -f "$field" ]]; then
  /usr/bin/time -f "weather synth: %e s, %M KiB peak" "$cli" weather synth \
    --region=-26,-179,-7,-143 --from 1984-12-31T18:00Z --to 1986-01-31T00:00Z --step 6h \
    --res 0.5 --seed 1985 --no-currents -o "$field"
fi

study=(study --from=-13.917,-171.750 --to=-17.530,-149.830
       --depart-from 1985-01-01T00:00Z --depart-to 1985-12-31T00:00Z --every 6h
       --factors 0.5:1.5:0.05 --ladder 10,15,20 --polar boeck-v2 --land i
       --store "$work/studies-$mode.db" --out "$work/out-$mode")
rm -f "$work/studies-$mode.db"*

if [[ "$mode" == local ]]; then
  /usr/bin/time -f "wall %e s, user %U s, sys %S s, peak %M KiB" \
    "$cli" "${study[@]}" --weather "$field" --local --parallel 2
else
  # A data directory with a manifest for the synthetic field, and the shipped polars.
  data="$work/data"
  mkdir -p "$data/weather"
  ln -sfn "$(cd "$(dirname "$0")/.." && pwd)/data/polars" "$data/polars"
  cp -f "$field" "$data/weather/"
  sha=$(sha256sum "$field" | cut -d' ' -f1)
  cat >"$data/weather/synthetic-1985.json" <<EOF
{"id": "synthetic-1985", "description": "Synthetic trade winds and waves for 1985 (seed 1985)",
 "licence": "generated", "attribution": "wxroute weather synth",
 "files": [{"path": "synthetic-1985.nc", "sha256": "$sha"}]}
EOF
  "$server_bin" --grpc-listen 127.0.0.1:0 --http-listen 127.0.0.1:0 --db "$work/runs.db" \
    --study-db "$work/server-studies.db" --data-dir "$data" --workers 2 \
    --port-file "$work/ports" >"$work/wxroute-server.log" 2>&1 &
  pid=$!
  trap 'kill $pid 2>/dev/null || true; wait $pid 2>/dev/null || true' EXIT
  for _ in $(seq 100); do [[ -s "$work/ports" ]] && break; sleep 0.1; done
  grpc=$(cut -d' ' -f1 "$work/ports")
  /usr/bin/time -f "wall %e s, user %U s, sys %S s (client), peak %M KiB (client)" \
    "$cli" "${study[@]}" --weather synthetic-1985 --server "127.0.0.1:$grpc" --parallel 4
  echo "server peak RSS: $(awk '/VmHWM/ {print $2, $3}' /proc/$pid/status)"
fi
