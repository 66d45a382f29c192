#!/usr/bin/env python3
"""An outside Foxglove client of `glint view`, speaking the Foxglove WebSocket protocol itself.

The `foxglove` crate's server (0.30) negotiates `foxglove.sdk.v1`, the protocol once named
`foxglove.websocket.v1` (the same JSON operations and binary message frames; a client
offering only the old name is refused with HTTP 400), so this client offers that.

Connects, subscribes to the colour image, the score map and the scene of CELL as they are
advertised, decodes every message with foxglove-schemas-protobuf and counts them per
channel. After LATE_AFTER colour images a second client connects, subscribes to the scene
and the calibration, and times how soon each arrives (a latched message carries a log
time from before that subscription). Runs until its standard input closes, then prints
one JSON object.

With --all it subscribes to every advertised channel instead (decoding the three above),
as a Foxglove app showing everything would (the view's cost is measured so).

Usage: check_view.py --url ws://127.0.0.1:PORT --cell CELL [--late-after N] [--all]
"""

import argparse
import asyncio
import json
import struct
import sys
import threading
import time

import websockets
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01


def check_image(raw: bytes) -> str:
    img = RawImage()
    img.ParseFromString(raw)
    if img.encoding != "rgb8" or img.step != 3 * img.width or len(img.data) != img.step * img.height:
        return f"image {img.width}x{img.height} {img.encoding} step {img.step}: {len(img.data)} bytes"
    return ""


def check_scene(raw: bytes) -> str:
    s = SceneUpdate()
    s.ParseFromString(raw)
    if not s.entities or not any(e.id == "workspace" for e in s.entities):
        return f"scene of {len(s.entities)} entities without the workspace"
    return ""


def check_calibration(raw: bytes) -> str:
    c = CameraCalibration()
    c.ParseFromString(raw)
    return "" if c.width > 0 and len(c.K) == 9 and c.K[0] > 0 else f"calibration {c.width} {list(c.K)}"


class Client:
    """One connection: the channels it has seen advertised, what it subscribed to."""

    def __init__(self, ws, wanted, every=False):
        self.ws = ws
        self.wanted = wanted  # topic -> checker
        self.every = every
        self.advertised = {}  # channel id -> topic
        self.subs = {}  # subscription id -> (topic, subscribed at ns)
        self.counts = {}
        self.errors = []
        self.first = {}  # topic -> (arrival ns, log time ns, subscribed at ns)
        self.resubscribed = 0

    async def subscribe(self, channel):
        sid = len(self.subs) + 1
        self.subs[sid] = (self.advertised[channel], time.time_ns())
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sid, "channelId": channel}]}))

    async def handle(self, msg):
        if isinstance(msg, str):
            m = json.loads(msg)
            if m.get("op") == "advertise":
                for ch in m["channels"]:
                    self.advertised[ch["id"]] = ch["topic"]
                    if self.every or (ch["topic"] in self.wanted and ch["encoding"] == "protobuf"):
                        await self.subscribe(ch["id"])
            elif m.get("op") == "status" and m.get("level", 0) >= 2:
                text = m.get("message", "")
                gone = text.startswith("Unknown channel ID: ") and text.split(": ")[1].isdigit()
                if gone and int(text.split(": ")[1]) in self.advertised:
                    # The server sends an advertisement before it files the channel under
                    # this client, so a subscription that answers it at once can arrive
                    # first (foxglove 0.30): subscribe again, a moment later.
                    await asyncio.sleep(0.05)
                    await self.subscribe(int(text.split(": ")[1]))
                    self.resubscribed += 1
                else:
                    self.errors.append(f"server status: {text}")
            return None
        if not msg or msg[0] != MESSAGE_DATA:
            return None
        sid, log_time = struct.unpack_from("<IQ", msg, 1)
        topic, subscribed = self.subs.get(sid, ("?", 0))
        if sid not in self.subs:
            why = f"data for unknown subscription {sid}"
        else:
            why = self.wanted[topic](msg[13:]) if topic in self.wanted else ""
        if why:
            self.errors.append(f"{topic}: {why}")
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self.first.setdefault(topic, (time.time_ns(), log_time, subscribed))
        return topic


async def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--cell", required=True)
    ap.add_argument("--late-after", type=int, default=2)
    ap.add_argument("--all", action="store_true")
    a = ap.parse_args()
    c = a.cell
    colour, score, scene, calib = f"/{c}/camera/color", f"/{c}/score_map", f"/{c}/scene", f"/{c}/camera/calibration"
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), loop.call_soon_threadsafe(stop.set)), daemon=True).start()
    out = {"subprotocol": None, "late": None}

    async with websockets.connect(a.url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        out["subprotocol"] = ws.subprotocol
        main_client = Client(ws, {colour: check_image, score: check_image, scene: check_scene}, a.all)
        late_task = None

        async def late():
            async with websockets.connect(a.url, subprotocols=[SUBPROTOCOL], max_size=None) as ws2:
                cl = Client(ws2, {scene: check_scene, calib: check_calibration})
                t0 = time.time_ns()
                while len(cl.first) < 2 and time.time_ns() - t0 < 10e9:
                    try:
                        await cl.handle(await asyncio.wait_for(ws2.recv(), 1.0))
                    except asyncio.TimeoutError:
                        pass
                res = {"errors": cl.errors, "advertised": len(cl.advertised), "resubscribed": cl.resubscribed}
                for topic in (scene, calib):
                    if topic in cl.first:
                        arrived, logged, subscribed = cl.first[topic]
                        res[topic] = {
                            "after_subscribe_ms": (arrived - subscribed) / 1e6,
                            "logged_before_subscribe": logged < subscribed,
                        }
                return res

        while not stop.is_set():
            try:
                msg = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            await main_client.handle(msg)
            if late_task is None and main_client.counts.get(colour, 0) >= a.late_after:
                late_task = asyncio.create_task(late())
        if late_task is not None:
            out["late"] = await late_task
        out["advertised"] = sorted(main_client.advertised.values())
        out["counts"] = main_client.counts
        out["errors"] = main_client.errors
        out["resubscribed"] = main_client.resubscribed
    print(json.dumps(out))


if __name__ == "__main__":
    asyncio.run(main())
