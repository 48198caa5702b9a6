#!/usr/bin/env python3
"""The download tests' HTTP server: serves a folder on 127.0.0.1 (port 0) with Range requests,
and misbehaves on purpose by the URL's first path component:

  /ok/PATH        serves PATH (Range requests answered 206 with Content-Range)
  /truncate/PATH  Range answers announce the full length and close the connection halfway
  /stall/PATH     Range answers send half the bytes and then nothing (until the server stops)
  /wronglen/PATH  Range answers are 206 but 100 bytes short, with a matching Content-Length
  /flaky/PATH     the first request for each URL and range answers 503, later ones are served
  /gate/PATH      the --gate-after'th Range request sends half its bytes, creates --gate-file and
                  holds the connection until --release-file exists; then the server serves normally

Inventories (.idx, .index) are always served whole and correctly; a missing file is a 404.
The chosen port is written to --port-file; every request is appended to --log as
"MODE PATH[?QUERY] RANGE STATUS".
"""
import argparse
import http.server
import os
import re
import sys
import threading
import time

args = None
lock = threading.Lock()
seen = set()
range_requests = 0
gate_done = False


class Handler(http.server.BaseHTTPRequestHandler):
    def log_message(self, *a):
        pass

    def note(self, mode, path, rng, status):
        with lock:
            with open(args.log, "a") as f:
                f.write(f"{mode} {path} {rng or '-'} {status}\n")

    def do_GET(self):
        global range_requests, gate_done
        query = self.path.split("?", 1)[1] if "?" in self.path else ""
        parts = self.path.split("?")[0].lstrip("/").split("/", 1)
        mode, rel = (parts[0], parts[1]) if len(parts) == 2 else ("", "")
        full = os.path.realpath(os.path.join(args.root, rel))
        rng = self.headers.get("Range")
        if mode not in ("ok", "truncate", "stall", "wronglen", "flaky", "gate") or \
                not full.startswith(os.path.realpath(args.root) + os.sep) or not os.path.isfile(full):
            self.note(mode, rel, rng, 404)
            self.send_error(404)
            return
        with open(full, "rb") as f:
            data = f.read()
        inventory = rel.endswith(".idx") or rel.endswith(".index")
        if mode == "flaky":
            key = (rel, rng)
            with lock:
                first = key not in seen
                seen.add(key)
            if first:
                self.note(mode, rel, rng, 503)
                self.send_error(503)
                return
        if rng is None:
            self.note(mode, rel + ("?" + query if query else ""), rng, 200)
            self.send_response(200)
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)
            return
        m = re.fullmatch(r"bytes=(\d+)-(\d*)", rng)
        if not m or int(m.group(1)) >= len(data):
            self.note(mode, rel, rng, 416)
            self.send_error(416)
            return
        start = int(m.group(1))
        end = min(int(m.group(2)) if m.group(2) else len(data) - 1, len(data) - 1)
        body = data[start:end + 1]
        gate = False
        if not inventory:
            with lock:
                range_requests += 1
                gate = mode == "gate" and not gate_done and range_requests == args.gate_after
        if not inventory and mode == "wronglen":
            body = body[:-100]
            end = start + len(body) - 1
        self.note(mode, rel, rng, 206)
        self.send_response(206)
        self.send_header("Content-Range", f"bytes {start}-{end}/{len(data)}")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if inventory or mode in ("ok", "wronglen", "flaky") or (mode == "gate" and not gate):
            self.wfile.write(body)
            return
        self.wfile.write(body[:len(body) // 2])
        self.wfile.flush()
        if mode == "truncate":
            return  # HTTP/1.0: the connection closes short of Content-Length
        if gate:
            open(args.gate_file, "w").close()
            while not os.path.exists(args.release_file):
                time.sleep(0.02)
            with lock:
                gate_done = True
            return
        time.sleep(600)  # stall: the client's stall timeout ends it


def main():
    global args
    p = argparse.ArgumentParser()
    p.add_argument("--root", required=True)
    p.add_argument("--port-file", required=True)
    p.add_argument("--log", required=True)
    p.add_argument("--gate-after", type=int, default=0)
    p.add_argument("--gate-file", default="")
    p.add_argument("--release-file", default="")
    args = p.parse_args()
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    tmp = args.port_file + ".tmp"
    with open(tmp, "w") as f:
        f.write(str(server.server_address[1]))
    os.rename(tmp, args.port_file)
    server.serve_forever()


if __name__ == "__main__":
    sys.exit(main())
