"""Headless Chromium driven through the DevTools protocol (websocket-client), for tests that
interact with a page: evaluate JavaScript, dispatch real mouse events, take screenshots.

Chromium comes from .ci/system-deps.sh. Without it a test skips, except under CI
(environment variable ``CI`` set), where it fails.
"""

from __future__ import annotations

import base64
import itertools
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def chromium() -> str:
    for name in BROWSERS:
        exe = shutil.which(name)
        if exe:
            return exe
    if os.environ.get("CI"):
        pytest.fail("chromium is not installed (.ci/system-deps.sh installs it)")
    pytest.skip("chromium is not installed (apt-get install -y chromium)")


class Page:
    """One page of a headless Chromium started for it; use as a context manager."""

    def __init__(self, width: int = 1200, height: int = 800):
        self.size = (width, height)
        self._ids = itertools.count(1)

    def __enter__(self) -> Page:
        import websocket

        self._profile = tempfile.mkdtemp(prefix="pendulab-chromium-")
        self.proc = subprocess.Popen(
            [chromium(), "--headless", "--no-sandbox", "--disable-quic", "--mute-audio",
             "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             "--remote-debugging-port=0", f"--user-data-dir={self._profile}",
             f"--window-size={self.size[0]},{self.size[1]}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = self.proc.stderr.readline()
            m = re.search(r"DevTools listening on (ws://\S+)", line)
            url = m.group(1) if m else None
            if not line and self.proc.poll() is not None:
                break
        if url is None:
            self.__exit__()
            raise RuntimeError("chromium did not start its DevTools endpoint")
        browser = websocket.create_connection(url, timeout=60)
        self._ws = browser
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        session = self.call("Target.attachToTarget", targetId=target, flatten=True)
        self._session = session["sessionId"]
        return self

    def __exit__(self, *exc) -> None:
        if getattr(self, "_ws", None) is not None:
            self._ws.close()
        self.proc.kill()
        self.proc.wait()
        shutil.rmtree(self._profile, ignore_errors=True)

    def call(self, method: str, **params):
        """One DevTools command; returns its result (events in between are dropped)."""
        msg_id = next(self._ids)
        msg = {"id": msg_id, "method": method, "params": params}
        if getattr(self, "_session", None) and not method.startswith("Target."):
            msg["sessionId"] = self._session
        self._ws.send(json.dumps(msg))
        while True:
            reply = json.loads(self._ws.recv())
            if reply.get("id") == msg_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def open(self, path: Path) -> None:
        self.call("Page.enable")
        self.call("Page.navigate", url=Path(path).resolve().as_uri())
        self.wait_for("document.readyState === 'complete'")

    def eval(self, expression: str):
        res = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                        awaitPromise=True)
        if "exceptionDetails" in res:
            raise RuntimeError(f"{expression}: {res['exceptionDetails']}")
        return res["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while not self.eval(f"!!({expression})"):
            if time.monotonic() > deadline:
                raise TimeoutError(expression)
            time.sleep(0.1)

    def click(self, x: float, y: float) -> None:
        """A left click at page pixel (x, y): press and release, as a user's mouse."""
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left",
                      clickCount=1)

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
