#!/usr/bin/env bash
# make demo-forecast: the embedded GFS forecast (what it holds), then a passage of several days
# routed on it in process: Beaufort, North Carolina -> Bermuda leaving 2017-09-06T18Z, with its
# error bar; writes forecast_route.geojson and forecast_route.gpx.
set -euo pipefail
build=${1:-build/release}
"$build/client/wxroute" datasets --local gfs-2017-09-06-caribbean
echo
"$build/client/wxroute" route --local \
  --from 34.60,-76.60 --to 32.40,-64.60 --depart 2017-09-06T18:00Z --dn 10 \
  --polar first40-orgi --weather gfs-2017-09-06-caribbean --land i \
  --geojson forecast_route.geojson --gpx forecast_route.gpx
echo "wrote forecast_route.geojson and forecast_route.gpx"
