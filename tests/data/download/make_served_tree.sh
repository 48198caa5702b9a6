#!/usr/bin/env bash
# Rebuilds served/ from gfs_1p00_2017090618_f000-f144_caribbean.grib2 (see README.md): the real
# GRIB messages of each forecast step concatenated unchanged into one file per step, with an
# inventory in the real layout of each source: NOAA's wgrib2-style .idx beside a GFS 1° file, and
# ECMWF open data's JSON-lines .index beside an IFS file. Needs ecCodes' tools (grib_ls, grib_copy).
set -euo pipefail
cd "$(dirname "$0")"
src=gfs_1p00_2017090618_f000-f144_caribbean.grib2
rm -rf served
noaa=served/noaa/gfs.20170906/18/atmos
ecmwf=served/ecmwf/20170906/18z/ifs/0p25/oper
mkdir -p "$noaa" "$ecmwf"
for step in $(seq 0 3 144); do
  fff=$(printf '%03d' "$step")
  grib_copy -w stepRange="$step" "$src" "$noaa/gfs.t18z.pgrb2.1p00.f$fff"
  cp "$noaa/gfs.t18z.pgrb2.1p00.f$fff" "$ecmwf/20170906180000-${step}h-oper-fc.grib2"
  n=0
  at=0
  : >"$noaa/gfs.t18z.pgrb2.1p00.f$fff.idx"
  : >"$ecmwf/20170906180000-${step}h-oper-fc.index"
  while read -r length short; do
    n=$((n + 1))
    case "$short" in
      10u) var=UGRD lev="10 m above ground" param=10u ;;
      10v) var=VGRD lev="10 m above ground" param=10v ;;
      prmsl) var=PRMSL lev="mean sea level" param=msl ;;
      *) echo "unexpected $short" >&2; exit 1 ;;
    esac
    if [ "$step" -eq 0 ]; then fc=anl; else fc="$step hour fcst"; fi
    echo "$n:$at:d=2017090618:$var:$lev:$fc:" >>"$noaa/gfs.t18z.pgrb2.1p00.f$fff.idx"
    echo "{\"domain\": \"g\", \"date\": \"20170906\", \"time\": \"1800\", \"expver\": \"0001\", \"class\": \"od\", \"type\": \"fc\", \"stream\": \"oper\", \"step\": \"$step\", \"levtype\": \"sfc\", \"param\": \"$param\", \"_offset\": $at, \"_length\": $length}" \
      >>"$ecmwf/20170906180000-${step}h-oper-fc.index"
    at=$((at + length))
  done < <(grib_ls -p totalLength,shortName "$noaa/gfs.t18z.pgrb2.1p00.f$fff" | awk 'NR>2 && NF==2 && $1 ~ /^[0-9]+$/')
  [ "$at" -eq "$(stat -c %s "$noaa/gfs.t18z.pgrb2.1p00.f$fff")" ] || { echo "f$fff: lengths do not add up" >&2; exit 1; }
done
