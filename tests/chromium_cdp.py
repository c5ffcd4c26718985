"""A headless Chromium driven over the DevTools protocol through a pipe (Chromium's
``--remote-debugging-pipe``: JSON messages ended by a NUL byte, read on its fd 3 and written on
its fd 4), so that tests can open a live page, run JavaScript in it and take screenshots with
nothing but Debian's ``chromium`` (no chromedriver, no websocket client).

Used by ``tests/test_teleop.py``; the flags are those ``tests/test_visualization.py`` renders
Meshcat with (software WebGL, no network beyond the page, a fresh profile).
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import queue
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"


def RequireChromium() -> str:
    """Chromium's path; a test without it fails in CI (``.ci/run`` installs it) and is skipped
    elsewhere, saying how to install it."""
    if os.path.exists(CHROMIUM):
        return CHROMIUM
    if os.environ.get("CI"):
        pytest.fail(f"{CHROMIUM} is missing in CI (.ci/run installs Debian's chromium)")
    pytest.skip(f"{CHROMIUM} not installed (apt-get install chromium)")


class Chromium:
    """One headless browser; :meth:`Open` a page, then :meth:`Evaluate` and
    :meth:`Screenshot` in it; :meth:`Close` ends the browser and its helper processes."""

    def __init__(self, profile: Path, size: tuple[int, int] = (1000, 700)) -> None:
        chromium = RequireChromium()
        # Parent's ends: to_browser (written here), from_browser (read here); the child's ends
        # are moved to fds 3 and 4 (kept high first, so that dup2 cannot overwrite one).
        child_in, to_browser = os.pipe()
        from_browser, child_out = os.pipe()
        high_in = fcntl.fcntl(child_in, fcntl.F_DUPFD_CLOEXEC, 10)
        high_out = fcntl.fcntl(child_out, fcntl.F_DUPFD_CLOEXEC, 10)
        os.close(child_in)
        os.close(child_out)

        def Pipes():  # in the child, before exec
            os.dup2(high_in, 3)
            os.dup2(high_out, 4)

        args = [
            chromium, "--headless", "--no-sandbox", "--remote-debugging-pipe",
            "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--no-first-run", "--no-default-browser-check", "--hide-scrollbars",
            "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
            "--disable-backgrounding-occluded-windows",
            f"--user-data-dir={profile}", f"--window-size={size[0]},{size[1]}",
            "about:blank",
        ]
        env = dict(os.environ, HOME=str(profile))
        self._proc = subprocess.Popen(args, stdin=subprocess.DEVNULL,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                      env=env, start_new_session=True, close_fds=False,
                                      preexec_fn=Pipes)
        os.close(high_in)
        os.close(high_out)
        self._write = os.fdopen(to_browser, "wb", buffering=0)
        self._read = os.fdopen(from_browser, "rb", buffering=0)
        self._messages = queue.Queue()
        self._next_id = 0
        self._size = size
        self._reader = threading.Thread(target=self._Read, daemon=True)
        self._reader.start()
        self._stderr = []
        threading.Thread(target=self._Drain, daemon=True).start()

    def _Read(self):
        buffer = b""
        while True:
            chunk = self._read.read(65536)
            if not chunk:
                self._messages.put(None)
                return
            buffer += chunk
            while b"\0" in buffer:
                message, buffer = buffer.split(b"\0", 1)
                self._messages.put(json.loads(message))

    def _Drain(self):
        for line in self._proc.stderr:
            self._stderr.append(line.decode(errors="replace"))

    def Send(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 30.0) -> dict:
        """Sends one DevTools command and returns its result (events are dropped)."""
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session is not None:
            message["sessionId"] = session
        self._write.write(json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            try:
                reply = self._messages.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise TimeoutError(f"Chromium did not answer {method} within {timeout} s; "
                                   f"stderr: {''.join(self._stderr)[-2000:]}") from None
            if reply is None:
                raise RuntimeError(f"Chromium exited; stderr: {''.join(self._stderr)[-2000:]}")
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def Open(self, url: str) -> str:
        """Opens ``url`` in a new page; returns its session id."""
        target = self.Send("Target.createTarget", {"url": url})["targetId"]
        session = self.Send("Target.attachToTarget", {"targetId": target,
                                                      "flatten": True})["sessionId"]
        self.Send("Emulation.setDeviceMetricsOverride", {
            "width": self._size[0], "height": self._size[1], "deviceScaleFactor": 1,
            "mobile": False}, session)
        return session

    def Evaluate(self, session: str, expression: str) -> object:
        """The value of a JavaScript expression in the page (JSON-serializable)."""
        result = self.Send("Runtime.evaluate", {"expression": expression,
                                                "returnByValue": True}, session)
        if "exceptionDetails" in result:
            raise RuntimeError(f"JavaScript error in {expression!r}: "
                               f"{result['exceptionDetails']}")
        return result["result"].get("value")

    def WaitFor(self, session: str, expression: str, timeout: float,
                what: str = "") -> object:
        """Polls ``expression`` until it is truthy (returns it) or ``timeout`` [s] passes."""
        deadline = time.monotonic() + timeout
        while True:
            value = self.Evaluate(session, expression)
            if value:
                return value
            if time.monotonic() > deadline:
                raise TimeoutError(f"the page did not show {what or expression} within "
                                   f"{timeout} s")
            time.sleep(0.1)

    def Screenshot(self, session: str, path: Path) -> Path:
        data = self.Send("Page.captureScreenshot", {"format": "png"}, session)["data"]
        path.write_bytes(base64.b64decode(data))
        return path

    def Close(self) -> None:
        try:
            self.Send("Browser.close", timeout=5.0)
        except (TimeoutError, RuntimeError, OSError):
            pass
        try:
            self._proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            os.killpg(self._proc.pid, signal.SIGKILL)  # the browser and its helpers, only
            self._proc.wait()
        for f in (self._write, self._read):
            try:
                f.close()
            except OSError:
                pass
