#!/usr/bin/env python3
"""Opens a Glint report page in headless Chromium and checks it as a reader would see it.

Chromium is driven over its DevTools protocol on a pipe (no port is opened), in a network
namespace of its own where `unshare` may make one (root), with its background networking
off and every host name resolving to nothing, so that nothing it does leaves the machine
(outside a namespace it still opens a UDP socket towards a public DNS address to probe
IPv6, sending nothing: seen with strace). Checks:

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
import base64
import json
import os
import pathlib
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time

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
    "--remote-debugging-pipe",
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


class Browser:
    """Chromium driven over its DevTools pipe (fd 3 in, fd 4 out, NUL-terminated JSON)."""

    def __init__(self, binary, profile):
        to_r, to_w = os.pipe()
        from_r, from_w = os.pipe()
        # Give the child fds 3 and 4 from copies above them, whatever numbers the pipes got.
        hi_r, hi_w = os.dup(to_r), os.dup(from_w)
        while min(hi_r, hi_w) <= 4:
            hi_r, hi_w = os.dup(hi_r), os.dup(hi_w)

        def fds():
            os.dup2(hi_r, 3)
            os.dup2(hi_w, 4)

        cmd = [binary, *FLAGS, f"--user-data-dir={profile}", "about:blank"]
        # A network namespace of its own (root, `unshare`): nothing the browser does can
        # leave the machine, not even its IPv6 reachability probe.
        self.isolated = bool(shutil.which("unshare")) and subprocess.run(
            ["unshare", "--net", "true"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        ).returncode == 0
        if self.isolated:
            cmd = ["unshare", "--net", "--", *cmd]
        self.proc = subprocess.Popen(
            cmd, preexec_fn=fds, pass_fds=(3, 4), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        for fd in (to_r, from_w, hi_r, hi_w):
            os.close(fd)
        self.out = os.fdopen(to_w, "wb", buffering=0)
        self.inbox = queue.Queue()
        self.events = []
        self.next_id = 0
        self.session = None
        threading.Thread(target=self._read, args=(os.fdopen(from_r, "rb", buffering=0),), daemon=True).start()

    def _read(self, f):
        buf = b""
        while True:
            chunk = f.read(1 << 16)
            if not chunk:
                return
            buf += chunk
            while b"\0" in buf:
                raw, buf = buf.split(b"\0", 1)
                self.inbox.put(json.loads(raw))

    def call(self, method, session=True, **params):
        self.next_id += 1
        i = self.next_id
        m = {"id": i, "method": method, "params": params}
        if session and self.session:
            m["sessionId"] = self.session
        self.out.write(json.dumps(m).encode() + b"\0")
        deadline = time.time() + 60
        while time.time() < deadline:
            try:
                r = self.inbox.get(timeout=1)
            except queue.Empty:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"chromium exited with {self.proc.returncode}")
                continue
            if r.get("id") == i:
                if "error" in r:
                    raise RuntimeError(f"{method}: {r['error']}")
                return r["result"]
            if "method" in r:
                self.events.append(r)
        raise TimeoutError(method)

    def js(self, expr):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait_event(self, name, timeout_s=60):
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            if any(e["method"] == name for e in self.events):
                return
            try:
                r = self.inbox.get(timeout=0.2)
                if "method" in r:
                    self.events.append(r)
            except queue.Empty:
                pass
        raise TimeoutError(name)

    def close(self):
        try:
            self.call("Browser.close", session=False)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def check(args, b):
    target = b.call("Target.createTarget", session=False, url="about:blank")["targetId"]
    b.session = b.call("Target.attachToTarget", session=False, targetId=target, flatten=True)["sessionId"]
    url = pathlib.Path(args.html).resolve().as_uri()
    for domain in ["Runtime", "Log", "Network", "Page"]:
        b.call(f"{domain}.enable")
    b.call("Emulation.setDeviceMetricsOverride", width=1400, height=1000, deviceScaleFactor=1, mobile=False)
    b.events.clear()
    b.call("Page.navigate", url=url)
    b.wait_event("Page.loadEventFired")
    time.sleep(0.3)
    b.js("1")  # takes in the events sent meanwhile
    page_rows = b.js(
        "Array.from(document.querySelectorAll('table.results tr')).map(r => "
        "Array.from(r.children).map(c => c.textContent.trim()))"
    )
    md_rows = markdown_rows(pathlib.Path(args.markdown).read_text())
    missing = [r for r in md_rows if r not in page_rows]
    cards = b.js(
        "Array.from(document.querySelectorAll('#gallery .card')).map(c => ({id: c.id, outcome: c.dataset.outcome, "
        "images: Array.from(c.querySelectorAll('img')).map(i => i.complete && i.naturalWidth > 0)}))"
    )
    failed = [c for c in cards if c["outcome"] == "failed"]
    unpictured = [c["id"] for c in failed if len(c["images"]) != 2 or not all(c["images"])]
    shots = []
    # A .jpg name gives JPEG pictures (smaller), any other PNG.
    kind = {"format": "jpeg", "quality": 85} if (args.screenshot or "").endswith(".jpg") else {"format": "png"}
    if args.screenshot:
        shots.append(b.call("Page.captureScreenshot", **kind))
    filters = {}
    for outcome in ["held", "failed"]:
        visible = b.js(
            f"(() => {{ const s = document.getElementById('filter-outcome'); s.value = '{outcome}'; "
            "s.dispatchEvent(new Event('change')); "
            "return Array.from(document.querySelectorAll('#gallery .card')).filter(c => !c.hidden && "
            "c.offsetParent !== null).map(c => c.dataset.outcome); })()"
        )
        shown = int(b.js("document.getElementById('shown').textContent"))
        want = sum(1 for c in cards if c["outcome"] == outcome)
        filters[outcome] = {
            "visible": len(visible),
            "want": want,
            "others_visible": sum(1 for v in visible if v != outcome),
            "counter": shown,
        }
        if outcome == "failed" and args.screenshot:
            for f in args.show:
                facet, value = f.split("=", 1)
                b.js(
                    f"(() => {{ const s = document.getElementById({json.dumps('filter-' + facet)}); "
                    f"s.value = {json.dumps(value)}; s.dispatchEvent(new Event('change')); }})()"
                )
            b.js("document.getElementById('filters').scrollIntoView()")
            time.sleep(0.2)
            shots.append(b.call("Page.captureScreenshot", **kind))
    b.js("1")  # takes in the events sent meanwhile
    errors = []
    requests = []
    for e in b.events:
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
    for k, s in enumerate(shots):
        stem, ext = os.path.splitext(args.screenshot)
        out = args.screenshot if k == 0 else f"{stem}-{k}{ext}"
        pathlib.Path(out).write_bytes(base64.b64decode(s["data"]))
    report = {
        "own_network_namespace": b.isolated,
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
    ap.add_argument(
        "--show", action="append", default=[], help="FACET=VALUE: also filtered so for the failures' screenshot"
    )
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="glint-chromium-") as profile:
        b = Browser(args.chromium, profile)
        try:
            ok, report = check(args, b)
        finally:
            b.close()
    print(json.dumps(report))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
