#!/usr/bin/env bash
# End-to-end check of the image and docker/compose.yaml, with docker or podman:
#   1. builds the image (and, where no registry answers, its base and the PostgreSQL and Redis
#      images from Debian packages: docker/base-image.sh), then rebuilds it after a one-line
#      change to the sources, timing both;
#   2. starts a fresh container and checks its numba kernels load from the image's cache;
#   3. runs the compose topology (API, two workers, PostgreSQL, Redis), checks the healthchecks,
#      uploads lund_door (../shared/datasets) with a COLMAP model, kills the worker that runs the
#      indexing job and sees the other finish it, runs a greedy and an ILP reduction, downloads
#      the archive, localizes a photo (docker/smoke_flow.py);
#   4. tears everything down (also on failure or Ctrl-C) and exits non-zero on any failure.
# Needs: docker with compose v2, or podman with podman-compose; curl, python3 (3.8+).
#   docker/smoke.sh                      # ENGINE=docker|podman to choose; API_PORT (18000)
# It need not run in CI (several minutes, ~2 GB of images). docs/service.md has a recorded run.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
SHARED="${SHARED_DATASETS:-$REPO/../shared/datasets}"
PROJECT="${PROJECT:-slimloc-smoke}"
export API_PORT="${API_PORT:-18000}"
export POSTGRES_PASSWORD="smoke-$RANDOM$RANDOM"
IMAGE=slimloc:latest
STARTED=$(date +%s)

say() { printf 'smoke: %s\n' "$*"; }
fail() { printf 'smoke: FAILED: %s\n' "$*" >&2; exit 1; }
elapsed() { echo $(($(date +%s) - $1)); }

# --- the engine ---------------------------------------------------------------------------
if [[ -z "${ENGINE:-}" ]]; then
    if command -v docker >/dev/null && timeout 20 docker info >/dev/null 2>&1; then
        ENGINE=docker
    elif command -v podman >/dev/null; then
        ENGINE=podman
    else
        fail "neither a running docker nor podman"
    fi
fi
BUILD_FLAGS=(--network host)
if [[ "$ENGINE" == podman ]]; then
    # runc and cgroupfs, no default ulimits: works without systemd (a CI runner, a container).
    export CONTAINERS_CONF="${CONTAINERS_CONF:-$REPO/docker/containers.conf}"
    command -v podman-compose >/dev/null || fail "podman-compose is not installed"
    COMPOSE=(podman-compose -p "$PROJECT" -f docker/compose.yaml)
    BUILD_FLAGS+=(--format docker)  # keeps HEALTHCHECK (the OCI format has none)
else
    docker compose version >/dev/null 2>&1 || fail "docker compose (v2) is not installed"
    COMPOSE=(docker compose -p "$PROJECT" -f docker/compose.yaml)
fi
say "engine: $($ENGINE --version)"
CA_BUNDLE="${CA_BUNDLE:-/etc/ssl/certs/ca-certificates.crt}"
if [[ -s "$CA_BUNDLE" ]]; then
    BUILD_FLAGS+=(--secret "id=ca,src=$CA_BUNDLE")
fi
[[ -d "$SHARED/lund_door/images" ]] || fail "no lund_door photos under $SHARED"

WORK="$(mktemp -d /var/tmp/slimloc-smoke.XXXXXX)"
teardown() {
    local status=$?
    trap - EXIT INT TERM
    if [[ $status -ne 0 && -n "${COMPOSE_UP:-}" ]]; then
        say "logs of the failed run (tail):"
        "${COMPOSE[@]}" logs 2>&1 | grep -v "systemd" | tail -n 60 || true
    fi
    say "tearing down"
    if [[ -n "${COMPOSE_UP:-}" ]]; then
        timeout 180 "${COMPOSE[@]}" down -v >/dev/null 2>&1 || true
        # podman-compose 1.0 leaves the named volumes and the network of a project behind.
        for volume in $($ENGINE volume ls -q --filter "label=com.docker.compose.project=$PROJECT"); do
            $ENGINE volume rm -f "$volume" >/dev/null 2>&1 || true
        done
        $ENGINE network rm "${PROJECT}_default" >/dev/null 2>&1 || true
    fi
    $ENGINE rmi slimloc:smoke-rebuild >/dev/null 2>&1 || true
    rm -rf "$WORK"
    if [[ $status -eq 0 ]]; then say "PASSED in $(elapsed "$STARTED") s"; fi
    exit "$status"
}
trap teardown EXIT
trap 'exit 130' INT TERM

# --- base images ---------------------------------------------------------------------------
export BASE_IMAGE="${BASE_IMAGE:-python:3.11-slim-bookworm}"
if ! $ENGINE image inspect "$BASE_IMAGE" >/dev/null 2>&1 \
    && ! timeout 120 $ENGINE pull -q "$BASE_IMAGE" >/dev/null 2>&1; then
    say "no registry answers for $BASE_IMAGE: the images from Debian packages (docker/base-image.sh)"
    started=$(date +%s)
    ENGINE="$ENGINE" timeout 1200 docker/base-image.sh >"$WORK/base-image.log" 2>&1 \
        || { tail -n 30 "$WORK/base-image.log"; fail "docker/base-image.sh"; }
    export BASE_IMAGE=localhost/python:3.11-bookworm
    export POSTGRES_IMAGE=localhost/postgres:15-bookworm REDIS_IMAGE=localhost/redis:7-bookworm
    say "base images ready ($(elapsed "$started") s)"
fi

# --- build, and rebuild after a one-line change ----------------------------------------------
build() {  # build TAG CONTEXT LOG
    timeout 1800 $ENGINE build "${BUILD_FLAGS[@]}" --build-arg "BASE_IMAGE=$BASE_IMAGE" \
        ${PIP_INDEX_URL:+--build-arg "PIP_INDEX_URL=$PIP_INDEX_URL"} \
        ${PIP_EXTRA_INDEX_URL:+--build-arg "PIP_EXTRA_INDEX_URL=$PIP_EXTRA_INDEX_URL"} \
        -t "$1" "$2" >"$3" 2>&1 || { tail -n 40 "$3"; fail "building $1"; }
}
started=$(date +%s)
build "$IMAGE" "$REPO" "$WORK/build.log"
say "image built ($(elapsed "$started") s; $($ENGINE image inspect "$IMAGE" --format '{{.Size}}' \
    | awk '{printf "%.2f GB", $1 / 1e9}'))"

# The same context with one line of app/ changed: only the layers from the sources on rebuild.
mkdir "$WORK/context"
git ls-files -z --cached --others --exclude-standard \
    | tar --null -T - -c 2>/dev/null | tar -x -C "$WORK/context"
echo "# smoke rebuild $(date +%s)" >>"$WORK/context/app/__init__.py"
started=$(date +%s)
build slimloc:smoke-rebuild "$WORK/context" "$WORK/rebuild.log"
say "rebuilt after a one-line change ($(elapsed "$started") s)"

# --- a fresh container: the kernels load from the image's numba cache ------------------------
started_ns=$(date +%s%N)
$ENGINE run --rm "$IMAGE" sh -c 'NUMBA_DEBUG_CACHE=1 slimloc warm-up' >"$WORK/fresh.log" 2>&1 \
    || { cat "$WORK/fresh.log"; fail "warm-up in a fresh container"; }
fresh_ms=$((($(date +%s%N) - started_ns) / 1000000))
grep -q "data saved" "$WORK/fresh.log" && fail "a fresh container compiled numba kernels"
say "fresh container: $(grep -c 'data loaded' "$WORK/fresh.log") kernels loaded from the" \
    "image's cache, none compiled; $(grep 'numba kernels ready' "$WORK/fresh.log")" \
    "(container start to exit: ${fresh_ms} ms)"

# --- the upload: lund_door with its COLMAP model, built in the image (it has pycolmap) --------
started=$(date +%s)
mkdir -p "$REPO/.cache/tests" "$WORK/upload"
timeout 900 $ENGINE run --rm --user 0 --network none \
    -v "$REPO:/src:ro" -v "$REPO/.cache/tests:/src/.cache/tests" \
    -v "$(cd "$SHARED" && pwd):/shared/datasets:ro" -v "$WORK/upload:/out" \
    "$IMAGE" python /src/docker/smoke_archive.py /out/lund_door.zip >"$WORK/archive.log" 2>&1 \
    || { tail -n 30 "$WORK/archive.log"; fail "making the lund_door archive"; }
say "lund_door archive: $(du -h "$WORK/upload/lund_door.zip" | cut -f1) ($(elapsed "$started") s)"

# --- the first job in a fresh container: greedy point cover of the lund_door model (9k points) --
model="$(find "$REPO/.cache/tests/sfm" -path '*/lund_door-*/points3D.bin' | head -n 1)"
[[ -n "$model" ]] || fail "no lund_door model under .cache/tests/sfm"
# A copy the image's user (uid 10001) may read.
cp -r "$(dirname "$model")" "$WORK/model" && chmod -R a+rX "$WORK/model" && chmod 755 "$WORK"
started_ns=$(date +%s%N)
$ENGINE run --rm --network none -v "$WORK/model:/model:ro" "$IMAGE" sh -c '
    started=$(date +%s%N)
    NUMBA_DEBUG_CACHE=1 slimloc reduce-points /model --min-points 100 --method greedy \
        --output /tmp/points.json
    echo "job: $((($(date +%s%N) - started) / 1000000)) ms"' >"$WORK/first-job.log" 2>&1 \
    || { tail -n 20 "$WORK/first-job.log"; fail "the first job in a fresh container"; }
first_ms=$((($(date +%s%N) - started_ns) / 1000000))
grep -q "saved to" "$WORK/first-job.log" && fail "the first job compiled numba kernels"
say "first job in a fresh container (slimloc reduce-points --method greedy, lund_door):" \
    "$(grep -o 'job: [0-9]* ms' "$WORK/first-job.log"), container start to exit ${first_ms} ms," \
    "no kernel compiled"

# --- the topology ------------------------------------------------------------------------------
started=$(date +%s)
COMPOSE_UP=1
# Stores first, then the services: podman-compose does not wait for `service_healthy`.
timeout 300 "${COMPOSE[@]}" up -d --no-build postgres redis >"$WORK/up.log" 2>&1 \
    || { tail -n 30 "$WORK/up.log"; fail "starting postgres and redis"; }
container() {  # the first container of a service (project_service_N or project-service-N)
    $ENGINE ps --filter "label=com.docker.compose.project=$PROJECT" --format '{{.Names}}' \
        | grep -E "^${PROJECT}[-_]$1[-_][0-9]+$" | sort | head -n 1
}
wait_for() {  # wait_for SECONDS WHAT COMMAND...
    local deadline=$(($(date +%s) + $1)) what=$2
    shift 2
    until "$@" >/dev/null 2>&1; do
        (($(date +%s) < deadline)) || fail "$what not ready after the wait"
        sleep 1
    done
}
wait_for 120 "postgres (database slimloc)" \
    $ENGINE exec "$(container postgres)" psql -U slimloc -d slimloc -c "select 1"
wait_for 60 redis $ENGINE exec "$(container redis)" redis-cli ping
timeout 300 "${COMPOSE[@]}" up -d --no-build api worker >>"$WORK/up.log" 2>&1 \
    || { tail -n 30 "$WORK/up.log"; fail "starting the api and the workers"; }
wait_for 180 "the API (/readyz)" curl -fsS --max-time 5 "http://127.0.0.1:$API_PORT/readyz"
say "topology up: $($ENGINE ps --filter "label=com.docker.compose.project=$PROJECT" \
    --format '{{.Names}}' | sort | tr '\n' ' ')($(elapsed "$started") s)"

healthy() {  # healthy CONTAINER: run its healthcheck now (podman runs none without systemd)
    if [[ "$ENGINE" == podman ]]; then
        podman healthcheck run "$1"
    else  # docker has no "run it now": exec the container's own healthcheck command
        local test
        mapfile -t test < <(docker inspect --format '{{json .Config.Healthcheck.Test}}' "$1" \
            | python3 -c 'import json, sys; t = json.load(sys.stdin)
print(*(["sh", "-c", t[1]] if t[0] == "CMD-SHELL" else t[1:]), sep="\n")')
        docker exec "$1" "${test[@]}"
    fi
}
api="$(container api)"
wait_for 120 "the API healthcheck" healthy "$api"
mapfile -t workers < <($ENGINE ps --filter "label=com.docker.compose.project=$PROJECT" \
    --format '{{.Names}}' | grep -E "^${PROJECT}[-_]worker[-_][0-9]+$" | sort)
((${#workers[@]} == 2)) || fail "expected 2 worker containers, got ${workers[*]:-none}"
for worker in "${workers[@]}"; do
    wait_for 120 "the healthcheck of $worker" healthy "$worker"
done
# The worker check fails when that container's own consumers stop (not just Redis reachable).
$ENGINE exec "${workers[0]}" sh -c 'kill -STOP $(cat /tmp/slimloc-worker-health/*/pool)'
sleep 17
if healthy "${workers[0]}" >/dev/null 2>&1; then
    $ENGINE exec "${workers[0]}" sh -c 'kill -CONT $(cat /tmp/slimloc-worker-health/*/pool)'
    fail "the healthcheck of ${workers[0]} passed with its worker processes frozen"
fi
$ENGINE exec "${workers[0]}" sh -c 'kill -CONT $(cat /tmp/slimloc-worker-health/*/pool)'
wait_for 30 "the healthcheck of ${workers[0]} after SIGCONT" healthy "${workers[0]}"
say "healthchecks: api and both workers healthy; a worker with frozen processes unhealthy"

KEY="$($ENGINE exec "$api" slimloc keys create --scope admin --name smoke \
    | python3 -c 'import json, sys; print(json.load(sys.stdin)["key"])')"
python3 docker/smoke_flow.py --engine "$ENGINE" --project "$PROJECT" \
    --url "http://127.0.0.1:$API_PORT" --key "$KEY" --archive "$WORK/upload/lund_door.zip" \
    --photo "$SHARED/lund_door/images/DSC_0006.JPG" --timeout 300
survivor="$(container worker)"
healthy "$survivor" >/dev/null || fail "the surviving worker $survivor is unhealthy"
