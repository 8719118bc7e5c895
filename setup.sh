#!/usr/bin/env bash
# Create (or refresh) the project environment in .venv from environment.lock; idempotent and quick
# when nothing changed. Checks the system packages the environment needs and installs them with
# apt-get when run as root, or says exactly what to install otherwise.
set -euo pipefail
cd "$(dirname "$0")"

PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null || PYTHON=python3
"$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || {
  echo "setup.sh: pcss needs Python 3.11 (found $("$PYTHON" --version 2>&1)); set PYTHON=/path/to/python3.11" >&2; exit 1; }

# open3d's wheel links libusb-1.0 (Debian: libusb-1.0-0).
need_debian=()
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || need_debian+=(libusb-1.0-0)
if [ ${#need_debian[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup.sh: installing Debian packages: ${need_debian[*]}"
    (apt-get install -y -qq "${need_debian[@]}" >/dev/null 2>&1) || \
      (apt-get update -qq && apt-get install -y -qq "${need_debian[@]}" >/dev/null)
  else
    echo "setup.sh: missing system libraries; install them first: sudo apt-get install ${need_debian[*]}" >&2
    exit 1
  fi
fi

# numba compiles the feature and partition kernels once into its cache beside them (about a
# minute, seconds when cached): here, rather than in the first jobs, several of which would
# compile at once.
compile_kernels() {
  .venv/bin/python -c 'from pcss.features.compute import compile_kernels; compile_kernels()
from pcss.points.partition import compile_kernels; compile_kernels()' || {
    echo "setup.sh: compiling the numba kernels failed (see above)" >&2; exit 1; }
}

stamp=.venv/.environment.lock.sha256
want=$(sha256sum environment.lock pyproject.toml | sha256sum | cut -c1-64)
if [ -x .venv/bin/python ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  compile_kernels
  exit 0
fi
echo "setup.sh: creating the environment in .venv from environment.lock (a few minutes the first time)"
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -r environment.lock
.venv/bin/python -m pip install -q --no-deps -e .
.venv/bin/python -c 'import open3d, torch, laspy, pyarrow, snakemake' || {
  echo "setup.sh: the environment was installed but an import failed (see above)" >&2; exit 1; }
echo "$want" > "$stamp"
compile_kernels
