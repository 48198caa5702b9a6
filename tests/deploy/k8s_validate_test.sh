#!/usr/bin/env bash
# deploy/k8s validated offline: no cluster, no network once the npm packages are in place.
#   usage: k8s_validate_test.sh WORKDIR [WXROUTE_SERVER [WXROUTE_CLI]]
# WORKDIR (in the build tree) gets package.json, package-lock.json and validate_k8s.mjs copied
# from here, and `npm ci` from the lockfile (kubernetes-models: the Kubernetes OpenAPI schemas;
# yaml) when the lockfile changed; the npm cache makes later installs offline.
# Then, for deploy/k8s (PostgreSQL, two replicas) and deploy/k8s/sqlite (one replica on SQLite):
# validate_k8s.mjs (schema, strict fields, deployment rules; --self-test on deploy/k8s: broken
# copies that must be rejected); `kubectl kustomize` renders each when kubectl is present; with
# WXROUTE_SERVER, the real server starts with the ConfigMap's server.json and each Deployment's
# arguments (the PostgreSQL URL from the Secret replaced by a SQLite file here: no database;
# tests/deploy/podman_compose_test.sh runs the servers on a real one); with WXROUTE_CLI, the Job's
# `wxroute study` flags exist.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 WORKDIR [WXROUTE_SERVER [WXROUTE_CLI]]" >&2; exit 2; }
workdir=$1
server_bin=${2:-}
cli_bin=${3:-}
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
k8s="$repo/deploy/k8s"
command -v node >/dev/null && command -v npm >/dev/null || { echo "FAIL: node and npm are needed" >&2; exit 1; }

# shellcheck source=../lib/test_lib.sh
source "$here/../lib/test_lib.sh"
npm_ci_into "$workdir" "$here" "$here/validate_k8s.mjs"

timeout 120 node "$workdir/validate_k8s.mjs" --self-test "$k8s"
timeout 120 node "$workdir/validate_k8s.mjs" "$k8s/sqlite"

for dir in "$k8s" "$k8s/sqlite"; do
  if command -v kubectl >/dev/null; then
    timeout 60 kubectl kustomize "$dir" >"$workdir/kustomized.yaml" ||
      { echo "FAIL: kubectl kustomize $dir" >&2; exit 1; }
    echo "ok   kubectl kustomize $dir renders $(grep -c '^kind:' "$workdir/kustomized.yaml") objects offline"
  else
    echo "NOTE kubectl is not installed: $dir/kustomization.yaml checked by validate_k8s.mjs only"
  fi
done

# Values from the manifests, through the same YAML parser: DIR's files and the shared base's.
extract() {  # extract DIR JS-EXPRESSION-ON-docs
  (cd "$workdir" && node --input-type=module -e "
import fs from 'node:fs'; import { parseAllDocuments } from 'yaml';
const docs = ['$1', '$k8s/base'].flatMap(d => fs.readdirSync(d).filter(f => f.endsWith('.yaml'))
  .flatMap(f => parseAllDocuments(fs.readFileSync(d + '/' + f, 'utf8')).map(x => x.toJS())));
const out = ($2);
process.stdout.write(Array.isArray(out) ? out.join('\n') : String(out));")
}

if [ -n "$server_bin" ]; then
  tmp=$(mktemp -d "${TMPDIR:-/tmp}/wxroute-k8s.XXXXXX")
  pid=""
  trap '[ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null; rm -rf "$tmp"' EXIT
  extract "$k8s" "docs.find(d => d?.kind === 'ConfigMap').data['server.json']" |
    sed -e "s|/opt/wxroute/web|$repo/client/web/dist|" -e "s|/var/lib/wxroute|$tmp|g" >"$tmp/server.json"
  printf 'not-used-by-sqlite' >"$tmp/db-password"
  for dir in "$k8s" "$k8s/sqlite"; do
    rm -rf "$tmp/runs" "$tmp/ports"
    mkdir -p "$tmp/runs"
    mapfile -t args < <(extract "$dir" "docs.find(d => d?.kind === 'Deployment').spec.template.spec.containers[0].args")
    # The pod's paths here; the database URL from the Secret a SQLite file; the listen addresses
    # on loopback (flags override the file).
    local_args=()
    prev=""
    for a in "${args[@]}"; do
      a=${a//\/etc\/wxroute\/server.json/$tmp/server.json}
      a=${a//\/etc\/wxroute-db\/password/$tmp/db-password}
      if [ "$prev" = --study-db ]; then
        a=${a//\$(WXROUTE_DB_URL)/\/var\/lib\/wxroute\/runs\/from-secret.studies.db}
      else
        a=${a//\$(WXROUTE_DB_URL)/\/var\/lib\/wxroute\/runs\/from-secret.db}
      fi
      prev=$a
      local_args+=("${a//\/var\/lib\/wxroute/$tmp}")
    done
    "$server_bin" "${local_args[@]}" --grpc-listen 127.0.0.1:0 --http-listen 127.0.0.1:0 \
      --data-dir "$repo/data" --port-file "$tmp/ports" >"$tmp/server.log" 2>&1 &
    pid=$!
    for _ in $(seq 1 200); do
      [ -s "$tmp/ports" ] && break
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.1
    done
    [ -s "$tmp/ports" ] || { cat "$tmp/server.log" >&2; echo "FAIL: wxroute-server rejects $dir's ConfigMap/Deployment arguments" >&2; exit 1; }
    want_db=$tmp/runs/runs.db
    [ "$dir" = "$k8s" ] && want_db=$tmp/runs/from-secret.db
    [ -f "$want_db" ] || { ls "$tmp/runs" >&2; echo "FAIL: $dir: the run log is not at the Deployment's --db ($want_db)" >&2; exit 1; }
    # The readiness probe's path answers 200 SERVING on the REST port (it asks gRPC too).
    ready_path=$(extract "$dir" "docs.find(d => d?.kind === 'Deployment').spec.template.spec.containers[0].readinessProbe.httpGet.path")
    http_port=$(cut -d' ' -f2 "$tmp/ports")
    ready=$(timeout 30 python3 -c "import urllib.request; r = urllib.request.urlopen('http://127.0.0.1:$http_port$ready_path', timeout=20); print(r.status, r.read().decode())") ||
      { cat "$tmp/server.log" >&2; echo "FAIL: $dir: the readiness probe $ready_path does not answer 200" >&2; exit 1; }
    case "$ready" in
      "200 "*'"grpc":"SERVING"'*) echo "ok   $dir: readiness probe GET $ready_path: $ready" ;;
      *) echo "FAIL: $dir: readiness probe $ready_path answered: $ready" >&2; exit 1 ;;
    esac
    kill -TERM "$pid"
    for _ in $(seq 1 200); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    wait "$pid" || { echo "FAIL: wxroute-server did not exit 0 on SIGTERM" >&2; exit 1; }
    pid=""
    echo "ok   wxroute-server starts with the ConfigMap's server.json and $dir's Deployment args (${args[*]})"
  done
fi

if [ -n "$cli_bin" ]; then
  help=$(timeout 10 "$cli_bin" study --help 2>&1 || true)
  if grep -q 'Usage: wxroute study' <<<"$help"; then
    mapfile -t flags < <(extract "$k8s" "docs.find(d => d?.kind === 'Job').spec.template.spec.containers[0].args.filter(a => String(a).startsWith('--'))")
    for f in "${flags[@]}"; do
      grep -q -- "$f\b" <<<"$help" || { echo "FAIL: wxroute study has no $f (the Job passes it)" >&2; exit 1; }
    done
    echo "ok   wxroute study accepts the Job's flags: ${flags[*]}"
  else
    echo "FAIL: \`wxroute study --help\` did not print its usage; the Job's flags cannot be checked" >&2
    exit 1
  fi
fi
echo "k8s_validate_test: passed"
