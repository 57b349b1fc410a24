"""Headless Chromium driven over its DevTools protocol, standard library only: the screenshots of
``cobot-casadi view --screenshot`` and the browser tests of the viewer page.

Chromium runs with ``--remote-debugging-pipe``: it reads commands on fd 3 and writes replies and
events on fd 4, JSON messages ended by a NUL byte. No port is opened, no websocket or Playwright
is needed, and no browser is downloaded: Debian's ``chromium`` (``apt-get install chromium``), or
the executable named by ``$COBOT_CASADI_CHROMIUM``.

The network is off: every host name resolves to nothing, any proxy is a closed local port and
background networking is disabled; the page's own Content-Security-Policy forbids requests too.
Every request a page makes is recorded (:attr:`Page.requests`), with its console errors,
uncaught exceptions and log errors (:meth:`Page.problems`). WebGL runs on SwiftShader (software).

>>> find_chromium() is None or Path(find_chromium()).exists()
True
"""
from __future__ import annotations

import base64
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

CHROMIUM_ENV = "COBOT_CASADI_CHROMIUM"
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
INSTALL_HINT = "apt-get install chromium (Debian), or set COBOT_CASADI_CHROMIUM to a Chromium/Chrome executable"
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-quic", "--no-first-run",
    "--no-default-browser-check", "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-extensions", "--disable-default-apps", "--mute-audio", "--hide-scrollbars", "--metrics-recording-only",
    # no network: no host name resolves, every proxied request goes to a closed port
    "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>",
    # WebGL without a GPU: ANGLE on SwiftShader, which Chromium >= 137 wants asked for explicitly
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--remote-debugging-pipe",
)
# SwiftShader logs this whenever pixels are read back (a screenshot, readPixels): not a page problem.
BENIGN_WARNINGS = ("GPU stall due to ReadPixels",)


class BrowserError(RuntimeError):
    """Chromium is missing, failed, or a page did not do what was asked."""


def find_chromium() -> str | None:
    """The Chromium executable: ``$COBOT_CASADI_CHROMIUM``, else the first of CHROMIUM_NAMES on PATH, else None."""
    env = os.environ.get(CHROMIUM_ENV)
    if env:
        return env if Path(env).exists() else None
    return next((p for p in (shutil.which(n) for n in CHROMIUM_NAMES) if p), None)


class Chromium:
    """One headless Chromium process (a context manager); :meth:`open` a page in it."""

    def __init__(self, executable: str | None = None, size: tuple[int, int] = (1280, 800), extra_flags=()):
        exe = executable or find_chromium()
        if exe is None:
            raise BrowserError(f"Chromium not found ({INSTALL_HINT})")
        self.size = size
        self._profile = tempfile.mkdtemp(prefix="cobot-casadi-chromium-")
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def pipes_to_3_and_4() -> None:  # in the child, before exec
            os.dup2(to_child_r, 3)
            os.dup2(from_child_w, 4)

        self._stderr = open(Path(self._profile) / "stderr.txt", "w+b")
        # close_fds runs after preexec_fn: fds 3 and 4 must be in pass_fds to survive it
        self.proc = subprocess.Popen(
            [exe, *FLAGS, *extra_flags, f"--window-size={size[0]},{size[1]}", f"--user-data-dir={self._profile}", "about:blank"],
            pass_fds=(3, 4, to_child_r, from_child_w), preexec_fn=pipes_to_3_and_4, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=self._stderr, start_new_session=True)
        os.close(to_child_r)
        os.close(from_child_w)
        self._buffer = b""
        self._id = 0
        self._events: list[dict] = []
        self._closed = False
        try:
            self.version = self.send("Browser.getVersion", timeout=60).get("product", "?")
        except Exception:
            self.close()
            raise

    # ---- the protocol ----------------------------------------------------------------------

    def _read(self, timeout: float) -> dict:
        deadline = time.monotonic() + timeout
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_child], [], [], left)[0]:
                raise TimeoutError("no message from Chromium")
            chunk = os.read(self._from_child, 1 << 20)
            if not chunk:
                raise BrowserError("Chromium closed the pipe: " + self.stderr_tail())
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def send(self, method: str, params: dict | None = None, session: str | None = None, timeout: float = 30.0) -> dict:
        """Send one command and return its result (events that arrive meanwhile are kept)."""
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        while True:
            reply = self._read(timeout)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error'].get('message', reply['error'])}")
                return reply.get("result", {})
            self._events.append(reply)

    def wait_event(self, method: str, session: str | None, timeout: float = 60.0) -> dict:
        for i, ev in enumerate(self._events):
            if ev.get("method") == method and ev.get("sessionId") == session:
                return self._events.pop(i)
        deadline = time.monotonic() + timeout
        while True:
            ev = self._read(max(0.0, deadline - time.monotonic()))
            if ev.get("method") == method and ev.get("sessionId") == session:
                return ev
            self._events.append(ev)

    def drain(self, quiet: float = 0.2) -> None:
        """Collect the events that arrive until `quiet` seconds pass without one."""
        try:
            while True:
                self._events.append(self._read(quiet))
        except TimeoutError:
            pass

    def events(self, session: str) -> list[dict]:
        return [ev for ev in self._events if ev.get("sessionId") == session]

    def stderr_tail(self, n: int = 2000) -> str:
        self._stderr.flush()
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")[-n:]

    # ---- pages -----------------------------------------------------------------------------

    def open(self, target, wait_for: str | None = None, timeout: float = 60.0) -> "Page":
        """Open `target` (a path, opened as file://, or a URL) in a fresh tab; wait for the load
        event and, if given, until the JavaScript expression `wait_for` is true."""
        url = Path(target).resolve().as_uri() if not str(target).startswith(("file:", "about:", "data:")) else str(target)
        target_id = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target_id, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.send(f"{domain}.enable", {}, session)
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": self.size[0], "height": self.size[1], "deviceScaleFactor": 1, "mobile": False}, session)
        page = Page(self, session, target_id, url)
        self.send("Page.navigate", {"url": url}, session)
        self.wait_event("Page.loadEventFired", session, timeout=timeout)
        if wait_for is not None:
            deadline = time.monotonic() + timeout
            while not page.evaluate(f"!!({wait_for})"):
                if time.monotonic() > deadline:
                    raise BrowserError(f"{url}: {wait_for} still false after {timeout:g} s; problems: {page.problems()}")
                time.sleep(0.05)
        return page

    def close(self) -> None:
        """Close the browser; kill it (its own process group only) if it does not exit."""
        if self._closed:
            return
        self._closed = True
        try:
            self.send("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)  # the group this Popen started (start_new_session)
            self.proc.wait()
        os.close(self._to_child)
        os.close(self._from_child)
        self._stderr.close()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> "Chromium":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Page:
    """One tab of a :class:`Chromium`."""

    def __init__(self, browser: Chromium, session: str, target_id: str, url: str):
        self.browser, self.session, self.target_id, self.url = browser, session, target_id, url

    def evaluate(self, expression: str, timeout: float = 60.0):
        """The value of a JavaScript expression (promises awaited), or BrowserError with the exception."""
        r = self.browser.send("Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True},
                              self.session, timeout=timeout)
        if "exceptionDetails" in r:
            d = r["exceptionDetails"]
            raise BrowserError(f"{expression[:200]}: {d.get('exception', {}).get('description', d.get('text'))}")
        return r["result"].get("value")

    def click(self, selector: str) -> None:
        """A real mouse click (press and release) at the centre of the element `selector`."""
        box = self.evaluate(f"(() => {{ const r = document.querySelector({json.dumps(selector)}).getBoundingClientRect();"
                            " return [r.x + r.width / 2, r.y + r.height / 2]; })()")
        for kind in ("mousePressed", "mouseReleased"):
            self.browser.send("Input.dispatchMouseEvent", {"type": kind, "x": box[0], "y": box[1], "button": "left",
                                                           "clickCount": 1}, self.session)

    def screenshot(self) -> bytes:
        """The viewport as PNG bytes."""
        return base64.b64decode(self.browser.send("Page.captureScreenshot", {"format": "png"}, self.session)["data"])

    @property
    def requests(self) -> list[str]:
        """The URL of every request the page made (the page itself included)."""
        return [ev["params"]["request"]["url"] for ev in self.browser.events(self.session)
                if ev.get("method") == "Network.requestWillBeSent"]

    def problems(self) -> list[str]:
        """Console errors and warnings, uncaught exceptions, log errors and warnings (CSP violations,
        failed loads), and requests to anything but the page's own URL, as text."""
        self.browser.drain()
        out = []
        for ev in self.browser.events(self.session):
            method, p = ev.get("method"), ev.get("params", {})
            if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert", "warning"):
                text = " ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", []))
                out.append(f"console.{p['type']}: {text}")
            elif method == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                out.append("exception: " + d.get("exception", {}).get("description", d.get("text", "")))
            elif method == "Log.entryAdded" and p["entry"]["level"] in ("error", "warning"):
                out.append(f"log.{p['entry']['level']}: {p['entry']['text']} {p['entry'].get('url', '')}".rstrip())
        out = [x for x in out if not any(b in x for b in BENIGN_WARNINGS)]
        out += [f"request: {u}" for u in self.requests if u != self.url]
        return out
