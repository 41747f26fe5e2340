# The scale-out deployment: the API, two workers, PostgreSQL, Redis and one artifact volume
# shared by the API and the workers (on several hosts, make it a shared mount: NFS, EFS, ...).
#
#   docker compose -f docker/compose.yaml up --build
#   curl http://127.0.0.1:8000/readyz
#
# Scale the workers with `docker compose -f docker/compose.yaml up --scale worker=4`.
# docker/smoke.sh runs this topology end to end (docker or podman); docs/service.md has the
# build arguments (BASE_IMAGE, PIP_INDEX_URL, PIP_EXTRA_INDEX_URL) and the CA-bundle secret.

name: slimloc

x-slimloc: &slimloc
  image: slimloc:latest
  build:
    context: ..
    dockerfile: Dockerfile
    args:
      BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim-bookworm}
      PIP_INDEX_URL: ${PIP_INDEX_URL:-}
      PIP_EXTRA_INDEX_URL: ${PIP_EXTRA_INDEX_URL:-}
  environment: &slimloc-environment
    DATABASE_URL: postgresql+psycopg://slimloc:${POSTGRES_PASSWORD:-slimloc}@postgres:5432/slimloc
    QUEUE_URL: redis://redis:6379/0
    DATA_DIR: /data
    STORAGE_DIR: /data/artifacts
    # A job whose worker stops heartbeating for this long is requeued (or failed after
    # MAX_ATTEMPTS); dramatiq redelivers a dead worker's message after QUEUE_HEARTBEAT_TIMEOUT_S.
    HEARTBEAT_INTERVAL_S: "2"
    STALE_AFTER_S: "30"
    QUEUE_HEARTBEAT_TIMEOUT_S: "20"
    MAX_UPLOAD_BYTES: "2147483648"
    MAX_IMAGE_PIXELS: "50000000"
  volumes:
    - artifacts:/data
  depends_on:
    postgres:
      condition: service_healthy
    redis:
      condition: service_healthy
  restart: unless-stopped

services:
  api:
    <<: *slimloc
    # HOST and PORT (not --host/--port): the image's healthcheck reads the same PORT.
    environment:
      <<: *slimloc-environment
      HOST: 0.0.0.0
      PORT: "8000"
    command: ["slimloc", "serve"]
    ports:
      # API_PORT: where the host reaches it (docker/smoke.sh uses another port).
      - "${API_PORT:-8000}:8000"

  worker:
    <<: *slimloc
    # One job per process at a time (jobs are CPU-bound); two processes per container.
    command: ["slimloc", "worker", "--processes", "2", "--threads", "1"]
    deploy:
      replicas: 2
    # Workers serve no HTTP: the image's /healthz check is replaced by a check of this
    # container's own worker processes, each of which beats while it consumes (workers/health.py).
    healthcheck:
      # A string (run by the shell), not a list: podman-compose 1.0 consumes a list's "CMD" for
      # the first replica only and refuses the second.
      test: python -m workers.health
      interval: 30s
      timeout: 10s
      retries: 3
      start_period: 60s
    # Let a running job be handed back to the queue on `docker compose stop`.
    stop_grace_period: 60s

  postgres:
    image: ${POSTGRES_IMAGE:-postgres:16-bookworm}
    environment:
      POSTGRES_USER: slimloc
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-slimloc}
      POSTGRES_DB: slimloc
    volumes:
      - postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U slimloc -d slimloc"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  redis:
    image: ${REDIS_IMAGE:-redis:7-bookworm}
    # Append-only file: queued messages survive a Redis restart.
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redis:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

volumes:
  artifacts:
  postgres:
  redis:
