#!/bin/sh
# Like the official redis image, which is built with protected mode off: docker/compose.yaml
# runs `redis-server --appendonly yes` and reaches it from the other containers.
if [ "$1" = redis-server ]; then
    shift
    exec redis-server --protected-mode no "$@"
fi
exec "$@"
