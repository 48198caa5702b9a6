# wxroute: two wxroute-server replicas on one PostgreSQL, behind an nginx front end.
#   printf '%s' "$(openssl rand -hex 24)" > deploy/postgres-password.txt    # once; keep it private
#   docker compose -f deploy/compose.yaml up --build -d
#   page and REST: http://127.0.0.1:8080/   gRPC (h2c): 127.0.0.1:50051
# The wxroute images come from the Dockerfile at the repository root (targets `runtime` and `web`);
# PostgreSQL is the official image. Both replicas keep their run log and their studies in it, so a
# run solved through one is read through the other and a study survives either (docs/storage.md).
# WXROUTE_PUBLISH sets the host address the front end's ports are published on (default loopback
# only; 0.0.0.0 for every interface). Nothing else is published. One replica on SQLite instead:
# deploy/compose.sqlite.yaml. tests/deploy/podman_compose_test.sh runs this file for real.
name: wxroute

# The server replicas' common part (a YAML anchor; compose ignores top-level x- keys).
x-wxroute-server: &wxroute-server
  image: wxroute:latest
  build:
    context: ..
    target: runtime
  depends_on:
    seed-data:
      condition: service_completed_successfully
    postgres:
      condition: service_healthy
  command:
    - --grpc-listen=0.0.0.0:50051
    - --http-listen=0.0.0.0:8080
    # The run log and the study store: one PostgreSQL database shared by the replicas. The
    # password is the secret's file, never in the URL or the environment.
    - --db=postgresql://wxroute@postgres:5432/wxroute
    - --study-db=postgresql://wxroute@postgres:5432/wxroute
    - --db-password-file=/run/secrets/postgres-password
    - --data-dir=/var/lib/wxroute/data
    - --web-dir=/opt/wxroute/web
    - --workers=${WXROUTE_WORKERS:-2}
    - --drain-ms=10000
  environment:
    WXROUTE_DATA_DIR: /var/lib/wxroute/data
  secrets:
    - postgres-password
  volumes:
    # shipped and user weather datasets and polars: <dir>/weather/*.json, <dir>/polars/*.csv
    - datasets:/var/lib/wxroute/data
    # user polars (PUT /v1/polars/{id}): files in the working directory's polars/, shared
    - polars:/var/lib/wxroute/polars
  tmpfs:
    - /tmp
  read_only: true
  security_opt: ["no-new-privileges:true"]
  cap_drop: [ALL]
  expose: ["50051", "8080"]
  # SIGTERM drains for up to --drain-ms before exiting.
  stop_grace_period: 30s
  restart: unless-stopped
  # The image's HEALTHCHECK (curl /healthz) applies.

services:
  # The official image; WXROUTE_POSTGRES_IMAGE names another (the test builds a stand-in from
  # Debian's postgresql, tests/deploy/postgres/, since no registry is reachable there).
  postgres:
    image: ${WXROUTE_POSTGRES_IMAGE:-docker.io/library/postgres:15-bookworm}
    environment:
      POSTGRES_USER: wxroute
      POSTGRES_DB: wxroute
      POSTGRES_PASSWORD_FILE: /run/secrets/postgres-password
    secrets:
      - postgres-password
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-q", "-h", "127.0.0.1", "-U", "wxroute", "-d", "wxroute"]
      interval: 5s
      timeout: 5s
      retries: 10
      start_period: 10s
    tmpfs:
      - /tmp
    security_opt: ["no-new-privileges:true"]
    expose: ["5432"]
    stop_grace_period: 60s
    restart: unless-stopped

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

  wxroute-server-1:
    <<: *wxroute-server

  wxroute-server-2:
    <<: *wxroute-server

  web:
    image: wxroute-web:latest
    build:
      context: ..
      target: web
    depends_on:
      wxroute-server-1:
        condition: service_healthy
      wxroute-server-2:
        condition: service_healthy
    environment:
      # Both replicas; nginx takes turns and passes a request to the other when one is down.
      WXROUTE_REST_UPSTREAM: wxroute-server-1:8080,wxroute-server-2:8080
      WXROUTE_GRPC_UPSTREAM: wxroute-server-1:50051,wxroute-server-2:50051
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

secrets:
  # One line, the password of the database user wxroute (also the superuser the official image
  # creates on an empty volume). WXROUTE_POSTGRES_PASSWORD_FILE names another file.
  postgres-password:
    file: ${WXROUTE_POSTGRES_PASSWORD_FILE:-./postgres-password.txt}

volumes:
  pgdata: {}
  datasets: {}
  polars: {}
