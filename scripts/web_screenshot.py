"""Screenshot of a recording in the Rerun web viewer, rendered by headless Chromium.

Drives Debian's ``chromium`` through ``chromedriver``'s plain HTTP WebDriver API (no
selenium), waits in real time until ``ready(picture)`` holds (software WebGL needs
20-30 s to start on 2 cores), and saves a PNG. Used by ``tests/test_recording.py`` and for
the screenshots in docs/recordings.md::

    python scripts/web_screenshot.py OUT.png RUN_DIR [RUN_DIR ...] [--episode K] [--wait S]
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import json
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from dreamer_lvs import recording, viewer

CHROMIUM = ("chromium", "chromium-browser", "google-chrome")


def find_browser() -> tuple[str, str] | None:
    """``(chromium, chromedriver)`` paths, or None when either is missing."""
    browser = next((shutil.which(c) for c in CHROMIUM if shutil.which(c)), None)
    driver = shutil.which("chromedriver")
    return (browser, driver) if browser and driver else None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _call(base: str, method: str, path: str, body: dict | None = None, timeout: float = 60):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method)
    req.add_header("Content-Type", "application/json")
    with urllib.request.urlopen(req, timeout=timeout) as r:
        return json.loads(r.read() or b"{}").get("value")


@contextlib.contextmanager
def chromium_session(size=(1600, 1000)):
    """A headless Chromium WebDriver session; yields ``(base_url, session_id)``."""
    found = find_browser()
    if found is None:
        raise RuntimeError(
            "chromium and chromedriver are needed (Debian: chromium chromium-driver)"
        )
    browser, driver = found
    port = free_port()
    proc = subprocess.Popen(
        [driver, f"--port={port}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(100):
            try:
                _call(base, "GET", "/status", timeout=2)
                break
            except OSError:
                time.sleep(0.1)
        with tempfile.TemporaryDirectory() as profile:
            args = [*viewer.CHROMIUM_FLAGS, f"--user-data-dir={profile}"]
            args.append(f"--window-size={size[0]},{size[1]}")
            caps = {
                "capabilities": {
                    "alwaysMatch": {"goog:chromeOptions": {"binary": browser, "args": args}}
                }
            }
            session = _call(base, "POST", "/session", caps)["sessionId"]
            try:
                yield base, session
            finally:
                with contextlib.suppress(OSError):
                    _call(base, "DELETE", f"/session/{session}")
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def screenshot(
    url: str,
    out: str | Path,
    ready: Callable[[np.ndarray], bool] | None = None,
    wait: float = 60.0,
    settle: float = 5.0,
) -> bool:
    """Open ``url``, take a picture every 2 s until ``ready(rgb)`` (then ``settle`` s more) or
    ``wait`` s have passed; save the last picture to ``out``. Returns whether it was ready."""
    ok = False
    with chromium_session() as (base, session):
        _call(base, "POST", f"/session/{session}/url", {"url": url})
        deadline = time.monotonic() + wait
        while True:
            png = base64.b64decode(_call(base, "GET", f"/session/{session}/screenshot"))
            rgb = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[..., ::-1]
            if ready is not None and ready(rgb):
                ok = True
                time.sleep(settle)
                png = base64.b64decode(_call(base, "GET", f"/session/{session}/screenshot"))
                break
            if time.monotonic() > deadline:
                break
            time.sleep(2.0)
    Path(out).write_bytes(png)
    return ok


def colour_pixels(rgb: np.ndarray, colour, tol: int = 40) -> int:
    """How many pixels lie within ``tol`` (L1) of ``colour``."""
    return int((np.abs(rgb.reshape(-1, 3).astype(int) - colour).sum(1) < tol).sum())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("paths", nargs="+")
    parser.add_argument("--episode", type=int, default=0)
    parser.add_argument("--training", action="store_true", help="open on the training tab")
    parser.add_argument("--wait", type=float, default=90.0)
    args = parser.parse_args(argv)
    files = [f for group in viewer.recording_files(args.paths) for f in group]
    port, grpc = free_port(), free_port()
    with tempfile.TemporaryDirectory() as tmp:
        layout = Path(tmp) / "layout.rbl"
        tag = viewer.latest_tag(files)
        recording.blueprint(tag, args.episode, args.training).save(recording.APP_ID, layout)
        cmd = viewer.viewer_command(files, layout, True, port, grpc)
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            time.sleep(3)

            def ready(rgb):  # the map image (cliff red) and the trajectory are drawn
                return (
                    colour_pixels(rgb, (200, 40, 40)) > 500
                    and colour_pixels(rgb, recording.PATH_COLOR) > 100
                )

            ok = screenshot(viewer.web_url(port, grpc), args.out, ready, args.wait)
            print(f"{args.out}: {'rendered' if ok else 'not ready after the wait'}")
        finally:
            proc.terminate()
            proc.wait(timeout=15)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
