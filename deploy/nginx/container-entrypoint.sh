#!/bin/sh
# The `web` image's entrypoint: render the template from the environment, check, run nginx.
set -eu
/etc/wxroute-nginx/render.sh /etc/wxroute-nginx/wxroute.conf.template /tmp/wxroute.conf
nginx -t -q -c /etc/wxroute-nginx/nginx-container.conf
exec nginx -c /etc/wxroute-nginx/nginx-container.conf "$@"
