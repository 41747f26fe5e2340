# One image for the API and the workers: they differ only in their command
#   api:    slimloc serve                 (the default CMD; HOST and PORT say where it listens)
#   worker: slimloc worker --processes N   (needs QUEUE_URL)
# Settings come from the environment (app/config.py); see docker/compose.yaml.
#
# Build arguments and secrets (all optional; docs/service.md "Building the image"):
#   --build-arg BASE_IMAGE=...           another Python 3.11 bookworm image (docker/base-image.sh
#                                        makes one from Debian packages where no registry is
#                                        reachable)
#   --build-arg PIP_INDEX_URL=...        a private index or PyPI mirror instead of PyPI
#   --build-arg PIP_EXTRA_INDEX_URL=...  an index searched besides it
#   --secret id=ca,src=/etc/ssl/certs/ca-certificates.crt
#                                        a CA bundle pip trusts (a TLS-intercepting proxy); it
#                                        is mounted for pip only and stays out of the image
ARG BASE_IMAGE=python:3.11-slim-bookworm

FROM ${BASE_IMAGE}
ARG PIP_INDEX_URL
ARG PIP_EXTRA_INDEX_URL
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_ROOT_USER_ACTION=ignore
RUN python -m venv /opt/slimloc
# The dependencies first, from the lock alone (docker/lock.sh): a change to the sources or the
# README reuses this layer (about 1 GB) and only the small layers below are built again.
COPY requirements.lock /tmp/requirements.lock
RUN --mount=type=secret,id=ca \
    [ -n "${PIP_INDEX_URL:-}" ] || unset PIP_INDEX_URL; \
    [ -n "${PIP_EXTRA_INDEX_URL:-}" ] || unset PIP_EXTRA_INDEX_URL; \
    if [ -s /run/secrets/ca ]; then export PIP_CERT=/run/secrets/ca; fi; \
    /opt/slimloc/bin/pip install --require-hashes --no-deps -r /tmp/requirements.lock \
    && rm /tmp/requirements.lock
# No system packages beyond the base: the wheels carry their native libraries (OpenCV, faiss
# and pycolmap vendor their own libgomp and codecs; docs/service.md has the ldd check).
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin slimloc \
    && mkdir -p /data/artifacts \
    && chown -R slimloc:slimloc /data
ENV PATH=/opt/slimloc/bin:$PATH \
    NUMBA_CACHE_DIR=/opt/slimloc/numba-cache \
    PYTHONUNBUFFERED=1 \
    DATA_DIR=/data \
    STORAGE_DIR=/data/artifacts \
    HOST=0.0.0.0 \
    PORT=8000
# A fresh named volume mounted here starts with this folder's owner (slimloc).
VOLUME ["/data"]
# numba uses NUMBA_CACHE_DIR only where the process may write to it (else it falls back to
# ~/.cache and compiles again): the folder is the runtime user's (group 0 for runtimes that pick
# another uid).
RUN install -d -o slimloc -g 0 -m 2775 /opt/slimloc/numba-cache
COPY docker/stamp_sources.py /usr/local/lib/slimloc-build/stamp_sources.py
# The package itself: a change to the sources or the README builds only the layers from here.
WORKDIR /tmp/slimloc-src
COPY pyproject.toml README.md ./
COPY app ./app
COPY workers ./workers
COPY schemas ./schemas
COPY migrations ./migrations
# --no-deps: every dependency is in the layer above (pip check proves it); no build isolation:
# the lock installed setuptools, so nothing is fetched. stamp_sources.py compiles the .pyc.
RUN pip install --no-deps --no-build-isolation --no-compile . \
    && pip check \
    && python /usr/local/lib/slimloc-build/stamp_sources.py \
    && cd / && rm -rf /tmp/slimloc-src
WORKDIR /home/slimloc
USER slimloc
# The numba kernels compiled into the image, where the installed sources are: no container
# compiles them, the first job runs at once. numba keys its cache by each kernel file's path,
# size and time, which docker/stamp_sources.py made a function of the content: the build-cache
# mount keeps the compiled kernels of unchanged files from one build to the next (a rebuild
# after a code change loads them in a second instead of compiling for ~40 s), and only the
# files this warm-up used are copied into the image. The last run fails the build if a new
# process would compile them again instead of loading them.
RUN --mount=type=cache,id=slimloc-numba,target=/var/cache/slimloc-numba,uid=10001,gid=0 \
    NUMBA_CACHE_DIR=/var/cache/slimloc-numba NUMBA_DEBUG_CACHE=1 slimloc warm-up \
        >/tmp/warm-up.log \
    && cd /var/cache/slimloc-numba \
    && sed -nE "s#^\[cache\] (index|data) (loaded from|saved to) '/var/cache/slimloc-numba/(.*)'\$#\3#p" \
        /tmp/warm-up.log | sort -u | xargs cp --parents -t /opt/slimloc/numba-cache \
    && cd && NUMBA_DEBUG_CACHE=1 slimloc warm-up >/tmp/warm-up.log \
    && if grep -q "saved to" /tmp/warm-up.log; then \
        echo "the numba cache is not reused:" >&2; cat /tmp/warm-up.log >&2; exit 1; \
    fi \
    && grep "numba kernels ready" /tmp/warm-up.log && rm /tmp/warm-up.log
EXPOSE 8000
# The API's liveness, on the PORT it listens on (`slimloc serve` reads HOST and PORT);
# docker/compose.yaml gives the workers their own check.
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('PORT', '8000'), timeout=4)"]
CMD ["slimloc", "serve"]
