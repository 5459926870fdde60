# roomgraph's demo image: the HTTP service on 8000 and the 3-D viewer on 8080, one process.
#
#   docker build -t roomgraph .
#   docker run --rm -p 8000:8000 -p 8080:8080 roomgraph
#
# Stored floor plans live in /data (mount a volume there to keep them).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/tmp/numba-cache \
    ROOMGRAPH_DB=/data/roomgraph.sqlite3

RUN groupadd --system --gid 10001 app \
    && useradd --system --uid 10001 --gid 10001 --create-home --home-dir /home/app app \
    && mkdir -p /data /tmp/numba-cache \
    && chown 10001:10001 /data /tmp/numba-cache

WORKDIR /src

# The dependencies first (from pyproject.toml), so that a code change does not reinstall them.
COPY pyproject.toml README.md ./
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" > /tmp/requirements.txt \
    && pip install --no-cache-dir -r /tmp/requirements.txt

# Then the project itself, without its test extra (the Makefile adds that, editable).
COPY core ./core
COPY server ./server
COPY web ./web
RUN pip install --no-cache-dir --no-deps .

USER 10001:10001
WORKDIR /home/app
VOLUME ["/data"]
EXPOSE 8000 8080

HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; port = os.environ.get('ROOMGRAPH_PORT', '8000'); sys.exit(0 if urllib.request.urlopen(f'http://127.0.0.1:{port}/health', timeout=3).status == 200 else 1)"]

CMD ["roomgraph", "serve", "--host", "0.0.0.0"]
