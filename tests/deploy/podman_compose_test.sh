#!/usr/bin/env bash
# The deployment built and run for real: the Dockerfile's images built with podman, and
# deploy/compose.yaml run with podman-compose: PostgreSQL, two wxroute-server replicas, nginx.
#   usage: podman_compose_test.sh [PRESET]
# PRESET: the CMake preset the image's build stage builds with, release (the default) or ci: the
# one the host's build tree was made with, so that the build stage hits the compiler cache that
# build filled.
# Needs root (podman, runc, podman-compose, debootstrap: scripts/setup.sh) and the Debian archive.
#
# 1. debian:bookworm and debian:bookworm-slim made here (no image registry is reachable):
#    debootstrap --variant=minbase from the Debian archive, `podman import`; slim without docs.
# 2. The images, with `--network host` (the build's apt and npm reach the archive and the npm
#    registry as the host does) and the trust store as the build secret ca_bundle (a
#    TLS-inspecting proxy's CA is in it; WXROUTE_CA_BUNDLE names another file, "" none):
#    wxroute (target runtime), wxroute-web (target web), and a PostgreSQL image from Debian's
#    postgresql (tests/deploy/postgres/: the official image cannot be pulled here).
# 3. compose up: postgres (password from a secret file), seed-data, wxroute-server-1 and -2 on
#    the database, web (nginx) published on free loopback ports; each image's HEALTHCHECK run.
# 4. Through nginx: /healthz, a solve; the replica that served it (its own /metrics) killed with
#    SIGKILL; the run fetched through the other replica (inside its container) and through nginx;
#    another solve through nginx.
# 5. Everything torn down on every exit: compose down, containers, images, volumes, networks,
#    mounts, the temporary directory.
#
# All podman state (storage, run root, networks' configuration, volumes, images, temp files) is
# in one mkdtemp directory; podman runs with runc (crun fails on this cgroup layout) and the
# default ulimits cleared (raising rlimits is not permitted here) through CONTAINERS_CONF.
# Each phase's duration is printed ("phase NAME: N s").
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)

fail() { echo "FAIL: $*" >&2; exit 1; }
ok() { echo "ok   $*"; }
preset=${1:-release}
case "$preset" in
  release | ci) ;;
  *) fail "PRESET is '$preset'; allowed: release, ci (the Dockerfile's WXROUTE_PRESET)" ;;
esac
if [ "$(id -u)" -ne 0 ]; then
  echo "SKIP: needs root (podman with its own storage, debootstrap); CI runs as root" >&2
  exit 77
fi
if ! command -v podman >/dev/null; then
  echo "SKIP: no podman (scripts/setup.sh installs it)" >&2
  exit 77
fi
for c in podman runc podman-compose debootstrap curl python3; do
  command -v "$c" >/dev/null || fail "$c is not installed (scripts/setup.sh installs it)"
done

# WXROUTE_PODMAN_KEEP=DIR (by hand, when working on this test): the state in DIR, kept between
# runs, and the images already there reused; containers, volumes and networks still removed.
keep=${WXROUTE_PODMAN_KEEP:-}
if [ -n "$keep" ]; then
  mkdir -p "$keep"
  tmp=$(cd "$keep" && pwd)
  rm -rf "$tmp/tmp" "$tmp/rootfs"
else
  tmp=$(mktemp -d "${TMPDIR:-/tmp}/wxroute-podman.XXXXXX")
fi
chmod 755 "$tmp"
project="wxroute-test-$(basename "$tmp" | tr -dc 'a-zA-Z0-9' | tr 'A-Z' 'a-z')"
mkdir -p "$tmp/root" "$tmp/runroot" "$tmp/cni" "$tmp/tmp" "$tmp/libpod-tmp"
cat >"$tmp/containers.conf" <<EOF
[containers]
default_ulimits = []
[engine]
runtime = "runc"
tmp_dir = "$tmp/libpod-tmp"
events_logger = "none"
[network]
network_backend = "cni"
network_config_dir = "$tmp/cni"
EOF
cat >"$tmp/storage.conf" <<EOF
[storage]
driver = "overlay"
graphroot = "$tmp/root"
runroot = "$tmp/runroot"
EOF
export CONTAINERS_CONF="$tmp/containers.conf" CONTAINERS_STORAGE_CONF="$tmp/storage.conf"

# Nothing downloaded twice. One package archive for the whole run: the .debs the host's apt kept
# (/var/cache/apt/archives, filled by scripts/setup.sh; WXROUTE_APT_ARCHIVES names another, ""
# none) hard-linked into $tmp/apt-archives, which debootstrap takes as its --cache-dir and every
# image build's apt as its /var/cache/apt/archives (a build volume: in no layer). A package is
# used only when its checksum is the one in the archive's index (debootstrap and apt check it;
# a stale one is fetched again); what one step fetches is there for the next.
# The packages fetched (those of debootstrap's base system: the host's apt never downloaded
# them; Node.js for the web build) are kept for the next run in a per-user cache
# (WXROUTE_PODMAN_CACHE, "" none), by the same name and checked the same way.
apt_archives="$tmp/apt-archives"
mkdir -p "$apt_archives/partial"
host_archives=${WXROUTE_APT_ARCHIVES-/var/cache/apt/archives}
deb_cache=${WXROUTE_PODMAN_CACHE-${XDG_CACHE_HOME:-$HOME/.cache}/wxroute-podman}
deb_cache=${deb_cache:+$deb_cache/debs}
for d in "$host_archives" "$deb_cache"; do
  if [ -n "$d" ] && compgen -G "$d/*.deb" >/dev/null; then
    cp -l -n "$d/"*.deb "$apt_archives/" 2>/dev/null || cp -n "$d/"*.deb "$apt_archives/"
  fi
done
echo "NOTE $(find "$apt_archives" -maxdepth 1 -name '*.deb' | wc -l) packages from ${host_archives:-nowhere} and ${deb_cache:-nowhere} in the run's package archive"
keep_debs() {  # the packages this run fetched, into the per-user cache
  [ -n "$deb_cache" ] && mkdir -p "$deb_cache" || return 0
  find "$apt_archives" -maxdepth 1 -name '*.deb' -links 1 -exec cp -l -n {} "$deb_cache/" \; 2>/dev/null
}
# The compiler cache: the host's ccache directory (`make build` fills it: the Makefile compiles
# through ccache), mounted at /ccache, which the build stage uses when it is there. The build
# stage runs make build's cmake commands with this tree's preset and in this tree's path
# (WXROUTE_PRESET, WXROUTE_SRC), so the compiler runs with the same arguments as here; an object
# is reused when the headers it was compiled with are the same too (not when the host's -dev
# packages are older than the archive's, which the image installs), and the image's own objects
# are kept there for the next run. WXROUTE_CCACHE_DIR names another cache directory, "" none.
ccache_dir=${WXROUTE_CCACHE_DIR-$(ccache -k cache_dir 2>/dev/null || true)}
[ -n "$ccache_dir" ] && [ ! -d "$ccache_dir" ] && ccache_dir=""
volumes=(-v "$apt_archives:/var/cache/apt/archives")
[ -n "$ccache_dir" ] && volumes+=(-v "$ccache_dir:/ccache")
echo "NOTE compiler cache: ${ccache_dir:-none}"
export TMPDIR="$tmp/tmp"
PM=(podman --root "$tmp/root" --runroot "$tmp/runroot")
pm() { "${PM[@]}" "$@"; }
compose_file="$repo/deploy/compose.yaml"
PC=(podman-compose --podman-args "--root $tmp/root --runroot $tmp/runroot" -p "$project"
    -f "$compose_file")

cleanup() {
  local rc=$?
  set +e
  if [ "$rc" -ne 0 ] && [ -n "${compose_up:-}" ]; then
    for c in $(pm ps -a --format '{{.Names}}' 2>/dev/null); do
      echo "---- logs of $c (last 40 lines)" >&2
      pm logs --tail 40 "$c" >&2 2>&1
    done
  fi
  if [ -n "${compose_up:-}" ]; then
    timeout 120 "${PC[@]}" down -v -t 5 >"$tmp/down.log" 2>&1 || cat "$tmp/down.log" >&2
  fi
  timeout 60 "${PM[@]}" rm -af -t 0 >/dev/null 2>&1
  timeout 60 "${PM[@]}" pod rm -af >/dev/null 2>&1
  timeout 60 "${PM[@]}" volume rm -af >/dev/null 2>&1
  for n in $(pm network ls --format '{{.Name}}' 2>/dev/null); do
    [ "$n" = podman ] && continue
    br=$(pm network inspect -f '{{.NetworkInterface}}' "$n" 2>/dev/null)
    pm network rm -f "$n" >/dev/null 2>&1
    # The dnsname plugin's rule letting the network's containers ask its dnsmasq stays behind.
    [ -n "$br" ] && iptables -D INPUT -i "$br" -p udp -m udp --dport 53 -j ACCEPT 2>/dev/null
  done
  keep_debs
  if [ -z "$keep" ]; then
    # The images go with the directory (quicker than `podman rmi`); first whatever podman left
    # mounted under it (its storage's own bind mount, overlay layers, shm), deepest first.
    awk -v t="$tmp/" 'index($2, t) == 1 { print $2 }' /proc/mounts | sort -r |
      while read -r m; do umount -l "$m" 2>/dev/null; done
    rm -rf "$tmp"
  fi
  echo "phase total: $((SECONDS - t_total)) s"
  exit "$rc"
}
t_total=$SECONDS
trap cleanup EXIT
trap 'exit 130' INT TERM

t_phase=$SECONDS
phase() { echo "phase $1: $((SECONDS - t_phase)) s"; t_phase=$SECONDS; }

# ---- 1. the Debian base images
suite=bookworm
mirror=${WXROUTE_DEBIAN_MIRROR:-http://deb.debian.org/debian}
mkdir -p "$tmp/tmp"
if [ -n "$keep" ] && pm image exists "debian:$suite" && pm image exists "debian:$suite-slim"; then
  echo "NOTE reusing debian:$suite and debian:$suite-slim from $keep"
else
timeout 1800 debootstrap --variant=minbase --cache-dir="$apt_archives" "$suite" "$tmp/rootfs" "$mirror" >"$tmp/debootstrap.log" 2>&1 ||
  { tail -30 "$tmp/debootstrap.log" >&2; fail "debootstrap $suite $mirror"; }
# The official images' sources (with security updates) and no apt lists or caches.
rm -f "$tmp/rootfs/etc/apt/sources.list"
cat >"$tmp/rootfs/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: http://deb.debian.org/debian
Suites: $suite $suite-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: http://deb.debian.org/debian-security
Suites: $suite-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
# As in the official images: dpkg without a sync per file (a container's file system is thrown
# away if the machine crashes mid-install).
echo force-unsafe-io >"$tmp/rootfs/etc/dpkg/dpkg.cfg.d/docker-apt-speedup"
rm -rf "$tmp/rootfs/var/lib/apt/lists/"* "$tmp/rootfs/var/cache/apt/"*.bin \
  "$tmp/rootfs/var/cache/apt/archives/"*.deb "$tmp/rootfs/var/log/"*.log
tar -C "$tmp/rootfs" -c . | pm import -q --change 'CMD ["bash"]' - "debian:$suite" >/dev/null
# slim: as the official one, without documentation, manual pages and translations, and dpkg
# told not to install them.
cat >"$tmp/rootfs/etc/dpkg/dpkg.cfg.d/docker" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
EOF
find "$tmp/rootfs/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete
rm -rf "$tmp/rootfs/usr/share/man/"* "$tmp/rootfs/usr/share/info/"* "$tmp/rootfs/usr/share/locale/"*
tar -C "$tmp/rootfs" -c . | pm import -q --change 'CMD ["bash"]' - "debian:$suite-slim" >/dev/null
rm -rf "$tmp/rootfs"
fi
pm image exists "debian:$suite" && pm image exists "debian:$suite-slim" || fail "the base images"
ok "debian:$suite and debian:$suite-slim made with debootstrap --variant=minbase and podman import"
phase base-images

# ---- 2. the images
ca=${WXROUTE_CA_BUNDLE-/etc/ssl/certs/ca-certificates.crt}
secret=()
[ -n "$ca" ] && [ -s "$ca" ] && secret=(--secret "id=ca_bundle,src=$ca")
build() {  # build LOG ARG...
  local log=$1
  shift
  timeout 5400 "${PM[@]}" build --runtime runc --network host --format docker --layers "${secret[@]}" \
    "${volumes[@]}" "$@" >"$tmp/$log" 2>&1 || { tail -60 "$tmp/$log" >&2; fail "podman build $* (log above)"; }
}
build_image() {  # build_image IMAGE LOG ARG...: built, or (WXROUTE_PODMAN_KEEP) reused if there
  local image=$1 log=$2
  shift 2
  if [ -n "$keep" ] && pm image exists "$image"; then
    echo "NOTE reusing $image from $keep"
  else
    build "$log" -t "$image" "$@"
  fi
}
build_image localhost/wxroute:latest build-runtime.log --target runtime \
  --build-arg "WXROUTE_PRESET=$preset" --build-arg "WXROUTE_SRC=$repo" "$repo"
grep -A12 '^Cacheable calls' "$tmp/build-runtime.log" | grep -E 'Hits|Misses|Cacheable' | sed 's/^/NOTE ccache in the build stage: /' || true
phase image-runtime
build_image localhost/wxroute-web:latest build-web.log --target web \
  --build-arg "WXROUTE_PRESET=$preset" --build-arg "WXROUTE_SRC=$repo" "$repo"
phase image-web
build_image localhost/wxroute-test-postgres:15 build-postgres.log "$here/postgres"
phase image-postgres
pm run --rm --network none wxroute:latest --help >"$tmp/help.txt" 2>&1 ||
  { cat "$tmp/help.txt" >&2; fail "wxroute-server --help in the image"; }
ok "images wxroute, wxroute-web, wxroute-test-postgres built ($(pm images --format '{{.Repository}}:{{.Tag}} {{.Size}}' | grep -E 'wxroute' | tr '\n' ';'))"

# ---- 3. compose up
# Two free loopback ports for the front end (both sockets held while choosing: two ports).
read -r http_port grpc_port < <(python3 -c '
import socket
a, b = socket.socket(), socket.socket()
a.bind(("127.0.0.1", 0)); b.bind(("127.0.0.1", 0))
print(a.getsockname()[1], b.getsockname()[1])')
python3 -c 'import secrets; print(secrets.token_hex(24), end="")' >"$tmp/postgres-password"
chmod 644 "$tmp/postgres-password"  # read by the postgres and wxroute users in the containers
export WXROUTE_POSTGRES_IMAGE=localhost/wxroute-test-postgres:15
export WXROUTE_POSTGRES_PASSWORD_FILE="$tmp/postgres-password"
export WXROUTE_PUBLISH=127.0.0.1 WXROUTE_HTTP_PORT=$http_port WXROUTE_GRPC_PORT=$grpc_port
cname() { echo "${project}_$1_1"; }
healthy() {  # healthy CONTAINER SECONDS: the image's (or compose's) HEALTHCHECK passes
  local c=$1 n=$2
  for _ in $(seq "$n"); do
    pm healthcheck run "$c" >/dev/null 2>&1 && return 0
    [ "$(pm inspect -f '{{.State.Running}}' "$c" 2>/dev/null)" = true ] || {
      pm logs --tail 40 "$c" >&2
      fail "$c is not running"
    }
    sleep 1
  done
  pm logs --tail 40 "$c" >&2
  fail "$c: HEALTHCHECK still failing after $n s"
}
# podman-compose 1.0.3 starts the services in dependency order but does not wait for their
# depends_on conditions, so they are brought up in steps and waited for here.
compose_up=1
timeout 300 "${PC[@]}" up -d --no-build postgres >"$tmp/up.log" 2>&1 || { cat "$tmp/up.log" >&2; fail "compose up postgres"; }
healthy "$(cname postgres)" 120
ok "postgres healthy (pg_isready)"
timeout 300 "${PC[@]}" up -d --no-build seed-data >>"$tmp/up.log" 2>&1 || { cat "$tmp/up.log" >&2; fail "compose up seed-data"; }
timeout 120 "${PM[@]}" wait "$(cname seed-data)" >"$tmp/seed.rc" || true
[ "$(cat "$tmp/seed.rc")" = 0 ] || { pm logs "$(cname seed-data)" >&2; fail "seed-data exited $(cat "$tmp/seed.rc")"; }
timeout 300 "${PC[@]}" up -d --no-build >>"$tmp/up.log" 2>&1 || { cat "$tmp/up.log" >&2; fail "compose up"; }
for s in wxroute-server-1 wxroute-server-2; do healthy "$(cname "$s")" 120; done
ok "wxroute-server-1 and -2 healthy (curl /healthz) on PostgreSQL"
front="http://127.0.0.1:$http_port"
for _ in $(seq 60); do
  curl -fsS --max-time 3 -o /dev/null "$front/healthz" 2>/dev/null && break
  sleep 1
done
phase compose-up

# ---- 4. through nginx: a solve, the replica that served it killed, the run through the other
code=$(curl -sS --max-time 10 -o "$tmp/healthz" -w '%{http_code}' "$front/healthz") || code=000
[ "$code" = 200 ] && grep -q SERVING "$tmp/healthz" || fail "GET $front/healthz through nginx -> $code $(cat "$tmp/healthz" 2>/dev/null)"
ok "GET /healthz through nginx (published on 127.0.0.1:$http_port) -> 200 SERVING"
solve='{"start":{"lat":-17.53,"lon":-149.83},"finish":{"lat":-9.8,"lon":-139.03},'
solve+='"departure":"2000-07-01T00:00:00Z","datasetId":"tahiti-2000-07","dnNm":20}'
code=$(curl -sS --max-time 180 -o "$tmp/solve.json" -w '%{http_code}' -H 'Content-Type: application/json' \
  --data "$solve" "$front/v1/routes:solve") || code=000
[ "$code" = 200 ] || fail "POST /v1/routes:solve through nginx -> $code $(head -c 300 "$tmp/solve.json")"
read -r run_id hours < <(python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
assert r["reachable"] and 100 < r["voyageHours"] < 400 and r["runId"], r
print(r["runId"], "%.2f" % r["voyageHours"])' "$tmp/solve.json") || fail "the solve's answer: $(head -c 300 "$tmp/solve.json")"
ok "POST /v1/routes:solve Moorea -> Hiva Oa through nginx -> 200, voyageHours $hours, run $run_id"
solves() {  # solves CONTAINER: SolveRoute requests it counted (its own /metrics, inside it)
  pm exec "$1" curl -fsS --max-time 5 http://127.0.0.1:8080/metrics |
    awk '/^wxroute_requests_total\{/ && /SolveRoute/ { n += $NF } END { print n + 0 }'
}
n1=$(solves "$(cname wxroute-server-1)")
n2=$(solves "$(cname wxroute-server-2)")
case "$n1 $n2" in
  "1 0") served=wxroute-server-1 other=wxroute-server-2 ;;
  "0 1") served=wxroute-server-2 other=wxroute-server-1 ;;
  *) fail "expected exactly one replica to count the solve, /metrics say: server-1 $n1, server-2 $n2" ;;
esac
ok "the solve was served by $served (its /metrics count it; $other's do not)"
pm kill --signal KILL "$(cname "$served")" >/dev/null
ok "$served killed (SIGKILL)"
code=$(pm exec "$(cname "$other")" curl -sS --max-time 10 -o /dev/null -w '%{http_code}' \
  "http://127.0.0.1:8080/v1/runs/$run_id") || code=000
[ "$code" = 200 ] || fail "GET /v1/runs/$run_id on $other -> $code"
pm exec "$(cname "$other")" curl -sS --max-time 10 "http://127.0.0.1:8080/v1/runs/$run_id" >"$tmp/run.json"
python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
assert r["id"] == sys.argv[2] and r["method"] == "SolveRoute" and r["statusCode"] == "OK", r
assert "%.2f" % r["voyageHours"] == sys.argv[3], (r["voyageHours"], sys.argv[3])' \
  "$tmp/run.json" "$run_id" "$hours" ||
  fail "GET /v1/runs/$run_id on $other: $(head -c 300 "$tmp/run.json")"
ok "GET /v1/runs/$run_id on $other (written by $served, now killed) -> 200: SolveRoute OK, $hours h"
for i in 1 2 3; do
  rm -f "$tmp/run-nginx.json"
  code=$(curl -sS --max-time 20 -o "$tmp/run-nginx.json" -w '%{http_code}' "$front/v1/runs/$run_id") || code=000
  [ "$code" = 200 ] && grep -q "$run_id" "$tmp/run-nginx.json" ||
    fail "GET /v1/runs/$run_id through nginx (call $i) with $served down -> $code $(head -c 300 "$tmp/run-nginx.json")"
done
ok "GET /v1/runs/$run_id through nginx, three times (each replica's turn), with $served down -> 200"
rm -f "$tmp/solve2.json"
code=$(curl -sS --max-time 180 -o "$tmp/solve2.json" -w '%{http_code}' -H 'Content-Type: application/json' \
  --data "$solve" "$front/v1/routes:solve") || code=000
[ "$code" = 200 ] || fail "a second solve through nginx with $served down -> $code $(head -c 300 "$tmp/solve2.json")"
ok "a second solve through nginx with $served down -> 200"
phase checks

compose_up_ok=1
timeout 180 "${PC[@]}" down -v -t 10 >"$tmp/down.log" 2>&1 || { cat "$tmp/down.log" >&2; fail "compose down"; }
compose_up=""
left=$(pm ps -a --format '{{.Names}}')
[ -z "$left" ] || fail "containers left after compose down: $left"
ok "compose down -v: no container left"
phase compose-down
echo "podman_compose_test: passed"
