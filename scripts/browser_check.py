#!/usr/bin/env python3
"""Loads a local HTML page in headless Chromium and reports what a reader would see.

    scripts/browser_check.py PAGE.html [--screenshot OUT.png] [--viewport] [--width PX] [--height PX]

Prints one JSON object: console errors and exceptions, every table and figure with its
bounding box, whether the page overflows the viewport horizontally, and the screenshot's
path. Exit status 0 when the page loaded without console errors and every table and
figure has a non-empty bounding box, 1 otherwise, 2 for bad usage.

Chromium (Debian's `chromium`) is driven over the DevTools protocol on a pipe
(--remote-debugging-pipe): no port is opened, the browser is started here and stopped
by its own pid before the script ends.
"""
import argparse
import base64
import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
PROBE = r"""
(() => {
  const box = (e) => { const r = e.getBoundingClientRect(); const s = getComputedStyle(e);
    return {w: r.width, h: r.height, visible: s.display !== 'none' && s.visibility !== 'hidden' && r.width > 0 && r.height > 0}; };
  const tables = [...document.querySelectorAll('table')].map(box);
  const figures = [...document.querySelectorAll('figure svg')].map(box);
  const doc = document.documentElement;
  return JSON.stringify({title: document.title, tables, figures,
    scroll_width: doc.scrollWidth, viewport_width: window.innerWidth,
    scripts: document.querySelectorAll('script').length});
})()
"""


class Browser:
    def __init__(self, exe, width, height):
        self.profile = tempfile.mkdtemp(prefix="gradcomp-chromium-")
        to_child_r, self.to_child_w = os.pipe()
        self.from_child_r, from_child_w = os.pipe()

        def fds():  # in the child: the protocol's pipe is fd 3 (in) and fd 4 (out)
            # Via copies above 4, so that neither end is clobbered and both are
            # inheritable (dup2 onto the same number would keep close-on-exec).
            a = fcntl.fcntl(to_child_r, fcntl.F_DUPFD, 10)
            b = fcntl.fcntl(from_child_w, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)
            os.dup2(b, 4)

        args = [exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe",
                f"--user-data-dir={self.profile}", "--no-first-run", "--no-default-browser-check",
                "--disable-extensions", "--disable-background-networking", "--disable-sync",
                "--mute-audio", f"--window-size={width},{height}", "about:blank"]
        # close_fds would run after preexec_fn and close fds 3 and 4 again.
        self.proc = subprocess.Popen(args, preexec_fn=fds, close_fds=False,
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=None if os.environ.get("BROWSER_CHECK_DEBUG") else subprocess.DEVNULL)
        os.close(to_child_r)
        os.close(from_child_w)
        self.buf = b""
        self.next_id = 0
        self.events = []

    def send(self, method, params=None, session=None, timeout=30.0):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.to_child_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            m = self.read(deadline)
            if m.get("id") == self.next_id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def read(self, deadline):
        import select
        while b"\0" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from chromium")
            r, _, _ = select.select([self.from_child_r], [], [], left)
            if r:
                chunk = os.read(self.from_child_r, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the protocol pipe")
                self.buf += chunk
        raw, self.buf = self.buf.split(b"\0", 1)
        return json.loads(raw)

    def wait_event(self, method, timeout=30.0):
        for i, e in enumerate(self.events):
            if e.get("method") == method:
                return self.events.pop(i)
        deadline = time.monotonic() + timeout
        while True:
            m = self.read(deadline)
            if m.get("method") == method:
                return m
            self.events.append(m)

    def close(self):
        try:
            self.send("Browser.close", timeout=5.0)
        except Exception:  # noqa: BLE001 -- stopping anyway
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self.to_child_w, self.from_child_r):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)


def find_chromium():
    for name in CHROMIUM_NAMES:
        p = shutil.which(name)
        if p:
            return p
    return None


def check_page(page, screenshot=None, width=1200, height=900, exe=None, full_page=True):
    exe = exe or find_chromium()
    if not exe:
        raise FileNotFoundError("chromium is not installed (scripts/install-deps.sh installs it)")
    b = Browser(exe, width, height)
    try:
        target = b.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = b.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page.enable", "Runtime.enable", "Log.enable"):
            b.send(domain, session=session)
        b.send("Emulation.setDeviceMetricsOverride",
               {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": width < 600}, session=session)
        b.send("Page.navigate", {"url": Path(page).resolve().as_uri()}, session=session)
        b.wait_event("Page.loadEventFired")
        probe = json.loads(b.send("Runtime.evaluate", {"expression": PROBE, "returnByValue": True},
                                  session=session)["result"]["value"])
        errors = []
        for e in b.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.exceptionThrown":
                errors.append(p.get("exceptionDetails", {}).get("text", "exception"))
            elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                errors.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
            elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                errors.append(p["entry"].get("text", "error"))
        if screenshot:
            shot = b.send("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": full_page},
                          session=session)
            Path(screenshot).write_bytes(base64.b64decode(shot["data"]))
        probe.update({"console_errors": errors, "screenshot": str(screenshot) if screenshot else None})
        return probe
    finally:
        b.close()


def main(argv):
    ap = argparse.ArgumentParser(description="Load a local HTML page in headless Chromium and check it.")
    ap.add_argument("page")
    ap.add_argument("--screenshot", metavar="OUT.png")
    ap.add_argument("--width", type=int, default=1200)
    ap.add_argument("--height", type=int, default=900)
    ap.add_argument("--viewport", action="store_true", help="screenshot the viewport only (default: the whole page)")
    a = ap.parse_args(argv)
    if not Path(a.page).is_file():
        print(f"browser_check: {a.page}: no such file", file=sys.stderr)
        return 2
    r = check_page(a.page, a.screenshot, a.width, a.height, full_page=not a.viewport)
    print(json.dumps(r, indent=1))
    ok = not r["console_errors"] and all(t["visible"] for t in r["tables"] + r["figures"])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
