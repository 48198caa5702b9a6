# One wxroute-server on SQLite (its run log and study store on the `runs` volume), behind nginx.
# ONE replica only: SQLite has one writer per file and its WAL needs shared memory on one host, so
# never scale this service or share the volume between servers; for several replicas use
# deploy/compose.yaml (PostgreSQL).
#   docker compose -f deploy/compose.sqlite.yaml up --build -d
#   page and REST: http://127.0.0.1:8080/   gRPC (h2c): 127.0.0.1:50051
# Both images come from the Dockerfile at the repository root (targets `runtime` and `web`).
# WXROUTE_PUBLISH sets the host address the front end's ports are published on (default
# loopback only; 0.0.0.0 for every interface). The server itself publishes nothing.
name: wxroute-sqlite

services:
  # Copies the image's shipped datasets and polars into the datasets volume, next to the user's
  # own (shipped files are refreshed from the image; user files are left alone), then exits.
  seed-data:
    image: wxroute:latest
    build:
      context: ..
      target: runtime
    entrypoint: ["cp", "-R", "-f", "/opt/wxroute/data/.", "/var/lib/wxroute/data/"]
    volumes:
      - datasets:/var/lib/wxroute/data
    read_only: true
    security_opt: ["no-new-privileges:true"]
    cap_drop: [ALL]
    restart: "no"

  wxroute-server:
    image: wxroute:latest
    build:
      context: ..
      target: runtime
    depends_on:
      seed-data:
        condition: service_completed_successfully
    command:
      - --grpc-listen=0.0.0.0:50051
      - --http-listen=0.0.0.0:8080
      # the run log, and the study store beside it (runs/studies.db)
      - --db=/var/lib/wxroute/runs/runs.db
      - --data-dir=/var/lib/wxroute/data
      - --web-dir=/opt/wxroute/web
      - --workers=${WXROUTE_WORKERS:-2}
      - --drain-ms=10000
    environment:
      WXROUTE_DATA_DIR: /var/lib/wxroute/data
    volumes:
      # the SQLite run log (and user polars, in runs/polars)
      - runs:/var/lib/wxroute/runs
      # shipped and user weather datasets and polars: <dir>/weather/*.json, <dir>/polars/*.csv
      - datasets:/var/lib/wxroute/data
    tmpfs:
      - /tmp
    read_only: true
    security_opt: ["no-new-privileges:true"]
    cap_drop: [ALL]
    expose: ["50051", "8080"]
    # SIGTERM drains for up to --drain-ms before exiting.
    stop_grace_period: 30s
    restart: unless-stopped
    # The image's HEALTHCHECK (curl /healthz) applies. Never more than one replica (above).

  web:
    image: wxroute-web:latest
    build:
      context: ..
      target: web
    depends_on:
      wxroute-server:
        condition: service_healthy
    environment:
      WXROUTE_REST_UPSTREAM: wxroute-server:8080
      WXROUTE_GRPC_UPSTREAM: wxroute-server:50051
      NGINX_HTTP_LISTEN: "8080"
      NGINX_GRPC_LISTEN: "50051"
      WXROUTE_WEB_ROOT: /usr/share/wxroute/web
    ports:
      - "${WXROUTE_PUBLISH:-127.0.0.1}:${WXROUTE_HTTP_PORT:-8080}:8080"
      - "${WXROUTE_PUBLISH:-127.0.0.1}:${WXROUTE_GRPC_PORT:-50051}:50051"
    tmpfs:
      - /tmp
    read_only: true
    security_opt: ["no-new-privileges:true"]
    cap_drop: [ALL]
    restart: unless-stopped

volumes:
  runs: {}
  datasets: {}
