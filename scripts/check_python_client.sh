#!/usr/bin/env bash
# A real outside client: Python's eclipse-zenoh + cbor2 run one attempt against a cell.
# Usage: scripts/check_python_client.sh PATH_TO_GLINT_BINARY
set -euo pipefail
glint="$1"
venv="${GLINT_PY_VENV:-$HOME/.cache/glint/pyenv}"
# The outside clients' packages (pinned): Zenoh and CBOR for the clients and drivers,
# numpy and Pillow for the camera driver's frames on disk, the official MCAP reader and
# the Foxglove schemas for checking recordings and the live view, and a WebSocket client
# for the view's Foxglove protocol.
packages="eclipse-zenoh==1.10.2 cbor2==6.3.0 numpy pillow mcap==1.6.0 foxglove-schemas-protobuf==0.4.0 websockets==15.0.1"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet $packages
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$glint" --router "tcp/127.0.0.1:$port" --cell pycheck cell up > /dev/null 2>&1 &
pid=$!
trap 'kill -INT $pid 2>/dev/null || true; wait $pid 2>/dev/null || true' EXIT
timeout 120 "$venv/bin/python" "$(dirname "$0")/python_client.py" --router "tcp/127.0.0.1:$port" --cell pycheck
