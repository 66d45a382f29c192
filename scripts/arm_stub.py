#!/usr/bin/env python3
"""An arm driver stub outside Glint, shaped like a driver of a real Sawyer (docs/nodes.md,
arm): it serves `arm/execute` (a joint trajectory in), checks the plan the way a robot
controller would (the seven joint names, finite positions inside the URDF's limits,
steps no faster than the joints' velocity limits), "moves" by publishing a joint state per
trajectory point on `arm/joint_states`, and replies with a GraspOutcome, also published on
`arm/outcome`. It has no gripper sensor and no scene: `held` is always false (a real
driver would read the gripper), `arm/scene/get` reports the arm's joints with no objects,
and `arm/reset` is refused (a real cell is reset by hand).

    python3 scripts/arm_stub.py --router tcp/127.0.0.1:7447 --cell cell0
"""
import math
import threading
import time

import cbor2

import glint_bus as gb

JOINTS = [f"right_j{i}" for i in range(7)]
# From shared/assets/sawyer.urdf: (lower, upper, velocity) per joint.
LIMITS = [(-3.0503, 3.0503, 1.74), (-3.8095, 2.2736, 1.328), (-3.0426, 3.0426, 1.957), (-3.0439, 3.0439, 1.957),
          (-2.9761, 2.9761, 3.485), (-2.9761, 2.9761, 3.485), (-4.7124, 4.7124, 4.545)]
# Intera's neutral pose, where a Sawyer starts.
NEUTRAL = [0.0, -1.18, 0.0, 2.18, 0.0, 0.57, 3.3161]
OPEN_GAP, CLOSED_GAP = 0.0417, 0.0


def check_plan(plan):
    if not isinstance(plan, dict):
        raise gb.BadInput("execute request without a plan")
    if plan.get("joint_names") != JOINTS:
        raise gb.BadInput(f"plan joints {plan.get('joint_names')!r}, this arm has {JOINTS}")
    moves = [s for s in plan.get("steps", []) if isinstance(s, dict) and s.get("type") == "move"]
    if not moves:
        raise gb.BadInput("plan without a move step")
    for s in moves:
        traj = s.get("trajectory") or {}
        dt, pts = traj.get("dt_s"), traj.get("points_rad")
        if not isinstance(dt, (int, float)) or not dt > 0 or not isinstance(pts, list) or not pts:
            raise gb.BadInput(f"step {s.get('label')!r}: trajectory needs dt_s > 0 and points")
        prev = None
        for n, p in enumerate(pts):
            if not isinstance(p, list) or len(p) != 7 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in p):
                raise gb.BadInput(f"step {s.get('label')!r} point {n}: not 7 finite joint positions")
            for j, (x, (lo, hi, vel)) in enumerate(zip(p, LIMITS)):
                if not lo - 1e-6 <= x <= hi + 1e-6:
                    raise gb.BadInput(f"step {s.get('label')!r} point {n}: {JOINTS[j]} = {x:.4f} outside [{lo}, {hi}]")
                if prev is not None and abs(x - prev[j]) / dt > vel * 1.001:
                    raise gb.BadInput(f"step {s.get('label')!r} point {n}: {JOINTS[j]} at {abs(x - prev[j]) / dt:.3f} rad/s > {vel}")
            prev = p
    return moves


def main():
    a = gb.driver_args()
    log = lambda m: print(f"arm stub: {m}", flush=True)  # noqa: E731
    base = f"glint/{a.cell}"
    state = {"q": list(NEUTRAL), "gap": OPEN_GAP, "t": 0.0, "seq": 0, "executed": 0}
    lock = threading.Lock()
    with gb.open_session(a.router, a.user, a.password) as s:
        joints_pub = s.declare_publisher(f"{base}/arm/joint_states")
        outcome_pub = s.declare_publisher(f"{base}/arm/outcome")

        def joint_state():
            state["seq"] += 1
            return {"schema": gb.SCHEMA, "header": gb.header(state["seq"]), "sim_time_s": state["t"],
                    "names": JOINTS, "positions_rad": state["q"], "finger_gap_m": state["gap"]}

        def execute(req):
            t0 = time.time()
            plan = req.get("plan")
            check_plan(plan)
            with lock:
                published = 0
                for step in plan["steps"]:
                    if step.get("type") == "move":
                        dt = step["trajectory"]["dt_s"]
                        for p in step["trajectory"]["points_rad"]:
                            state["q"], state["t"] = list(p), state["t"] + dt
                            joints_pub.put(cbor2.dumps(joint_state()))
                            published += 1
                    elif step.get("type") == "gripper":
                        state["gap"] = OPEN_GAP if step.get("action") == "open" else CLOSED_GAP
                        state["t"] += float(step.get("duration_s", 0.0))
                state["executed"] += 1
                out = {"schema": gb.SCHEMA, "header": gb.header(state["executed"]), "held": False, "object": None,
                       "object_name": None, "removed": False, "invalid": None, "guarded": None, "contacts": [],
                       "finger_gap_m": state["gap"], "sim_time_s": state["t"], "wall_ms": 1e3 * (time.time() - t0),
                       "final_poses": []}
            outcome_pub.put(cbor2.dumps(out))
            log(f"executed a plan of {len(plan['steps'])} steps: {published} joint states, ended at "
                f"{[round(x, 3) for x in state['q']]}")
            return out

        def scene(_req):
            with lock:
                return {"schema": gb.SCHEMA, "header": gb.header(0), "seed": 0, "sim_time_s": state["t"],
                        "objects": [], "links": [], "joints_rad": state["q"], "finger_gap_m": state["gap"]}

        def reset(_req):
            raise gb.BadInput("this arm cannot reset a scene: a real cell is reset by hand")

        qs = [gb.serve(s, f"{base}/arm/execute", execute, log), gb.serve(s, f"{base}/arm/scene/get", scene, log),
              gb.serve(s, f"{base}/arm/reset", reset, log)]
        gb.run_until_stopped(s, f"{base}/alive/arm", qs, log, f"serving {base}/arm/execute")


if __name__ == "__main__":
    main()
