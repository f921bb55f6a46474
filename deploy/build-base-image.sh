#!/usr/bin/env bash
# Build a local Debian bookworm base image (python3.11 from Debian) for machines that
# cannot pull from a container registry. Users with a registry do not need this: the
# Dockerfile's default base is python:3.11-slim.
#
#   deploy/build-base-image.sh            # build dexteleop-base:local if missing
#   deploy/build-base-image.sh --force    # rebuild (re-runs debootstrap)
#
# Env: BASE_IMAGE_TAG (default dexteleop-base:local), DEBIAN_MIRROR (default
# http://deb.debian.org/debian), DEXTELEOP_CACHE (default ~/.cache/dexteleop): the root
# filesystem tarball is kept there so a removed image re-imports in seconds.
set -euo pipefail

tag="${BASE_IMAGE_TAG:-dexteleop-base:local}"
mirror="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
suite="bookworm"
cache_dir="${DEXTELEOP_CACHE:-${HOME:-/root}/.cache/dexteleop}"
rootfs_tar="${cache_dir}/base-${suite}-rootfs.tar"
force=0
[[ "${1:-}" == "--force" ]] && force=1

need() {
  command -v "$1" >/dev/null 2>&1 || {
    echo "error: '$1' not found. $2" >&2
    exit 1
  }
}
need docker "Install Docker (Debian: apt-get install docker.io) and start the daemon."
docker info >/dev/null 2>&1 || {
  echo "error: the Docker daemon does not answer ('docker info' fails): start it or run as a user in the docker group." >&2
  exit 1
}

if [[ $force -eq 0 ]] && docker image inspect "$tag" >/dev/null 2>&1; then
  echo "base image $tag exists: skipping (use --force to rebuild)"
  exit 0
fi

# Packages beyond minbase: python3.11 + venv (ensurepip wheels) for the project's venv,
# CA certificates for pip over HTTPS, tini-like signal handling comes from `docker run --init`.
include="python3,python3-venv,ca-certificates,libgomp1"

if [[ $force -eq 1 || ! -s "$rootfs_tar" ]]; then
  need debootstrap "Install it: apt-get install debootstrap (needs root)."
  [[ $(id -u) -eq 0 ]] || { echo "error: debootstrap needs root: run with sudo." >&2; exit 1; }
  mkdir -p "$cache_dir"
  work="$(mktemp -d "${cache_dir}/rootfs.XXXXXX")"
  trap 'rm -rf "$work"' EXIT
  echo "debootstrap $suite (minbase + $include) from $mirror ..."
  start_s=$(date +%s)
  debootstrap --variant=minbase --include="$include" "$suite" "$work/root" "$mirror"
  # Slim the root: package caches and lists are rebuilt by apt-get update if ever needed.
  rm -rf "$work/root/var/cache/apt/archives/"*.deb "$work/root/var/lib/apt/lists/"* \
    "$work/root/usr/share/doc/"* "$work/root/usr/share/man/"* "$work/root/tmp/"*
  # debootstrap copies the host's resolver config; Docker injects its own at run time.
  : >"$work/root/etc/resolv.conf"
  tar -C "$work/root" --numeric-owner -cf "$rootfs_tar.tmp" .
  mv "$rootfs_tar.tmp" "$rootfs_tar"
  echo "debootstrap + tar took $(( $(date +%s) - start_s )) s"
fi

echo "importing $rootfs_tar as $tag ..."
docker import \
  --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
  --change 'ENV LANG=C.UTF-8' \
  --change 'CMD ["/usr/bin/python3"]' \
  "$rootfs_tar" "$tag"
docker run --rm "$tag" python3 -c 'import sys, venv; print("base ok: python", sys.version.split()[0])'
