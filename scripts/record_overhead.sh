#!/usr/bin/env bash
# What recording costs the cell: the same clutter experiment (same seeds) run alternately
# without and with `--record`, twice each; prints the median attempt wall time of each
# run and the ratio of the medians (with / without).
# Usage: scripts/record_overhead.sh PATH_TO_GLINT_BINARY [EXPERIMENT_FILE]
set -euo pipefail
glint="$1"
file="${2:-$(dirname "$0")/../experiments/record-overhead.toml}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for round in 1 2; do
  for mode in plain recorded; do
    extra=()
    [ "$mode" = recorded ] && extra=(--record "$out/rec-$round")
    "$glint" experiment run "$file" --db "$out/$mode-$round.sqlite" "${extra[@]}" 2>/dev/null | tail -2
  done
done
python3 "$(dirname "$0")/attempt_medians.py" "$out" recorded "the recorder"
