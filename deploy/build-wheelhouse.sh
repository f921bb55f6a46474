#!/usr/bin/env bash
# Build deploy/wheelhouse/: wheels of dexteleop's runtime dependencies (+ the build backend),
# made on the host so `docker build` installs with --no-index when the build cannot reach
# the package index. The project itself is installed from the repo by the Dockerfile.
#
#   deploy/build-wheelhouse.sh            # skip when pyproject.toml's dependencies are unchanged
#   deploy/build-wheelhouse.sh --force    # rebuild
#
# Env: PYTHON (default python3): must be CPython 3.11 on x86-64/aarch64 Linux, the image's
# Python, so the binary wheels (mujoco, pin, nlopt, zenoh) fit.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/.." && pwd)"
out="$here/wheelhouse"
py="${PYTHON:-python3}"
force=0
[[ "${1:-}" == "--force" ]] && force=1

"$py" - <<'EOF' || exit 1
import sys
if sys.version_info[:2] != (3, 11):
    sys.exit(f"error: {sys.executable} is Python {sys.version.split()[0]}; the image runs 3.11, "
             "so its wheels must be built with 3.11: set PYTHON=python3.11")
EOF

# The runtime requirements, read from pyproject.toml (one source of truth).
reqs="$("$py" - "$repo/pyproject.toml" <<'EOF'
import sys, tomllib
project = tomllib.load(open(sys.argv[1], "rb"))
build = tomllib.load(open(sys.argv[1], "rb"))["build-system"]["requires"]
print("\n".join(project["project"]["dependencies"] + build))
EOF
)"
stamp="$(printf '%s\n' "$reqs" | sha256sum | cut -c1-16)"

mkdir -p "$out"
if [[ $force -eq 0 && -f "$out/.stamp" && "$(cat "$out/.stamp")" == "$stamp" ]] \
   && ls "$out"/*.whl >/dev/null 2>&1; then
  echo "wheelhouse up to date ($(ls "$out"/*.whl | wc -l) wheels, stamp $stamp): skipping"
  exit 0
fi

printf '%s\n' "$reqs" >"$out/requirements.txt"
echo "building wheels for:"; sed 's/^/  /' "$out/requirements.txt"
start_s=$(date +%s)
# --prefer-binary: a manylinux wheel beats compiling an sdist inside a slim image.
"$py" -m pip wheel --prefer-binary --wheel-dir "$out" -r "$out/requirements.txt"
echo "$stamp" >"$out/.stamp"
echo "wheelhouse: $(ls "$out"/*.whl | wc -l) wheels, $(du -sh "$out" | cut -f1), $(( $(date +%s) - start_s )) s"
