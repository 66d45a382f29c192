#!/usr/bin/env python3
"""The median attempt wall time of each run database in DIR (`plain-*.sqlite` and
`<WITH>-*.sqlite`), the median of each mode's medians and their ratio; with MCAP files in
DIR, their size and the size per recorded attempt. Used by record_overhead.sh and
view_overhead.sh.

Usage: attempt_medians.py DIR WITH WHAT   (WITH: the databases' prefix, WHAT: its name)
"""
import os
import sqlite3
import statistics
import sys

d, with_, what = sys.argv[1], sys.argv[2], sys.argv[3]
med, attempts = {}, {}
for name in sorted(os.listdir(d)):
    if name.endswith(".sqlite"):
        rows = [r[0] for r in sqlite3.connect(os.path.join(d, name)).execute("SELECT wall_ms FROM attempts")]
        med[name], attempts[name] = statistics.median(rows), len(rows)
        print(f"{name:<22} {len(rows):>4} attempts, median attempt {med[name]:.1f} ms")
plain = statistics.median([v for k, v in med.items() if k.startswith("plain")])
other = statistics.median([v for k, v in med.items() if k.startswith(with_)])
line = (f"summary: median attempt {plain:.1f} ms without {what}, {other:.1f} ms with it: ratio {other / plain:.3f} "
        f"({100 * (other / plain - 1):+.1f}%)")
size = sum(os.path.getsize(os.path.join(r, f)) for r, _, fs in os.walk(d) for f in fs if f.endswith(".mcap"))
if size:
    n = sum(v for k, v in attempts.items() if k.startswith(with_))
    line += f"; {size / 2**20:.1f} MiB recorded, {size / n / 2**20:.2f} MiB per attempt"
print(line)
