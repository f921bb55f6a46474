#!/usr/bin/env bash
# Build the dexteleop image (one image, every service) on a machine with or without a registry.
#
#   deploy/build-image.sh                                  # local Debian base, wheelhouse install
#   BASE_IMAGE=python:3.11-slim deploy/build-image.sh      # a registry is reachable
#
# Steps, each skipped when already done: the local base image (build-base-image.sh, only
# when BASE_IMAGE is the local one), the wheelhouse (build-wheelhouse.sh), `docker build`
# (layer cache: a source edit rebuilds only the last layer).
# Env: BASE_IMAGE (default dexteleop-base:local), IMAGE (default dexteleop:local),
#      NO_WHEELHOUSE=1 to install from the index inside the build instead.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/.." && pwd)"
base="${BASE_IMAGE:-dexteleop-base:local}"
image="${IMAGE:-dexteleop:local}"
start_s=$(date +%s)

if [[ "$base" == "dexteleop-base:local" ]]; then
  BASE_IMAGE_TAG="$base" "$here/build-base-image.sh"
fi
if [[ "${NO_WHEELHOUSE:-0}" == "1" ]]; then
  find "$here/wheelhouse" -maxdepth 1 -name '*.whl' -delete
else
  "$here/build-wheelhouse.sh"
fi

# The project's own wheel, built here because the image has no C compiler: it carries the
# compiled hot path (common/_fastpath.c). Its build backend comes from the wheelhouse when
# there is one. Rebuilt only when the sources changed: a new wheel (new zip timestamps, same
# sources) would make docker redo the image's last, slowest layer.
wheel_dir="$here/project-wheel"
sources_stamp="$(cd "$repo" && find pyproject.toml README.md common services benchmarks -type f \
  \( -name '*.py' -o -name '*.c' -o -name '*.toml' -o -name '*.md' -o -name '*.xml' \
     -o -name '*.urdf' -o -name '*.dbc' -o -name '*.json5' -o -name '*.stl' -o -name '*.obj' \) \
  -not -path '*/__pycache__/*' | LC_ALL=C sort | xargs sha256sum | sha256sum | cut -c1-16)"
if [[ -f "$wheel_dir/.stamp" && "$(cat "$wheel_dir/.stamp")" == "$sources_stamp" ]] \
   && ls "$wheel_dir"/dexteleop-*.whl >/dev/null 2>&1; then
  echo "project wheel up to date (stamp $sources_stamp): skipping"
else
  rm -rf "$wheel_dir" && mkdir -p "$wheel_dir"
  find_links=()
  if ls "$here"/wheelhouse/*.whl >/dev/null 2>&1; then
    find_links=(--no-index --find-links "$here/wheelhouse")
  fi
  "${PYTHON:-python3}" -m pip wheel -q --no-deps "${find_links[@]}" -w "$wheel_dir" "$repo"
  echo "$sources_stamp" >"$wheel_dir/.stamp"
fi

# The legacy builder is what a Docker engine without buildx has; it reads the same file.
docker build --pull=false -f "$here/Dockerfile" --build-arg "BASE_IMAGE=$base" -t "$image" "$repo"
echo "built $image on $base in $(( $(date +%s) - start_s )) s"
