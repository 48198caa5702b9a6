#!/bin/sh
# The official postgres image's start-up, the part compose uses: on an empty PGDATA, initdb with
# the superuser POSTGRES_USER whose password is POSTGRES_PASSWORD_FILE's first line, password
# (SCRAM) authentication from any host, and the database POSTGRES_DB; then postgres itself.
set -eu
if [ "${1:-}" = postgres ]; then
  shift
  if [ ! -s "$PGDATA/PG_VERSION" ]; then
    user=${POSTGRES_USER:-postgres}
    db=${POSTGRES_DB:-$user}
    pwfile=${POSTGRES_PASSWORD_FILE:-}
    if [ -z "$pwfile" ] || [ ! -s "$pwfile" ]; then
      echo "entrypoint: POSTGRES_PASSWORD_FILE must name a non-empty file (it is '${pwfile}')" >&2
      exit 1
    fi
    initdb -D "$PGDATA" -U "$user" --pwfile="$pwfile" --auth-local=trust \
      --auth-host=scram-sha-256 --encoding=UTF8 --locale=C.UTF-8 >/dev/null
    echo "host all all all scram-sha-256" >>"$PGDATA/pg_hba.conf"
    echo "listen_addresses = '*'" >>"$PGDATA/postgresql.conf"
    if [ "$db" != postgres ]; then
      echo "CREATE DATABASE \"$db\" OWNER \"$user\";" |
        postgres --single -D "$PGDATA" -j postgres >/dev/null
    fi
    echo "entrypoint: initialised $PGDATA (user $user, database $db)"
  fi
  exec postgres -D "$PGDATA" "$@"
fi
exec "$@"
