#!/usr/bin/env bash
# The long survey run: N = 10, 12, 14, 16 in every boundary, in rounds of increasing sample counts so
# that every (boundary, N) has data early.  One process at a time, one worker, niced.  Resumable: rerun
# the same script; each `enumjam survey` call continues its records file.
#   usage: studies/survey_run.sh [CATALOG_DIR] [ROUNDS...]     (default: catalog/survey, 250 1000 2500 5000 10000)
#   PYTHON, and PYTHONPATH (the enumjam checkout to run), come from the environment.
#   BCS: the boundaries to run, in order (default "pbc fxw flw"), e.g. BCS="pbc fxw" for the fast ones first;
#   NS: the N to run, in order (default "10 12 14 16"); a second run with NS="16 14 12 10" works from the
#   other end (a file the first run is writing is refused, one line, and skipped)
#   FLW_REST: the flw rest-length reading (default scaled: the committed flw files were started under
#   it; a `fixed` survey writes to its own folder, e.g. FLW_REST=fixed studies/survey_run.sh catalog/survey-fixed)
set -u
OUT=${1:-catalog/survey}
shift || true
ROUNDS=${*:-250 1000 2500 5000 10000}
PY=${PYTHON:-python}
for S in $ROUNDS; do
  for N in ${NS:-10 12 14 16}; do
    for BC in ${BCS:-pbc fxw flw}; do
      echo "=== $(date -u +%H:%M:%S) $BC N=$N samples=$S"
      "$PY" -m enumjam survey --bc "$BC" --n "$N" --samples "$S" --out "$OUT/$BC/N$N.json" \
        --rest "${FLW_REST:-scaled}" 2>&1 \
        || { rc=$?; echo "stopped (exit $rc)"; case "$rc" in 130|143) exit "$rc";; esac; }
    done
  done
done
