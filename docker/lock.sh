#!/usr/bin/env bash
# Regenerates requirements.lock: every runtime dependency of pyproject.toml (not the test or
# bench extras) and its build-system requirement (setuptools), resolved from the index, pinned,
# with the sha256 of every file of each release. The Dockerfile installs the lock in a layer of
# its own, before the sources are copied, and then the package without a network fetch.
#   docker/lock.sh                       # PyPI
#   PIP_INDEX_URL=https://... docker/lock.sh
# The resolution is universal (uv pip compile --universal) from Python 3.11.0 up: a dependency
# that only some interpreters need carries its marker (redis needs async-timeout before 3.11.3,
# Debian bookworm's python3 is 3.11.2), so one lock serves python:3.11-slim-bookworm and the
# Debian-built base alike. The host's pip configuration (extra indexes, find-links,
# constraints) is ignored: the lock is what the index serves. A CA bundle: SSL_CERT_FILE.
set -euo pipefail
cd "$(dirname "$0")/.."
tools="$(mktemp -d)"
trap 'rm -rf "$tools"' EXIT
export PIP_CONFIG_FILE=/dev/null PIP_DISABLE_PIP_VERSION_CHECK=1 UV_NO_CONFIG=1
unset PIP_FIND_LINKS PIP_EXTRA_INDEX_URL PIP_CONSTRAINT
"${PYTHON:-python3}" -m venv "$tools"
"$tools/bin/pip" install -q "uv==0.13.*"
"$tools/bin/python" -c 'import tomllib; print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["build-system"]["requires"]))' \
    | "$tools/bin/uv" pip compile pyproject.toml - --quiet --universal --python-version 3.11 \
    --generate-hashes --custom-compile-command docker/lock.sh --output-file requirements.lock \
    ${PIP_INDEX_URL:+--index-url "$PIP_INDEX_URL"} "$@"
