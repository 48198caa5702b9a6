#!/bin/sh
# Renders deploy/nginx/wxroute.conf.template: substitutes exactly the five ${...} placeholders
# from the environment (nginx's own $variables are untouched) and refuses to write a file with
# a placeholder left or a value missing. The two upstreams may list several HOST:PORTs separated
# by commas (replicas): each becomes a `server` line of the upstream block.
#   usage: WXROUTE_REST_UPSTREAM=... WXROUTE_GRPC_UPSTREAM=... NGINX_HTTP_LISTEN=... \
#          NGINX_GRPC_LISTEN=... WXROUTE_WEB_ROOT=... render.sh TEMPLATE OUT
set -eu
[ $# -eq 2 ] || { echo "usage: render.sh TEMPLATE OUT" >&2; exit 2; }
template=$1
out=$2
for v in WXROUTE_REST_UPSTREAM WXROUTE_GRPC_UPSTREAM NGINX_HTTP_LISTEN NGINX_GRPC_LISTEN \
         WXROUTE_WEB_ROOT; do
  eval "val=\${$v:-}"
  [ -n "$val" ] || { echo "render.sh: $v is not set" >&2; exit 2; }
  if printf '%s' "$val" | grep -q '[;|{}&\\[:space:]]'; then
    echo "render.sh: $v='$val' holds a character nginx or sed would misread" >&2
    exit 2
  fi
done
for v in WXROUTE_REST_UPSTREAM WXROUTE_GRPC_UPSTREAM; do
  eval "val=\${$v}"
  case ",$val," in
    *,,*) echo "render.sh: $v='$val' has an empty HOST:PORT in its list" >&2; exit 2 ;;
  esac
done
rest=$(printf '%s' "$WXROUTE_REST_UPSTREAM" | sed 's/,/; server /g')
grpc=$(printf '%s' "$WXROUTE_GRPC_UPSTREAM" | sed 's/,/; server /g')
sed -e "s|\${WXROUTE_REST_UPSTREAM}|$rest|g" \
    -e "s|\${WXROUTE_GRPC_UPSTREAM}|$grpc|g" \
    -e "s|\${NGINX_HTTP_LISTEN}|$NGINX_HTTP_LISTEN|g" \
    -e "s|\${NGINX_GRPC_LISTEN}|$NGINX_GRPC_LISTEN|g" \
    -e "s|\${WXROUTE_WEB_ROOT}|$WXROUTE_WEB_ROOT|g" \
    "$template" >"$out.tmp"
if grep -v '^[[:space:]]*#' "$out.tmp" | grep -q '\${'; then
  echo "render.sh: unsubstituted placeholder in $template:" >&2
  grep -n '\${' "$out.tmp" | grep -v '^[0-9]*:[[:space:]]*#' >&2
  rm -f "$out.tmp"
  exit 2
fi
mv "$out.tmp" "$out"
