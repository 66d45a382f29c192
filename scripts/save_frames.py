#!/usr/bin/env python3
"""Records frames of a running cell's camera to disk in the layout the camera driver
reads (depth_N.npy in metres, color_N.png, intrinsics.json): "recorded frames on disk"
for the driver test where the real PrimeSense frames are not at hand.

    python3 scripts/save_frames.py --router tcp/127.0.0.1:7447 --cell cell0 --out DIR -n 3
"""
import argparse
import json
import os

import cbor2
import numpy as np
from PIL import Image

import glint_bus as gb


def ask(s, key, msg):
    for r in s.get(key, payload=cbor2.dumps(msg), timeout=60.0):
        if r.ok is not None:
            return cbor2.loads(r.ok.payload.to_bytes())
        raise SystemExit(f"{key}: {cbor2.loads(r.err.payload.to_bytes())['message']}")
    raise SystemExit(f"{key}: no reply")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--router", required=True)
    ap.add_argument("--cell", default="cell0")
    ap.add_argument("--out", required=True)
    ap.add_argument("-n", type=int, default=3)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    base = f"glint/{a.cell}"
    with gb.open_session(a.router) as s:
        for i in range(a.n):
            ask(s, f"{base}/arm/reset", {"schema": gb.SCHEMA, "header": gb.header(i), "seed": 100 + i,
                                         "objects": {"type": "from_set", "set": "test-opaque", "count": 3}})
            f = ask(s, f"{base}/camera/capture", {"schema": gb.SCHEMA, "header": gb.header(i), "scenario": "standard", "seed": i})
            k = f["intrinsics"]
            h, w = k["height"], k["width"]
            np.save(os.path.join(a.out, f"depth_{i}.npy"), np.frombuffer(f["depth_m"], "<f4").reshape(h, w))
            Image.fromarray(np.frombuffer(f["rgb"], np.uint8).reshape(h, w, 3)).save(os.path.join(a.out, f"color_{i}.png"))
            with open(os.path.join(a.out, "intrinsics.json"), "w") as fh:
                json.dump(k, fh)
            print(f"saved frame {i} ({w} x {h})")


if __name__ == "__main__":
    main()
