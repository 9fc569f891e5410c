# handbench: API, landing page and browser workbench on one port (8000).
#   docker build -t handbench .
#   docker run --rm -p 127.0.0.1:8000:8000 handbench   # then open the URL it prints (…/workbench/?token=...)
# It binds 0.0.0.0 in the container, so it runs in token mode: writes and the workbench need the token, which
# is HANDBENCH_TOKEN (docker run -e HANDBENCH_TOKEN=...) or one generated at start and printed in that URL.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# Pinocchio's wheel links the OpenMP runtime, which slim images lack (a shared library, not a compiler).
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends libgomp1 \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app

# Dependencies first, from pyproject.toml alone, so editing the source does not reinstall them.
# Wheels only.
COPY pyproject.toml ./
RUN python -c "import tomllib; deps = tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']; \
open('/tmp/requirements.txt', 'w').write('\n'.join(deps))" \
 && pip install --only-binary=:all: -r /tmp/requirements.txt \
 && rm /tmp/requirements.txt

# The source. Editable on purpose: the hand library (hands/) and the landing page (static/) are found
# beside the `app` package, so the package must stay in /app rather than move to site-packages.
COPY README.md ./
COPY app ./app
COPY hands ./hands
COPY static ./static
# Building handbench compiles its one C file (app/core/quality/_epa.c): gcc, and Python's headers where the base
# image lacks them (python:3.11-slim has them; an image of Debian's python3.11 needs python3.11-dev).
# They are removed in the same layer.
RUN build_deps="gcc libc6-dev" \
 && { python -c "import os, sysconfig; assert os.path.exists(sysconfig.get_path('include') + '/Python.h')" \
      || build_deps="$build_deps python3.11-dev"; } \
 && apt-get update -q \
 && apt-get install -y -q --no-install-recommends $build_deps \
 && pip install --no-deps --only-binary=:all: -e . \
 && apt-get purge -y -q --auto-remove $build_deps \
 && rm -rf /var/lib/apt/lists/* \
 && python -c "import app.core.quality._epa" \
 && useradd --create-home --uid 10001 handbench \
 && mkdir -p /data && chown handbench /data

# Uploaded hands and meshes: mount a volume here to keep them (docker run -v handbench-data:/data ...).
ENV HANDBENCH_DATA_DIR=/data
VOLUME /data
USER handbench
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
  CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=4).status != 200)"]
CMD ["handbench", "serve", "--host", "0.0.0.0", "--port", "8000"]
