"""RerunRecorder(serve=True): the web viewer served on 127.0.0.1, opened in headless Chromium.

The recording is served by a child process (started and ended here); Chromium may resolve no
name but 127.0.0.1, so neither the page nor the viewer reaches outside this machine. The
screenshot must show the viewer with the robot drawn in its colour, not a blank or loading page.
"""

from __future__ import annotations

import asyncio
import base64
import io
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytest.importorskip("rerun", reason="the viz tests need rerun-sdk (extra viz)")
tornado_websocket = pytest.importorskip("tornado.websocket", reason="CDP client (tornado)")
Image = pytest.importorskip("PIL.Image", reason="Pillow decodes the screenshot").Image
from PIL import Image as PILImage  # noqa: E402

from heyrobot.viz._rerun import ROBOT_COLOR  # noqa: E402

DATA = Path(__file__).parent / "data"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

SERVER = """
import sys, time
from heyrobot.navigator import Episode
from heyrobot.viz import RerunRecorder
recorder = RerunRecorder(serve=True)
recorder.log_episode(Episode.load(sys.argv[1]))
recorder.close()  # logged and flushed; serving goes on
print(recorder.viewer_url, flush=True)
sys.stdin.read()  # until the test closes our stdin
recorder.shutdown()
"""


async def _screenshots(url: str, profile: str, deadline: float):
    """Start Chromium on ``url`` and yield screenshots (PNG bytes) every few seconds."""
    import httpx

    assert CHROMIUM is not None
    args = [
        CHROMIUM,
        "--headless=new",
        "--no-sandbox",
        "--no-first-run",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
        "--disable-background-networking",
        "--disable-sync",
        "--disable-component-update",
        "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
        "--window-size=1280,800",
        "--remote-debugging-port=0",
        f"--user-data-dir={profile}",
        url,
    ]
    browser = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        port_file = Path(profile) / "DevToolsActivePort"
        while not port_file.exists():
            if time.monotonic() > deadline or browser.poll() is not None:
                raise AssertionError("Chromium did not start its debugging port")
            await asyncio.sleep(0.2)
        port = int(port_file.read_text().split()[0])
        pages = httpx.get(f"http://127.0.0.1:{port}/json/list", timeout=10).json()
        target = next(p["webSocketDebuggerUrl"] for p in pages if p["type"] == "page")
        ws = await tornado_websocket.websocket_connect(target, max_message_size=64 << 20)
        try:
            n = 0
            while time.monotonic() < deadline:
                await asyncio.sleep(3.0)
                n += 1
                ws.write_message(
                    json.dumps(
                        {"id": n, "method": "Page.captureScreenshot", "params": {"format": "png"}}
                    )
                )
                while True:
                    message = json.loads(await ws.read_message())
                    if message.get("id") == n:
                        break
                yield base64.b64decode(message["result"]["data"])
        finally:  # also when the caller stops early
            ws.close()
    finally:
        browser.terminate()
        try:
            browser.wait(timeout=15)
        except subprocess.TimeoutExpired:
            browser.kill()
            browser.wait()


def _robot_pixels(png: bytes) -> int:
    picture = PILImage.open(io.BytesIO(png)).convert("RGB")
    r, g, b = ROBOT_COLOR
    pixels = 0
    for count, color in picture.getcolors(1 << 24) or []:
        assert isinstance(color, tuple)  # an RGB picture's colours are (r, g, b)
        pr, pg, pb = color
        if abs(pr - r) < 25 and abs(pg - g) < 25 and abs(pb - b) < 25:
            pixels += count
    return pixels


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium: apt-get install chromium")
def test_the_served_web_viewer_shows_the_run(tmp_path: Path) -> None:
    server = subprocess.Popen(
        [sys.executable, "-c", SERVER, str(DATA / "episode_v1.npz")],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert server.stdin is not None and server.stdout is not None and server.stderr is not None
    try:
        url = server.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), server.stderr.read()[-2000:]
        assert "analytics=off" in url
        # Software rendering in a headless browser: WebGL through SwiftShader.
        page = url + "&renderer=webgl"
        deadline = time.monotonic() + 150.0
        last = b""
        found = 0

        async def watch() -> None:
            nonlocal last, found
            with tempfile.TemporaryDirectory() as profile:
                async for png in _screenshots(page, profile, deadline):
                    last = png
                    found = _robot_pixels(png)
                    if found > 30:
                        return

        asyncio.run(watch())
        (tmp_path / "viewer.png").write_bytes(last)
        picture = PILImage.open(io.BytesIO(last)).convert("L")
        assert picture.size[0] == 1280 and picture.size[1] > 500
        assert len(picture.getcolors(1 << 16) or []) > 50, "the page is blank"
        assert found > 30, f"the robot is not drawn (screenshot kept in {tmp_path})"
    finally:
        server.stdin.close()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        server.stdout.close()
        server.stderr.close()
