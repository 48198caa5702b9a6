#!/usr/bin/env bash
# The paper-scale study (issue 5): Upolu -> Moorea, departures every 6 h through 1985 (1457),
# 21 performance factors, the Boeck canoe, land at GSHHG i, on a synthetic 1985 field written by
# `wxroute weather synth` (wind and waves, 0.5 deg, 6-hourly).
#
# Usage: bench/paper_study.sh BUILD_DIR [local|server] [WORK_DIR] [default|paper]
#   local:  `wxroute study --local --parallel 2` (the solver in the CLI's process, 2 threads)
#   server: one wxroute-server on loopback with 2 workers and `wxroute study --server`
#   default: the default method (converging lattice, hull arcs, the study's default ladder
#            10, 12.5, 15, 17.5, 20 nm, least-squares error bars); paper: `--lattice paper`
#            (the paper's lattice and arcs, grids 10/15/20 nm, Celik's GCI)
# DEPART_TO (e.g. 1985-01-31T18:00Z) ends the schedule early: a stated fraction of the study.
# Prints the wall time, the load average, solves per second and the study's statistics; the
# figures and CSV tables go to WORK_DIR/out-MODE-METHOD.
set -euo pipefail
build=${1:-build/release}
mode=${2:-local}
work=${3:-$(mktemp -d /tmp/wxroute-paper.XXXXXX)}
method=${4:-default}
depart_to=${DEPART_TO:-1985-12-31T00:00Z}
case "$method" in
  default) discretisation=() ;;
  paper) discretisation=(--lattice paper --ladder 10,15,20) ;;
  *) echo "method must be default or paper, not $method" >&2; exit 2 ;;
esac
cli="$build/client/wxroute"
server_bin="$build/server/wxroute-server"
mkdir -p "$work"
field="$work/synthetic-1985.nc"

echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "date: $(date -u +%Y-%m-%dT%H:%MZ)  mode: $mode  method: $method  departures to: $depart_to  work: $work"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
if [[ ! -f "$field" ]]; then
  /usr/bin/time -f "weather synth: %e s, %M KiB peak" "$cli" weather synth \
    --region=-26,-179,-7,-143 --from 1984-12-31T18:00Z --to 1986-01-31T00:00Z --step 6h \
    --res 0.5 --seed 1985 --no-currents -o "$field"
fi

study=(study --from=-13.917,-171.750 --to=-17.530,-149.830
       --depart-from 1985-01-01T00:00Z --depart-to "$depart_to" --every 6h
       --factors 0.5:1.5:0.05 "${discretisation[@]}" --polar boeck-v2 --land i
       --store "$work/studies-$mode-$method.db" --out "$work/out-$mode-$method")
rm -f "$work/studies-$mode-$method.db"*
# The load average over the run, sampled every 10 s (other work on the machine slows the study).
(while sleep 10; do cut -d' ' -f1 /proc/loadavg; done >"$work/load-$mode-$method.txt") &
sampler=$!
report_load() {
  kill "$sampler" 2>/dev/null || true
  awk '{s += $1; if ($1 > m) m = $1; n++} END {if (n) printf "load average during the run: mean %.2f, max %.2f over %d samples\n", s / n, m, n}' \
    "$work/load-$mode-$method.txt"
}

if [[ "$mode" == local ]]; then
  /usr/bin/time -f "wall %e s, user %U s, sys %S s, peak %M KiB" \
    "$cli" "${study[@]}" --weather "$field" --local --parallel 2
  report_load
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
  trap 'kill $pid 2>/dev/null || true; wait $pid 2>/dev/null || true; kill $sampler 2>/dev/null || true' EXIT
  for _ in $(seq 100); do [[ -s "$work/ports" ]] && break; sleep 0.1; done
  grpc=$(cut -d' ' -f1 "$work/ports")
  /usr/bin/time -f "wall %e s, user %U s, sys %S s (client), peak %M KiB (client)" \
    "$cli" "${study[@]}" --weather synthetic-1985 --server "127.0.0.1:$grpc" --parallel 4
  echo "server peak RSS: $(awk '/VmHWM/ {print $2, $3}' /proc/$pid/status)"
  report_load
fi
