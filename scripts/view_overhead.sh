#!/usr/bin/env bash
# What the live view costs the cell: the same clutter experiment (same seeds) run against a
# running cell (`glint cell up`, `experiment run --attach`) alternately without and with
# `glint view` serving it to a Foxglove client that subscribes to every channel
# (scripts/check_view.py --all), twice each; prints the median attempt wall time of each
# run and the ratio of the medians (with / without).
# Usage: scripts/view_overhead.sh PATH_TO_GLINT_BINARY PYTHON [EXPERIMENT_FILE]
#   PYTHON: an interpreter with websockets and foxglove-schemas-protobuf (the CI venv's).
set -euo pipefail
glint="$1"
py="$2"
here="$(cd "$(dirname "$0")" && pwd)"
file="${3:-$here/../experiments/record-overhead.toml}"
out="$(mktemp -d)"
port=$("$py" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
router="tcp/127.0.0.1:$port"
"$glint" --router "$router" --cell vo cell up > "$out/cell.log" 2>&1 &
cell=$!
trap 'kill -INT $cell 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$out"' EXIT
for _ in $(seq 600); do grep -q "cell vo up" "$out/cell.log" && break; sleep 0.1; done
for round in 1 2; do
  for mode in plain viewed; do
    if [ "$mode" = viewed ]; then
      "$glint" --router "$router" --cell vo view --port 0 > "$out/view.log" 2>&1 &
      view=$!
      for _ in $(seq 300); do grep -q "ws://" "$out/view.log" && break; sleep 0.1; done
      ws=$(grep -o 'ws://127.0.0.1:[0-9]*' "$out/view.log" | head -1)
      mkfifo "$out/stop"
      "$py" "$here/check_view.py" --url "$ws" --cell vo --all < "$out/stop" > "$out/client-$round.json" &
      client=$!
      exec 3> "$out/stop"
      sleep 1
    fi
    "$glint" --router "$router" --cell vo experiment run "$file" --attach --db "$out/$mode-$round.sqlite" 2>/dev/null | tail -1
    if [ "$mode" = viewed ]; then
      exec 3>&-
      wait $client
      rm -f "$out/stop"
      kill -INT $view
      wait $view || true
      tail -1 "$out/view.log"
      "$py" -c 'import json,sys; d=json.load(open(sys.argv[1])); print("client:", sum(d["counts"].values()), "messages on", len(d["counts"]), "channels, errors:", len(d["errors"]))' "$out/client-$round.json"
    fi
  done
done
python3 "$(dirname "$0")/attempt_medians.py" "$out" viewed "the view and a client on every channel"
