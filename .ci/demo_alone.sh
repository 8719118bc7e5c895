#!/usr/bin/env bash
# The demo as a user outside the team gets it: a copy of the clone with nothing beside it (no
# ../shared) and no PCSS_SHARED_DATA. The dry run must name each absent real sample in one line
# and plan the synthetic part; then the synthetic part runs to the end.
#   bash .ci/demo_alone.sh
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
TMP=$(mktemp -d "${TMPDIR:-/tmp}/pcss-alone.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
COPY=$TMP/pcss
mkdir -p "$COPY"
(cd "$ROOT" && git ls-files -z -c -o --exclude-standard |
   while IFS= read -r -d '' f; do [ -e "$f" ] && printf '%s\0' "$f"; done | tar --null -T - -cf -) | tar -C "$COPY" -xf -
[ ! -e "$TMP/shared" ] || { echo "demo-alone: $TMP/shared exists" >&2; exit 1; }
unset PCSS_SHARED_DATA
SNAKEMAKE=("$ROOT/.venv/bin/python" -m snakemake --cores 2)
cd "$COPY"
t0=$(date +%s)
"${SNAKEMAKE[@]}" -n > "$TMP/dry.out" 2> "$TMP/dry.err" || { tail -30 "$TMP/dry.err" >&2; exit 1; }
absent=$(grep -c '^pcss: sample .* is absent' "$TMP/dry.err" || true)
[ "$absent" = 4 ] || { echo "demo-alone: expected 4 absent-sample lines, got $absent:" >&2; cat "$TMP/dry.err" >&2; exit 1; }
grep -q synthetic_scene "$TMP/dry.out" || { echo "demo-alone: the dry run plans no synthetic scene" >&2; exit 1; }
echo "demo-alone: dry run ok ($absent absent samples named, synthetic part planned)"
"${SNAKEMAKE[@]}" > "$TMP/run.log" 2>&1 || { tail -40 "$TMP/run.log" >&2; exit 1; }
n=$(find results/report/chapter2 -name '*.csv' | wc -l)
[ "$n" -gt 0 ] || { echo "demo-alone: no Chapter 2 table written" >&2; exit 1; }
echo "demo-alone: the synthetic demo ran to the end in $(( $(date +%s) - t0 )) s ($n Chapter 2 tables)"
