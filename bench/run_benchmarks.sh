#!/usr/bin/env bash
# Runs the benchmarks and prints the figures recorded in bench/RESULTS.md.
# Usage: bench/run_benchmarks.sh BUILD_DIR
set -euo pipefail
build=${1:-build/release}
echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
echo
"$build/bench/arc_kernel_bench" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
echo
"$build/bench/route_bench"
echo
"$build/bench/ensemble_bench"
echo
"$build/bench/data_bench"
echo
"$build/bench/forecast_load_bench" 2>&1 | grep -v "\[info\]"
echo
"$build/bench/land_bench"
echo
"$build/bench/serve_bench" 2>&1 | grep -v "\[info\]"
