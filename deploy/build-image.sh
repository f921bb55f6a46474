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

# The legacy builder is what a Docker engine without buildx has; it reads the same file.
docker build --pull=false -f "$here/Dockerfile" --build-arg "BASE_IMAGE=$base" -t "$image" "$repo"
echo "built $image on $base in $(( $(date +%s) - start_s )) s"
