#!/usr/bin/env python3
"""Re-records tests/golden/ (what tests/tests/fronts.rs compares `glint run`, `glint
experiment eval isolated` and `glint cell grasp` against) with a given glint binary.

The goldens were first recorded with the binaries from before the attempt engine (4db9d3e,
2b6b09a), to show the engine's fronts give the outcomes the old commands gave. A change
meant to move the outcomes (the camera's noise draws, say) re-records them with this
script, and says so in the files' headers and the commit; a change that is not meant to
must leave them as they are.

    python3 scripts/record_goldens.py BIN REASON

BIN: a glint binary (e.g. target/debug/glint-cell); REASON: a line for the headers.
Runs from the repository root, with its cell.toml; the cell for `cell grasp` starts on a
free loopback port (Zenoh: listen and connect on 127.0.0.1 only, as cell.toml sets).
"""

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden"
CONFIG = str(ROOT / "cell.toml")


def stdout(bin_, args, may_fail=False):
    """The command's stdout; its failure ends the script unless it may fail (`eval` exits 1
    when a category misses its mark, `cell status` while a node is not yet alive, `cell
    grasp` when nothing is held)."""
    out = subprocess.run([bin_, "--config", CONFIG, *args], capture_output=True, text=True)
    if out.returncode != 0 and not may_fail:
        sys.exit(f"{args}: exit {out.returncode}: {out.stderr}")
    return out.stdout


def without_wall(line):
    """Drops ', N ms wall' from a line, as the test does."""
    i = line.rfind(", ")
    return line[:i] + ")" if i >= 0 and line.endswith(" ms wall)") else line


def header_lines(path):
    return [l for l in path.read_text().splitlines() if l.startswith("#")]


def record(name, lines, reason):
    path = GOLDEN / name
    head = header_lines(path) + [f"# re-recorded: {reason}"]
    path.write_text("\n".join(head + lines) + "\n")
    print(f"{name}: {len(lines)} lines")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    bin_, reason = sys.argv[1], sys.argv[2]
    # Each file's case is its `#> ` header line (the test reads the same): the command's
    # arguments and the prefixes of the stdout lines kept. grasp.txt holds its cases a line each.
    for path in sorted(GOLDEN.glob("*.txt")):
        case = next((json.loads(l[3:]) for l in header_lines(path) if l.startswith("#> ")), None)
        if case is None:
            continue
        args, keep = case["args"], tuple(case["keep"])
        text = stdout(bin_, args, may_fail=args[0] == "eval")
        record(path.name, [without_wall(l) for l in text.splitlines() if l.startswith(keep)], reason)

    # `cell grasp` on a running cell, each case of grasp.txt.
    router, cell = f"tcp/127.0.0.1:{free_port()}", "record-goldens"
    at = ["--router", router, "--cell", cell]
    up = subprocess.Popen([bin_, "--config", CONFIG, *at, "cell", "up"], stdout=subprocess.DEVNULL,
                          stderr=subprocess.DEVNULL)
    try:
        t0 = time.time()
        while True:
            text = stdout(bin_, [*at, "cell", "status"], may_fail=True)
            if all(any(l.startswith(n) and l.endswith("alive") for l in text.splitlines())
                   for n in ("camera", "perception", "planner", "arm")):
                break
            if time.time() - t0 > 120:
                sys.exit(f"cell not live in 120 s: {text}")
            time.sleep(0.2)
        cases = [l.split("\t", 1)[0] for l in (GOLDEN / "grasp.txt").read_text().splitlines()
                 if not l.startswith("#")]
        lines = []
        for args in cases:
            text = stdout(bin_, [*at, "cell", "grasp", *args.split(" ")], may_fail=True)
            body = text.split("outcome: ", 1)[1].split("\nsummary:", 1)[0]
            outcome = json.loads(body)
            outcome.pop("header", None)
            outcome.pop("wall_ms", None)
            lines.append(args + "\t" + json.dumps(outcome, separators=(",", ":"), sort_keys=True))
        record("grasp.txt", lines, reason)
    finally:
        up.terminate()
        up.wait(timeout=30)


if __name__ == "__main__":
    main()
