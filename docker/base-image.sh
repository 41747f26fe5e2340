#!/usr/bin/env bash
# Builds the images docker/compose.yaml needs from Debian packages, for a host that reaches a
# Debian mirror but no image registry:
#   localhost/debian:bookworm         debootstrap --variant=minbase bookworm
#   localhost/python:3.11-bookworm    + Debian's python3 (3.11), python3-venv, python-is-python3
#   localhost/postgres:15-bookworm    + postgresql-15, started like the official image
#   localhost/redis:7-bookworm        + redis-server
# Use the Python one as the Dockerfile's base:
#   podman build --build-arg BASE_IMAGE=localhost/python:3.11-bookworm -t slimloc .
# Images that exist already are kept (FORCE=1 rebuilds them). Needs root, debootstrap, podman.
set -euo pipefail
cd "$(dirname "$0")"
export CONTAINERS_CONF="${CONTAINERS_CONF:-$PWD/containers.conf}"
MIRROR="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
ENGINE="${ENGINE:-podman}"

have() { [[ "${FORCE:-0}" != 1 ]] && "$ENGINE" image exists "$1" 2>/dev/null; }

if ! have localhost/debian:bookworm; then
    rootfs="$(mktemp -d /var/tmp/debian-bookworm.XXXXXX)"
    trap 'rm -rf "$rootfs"' EXIT
    debootstrap --variant=minbase bookworm "$rootfs" "$MIRROR"
    # The same clean-ups the official debian:bookworm-slim image makes.
    chroot "$rootfs" apt-get clean
    rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/*.bin \
        "$rootfs"/usr/share/doc/* "$rootfs"/usr/share/man/* "$rootfs"/usr/share/locale/*
    tar -C "$rootfs" -c . | "$ENGINE" import \
        --change 'CMD ["bash"]' --change 'ENV LANG=C.UTF-8' - localhost/debian:bookworm
    rm -rf "$rootfs"
    trap - EXIT
fi

build() {  # build TAG: a Containerfile read from stdin, FROM the debootstrapped image
    have "$1" || "$ENGINE" build --network host -t "$1" -f - . 
}

build localhost/python:3.11-bookworm <<'CONTAINERFILE'
FROM localhost/debian:bookworm
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3 python3-venv python-is-python3 \
        ca-certificates \
    && rm -rf /var/lib/apt/lists/*
CMD ["python3"]
CONTAINERFILE

build localhost/postgres:15-bookworm <<'CONTAINERFILE'
FROM localhost/debian:bookworm
RUN apt-get update \
    && apt-get install -y --no-install-recommends postgresql-15 \
    && rm -rf /var/lib/apt/lists/* \
    && mkdir -p /var/lib/postgresql/data /run/postgresql \
    && chown -R postgres:postgres /var/lib/postgresql /run/postgresql
ENV PATH=/usr/lib/postgresql/15/bin:$PATH PGDATA=/var/lib/postgresql/data
COPY postgres-entrypoint.sh /usr/local/bin/postgres-entrypoint.sh
USER postgres
EXPOSE 5432
ENTRYPOINT ["/usr/local/bin/postgres-entrypoint.sh"]
CMD ["postgres", "-c", "listen_addresses=*"]
CONTAINERFILE

build localhost/redis:7-bookworm <<'CONTAINERFILE'
FROM localhost/debian:bookworm
RUN apt-get update \
    && apt-get install -y --no-install-recommends redis-server \
    && rm -rf /var/lib/apt/lists/* \
    && mkdir -p /data && chown redis:redis /data
COPY redis-entrypoint.sh /usr/local/bin/redis-entrypoint.sh
WORKDIR /data
USER redis
EXPOSE 6379
ENTRYPOINT ["/usr/local/bin/redis-entrypoint.sh"]
CMD ["redis-server"]
CONTAINERFILE
