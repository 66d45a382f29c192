#!/usr/bin/env python3
"""Opens a Glint report page in headless Chromium and checks it as a reader would see it.

Chromium is driven over its DevTools protocol (a WebSocket on loopback, the `websockets`
package), with its own background networking off and every host name resolving to
nothing, so that nothing it does leaves the machine. Checks:

- the page loads with no console error, no uncaught exception, no log entry of level
  error (a refused load under the page's security policy is one) and no network request
  other than the page's own file and its data: images;
- every table row of the report's Markdown (`--markdown`) is a row of the page's tables,
  cell for cell;
- every card of a failed attempt shows its pictures (decoded: natural width > 0), and
  there are `--failed` of them;
- choosing an outcome in the filter hides every card of the other outcome and keeps
  every card of that one.

Prints one JSON line of what it found; exits 1 when a check fails. `--screenshot PNG`
writes a picture of the page (the top, then the gallery filtered to failures).
"""

import argparse
import asyncio
import base64
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time
import urllib.request

import websockets

FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--disable-domain-reliability",
    "--disable-client-side-phishing-detection",
    "--metrics-recording-only",
    "--host-resolver-rules=MAP * ~NOTFOUND",
    "--remote-debugging-address=127.0.0.1",
    "--remote-debugging-port=0",
    "--window-size=1400,1000",
]


def markdown_rows(md):
    rows = []
    for line in md.splitlines():
        t = line.strip()
        if not t.startswith("|") or set(t) <= set("|-: "):
            continue
        rows.append([c.strip() for c in t.strip("|").split("|")])
    return rows


class Page:
    def __init__(self, ws):
        self.ws = ws
        self.next_id = 0
        self.events = []
        self.replies = {}

    async def pump(self):
        async for raw in self.ws:
            m = json.loads(raw)
            if "id" in m:
                self.replies[m["id"]] = m
            else:
                self.events.append(m)

    async def call(self, method, **params):
        self.next_id += 1
        i = self.next_id
        await self.ws.send(json.dumps({"id": i, "method": method, "params": params}))
        for _ in range(3000):
            if i in self.replies:
                r = self.replies.pop(i)
                if "error" in r:
                    raise RuntimeError(f"{method}: {r['error']}")
                return r["result"]
            await asyncio.sleep(0.01)
        raise TimeoutError(method)

    async def js(self, expr):
        r = await self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    async def wait_event(self, name, timeout_s=60):
        t0 = time.time()
        while time.time() - t0 < timeout_s:
            if any(e["method"] == name for e in self.events):
                return
            await asyncio.sleep(0.05)
        raise TimeoutError(name)


def start_chromium(binary, profile):
    proc = subprocess.Popen(
        [binary, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    port_file = pathlib.Path(profile) / "DevToolsActivePort"
    for _ in range(600):
        if port_file.exists() and port_file.read_text().strip():
            return proc, int(port_file.read_text().split()[0])
        if proc.poll() is not None:
            raise RuntimeError(f"chromium exited with {proc.returncode}")
        time.sleep(0.05)
    raise TimeoutError("chromium did not open its DevTools port")


async def check(args, port):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
        targets = json.load(r)
    target = next(t for t in targets if t.get("type") == "page")
    url = pathlib.Path(args.html).resolve().as_uri()
    async with websockets.connect(target["webSocketDebuggerUrl"], max_size=None) as ws:
        p = Page(ws)
        pump = asyncio.create_task(p.pump())
        for domain in ["Runtime", "Log", "Network", "Page"]:
            await p.call(f"{domain}.enable")
        await p.call("Emulation.setDeviceMetricsOverride", width=1400, height=1000, deviceScaleFactor=1, mobile=False)
        p.events.clear()
        await p.call("Page.navigate", url=url)
        await p.wait_event("Page.loadEventFired")
        await asyncio.sleep(0.3)
        errors = []
        requests = []
        for e in p.events:
            m, prm = e["method"], e.get("params", {})
            if m == "Runtime.consoleAPICalled" and prm.get("type") in ("error", "assert"):
                errors.append("console: " + " ".join(str(a.get("value", a.get("description"))) for a in prm["args"]))
            elif m == "Runtime.exceptionThrown":
                errors.append("exception: " + json.dumps(prm.get("exceptionDetails", {}))[:300])
            elif m == "Log.entryAdded" and prm["entry"].get("level") == "error":
                errors.append("log: " + prm["entry"].get("text", ""))
            elif m == "Network.requestWillBeSent":
                requests.append(prm["request"]["url"])
        outside = [u for u in requests if u != url and not u.startswith("data:")]
        page_rows = await p.js(
            "Array.from(document.querySelectorAll('table.results tr')).map(r => "
            "Array.from(r.children).map(c => c.textContent.trim()))"
        )
        md_rows = markdown_rows(pathlib.Path(args.markdown).read_text())
        missing = [r for r in md_rows if r not in page_rows]
        cards = await p.js(
            "Array.from(document.querySelectorAll('#gallery .card')).map(c => ({id: c.id, outcome: c.dataset.outcome, "
            "images: Array.from(c.querySelectorAll('img')).map(i => i.complete && i.naturalWidth > 0)}))"
        )
        failed = [c for c in cards if c["outcome"] == "failed"]
        unpictured = [c["id"] for c in failed if len(c["images"]) != 2 or not all(c["images"])]
        shots = []
        if args.screenshot:
            shots.append(await p.call("Page.captureScreenshot", format="png"))
        filters = {}
        for outcome in ["held", "failed"]:
            visible = await p.js(
                f"(() => {{ const s = document.getElementById('filter-outcome'); s.value = '{outcome}'; "
                "s.dispatchEvent(new Event('change')); "
                "return Array.from(document.querySelectorAll('#gallery .card')).filter(c => !c.hidden && "
                "c.offsetParent !== null).map(c => c.dataset.outcome); })()"
            )
            shown = int(await p.js("document.getElementById('shown').textContent"))
            want = sum(1 for c in cards if c["outcome"] == outcome)
            filters[outcome] = {
                "visible": len(visible),
                "want": want,
                "others_visible": sum(1 for v in visible if v != outcome),
                "counter": shown,
            }
            if outcome == "failed" and args.screenshot:
                await p.js("document.getElementById('filters').scrollIntoView()")
                await asyncio.sleep(0.2)
                shots.append(await p.call("Page.captureScreenshot", format="png"))
        pump.cancel()
    if args.screenshot:
        for k, s in enumerate(shots):
            out = args.screenshot if k == 0 else re.sub(r"(\.png)?$", f"-{k}.png", args.screenshot, count=1)
            pathlib.Path(out).write_bytes(base64.b64decode(s["data"]))
    report = {
        "errors": errors,
        "requests": len(requests),
        "outside_requests": outside,
        "markdown_rows": len(md_rows),
        "rows_missing": missing,
        "cards": len(cards),
        "failed_cards": len(failed),
        "failed_without_pictures": unpictured,
        "filters": filters,
    }
    ok = (
        not errors
        and not outside
        and md_rows
        and not missing
        and not unpictured
        and (args.failed is None or len(failed) == args.failed)
        and all(f["visible"] == f["want"] == f["counter"] and f["others_visible"] == 0 for f in filters.values())
    )
    return ok, report


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--html", required=True)
    ap.add_argument("--markdown", required=True)
    ap.add_argument("--failed", type=int, help="failed attempts the database holds")
    ap.add_argument("--chromium", default=os.environ.get("GLINT_CHROMIUM", "chromium"))
    ap.add_argument("--screenshot")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="glint-chromium-") as profile:
        proc, port = start_chromium(args.chromium, profile)
        try:
            ok, report = asyncio.run(check(args, port))
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
    print(json.dumps(report))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
