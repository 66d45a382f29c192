#!/usr/bin/env bash
# Outside drivers in place of Glint's own nodes (docs/nodes.md), run by CI:
#  (a) the Python camera driver serves the real PrimeSense frames while Glint's camera node
#      is not running; Glint's perception, planner and simulated arm propose, plan and
#      execute on them; the driver prints the grasp chosen on each frame;
#  (b) the Python arm stub takes the plans (joint trajectory in, joint states out) in
#      place of the simulated arm.
# Usage: scripts/check_drivers.sh PATH_TO_GLINT_BINARY FRAMES_DIR
set -euo pipefail
glint="$1"
frames="$2"
here="$(cd "$(dirname "$0")" && pwd)"
venv="${GLINT_PY_VENV:-$HOME/.cache/glint/pyenv}"
py="$venv/bin/python"
log="$(mktemp -d)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$log"
}
trap cleanup EXIT
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
start() { "$@" >> "$log/$(basename "$1")-$$.log" 2>&1 & pids+=($!); }
wait_alive() { # cell router nodes...
  local cell=$1 router=$2; shift 2
  for _ in $(seq 1 300); do
    local st ok=1
    st=$("$glint" --router "$router" --cell "$cell" cell status 2>/dev/null || true)
    for n in "$@"; do echo "$st" | grep -qE "^$n +alive" || ok=0; done
    [ $ok = 1 ] && return 0
    sleep 0.2
  done
  echo "nodes $* of cell $cell not alive"; cat "$log"/*.log; exit 1
}

if [ -f "$frames/depth_0.npy" ]; then
  echo "-- (a) Python camera driver on the real frames in $frames"
else
  # Recorded frames instead: a simulated cell's captures saved to disk.
  echo "-- (a) real PrimeSense frames ABSENT ($frames): frames recorded from a simulated cell instead"
  r="tcp/127.0.0.1:$(free_port)"
  start "$glint" --router "$r" --cell rec cell up
  wait_alive rec "$r" camera perception planner arm
  frames="$log/frames"
  "$py" "$here/save_frames.py" --router "$r" --cell rec --out "$frames" -n 3
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
fi
r="tcp/127.0.0.1:$(free_port)"
start "$glint" --router "$r" --cell real cell router
for n in perception planner arm; do start "$glint" --router "$r" --cell real cell node $n; done
"$py" "$here/camera_driver.py" --router "$r" --cell real --frames "$frames" > "$log/camera-a.log" 2>&1 & pids+=($!)
wait_alive real "$r" camera perception planner arm
n=$(ls "$frames"/depth_*.npy | wc -l)
for i in $(seq 0 $((n - 1))); do
  # The simulated arm's scene is not the one in the frame: the outcome is not the point,
  # the grasp chosen on the frame is.
  "$glint" --router "$r" --cell real cell grasp --seed "$i" --method fc-gqcnn > "$log/grasp-$i.log" 2>&1 || true
  grep -q "^outcome\|^summary" "$log/grasp-$i.log" || { echo "attempt $i on frame $i failed:"; cat "$log/grasp-$i.log"; exit 1; }
done
sleep 0.5
grep "frame [0-9]*:" "$log/camera-a.log"
chosen=$(grep -c "frame [0-9]*: chosen grasp\|frame [0-9]*: no grasp" "$log/camera-a.log" || true)
[ "$chosen" = "$n" ] || { echo "expected $n proposals on the frames, saw $chosen"; cat "$log/camera-a.log"; exit 1; }
executed=$(cat "$log"/grasp-*.log | grep -c "^outcome" || true)
echo "summary: (a) $n frames of $frames served by the Python camera driver and proposed on; $executed of the grasps planned and executed"
for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
pids=()

echo "-- (b) Python arm stub in place of the simulated arm"
r="tcp/127.0.0.1:$(free_port)"
start "$glint" --router "$r" --cell stub cell router
for n in perception planner; do start "$glint" --router "$r" --cell stub cell node $n; done
"$py" "$here/camera_driver.py" --router "$r" --cell stub --frames "$frames" > "$log/camera-b.log" 2>&1 & pids+=($!)
"$py" "$here/arm_stub.py" --router "$r" --cell stub > "$log/arm-b.log" 2>&1 & pids+=($!)
wait_alive stub "$r" camera perception planner arm
"$glint" --router "$r" --cell stub cell grasp --method fc-gqcnn > "$log/grasp-b.log" 2>&1 || true
grep -q '"held": false' "$log/grasp-b.log" || { echo "no outcome from the arm stub:"; cat "$log/grasp-b.log" "$log/arm-b.log"; exit 1; }
grep -q "executed a plan" "$log/arm-b.log" || { echo "the arm stub executed nothing:"; cat "$log/arm-b.log"; exit 1; }
"$glint" --router "$r" --cell stub cell grasp --seed 1 --x 0 --y 0 > "$log/reset-b.log" 2>&1 && { echo "the stub must refuse a reset"; exit 1; }
grep -q "reset by hand" "$log/reset-b.log" || { echo "reset refusal not reported:"; cat "$log/reset-b.log"; exit 1; }
grep "executed a plan" "$log/arm-b.log"
echo "summary: (b) the arm stub took the plan's joint trajectories, published joint states and reported the outcome"

echo "-- (c) the camera driver under access control, with the camera's identity"
r="tcp/127.0.0.1:$(free_port)"
creds="$log/acl.credentials"
for id in camera perception planner arm runner recorder; do echo "$id:$(python3 -c 'import secrets; print(secrets.token_hex(16))')"; done > "$creds"
sed -e 's/^access_control = false/access_control = true/' -e "s|^credentials = \"\"|credentials = \"$creds\"|" \
  "$here/../cell.toml" > "$log/acl.toml"
grep -q "^access_control = true" "$log/acl.toml" || { echo "could not switch access control on"; exit 1; }
acl=(--config "$log/acl.toml" --router "$r" --cell acl)
start "$glint" "${acl[@]}" cell router
for n in perception planner arm; do start "$glint" "${acl[@]}" cell node $n; done
pw=$(grep '^camera:' "$creds" | cut -d: -f2)
"$py" "$here/camera_driver.py" --router "$r" --cell acl --frames "$frames" --user camera --password "$pw" > "$log/camera-c.log" 2>&1 & pids+=($!)
for _ in $(seq 1 300); do
  st=$("$glint" "${acl[@]}" cell status 2>/dev/null || true)
  [ "$(echo "$st" | grep -cE '^(camera|perception|planner|arm) +alive')" = 4 ] && break
  sleep 0.2
done
"$glint" "${acl[@]}" cell grasp --seed 0 --method fc-gqcnn > "$log/grasp-c.log" 2>&1 || true
grep -q "^outcome" "$log/grasp-c.log" || { echo "no attempt through the authenticated camera driver:"; cat "$log/grasp-c.log" "$log/camera-c.log"; exit 1; }
# (The ACL lets the camera subscribe to nothing, so it cannot watch the proposals here.)
grep "served frame" "$log/camera-c.log"
# Without the password the router refuses the driver.
if timeout 20 "$py" "$here/camera_driver.py" --router "$r" --cell acl --frames "$frames" > "$log/camera-nopw.log" 2>&1; then
  echo "a driver without credentials was let in"; exit 1
fi
grep -q "serving" "$log/camera-nopw.log" && { echo "a driver without credentials served"; exit 1; }
echo "summary: (c) the camera driver authenticated as camera served a frame under the cell's ACL; without credentials it was refused"

