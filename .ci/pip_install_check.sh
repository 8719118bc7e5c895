#!/usr/bin/env bash
# `pip install .` check: a regular (non-editable) install of pcss into a fresh virtual
# environment outside the checkout, then `pcss info`, `features`, `convert`, `rank` and `predict`
# on the real Autzen sample, run from a directory that is not the checkout. Catches what an
# editable install hides: modules or data files that the wheel does not hold, and code that
# finds its files relative to the source tree.
#
#   bash .ci/pip_install_check.sh
#
# Needs ${PCSS_SHARED_DATA:-<checkout>/../shared/data}/als/autzen_class.las; without it the
# check says it skips and exits 0. PYTHON picks the interpreter (default python3.11, as setup.sh).
# The checkout is left untouched: pip builds the wheel from a copy of its files (tracked and
# untracked-but-not-ignored), so no build/ or *.egg-info is written into it and no stale
# build/lib from an earlier build can leak into the wheel.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
SAMPLE=${PCSS_SHARED_DATA:-$ROOT/../shared/data}/als/autzen_class.las
if [ ! -f "$SAMPLE" ]; then
  echo "pip install check: skipped ($SAMPLE is absent; set PCSS_SHARED_DATA to the shared data folder)"
  exit 0
fi
SAMPLE="$(cd "$(dirname "$SAMPLE")" && pwd)/$(basename "$SAMPLE")"

PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null || { echo "pip install check: $PYTHON not found (set PYTHON)" >&2; exit 1; }
"$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || {
  echo "pip install check: pcss needs Python 3.11 (found $("$PYTHON" --version 2>&1)); set PYTHON" >&2; exit 1; }

TMP=$(mktemp -d "${TMPDIR:-/tmp}/pcss-pip-check.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
case "$TMP/" in "$ROOT"/*) echo "pip install check: temp dir $TMP is inside the checkout" >&2; exit 1 ;; esac
VENV=$TMP/venv SRC=$TMP/src WORK=$TMP/work LOGS=$TMP/logs
mkdir -p "$SRC" "$WORK" "$LOGS"
# Nothing from the calling environment may put the checkout on the path.
unset PYTHONPATH PYTHONHOME VIRTUAL_ENV
export PYTHONNOUSERSITE=1

now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
# step NAME CMD...: run CMD with its output in $LOGS/NAME.log; on failure show the command and
# the end of its output, and stop.
step() {
  local name=$1 rc=0; shift
  "$@" >"$LOGS/$name.log" 2>&1 || rc=$?
  if [ "$rc" != 0 ]; then
    echo "pip install check: FAILED: $name exited $rc: $*" >&2
    tail -n 40 "$LOGS/$name.log" | sed 's/^/  | /' >&2
    exit 1
  fi
}
fail() { echo "pip install check: FAILED: $*" >&2; exit 1; }

t_start=$(now)
# ---- 1. a copy of the project's files (what a clean clone holds, plus uncommitted work)
if git -C "$ROOT" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  # Source files git ignores are not in a clean clone, so not in this check either: say so.
  ignored=$(cd "$ROOT" && git ls-files -o -i --exclude-standard -- src |
            grep -vE '(^|/)__pycache__/|\.egg-info/|\.py[co]$' || true)
  if [ -n "$ignored" ]; then
    echo "pip install check: note: git ignores these files under src/, so a clone lacks them and" \
         "so does this check: $(echo $ignored)" >&2
  fi
  (cd "$ROOT" && git ls-files -z -c -o --exclude-standard |
     while IFS= read -r -d '' f; do [ -e "$f" ] && printf '%s\0' "$f"; done |
     tar --null -T - -cf -) | tar -C "$SRC" -xf -
else
  tar -C "$ROOT" --exclude=./.git --exclude=./.venv --exclude=./build --exclude='*.egg-info' \
      --exclude=__pycache__ --exclude=./results --exclude=./resources -cf - . | tar -C "$SRC" -xf -
fi

# ---- 2. fresh venv; pinned dependencies from environment.lock (no editable / pcss lines); pcss as a wheel
t0=$(now)
"$PYTHON" -m venv "$VENV"
PY=$VENV/bin/python
grep -vE '^[[:space:]]*(-e|--editable)([[:space:]=]|$)' "$ROOT/environment.lock" |
  grep -viE '^[[:space:]]*pcss[[:space:]]*([=<>!~@;[]|$)' > "$TMP/requirements.txt" || true
# --no-compile: no .pyc for the whole environment (halves the install); imports compile what they use.
step install-deps "$PY" -m pip install -q --no-compile -r "$TMP/requirements.txt"
t_deps=$(since "$t0")
t1=$(now)
step install-pcss "$PY" -m pip install -q --no-deps "$SRC"
t_pcss=$(since "$t1")
echo "pip install: ok (dependencies from environment.lock ${t_deps}s, pcss wheel ${t_pcss}s)"
read -r torch_version torch_cuda < <("$PY" -I -c 'import torch; print(torch.__version__, torch.version.cuda)') ||
  fail "import torch failed in the new venv"
[ "$torch_cuda" = None ] || fail "pip installed a CUDA torch build ($torch_version, CUDA $torch_cuda)"

# ---- 3. the commands, from a directory that is not the checkout, with the venv's pcss
cd "$WORK"
PCSS=$VENV/bin/pcss
[ -x "$PCSS" ] || fail "the install made no $PCSS console script"
where=$("$PY" -I -c 'import pcss, json, importlib.metadata as m
d = m.distribution("pcss").read_text("direct_url.json") or "{}"
print(pcss.__file__, json.loads(d).get("dir_info", {}).get("editable", False))')
read -r pcss_file editable <<<"$where"
case "$pcss_file" in "$VENV"/*) ;; *) fail "pcss imports from $pcss_file, not from the venv" ;; esac
case "$pcss_file" in "$ROOT"/*) fail "pcss imports from the checkout ($pcss_file)" ;; esac
[ "$editable" = False ] || fail "pcss was installed editable"
echo "import pcss: ok ($pcss_file, torch $torch_version)"

t2=$(now)
t=$(now); step info "$PCSS" info "$SAMPLE"
points=$(sed -nE 's/^.*: ([0-9]+) points$/\1/p' "$LOGS/info.log" | head -n 1)
[ -n "$points" ] && [ "$points" -gt 0 ] || fail "pcss info printed no point count"
echo "pcss info $(basename "$SAMPLE"): ok ($points points, $(since "$t")s)"

t=$(now); step features "$PCSS" features "$SAMPLE" feats.parquet --radii 1 1.5 --unit foot
[ -s feats.parquet ] || fail "pcss features wrote no feats.parquet"
echo "pcss features: ok ($(tail -n 1 "$LOGS/features.log"), $(since "$t")s)"

t=$(now); step convert "$PCSS" convert "$SAMPLE" cloud.parquet
[ -s cloud.parquet ] || fail "pcss convert wrote no cloud.parquet"
echo "pcss convert: ok ($(tail -n 1 "$LOGS/convert.log"), $(since "$t")s)"

t=$(now); step rank "$PCSS" rank feats.parquet --labels-from cloud.parquet --label label \
  --ignore-class 1 --method ig,chi2 --config oakland_sample --out scores.json
[ -s scores.json ] || fail "pcss rank wrote no scores.json"
step rank-read "$PY" -I -c 'import json, sys; d = json.load(open("scores.json"))
d = d.get("scores", d)   # method -> {feature -> score}, bare or under "scores"
missing = [m for m in ("ig", "chi2") if not (isinstance(d.get(m), dict) and d[m])]
sys.exit(f"scores.json lacks method(s) {missing} (has {list(d)})" if missing else 0)'
echo "pcss rank: ok ($(tail -n 1 "$LOGS/rank.log"), $(since "$t")s)"

# No train command on the CLI: fit a small forest with the installed library.
t=$(now); step train "$PY" -I -c '
import sys
from pathlib import Path
import numpy as np, pyarrow.parquet as pq
import pcss
from pcss.classic.classifiers import build_classifier, fit_model
from pcss.classic.data import CHAPTER2_FEATURES   # Table 2.2: 12 neighbourhood features + height
from pcss.classic.model_io import save_model
from pcss.datasets.registry import available, load_dataset
from pcss.report.tables import load_reference
root = Path(sys.argv[1]).resolve()
# the package data: built-in dataset entries (validated by the packaged schema), reference tables
assert load_dataset("autzen").to_metres == 0.3048 and "toronto3d" in available()
assert load_reference("2.6").shape[0] > 0
here = Path(pcss.__file__).resolve()
assert root not in here.parents, f"pcss imports from the checkout: {here}"
names = pq.read_schema("feats.parquet").names
columns = [f"{f}_r1" if f"{f}_r1" in names else f for f in CHAPTER2_FEATURES]
assert set(columns) <= set(names), f"feats.parquet lacks {sorted(set(columns) - set(names))}"
feats = pq.read_table("feats.parquet", columns=columns)
labels = pq.read_table("cloud.parquet", columns=["label"]).column("label").to_numpy()
assert feats.num_rows == len(labels), (feats.num_rows, len(labels))
X = np.column_stack([feats.column(c).to_numpy(zero_copy_only=False) for c in columns]).astype(np.float32)
codes = [2, 5, 6]
keep = np.isfinite(X).all(axis=1) & np.isin(labels, codes)
y = np.searchsorted(codes, labels[keep])
model = build_classifier("rf", {"n_estimators": 10}, threads=2, seed=0)
fit_model(model, X[keep], y, threads=2)
save_model("model.pcssmodel", model, columns, ["ground", "vegetation", "building"],
           metadata={"las_codes": codes}, neighbourhoods="r1")
print(f"model.pcssmodel: rf on {int(keep.sum())} points x {len(columns)} features")
' "$ROOT"
[ -s model.pcssmodel ] || fail "the training snippet wrote no model.pcssmodel"
echo "train (library): ok ($(tail -n 1 "$LOGS/train.log"), $(since "$t")s)"

t=$(now); step predict "$PCSS" predict model.pcssmodel "$SAMPLE" labelled.laz --unit foot
[ -s labelled.laz ] || fail "pcss predict wrote no labelled.laz"
echo "pcss predict: ok ($(tail -n 1 "$LOGS/predict.log"), $(since "$t")s)"

t=$(now); step info-out "$PCSS" info labelled.laz
out_points=$(sed -nE 's/^.*: ([0-9]+) points$/\1/p' "$LOGS/info-out.log" | head -n 1)
[ "$out_points" = "$points" ] || fail "labelled.laz has ${out_points:-no} points, the sample $points"
echo "pcss info labelled.laz: ok ($out_points points, $(since "$t")s)"

echo "times: install $(awk -v a="$t_deps" -v b="$t_pcss" 'BEGIN { printf "%.1f", a + b }')s, commands $(since "$t2")s, total $(since "$t_start")s"
echo "pip install check: ok"
