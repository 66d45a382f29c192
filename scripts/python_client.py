#!/usr/bin/env python3
"""A Glint client in Python: proves the wire format is usable outside Rust.

Connects to a running cell (`cargo run -- up`) as a Zenoh client on loopback, resets the
scene, asks the planner for a plan toward the first object, executes it and prints the
outcome, all with plain CBOR maps (see docs/wire.md).

    pip install eclipse-zenoh cbor2
    python3 scripts/python_client.py [--router tcp/127.0.0.1:7447] [--cell cell0]
"""
import argparse
import json
import struct
import sys
import time

import cbor2
import zenoh

SCHEMA = 1


def header(seq):
    return {"seq": seq, "stamp_ns": time.time_ns(), "frame_id": "world"}


def ask(session, key, msg, timeout=30.0):
    for reply in session.get(key, payload=cbor2.dumps(msg), timeout=timeout):
        if reply.ok is not None:
            return cbor2.loads(reply.ok.payload.to_bytes())
        err = cbor2.loads(reply.err.payload.to_bytes())
        raise RuntimeError(f"{key}: {err['kind']}: {err['message']}")
    raise RuntimeError(f"{key}: no reply")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--router", default="tcp/127.0.0.1:7447")
    ap.add_argument("--cell", default="cell0")
    ap.add_argument("--seed", type=int, default=5)
    a = ap.parse_args()
    if not (a.router.startswith("tcp/127.") or a.router.startswith("tcp/localhost")):
        sys.exit("this example connects to loopback routers only")
    conf = zenoh.Config.from_json5(json.dumps({
        "mode": "client",
        "connect": {"endpoints": [a.router]},
        "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }))
    with zenoh.open(conf) as s:
        base = f"glint/{a.cell}"
        # Wait (up to a minute) for the nodes' liveliness tokens.
        need = {"arm", "planner", "camera"}
        deadline = time.time() + 60
        while True:
            live = {str(r.ok.key_expr).rsplit("/", 1)[-1] for r in s.liveliness().get(f"{base}/alive/*", timeout=2.0) if r.ok is not None}
            if need <= live:
                break
            if time.time() > deadline:
                sys.exit(f"nodes not up after 60 s: live = {sorted(live)}")
            time.sleep(0.2)
        print(f"live nodes: {sorted(live)}")
        scene = ask(s, f"{base}/arm/reset", {"schema": SCHEMA, "header": header(1), "seed": a.seed,
                                             "objects": {"type": "named", "names": ["opaque-008-box"]}})
        obj = scene["objects"][0]
        x, y, _ = obj["pose"]["position_m"]
        print(f"scene seed {scene['seed']}: {obj['spec']['name']} at ({x:.3f}, {y:.3f})")
        # A guarded top-down grasp over the object; try a few closing angles.
        last = None
        for k in range(8):
            grasp = {"x_m": x, "y_m": y, "angle_rad": k * 3.14159 / 8, "z_m": None, "quality": None}
            try:
                plan = ask(s, f"{base}/planner/plan", {"schema": SCHEMA, "header": header(2), "grasp": grasp,
                                                       "start_rad": scene["joints_rad"]})
                break
            except RuntimeError as e:
                last = e
        else:
            sys.exit(f"no plan: {last}")
        steps = [st["type"] + (":" + st["label"] if "label" in st else "") for st in plan["steps"]]
        print(f"plan with {len(steps)} steps: {' '.join(steps)}")
        out = ask(s, f"{base}/arm/execute", {"schema": SCHEMA, "header": header(3), "plan": plan})
        print(f"outcome: held={out['held']} object={out['object_name']} guarded={out['guarded']}")
        frame = ask(s, f"{base}/camera/capture", {"schema": SCHEMA, "header": header(5), "scenario": "dim", "seed": 1})
        intr = frame["intrinsics"]
        w, h = intr["width"], intr["height"]
        depth = struct.unpack(f"<{w * h}f", frame["depth_m"])
        assert len(frame["rgb"]) == 3 * w * h, "rgb size"
        centre = depth[(h // 2) * w + w // 2]
        valid = sum(1 for d in depth if d > 0) / len(depth)
        print(f"frame {w}x{h} at {frame['lux']:.0f} lux: centre depth {centre:.3f} m, {100 * valid:.1f}% valid")
        try:
            ask(s, f"{base}/planner/plan", {"schema": SCHEMA, "header": header(4),
                                            "grasp": dict(grasp, x_m=0.9), "start_rad": None})
        except RuntimeError as e:
            print(f"bad grasp refused as expected: {e}")
        print("summary: python client ok")


if __name__ == "__main__":
    main()
