#!/usr/bin/env python3
"""A camera driver outside Glint: serves `glint/<cell>/camera/capture` from RGB-D frames
on disk (the real PrimeSense frames: depth_N.npy in metres, color_N.png, segmask_N.png,
an intrinsics file) in place of the Glint camera node, the way a driver of a real sensor
would (docs/nodes.md, camera). Each capture returns the next frame, in turn.

The camera's pose comes from the table: the dominant plane of the depth image (iterated
least squares on the points within 1.5 cm of it) becomes the world's z = 0, world x along
image y and world y along image x (as the cell's camera is mounted), the origin where the optical axis meets the table (a real install would use its
hand-eye calibration instead).

It also watches `perception/proposals` and prints, for every frame served, the grasp the
cell chose on it and whether it lies on the object's segmask.

    python3 scripts/camera_driver.py --router tcp/127.0.0.1:7447 --cell cell0 --frames DIR
"""
import glob
import json
import os
import threading

import cbor2
import numpy as np
from PIL import Image

import glint_bus as gb


def intrinsics(d):
    path = os.path.join(d, "intrinsics.json")
    if not os.path.exists(path):
        found = sorted(glob.glob(os.path.join(d, "*.intr")))
        if len(found) != 1:
            raise SystemExit(f"{d}: need intrinsics.json or exactly one *.intr file, found {found}")
        path = found[0]
    with open(path) as f:
        v = json.load(f)
    get = lambda k: float(v[k] if k in v else v["_" + k])  # noqa: E731
    return {"width": int(get("width")), "height": int(get("height")), "fx": get("fx"), "fy": get("fy"),
            "cx": get("cx"), "cy": get("cy")}


def table_pose(depth, k):
    """World-from-optical pose with the table as z = 0 (see the module's doc)."""
    h, w = depth.shape
    v, u = np.mgrid[0:h:4, 0:w:4]
    d = depth[0:h:4, 0:w:4]
    ok = np.isfinite(d) & (d > 0)
    pts = np.stack([(u[ok] - k["cx"]) * d[ok] / k["fx"], (v[ok] - k["cy"]) * d[ok] / k["fy"], d[ok]], axis=1)
    if len(pts) < 100:
        raise gb.BadInput("too few depth readings to find the table plane")
    n, dist = np.array([0.0, 0.0, -1.0]), -np.median(pts[:, 2])
    for _ in range(4):
        inl = pts[np.abs(pts @ n - dist) < 0.015]
        if len(inl) < 50:
            break
        c = inl.mean(axis=0)
        _, vecs = np.linalg.eigh((inl - c).T @ (inl - c))
        m = vecs[:, 0]
        n = -m if m[2] > 0 else m
        n = n / np.linalg.norm(n)
        dist = n @ c
    z = n
    x = np.array([0.0, 1.0, 0.0]) - z * z[1]
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    rot = np.stack([x, y, z], axis=1)  # columns: world axes in the optical frame
    t = np.array([0.0, 0.0, dist / n[2]])
    # Invert camera_from_world = (rot, t).
    r_wc = rot.T
    p = -r_wc @ t
    return {"position_m": [float(a) for a in p], "orientation_xyzw": quaternion(r_wc)}


def quaternion(r):
    tr = np.trace(r)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0, 0.0, 0.0, (r[k, j] - r[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
    return [float(a) for a in q]


def load_frames(d):
    k = intrinsics(d)
    frames, i = [], 0
    while os.path.exists(os.path.join(d, f"depth_{i}.npy")):
        depth = np.load(os.path.join(d, f"depth_{i}.npy")).astype("<f4")
        if depth.shape[:2] != (k["height"], k["width"]):
            raise SystemExit(f"depth_{i}.npy is {depth.shape}, the intrinsics say {k['height']} x {k['width']}")
        depth = depth.reshape(k["height"], k["width"])
        depth = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0).astype("<f4")
        cpath = os.path.join(d, f"color_{i}.png")
        rgb = (np.asarray(Image.open(cpath).convert("RGB"), dtype=np.uint8) if os.path.exists(cpath)
               else np.full((k["height"], k["width"], 3), 128, np.uint8))
        mpath = os.path.join(d, f"segmask_{i}.png")
        mask = np.asarray(Image.open(mpath).convert("L")) > 127 if os.path.exists(mpath) else None
        frames.append({"depth": depth, "rgb": rgb, "mask": mask, "pose": table_pose(depth, k)})
        i += 1
    if not frames:
        raise SystemExit(f"{d}: no depth_0.npy")
    return k, frames


def main():
    a = gb.driver_args(lambda ap: ap.add_argument("--frames", required=True))
    k, frames = load_frames(a.frames)
    log = lambda m: print(f"camera driver: {m}", flush=True)  # noqa: E731
    base = f"glint/{a.cell}"
    state = {"n": 0, "served": []}
    lock = threading.Lock()
    with gb.open_session(a.router, a.user, a.password) as s:
        pub = s.declare_publisher(f"{base}/camera/frames")

        def capture(req):
            if not isinstance(req.get("scenario"), str):
                raise gb.BadInput("capture request without a scenario string")
            with lock:
                i = state["n"] % len(frames)
                state["n"] += 1
                state["served"].append(i)
            f = frames[i]
            msg = {"schema": gb.SCHEMA, "header": gb.header(state["n"], "camera_optical"), "intrinsics": k,
                   "camera_pose": f["pose"], "rgb": f["rgb"].tobytes(), "depth_m": f["depth"].tobytes(),
                   "scenario": "real", "seed": 0, "scene_seed": i, "lux": 0.0}
            pub.put(cbor2.dumps(msg))
            log(f"served frame {i}")
            return msg

        def on_proposal(sample):
            p = cbor2.loads(sample.payload.to_bytes())
            with lock:
                i = state["served"][-1] if state["served"] else None
            if i is None:
                return
            if p.get("grasp") is None:
                log(f"frame {i}: no grasp ({p.get('reason')})")
                return
            u, v = p["pixel"]
            m = frames[i]["mask"]
            on = m is not None and 0 <= int(v) < m.shape[0] and 0 <= int(u) < m.shape[1] and bool(m[int(v), int(u)])
            g = p["grasp"]
            log(f"frame {i}: chosen grasp at pixel ({u:.0f}, {v:.0f}), world ({g['x_m']:.3f}, {g['y_m']:.3f}) "
                f"angle {g['angle_rad']:.2f}, p {p['quality']:.3f}, "
                + ("no segmask" if m is None else f"{'on' if on else 'off'} the object's segmask"))

        sub = s.declare_subscriber(f"{base}/perception/proposals", on_proposal)
        q = gb.serve(s, f"{base}/camera/capture", capture, log)
        gb.run_until_stopped(s, f"{base}/alive/camera", [q, sub], log,
                             f"serving {base}/camera/capture from {len(frames)} frames of {a.frames}")


if __name__ == "__main__":
    main()
