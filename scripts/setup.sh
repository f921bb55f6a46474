#!/usr/bin/env bash
# Set up dexteleop on a fresh machine with Python 3.11: system packages (when root), a
# virtualenv in .venv, and the project installed into it in editable mode.
#   bash scripts/setup.sh          runtime only      (then: .venv/bin/teleop up)
#   bash scripts/setup.sh dev      + test tools      (then: .venv/bin/python -m pytest)
#   bash scripts/setup.sh dev peer + benchmark peers (dexi-rs, dex-retargeting + torch)
set -euo pipefail
cd "$(dirname "$0")/.."

extras=()
for arg in "$@"; do
  case "$arg" in
    dev|peer) extras+=("$arg") ;;
    *) echo "setup.sh: unknown option '$arg' (use: dev, peer)" >&2; exit 2 ;;
  esac
done

# System packages: offscreen rendering (osmesa/egl), network namespaces (iproute2), the local
# Docker base image (debootstrap). Only installed when missing and when we are root.
need=()
for pkg in libosmesa6 libegl1 libgl1 iproute2 debootstrap openssl; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
# the deployment tests drive Docker Compose: Debian's docker-compose if no v2 plugin is there
if command -v docker >/dev/null && ! docker compose version >/dev/null 2>&1 \
    && ! command -v docker-compose >/dev/null; then
  need+=(docker-compose)
fi
# A C compiler and Python's headers build the compiled hot path (common/_fastpath.c); without
# them the install still succeeds and the Python path serves (slower, same results).
command -v gcc >/dev/null || command -v cc >/dev/null || need+=(gcc)
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null || PY=python3
if ! "$PY" -c 'import os, sysconfig, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' 2>/dev/null \
    && [ "$(command -v "$PY")" = "/usr/bin/$(basename "$PY")" ]; then
  need+=("$(basename "$PY")-dev")  # Debian's python3.11 / python3: its headers come apart
fi
if ((${#need[@]})); then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing system packages: ${need[*]}"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  else
    echo "setup: missing system packages (rendering, deploy tests, the compiled hot path): ${need[*]}" >&2
  fi
fi

"$PY" -c 'import sys; assert sys.version_info[:2] == (3, 11), f"need Python 3.11, have {sys.version}"'
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
spec="."
if ((${#extras[@]})); then spec=".[$(IFS=,; echo "${extras[*]}")]"; fi
.venv/bin/python -m pip install -q -e "$spec"
if .venv/bin/python -c 'import sys; from common.fastpath import compiled; sys.exit(compiled is None)'; then
  echo "setup: done ($spec in .venv, compiled hot path built)"
else
  echo "setup: done ($spec in .venv); no C compiler: messages use the Python path (slower)" >&2
fi
