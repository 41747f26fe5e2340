#!/usr/bin/env bash
# Regenerate the Python client (package slimloc-client, import slimloc_client) from openapi.json
# with the openapi-python-client pinned in the `test` extra; settings in clients/python-config.yml.
#   clients/regenerate.sh            rewrite clients/python
#   clients/regenerate.sh DIR        write it to DIR instead (the staleness test compares the two)
# Regenerate openapi.json first when the API changed: .venv/bin/python -m app.openapi
# Any generator warning fails the run (--fail-on-warning).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
output="$(realpath -m "${1:-$root/clients/python}")"
python="${PYTHON:-$root/.venv/bin/python}"
cd "$root"
"$python" -m openapi_python_client generate \
  --path openapi.json \
  --config clients/python-config.yml \
  --meta setup \
  --output-path "$output" \
  --overwrite \
  --fail-on-warning
