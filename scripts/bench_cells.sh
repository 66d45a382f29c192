#!/usr/bin/env bash
# The runner's scaling on this machine: one experiment on 1 cell, then on 2 cells (each
# `glint up` its own process, the second joined to the first's router), side by side in one
# run, each run from an empty database. Prints both wall times, their ratio, and per cell
# the median time of each step of an attempt (where the cell's time goes).
# THREADS_PER_CELL (default: unset, every cell uses all cores) sets RAYON_NUM_THREADS of
# each cell process when two run (two cells on 2 cores otherwise oversubscribe them).
# ROUNDS (default 3) pairs are run alternately (1 cell, then 2), the machine being shared
# and noisy; each round's ratio is printed, and the median.
# Usage: scripts/bench_cells.sh PATH_TO_GLINT [TRIALS] (run from the repository root: it
# reads ./cell.toml and the models beside it).
set -euo pipefail
glint="$1"
trials="${2:-2}"
rounds="${ROUNDS:-3}"
work="$(mktemp -d)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
cat > "$work/cells.toml" <<EOF
name = "bench-cells"
protocol = "isolated"
methods = ["fc-gqcnn"]
sets = ["test-opaque", "test-transparent", "test-specular"]
trials = $trials
seed = 5000
[policy]
name = "argmax"
EOF
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
wait_live() { # router cell
  for _ in $(seq 1 240); do
    if "$glint" --router "$1" --cell "$2" cell status 2>/dev/null | grep -q "summary: 4 live"; then return 0; fi
    sleep 0.5
  done
  echo "cell $2 not live through $1" >&2
  return 1
}
run() { # n_cells round
  local router="tcp/127.0.0.1:$(free_port)" n="$1-$2" k="$1"
  local env=()
  if [ "$k" -ge 2 ] && [ -n "${THREADS_PER_CELL:-}" ]; then env=(env "RAYON_NUM_THREADS=$THREADS_PER_CELL"); fi
  "${env[@]}" "$glint" --router "$router" --cell cell-a cell up > "$work/a-$n.log" 2>&1 &
  pids+=($!)
  wait_live "$router" cell-a
  if [ "$k" -ge 2 ]; then
    "${env[@]}" "$glint" --router "$router" --cell cell-b cell up --join > "$work/b-$n.log" 2>&1 &
    pids+=($!)
    wait_live "$router" cell-b
  fi
  local t0 t1
  t0=$(date +%s.%N)
  "$glint" --router "$router" experiment run "$work/cells.toml" --db "$work/$n.sqlite" --attach > "$work/run-$n.log" 2>&1
  t1=$(date +%s.%N)
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
  python3 -c "print('%.1f' % ($t1 - $t0))" > "$work/wall-$n"
}
for r in $(seq 1 "$rounds"); do
  run 1 "$r"
  run 2 "$r"
done
python3 - "$work" "$rounds" <<'EOF'
import sqlite3, statistics, sys
work, rounds = sys.argv[1], int(sys.argv[2])
steps = ["reset_ms", "capture_ms", "propose_ms", "plan_ms", "execute_ms", "wall_ms"]
ratios = []
for k in range(1, rounds + 1):
    walls, rows = {}, {}
    for n in (1, 2):
        walls[n] = float(open(f"{work}/wall-{n}-{k}").read())
        c = sqlite3.connect(f"{work}/{n}-{k}.sqlite")
        rows[n] = c.execute(f"SELECT cell, {', '.join(steps)}, success FROM attempts").fetchall()
        held = sum(r[-1] for r in rows[n])
        print(f"round {k}, {n} cell(s): {len(rows[n])} attempts in {walls[n]:.1f} s wall, {held} held")
        for cell in sorted({r[0] for r in rows[n]}):
            mine = [r for r in rows[n] if r[0] == cell]
            med = [statistics.median(r[i + 1] for r in mine) for i in range(len(steps))]
            print(f"  {cell}: {len(mine)} attempts; median ms " + ", ".join(f"{s[:-3]} {m:.0f}" for s, m in zip(steps, med)))
    same = sorted(r[-1] for r in rows[1]) == sorted(r[-1] for r in rows[2])
    ratios.append(walls[2] / walls[1])
    print(f"round {k}: ratio 2 cells / 1 cell {ratios[-1]:.3f} (the same successes: {same})")
print(f"median ratio over {rounds} rounds: {statistics.median(ratios):.3f} (each: {', '.join(f'{r:.3f}' for r in ratios)})")
EOF
