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
python3 - "$out" <<'PY'
import sqlite3, statistics, sys, os
d = sys.argv[1]
med = {}
for name in sorted(os.listdir(d)):
    if name.endswith(".sqlite"):
        rows = [r[0] for r in sqlite3.connect(os.path.join(d, name)).execute("SELECT wall_ms FROM attempts")]
        med[name] = statistics.median(rows)
        print(f"{name:<22} {len(rows):>4} attempts, median attempt {med[name]:.1f} ms")
plain = statistics.median([v for k, v in med.items() if k.startswith("plain")])
rec = statistics.median([v for k, v in med.items() if k.startswith("recorded")])
size = sum(os.path.getsize(os.path.join(r, f)) for r, _, fs in os.walk(d) for f in fs if f.endswith(".mcap"))
print(f"summary: median attempt {plain:.1f} ms without the recorder, {rec:.1f} ms with it: ratio {rec / plain:.3f} "
      f"({100 * (rec / plain - 1):+.1f}%); {size / 2**20:.0f} MiB recorded")
PY
