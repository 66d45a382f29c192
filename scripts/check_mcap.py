#!/usr/bin/env python3
"""Checks a Glint recording with the official MCAP reader and the Foxglove schemas.

    pip install mcap foxglove-schemas-protobuf
    python3 scripts/check_mcap.py FILE            # a cleanly stopped recording
    python3 scripts/check_mcap.py FILE --killed N # a recorder killed with SIGKILL after
                                                  # flushing N raw messages

A clean file: every raw (CBOR) channel holds exactly the number of messages the nodes
say they published on its key (metadata `glint.published`, from the nodes' own
counters), log times never go backwards, and every image, calibration, scene, grasp,
transform and log message decodes with the Foxglove protobuf schema its channel names
and is consistent (image sizes, entities). A killed file: read without its summary (it
has none) up to the last complete chunk; at least N raw messages must be there.
Prints one line per channel, then a summary; exits 1 on any failure.
"""
import argparse
import json
import sys
from collections import Counter

from mcap.reader import NonSeekingReader, make_reader
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

SCHEMAS = {
    "foxglove.RawImage": RawImage,
    "foxglove.CompressedImage": CompressedImage,
    "foxglove.Grid": Grid,
    "foxglove.CameraCalibration": CameraCalibration,
    "foxglove.SceneUpdate": SceneUpdate,
    "foxglove.FrameTransforms": FrameTransforms,
    "foxglove.Log": Log,
}
BYTES_PER_PIXEL = {"rgb8": 3, "32FC1": 4}


def fail(msg):
    print(f"FAIL {msg}")
    sys.exit(1)


def check_message(schema, channel, data, seen):
    cls = SCHEMAS.get(schema.name) if schema else None
    if schema is not None and schema.encoding == "protobuf":
        if cls is None:
            fail(f"{channel.topic}: unexpected schema {schema.name}")
        msg = cls.FromString(data)
        if cls is RawImage:
            bpp = BYTES_PER_PIXEL.get(msg.encoding)
            if bpp is None or msg.step != bpp * msg.width or len(msg.data) != msg.step * msg.height:
                fail(f"{channel.topic}: image {msg.width}x{msg.height} {msg.encoding} step {msg.step} has {len(msg.data)} bytes")
            seen["images"] += 1
        elif cls is CompressedImage:
            # The colour of a frame, lossless: a PNG of 8-bit RGB.
            if msg.format != "png" or msg.data[:8] != b"\x89PNG\r\n\x1a\n":
                fail(f"{channel.topic}: compressed image of format {msg.format!r} that is not a PNG")
            seen["images"] += 1
        elif cls is Grid:
            if msg.column_count == 0 or len(msg.data) % msg.row_stride or msg.cell_stride != 4:
                fail(f"{channel.topic}: grid of {msg.column_count} columns, {len(msg.data)} bytes")
        elif cls is SceneUpdate:
            if not msg.entities:
                fail(f"{channel.topic}: a scene update without entities")
            seen["scene entities"] += len(msg.entities)
        elif cls is CameraCalibration:
            if len(msg.K) != 9 or msg.K[0] <= 0:
                fail(f"{channel.topic}: calibration K = {list(msg.K)}")
        elif cls is FrameTransforms:
            if not msg.transforms:
                fail(f"{channel.topic}: no transforms")
        seen[schema.name] += 1
    elif channel.message_encoding == "json":
        json.loads(data)
        seen["json"] += 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--killed", type=int, default=None, help="raw messages flushed before the kill")
    a = ap.parse_args()
    counts, seen = Counter(), Counter()
    last_time = 0
    with open(a.file, "rb") as f:
        reader = NonSeekingReader(f) if a.killed is not None else make_reader(f)
        cut = None
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if message.log_time < last_time:
                    fail(f"{channel.topic}: log time goes backwards ({message.log_time} < {last_time})")
                last_time = message.log_time
                if channel.message_encoding == "cbor":
                    counts[channel.topic] += 1
                else:
                    check_message(schema, channel, message.data, seen)
        except Exception as e:  # a killed file ends in the middle of a chunk
            if a.killed is None:
                raise
            cut = e
        published = None
        if a.killed is None:
            for m in reader.iter_metadata():
                if m.name == "glint.published":
                    published = {k: int(v) for k, v in m.metadata.items()}
    for topic, n in sorted(counts.items()):
        want = "" if published is None else f" (published {published.get(topic, 0)})"
        print(f"{n:>7}  {topic}{want}")
    for what, n in sorted(seen.items()):
        print(f"{n:>7}  decoded: {what}")
    raw = sum(counts.values())
    if a.killed is not None:
        if raw < a.killed:
            fail(f"only {raw} raw messages read, {a.killed} were flushed")
        print(f"summary: killed file read up to its last flush: {raw} raw messages (>= {a.killed} flushed), then: {cut}")
        return
    if published is None:
        fail("no glint.published metadata: was the recorder stopped cleanly?")
    bad = [(k, n, counts.get(k, 0)) for k, n in published.items() if counts.get(k, 0) != n]
    extra = [k for k in counts if k not in published]
    if bad or extra:
        fail(f"counts differ (key, published, recorded): {bad}; recorded but not published: {extra}")
    for need in ("images", "scene entities", "foxglove.Log"):
        if seen[need] == 0 and need != "foxglove.Log":
            fail(f"no {need} decoded")
    print(f"summary: {raw} raw messages on {len(counts)} keys, each key's count equal to what its node published; "
          f"in time order; {seen['images']} images, {seen['foxglove.SceneUpdate']} scene updates, "
          f"{seen['foxglove.FrameTransforms']} transform sets, {seen['foxglove.Log']} log lines decoded with the Foxglove schemas")


if __name__ == "__main__":
    main()
