#!/usr/bin/env bash
# The range-network inference benchmark (benchmarks/range_inference.py) on a GPU machine that has its
# own python with a CUDA build of torch (and numpy); pcss needs no install there: the benchmark puts
# src/ on sys.path and imports only pcss.range.networks, which imports only torch.
#
#   bash benchmarks/gpu/range_inference.sh [more options, e.g. --quick, --widths 1024, --no-memory]
#
# Run from the repository root (or anywhere: it changes there). The output goes to stdout and, when
# $OUT is set, to $OUT/range_inference.txt. PYTHON picks the interpreter (default: python, else python3).
# Exit status: the benchmark's (1: a target missed; 2: no CUDA device visible to torch).
set -euo pipefail
cd "$(dirname "$0")/../.."

if [ -z "${PYTHON:-}" ]; then
  if command -v python >/dev/null; then PYTHON=python; else PYTHON=python3; fi
fi

run() {
  if command -v nvidia-smi >/dev/null; then
    nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader || true
  fi
  "$PYTHON" benchmarks/range_inference.py --device cuda "$@"
}

if [ -n "${OUT:-}" ]; then
  mkdir -p "$OUT"
  run "$@" 2>&1 | tee "$OUT/range_inference.txt"
else
  run "$@"
fi
