#!/usr/bin/env python3
"""The Dockerfile and compose.yaml, checked without a container engine.

  dockerfile_test.py WXROUTE_SERVER WXROUTE_CLI

- The build stage runs scripts/setup.sh and the very commands `make build` runs (taken from
  `make -n`, not copied here): the same preset and build directory; `make web` when the Makefile
  has that target.
- Every stage is Debian 12; the runtime and web stages end with a non-root USER and a HEALTHCHECK
  whose program is installed in that stage; the runtime stage EXPOSEs 50051 and 8080.
- The runtime stage installs a package for every shared library the real binaries need (readelf
  NEEDED -> dpkg -S), and copies the binaries from the build directory make uses.
- The runtime CMD and each compose file's server commands are accepted by the real wxroute-server:
  it starts with them (addresses moved to 127.0.0.1:0, paths to a temporary directory, PostgreSQL
  URLs to SQLite files) and drains on SIGTERM. compose.yaml: two or more replicas on one
  PostgreSQL database (the official image), the password from a declared secret file, never in the
  URL, nginx's upstreams all of them; compose.sqlite.yaml: one server on SQLite.
- The web image's nginx.conf with the rendered template passes `nginx -t`.
- .dockerignore keeps build trees and node_modules out of the context.
"""
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
passed = 0


def fail(msg):
    print(f"FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def ok(msg):
    global passed
    passed += 1
    print(f"ok   {msg}")


def note(msg):
    print(f"NOTE {msg}")


def parse_dockerfile(path):
    """[(stage_name, [(INSTRUCTION, args)])], continuation lines joined, comments dropped."""
    text = open(path).read()
    lines, cur = [], ""
    for raw in text.splitlines():
        s = raw.strip()
        if not cur and (not s or s.startswith("#")):
            continue
        if s.startswith("#"):
            continue
        if s.endswith("\\"):
            cur += s[:-1] + " "
            continue
        cur += s
        lines.append(cur)
        cur = ""
    stages, defaults = [], {}
    for line in lines:
        instr, _, args = line.partition(" ")
        instr = instr.upper()
        if instr == "ARG":
            # Build arguments as they are without --build-arg: their defaults substituted below.
            name, eq, value = args.strip().partition("=")
            if eq:
                defaults[name] = value.strip('"')
            elif name not in defaults:
                fail(f"ARG {name} has no default")
            continue
        for name, value in defaults.items():
            var = rf"\$(?:\{{{name}\}}|{name}\b)"
            args = re.sub(rf'"([^"\s]*){var}([^"\s]*)"', rf"\g<1>{value}\g<2>", args)
            args = re.sub(var, value, args)
        if instr == "FROM":
            m = re.match(r"(\S+)(?:\s+AS\s+(\S+))?", args, re.I)
            stages.append({"image": m.group(1), "name": m.group(2) or str(len(stages)), "ins": []})
        elif stages:
            stages[-1]["ins"].append((instr, re.sub(r"\s+", " ", args).strip()))
    return stages


def make_commands(target):
    """The commands `make TARGET` runs outside CI, in order (None when there is no such target).

    With -B (as in a fresh checkout, every file target out of date), so that the list does not
    depend on the time stamps in this tree (client/web/dist, node_modules)."""
    env = dict(os.environ)
    env.pop("CI", None)
    r = subprocess.run(["make", "-n", "-s", "-B", "-C", REPO, target], capture_output=True,
                       text=True, env=env, timeout=60)
    if r.returncode != 0:
        return None
    return [l.strip() for l in r.stdout.splitlines() if l.strip()]


def normalise(cmd):
    cmd = re.sub(r"\s*>\s*/dev/null", "", cmd)
    cmd = re.sub(r"\s+-j\s*(\"\$\(nproc\)\"|\$\(nproc\)|\d+)", " -j N", cmd)
    return re.sub(r"\s+", " ", cmd).strip()


def run_commands(stage):
    out = []
    for instr, args in stage["ins"]:
        if instr == "RUN":
            out += [normalise(c) for c in re.split(r"\s*&&\s*", args)]
    return out


def package_of(path):
    real = os.path.realpath(path)
    candidates = [real, path]
    for p in list(candidates):
        if p.startswith("/usr/lib/"):
            candidates.append(p[len("/usr"):])
        elif p.startswith("/lib/"):
            candidates.append("/usr" + p)
    for p in candidates:
        r = subprocess.run(["dpkg", "-S", p], capture_output=True, text=True)
        if r.returncode == 0:
            return r.stdout.split(":")[0].strip()
    return None


def needed_packages(binary):
    r = subprocess.run(["ldd", binary], capture_output=True, text=True, timeout=30)
    paths = dict(re.findall(r"^\s*(\S+) => (/\S+)", r.stdout, re.M))
    d = subprocess.run(["readelf", "-d", binary], capture_output=True, text=True, timeout=30)
    needed = re.findall(r"\(NEEDED\)\s+Shared library: \[(.+?)\]", d.stdout)
    pkgs = {}
    for lib in needed:
        if lib not in paths:
            fail(f"{binary}: {lib} is not found by ldd")
        pkgs[lib] = package_of(paths[lib])
    return pkgs


def run_server(server, args, label, work):
    """Starts the real server with ARGS (+ a port file); healthy within 20 s, exit 0 on SIGTERM."""
    port_file = os.path.join(work, f"ports-{label}")
    log = open(os.path.join(work, f"server-{label}.log"), "w")
    p = subprocess.Popen([server] + args + ["--port-file", port_file], stdout=log,
                         stderr=subprocess.STDOUT)
    try:
        deadline = time.time() + 20
        while time.time() < deadline and not (os.path.exists(port_file) and
                                                os.path.getsize(port_file) > 0):
            if p.poll() is not None:
                break
            time.sleep(0.1)
        if p.poll() is not None or not os.path.exists(port_file):
            log.close()
            fail(f"wxroute-server {' '.join(args)} did not start ({label}):\n"
                 + open(log.name).read()[-2000:])
        grpc_port, http_port = open(port_file).read().split()
        body = subprocess.run(["curl", "-sS", "--max-time", "5",
                               f"http://127.0.0.1:{http_port}/healthz"],
                              capture_output=True, text=True).stdout
        if "SERVING" not in body:
            fail(f"{label}: /healthz answered {body!r}")
        p.send_signal(signal.SIGTERM)
        rc = p.wait(timeout=20)
        if rc != 0:
            fail(f"{label}: wxroute-server exited {rc} on SIGTERM")
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        log.close()


def localise(args, work, repo_data):
    """Container addresses and paths -> loopback and the temporary directory."""
    out = []
    for a in args:
        a = re.sub(r"0\.0\.0\.0:\d+", "127.0.0.1:0", a)
        a = a.replace("/var/lib/wxroute/data", repo_data).replace("/opt/wxroute/data", repo_data)
        a = a.replace("/opt/wxroute/web", os.path.join(REPO, "client", "web", "dist"))
        a = a.replace("/var/lib/wxroute", work)
        out.append(a)
    return out


def compose_default(value):
    """${VAR:-default} -> default, as compose does with VAR unset."""
    return re.sub(r"\$\{\w+:-([^}]*)\}", r"\1", str(value))


def check_compose(name, server, work, data, stages, replicated):
    """deploy/NAME: the wxroute services' commands start the real server; builds, volumes, and
    (replicated) PostgreSQL shared by two replicas with the password from a secret, nginx in front
    of both; (not replicated) one SQLite server."""
    import yaml  # python3-yaml (scripts/setup.sh)
    doc = yaml.safe_load(open(os.path.join(REPO, "deploy", name)))
    services = doc.get("services") or fail(f"{name}: no services")
    for svc in services.values():
        target = (svc.get("build") or {}).get("target")
        if target and target not in stages:
            fail(f"{name} builds target {target}, which the Dockerfile has not")
    servers = {n: s for n, s in services.items()
               if str(s.get("image", "")).startswith("wxroute:") and s.get("command")}
    web = services.get("web") or fail(f"{name}: no web service")
    upstream = web["environment"]["WXROUTE_REST_UPSTREAM"].split(",")
    grpc_upstream = web["environment"]["WXROUTE_GRPC_UPSTREAM"].split(",")
    if sorted(u.split(":")[0] for u in upstream) != sorted(servers) or \
            sorted(u.split(":")[0] for u in grpc_upstream) != sorted(servers):
        fail(f"{name}: nginx's upstreams {upstream} {grpc_upstream} are not the servers {sorted(servers)}")
    dbs = set()
    for sname, svc in servers.items():
        args = [compose_default(a) for a in svc["command"]]
        opts = dict(a[2:].split("=", 1) for a in args if a.startswith("--") and "=" in a)
        db, study_db = opts.get("db", ""), opts.get("study-db", "")
        dbs.add((db, study_db))
        if replicated:
            if not db.startswith("postgresql://") or not study_db.startswith("postgresql://"):
                fail(f"{name} {sname}: --db/--study-db are not PostgreSQL URLs: {db} {study_db}")
            if re.match(r"postgresql://[^@/]*:[^@/]*@", db):
                fail(f"{name} {sname}: a password in the --db URL")
            secret_files = [f"/run/secrets/{s if isinstance(s, str) else s['source']}"
                            for s in svc.get("secrets", [])]
            if opts.get("db-password-file") not in secret_files:
                fail(f"{name} {sname}: --db-password-file {opts.get('db-password-file')} is not one"
                     f" of its secrets {secret_files}")
            for s in svc.get("secrets", []):
                if (s if isinstance(s, str) else s["source"]) not in (doc.get("secrets") or {}):
                    fail(f"{name}: secret {s} is not declared")
            pg = services.get(urllib.parse.urlsplit(db).hostname) or \
                fail(f"{name}: no service {urllib.parse.urlsplit(db).hostname} (the --db host)")
            if not re.match(r"(docker\.io/library/)?postgres:", compose_default(pg["image"])):
                fail(f"{name}: the database runs {pg['image']}, not the official postgres image")
            # The real server with this command, on SQLite files instead (no PostgreSQL here:
            # tests/deploy/podman_compose_test.sh runs the very file with one).
            args = [a for a in args if not a.startswith(("--db=", "--study-db=",
                                                         "--db-password-file="))]
            args += [f"--db={work}/runs/{sname}.db", f"--study-db={work}/runs/{sname}.studies.db"]
        run_server(server, localise(args, work, data), f"{name} {sname}", work)
        ok(f"{name}: wxroute-server starts with {sname}'s command ({' '.join(args)})")
    if replicated:
        if len(servers) < 2 or len(dbs) != 1:
            fail(f"{name}: expected at least two replicas on one database, got {sorted(servers)} on {dbs}")
        ok(f"{name}: {len(servers)} replicas ({', '.join(sorted(servers))}) on one PostgreSQL database,"
           " the password from a secret file, nginx in front of them all")
    else:
        if len(servers) != 1 or not next(iter(dbs))[0].startswith("/var/lib/wxroute/runs/"):
            fail(f"{name}: expected one server on a SQLite run log in the runs volume, got {dbs}")
        if "runs" not in (doc.get("volumes") or {}):
            fail(f"{name}: declares no volume runs")
        ok(f"{name}: one server on SQLite (the runs volume), nginx in front")
    if "datasets" not in (doc.get("volumes") or {}):
        fail(f"{name}: declares no volume datasets")


def main():
    if len(sys.argv) != 3:
        print("usage: dockerfile_test.py WXROUTE_SERVER WXROUTE_CLI", file=sys.stderr)
        sys.exit(2)
    server, cli = sys.argv[1], sys.argv[2]
    stages = parse_dockerfile(os.path.join(REPO, "Dockerfile"))
    by_name = {s["name"]: s for s in stages}
    for s in stages:
        if not re.match(r"debian:bookworm(-slim)?$", s["image"]):
            fail(f"stage {s['name']} is FROM {s['image']}, not Debian 12 (debian:bookworm)")
    ok(f"stages {', '.join(s['name'] + ' (' + s['image'] + ')' for s in stages)}: all Debian 12")
    build = by_name.get("build") or fail("no stage named build")
    runtime = stages[-1]
    if runtime["name"] != "runtime":
        fail("the last (default) stage must be runtime, the server image")

    # ---- the build stage runs what make runs
    cmds = run_commands(build)
    make_build = make_commands("build") or fail("`make -n build` failed")
    print(f"     make build runs: {' ; '.join(make_build)}")
    make_web = make_commands("web")
    if make_web is not None and "make web" in cmds:
        # make build's prerequisite `web` runs as `make web` in the image: checked below.
        web_only = {normalise(c) for c in make_web} - {normalise("bash scripts/setup.sh")}
        make_build = [c for c in make_build if normalise(c) not in web_only]
    copied_setup = any(i == "COPY" and "scripts/setup.sh" in a for i, a in build["ins"])
    if not copied_setup:
        fail("the build stage does not COPY scripts/setup.sh")
    for mc in make_build:
        want = normalise(mc)
        if not any(c == want or c.startswith(want + " --target ") for c in cmds):
            fail(f"the build stage does not run `{want}` (make build does); it runs: {cmds}")
    ok("the build stage runs scripts/setup.sh and make build's cmake commands: "
       + "; ".join(normalise(c) for c in make_build))
    targets = [c.split("--target", 1)[1].split() for c in cmds if "--target" in c]
    if targets:
        note(f"the image builds only the targets {' '.join(targets[0])} of `cmake --build`"
             " (make build builds everything, tests and benchmarks included)")
    build_dir = next(re.search(r"cmake --build (\S+)", c).group(1) for c in make_build
                     if c.startswith("cmake --build"))

    if make_web is None:
        fail("the Makefile has no `web` target: the Dockerfile's `make web` would fail")
    else:
        web_cmds = [normalise(c) for c in make_web]
        if "make web" not in cmds and not all(any(w in c for c in cmds) for w in web_cmds
                                              if "setup.sh" not in w):
            fail(f"the build stage runs neither `make web` nor its commands {web_cmds}")
        ok(f"the build stage runs make web ({' ; '.join(web_cmds)})")

    # ---- non-root users, health checks, ports
    for s in (runtime, by_name.get("web")):
        if s is None:
            fail("no web stage")
        users = [a for i, a in s["ins"] if i == "USER"]
        if not users or users[-1].split(":")[0] in ("root", "0"):
            fail(f"stage {s['name']}: no non-root USER")
        hc = [a for i, a in s["ins"] if i == "HEALTHCHECK"]
        if not hc or "NONE" in hc[-1]:
            fail(f"stage {s['name']}: no HEALTHCHECK")
        installs = " ".join(a for i, a in s["ins"] if i == "RUN" and "apt-get install" in a)
        prog = "curl" if "curl" in hc[-1] else None
        if prog and not re.search(rf"\b{prog}\b", installs):
            fail(f"stage {s['name']}: the HEALTHCHECK runs {prog}, which the stage does not install")
        ok(f"stage {s['name']}: USER {users[-1]}, HEALTHCHECK {hc[-1][:90]}")
    exposed = " ".join(a for i, a in runtime["ins"] if i == "EXPOSE").split()
    if not {"50051", "8080"} <= set(exposed):
        fail(f"runtime EXPOSEs {exposed}, not 50051 and 8080")
    if "/healthz" not in [a for i, a in runtime["ins"] if i == "HEALTHCHECK"][-1] or \
            "8080" not in [a for i, a in runtime["ins"] if i == "HEALTHCHECK"][-1]:
        fail("the runtime HEALTHCHECK does not ask http://127.0.0.1:8080/healthz")

    # ---- runtime libraries: a package for every library the binaries need
    runtime_install = " ".join(a for i, a in runtime["ins"] if i == "RUN" and "apt-get install" in a)
    installed = set(re.findall(r"[a-z0-9][a-z0-9.+-]+", runtime_install))
    base = {"libc6", "libgcc-s1", "libstdc++6"}  # in debian:bookworm-slim already
    missing = {}
    for b in (server, cli):
        for lib, pkg in needed_packages(b).items():
            if pkg is None:
                fail(f"{b}: no Debian package owns {lib}")
            if pkg not in installed and pkg not in base:
                missing[lib] = pkg
    if missing:
        fail(f"the runtime stage lacks packages for: {missing}")
    ok("the runtime stage installs a package for every library wxroute-server and wxroute need")
    copies = [a for i, a in runtime["ins"] if i == "COPY" and "--from=build" in a]
    for binary in ("server/wxroute-server", "client/wxroute"):
        if not any(f"/src/{build_dir}/{binary}" in c for c in copies):
            fail(f"the runtime stage does not copy /src/{build_dir}/{binary}")
    if not any("/src/data" in c for c in copies):
        fail("the runtime stage does not copy the embedded data")
    if "gmt-gshhg-low" not in installed:
        fail("the runtime stage does not install gmt-gshhg-low (coastlines)")
    ok(f"the runtime stage copies the binaries from {build_dir} (make's build directory), data/,"
       " and installs GSHHG")

    # ---- the real server accepts the image's CMD and compose's command
    import json
    work = tempfile.mkdtemp(prefix="wxroute-docker.")
    try:
        os.makedirs(os.path.join(work, "runs"))
        cmd = [a for i, a in runtime["ins"] if i == "CMD"]
        entry = [a for i, a in runtime["ins"] if i == "ENTRYPOINT"]
        if json.loads(entry[-1]) != ["wxroute-server"]:
            fail(f"the runtime ENTRYPOINT is {entry[-1]}, not [\"wxroute-server\"]")
        cmd_args = json.loads(cmd[-1])
        if "--grpc-listen" not in cmd_args or "0.0.0.0:50051" not in cmd_args or \
                "0.0.0.0:8080" not in cmd_args:
            fail(f"the runtime CMD does not listen on 0.0.0.0:50051 and 0.0.0.0:8080: {cmd_args}")
        data = os.path.join(REPO, "data")
        run_server(server, localise(cmd_args, work, data), "Dockerfile CMD", work)
        ok(f"wxroute-server starts with the image's CMD ({' '.join(cmd_args)}) and drains on SIGTERM")

        check_compose("compose.yaml", server, work, data, by_name, replicated=True)
        check_compose("compose.sqlite.yaml", server, work, data, by_name, replicated=False)

        # ---- the web image's nginx.conf + the rendered template: nginx -t
        nginx = shutil.which("nginx") or "/usr/sbin/nginx"
        main_conf = open(os.path.join(REPO, "deploy", "nginx", "nginx-container.conf")).read()
        main_conf = main_conf.replace("/tmp/", work + "/")
        open(os.path.join(work, "nginx.conf"), "w").write(main_conf)
        env = dict(os.environ, WXROUTE_REST_UPSTREAM="127.0.0.1:8080",
                   WXROUTE_GRPC_UPSTREAM="127.0.0.1:50051", NGINX_HTTP_LISTEN="127.0.0.1:8080",
                   NGINX_GRPC_LISTEN="127.0.0.1:50051", WXROUTE_WEB_ROOT=work)
        subprocess.run([os.path.join(REPO, "deploy", "nginx", "render.sh"),
                        os.path.join(REPO, "deploy", "nginx", "wxroute.conf.template"),
                        os.path.join(work, "wxroute.conf")], env=env, check=True, timeout=30)
        t = subprocess.run([nginx, "-t", "-p", work + "/", "-c", os.path.join(work, "nginx.conf")],
                           capture_output=True, text=True, timeout=30)
        if t.returncode != 0:
            fail(f"nginx -t rejects the web image's config: {t.stderr}")
        ok("the web image's nginx.conf with the rendered template passes nginx -t")
    finally:
        shutil.rmtree(work, ignore_errors=True)

    ignore = open(os.path.join(REPO, ".dockerignore")).read().split()
    for pat in ("build", "build-*", "**/node_modules"):
        if pat not in ignore:
            fail(f".dockerignore does not exclude {pat}")
    ok(".dockerignore excludes build, build-* and node_modules")
    print(f"dockerfile_test: {passed} checks passed")


if __name__ == "__main__":
    main()
