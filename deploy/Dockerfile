# One image for every dexteleop service: `docker run IMAGE run <service> --config FILE`.
#
# Build from the repo root (deploy/build-image.sh does all of this):
#   docker build -f deploy/Dockerfile -t dexteleop:local .
# Without a registry, build a local base first (deploy/build-base-image.sh) and pass
#   --build-arg BASE_IMAGE=dexteleop-base:local
# With deploy/wheelhouse/*.whl present (deploy/build-wheelhouse.sh) the install uses no
# index at all; with an empty wheelhouse it installs from the package index.
ARG BASE_IMAGE=python:3.11-slim

# ---- reqs: the runtime requirements, read from pyproject.toml. The deps stage copies only
# this list, so an edit of pyproject.toml that leaves the dependencies alone keeps its cache.
FROM ${BASE_IMAGE} AS reqs
COPY pyproject.toml /pyproject.toml
RUN python3 -c 'import tomllib; d = tomllib.load(open("/pyproject.toml", "rb")); print("\n".join(d["project"]["dependencies"] + d["build-system"]["requires"]))' > /requirements.txt

# ---- deps: the third-party dependencies in a venv (the wheelhouse stays in this stage)
FROM ${BASE_IMAGE} AS deps
ENV VIRTUAL_ENV=/opt/teleop \
    PATH=/opt/teleop/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1
# A venv: Debian's python3 is "externally managed" (PEP 668) and python:3.11-slim's is
# not; a venv behaves the same on both bases.
RUN python3 -m venv "$VIRTUAL_ENV"
COPY deploy/wheelhouse/ /wheelhouse/
COPY --from=reqs /requirements.txt /requirements.txt
RUN set -eu; \
    if ls /wheelhouse/*.whl >/dev/null 2>&1; then \
        echo "installing dependencies from the wheelhouse (no index)"; \
        pip install --no-index --find-links /wheelhouse -r /requirements.txt; \
    else \
        echo "empty wheelhouse: installing dependencies from the package index"; \
        pip install --prefer-binary -r /requirements.txt; \
    fi

# ---- src: the project's sources, gathered on the small base, so the image below takes
# them in one layer (every layer step costs seconds on a slow storage driver)
FROM ${BASE_IMAGE} AS src
COPY pyproject.toml README.md* /src/
COPY common /src/common
COPY services /src/services
COPY benchmarks /src/benchmarks
# the project's own wheel, built on the host with its C compiler (deploy/build-image.sh):
# it carries the compiled hot path (common/_fastpath.c), which the base has no compiler for
COPY deploy/project-wheel/ /src/project-wheel/

# ---- the image: the deps venv (one layer, rebuilt only when the wheelhouse or
# pyproject.toml change), then the project itself from the repo (it is on no index).
# README.md* tolerates a checkout without it.
FROM ${BASE_IMAGE}
ENV VIRTUAL_ENV=/opt/teleop \
    PATH=/opt/teleop/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1 \
    MUJOCO_GL=disable
# Metadata before the sources, so a source edit does not redo these layers. Certificates
# and stack configs are mounted read-only at run time, never baked in.
WORKDIR /var/lib/dexteleop
ENTRYPOINT ["teleop"]
CMD ["--help"]
COPY --from=deps /opt/teleop /opt/teleop
COPY --from=src /src /src
# The project: from the host-built wheel when there is one, else from the sources (then
# without the compiled hot path: the base has no C compiler, and the Python path serves).
# The last step compiles the hand mappers' numba kernels into the image (numba's cache sits
# beside them), so a hand_mapper container does not spend seconds compiling at every start.
RUN set -eu; \
    if ls /src/project-wheel/dexteleop-*.whl >/dev/null 2>&1; then \
        pip install --no-index --no-deps /src/project-wheel/dexteleop-*.whl; \
    else \
        pip install --no-index --no-deps --no-build-isolation /src; \
    fi; \
    rm -rf /src \
    && python3 -c 'import common.config, services' \
    && python3 -c 'from common.fastpath import compiled; print("compiled hot path:", compiled is not None)' \
    && python3 -c 'from common.mapping.hand.mapper import create_mapper; [create_mapper("casia", m) for m in ("hybrid", "direct_cartesian")]'
