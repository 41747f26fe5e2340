# One image for the API and the workers: they differ only in their command
#   api:    slimloc serve --host 0.0.0.0   (the default CMD)
#   worker: slimloc worker --processes N   (needs QUEUE_URL)
# Settings come from the environment (app/config.py); see docker/compose.yaml.

FROM python:3.11-slim-bookworm AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
RUN python -m venv /opt/slimloc
WORKDIR /src
COPY pyproject.toml README.md ./
COPY app ./app
COPY workers ./workers
COPY schemas ./schemas
COPY migrations ./migrations
RUN /opt/slimloc/bin/pip install .

FROM python:3.11-slim-bookworm
# libgomp1: OpenMP runtime of the faiss and pycolmap wheels; libglib2.0-0: OpenCV.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 libglib2.0-0 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin slimloc \
    && mkdir -p /data/artifacts \
    && chown -R slimloc:slimloc /data
COPY --from=build /opt/slimloc /opt/slimloc
ENV PATH=/opt/slimloc/bin:$PATH \
    NUMBA_CACHE_DIR=/opt/slimloc/numba-cache \
    PYTHONUNBUFFERED=1 \
    DATA_DIR=/data \
    STORAGE_DIR=/data/artifacts \
    HOST=0.0.0.0 \
    PORT=8000
# The numba kernels compiled into the image, where the installed sources are (numba's cache is
# keyed by their path and timestamp): no container compiles them, the first job runs at once.
RUN slimloc warm-up && chmod -R a+rX /opt/slimloc/numba-cache
# A fresh named volume mounted here starts with this folder's owner (slimloc).
VOLUME ["/data"]
WORKDIR /home/slimloc
USER slimloc
EXPOSE 8000
# The API's liveness; docker/compose.yaml gives the workers a queue check instead.
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('PORT', '8000'), timeout=4)"]
CMD ["slimloc", "serve"]
