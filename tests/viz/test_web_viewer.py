"""RerunRecorder(serve=True): the web viewer served on 127.0.0.1, opened in headless Chromium.

The recording is served by a child process (started and ended here); Chromium (driven over
``--remote-debugging-pipe``, no port) may resolve no name but 127.0.0.1, so neither the page
nor the viewer reaches outside this machine. The test waits until the viewer's own state
says it holds the last tick, then takes one screenshot: it must show the viewer, the robot
in its colour, the metric grid, and the whole scene fitted to the top view (both ends of
the corridor, not a thin strip cut off at one end).
"""

from __future__ import annotations

import io
import subprocess
import sys
import time
import urllib.parse
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun", reason="the viz tests need rerun-sdk (extra viz)")
PILImage = pytest.importorskip("PIL.Image", reason="Pillow decodes the screenshot")

from heyrobot.cli._bench.chromium import HeadlessChromium, timeline_ranges  # noqa: E402
from heyrobot.viz._rerun_entities import GRID_MAJOR_COLOR, ROBOT_COLOR, WALL_COLOR  # noqa: E402

DATA = Path(__file__).parent / "data"

SERVER = """
import sys
from heyrobot.navigator import Episode
from heyrobot.viz import RerunRecorder
recorder = RerunRecorder(serve=True)
recorder.log_episode(Episode.load(sys.argv[1]))
recorder.close()  # logged and flushed; serving goes on
print(recorder.viewer_url, flush=True)
sys.stdin.read()  # until the test closes our stdin
recorder.shutdown()
"""


def _mask(picture: np.ndarray, color: tuple[int, int, int], tolerance: int) -> np.ndarray:
    return np.all(np.abs(picture.astype(int) - np.array(color)) < tolerance, axis=2)


def _longest_run(row: np.ndarray) -> tuple[int, int]:
    """``(start, stop)`` of the longest run of true values in a row of pixels."""
    padded = np.concatenate([[False], row, [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    if not len(edges):
        return 0, 0
    starts, stops = edges[::2], edges[1::2]
    best = int(np.argmax(stops - starts))
    return int(starts[best]), int(stops[best])


@pytest.mark.slow
def test_the_served_web_viewer_shows_the_whole_run(tmp_path: Path, require_tool) -> None:
    chromium = require_tool("chromium", "chromium-browser", hint="Debian: apt-get install chromium")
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
        with HeadlessChromium("about:blank", executable=chromium) as browser:
            browser.watch_requests()
            browser.call("Page.navigate", {"url": url + "&renderer=webgl"})
            deadline = time.monotonic() + 150.0
            held = None
            while held is None or held[1] < 29:  # the file's 30 ticks, 0..29
                assert time.monotonic() < deadline, f"the viewer held ticks {held} at the end"
                time.sleep(0.2)
                state = browser.evaluate(
                    "window._handle ? Array.from(window._handle.viewer_state()) : null"
                )
                held = timeline_ranges(bytes(state)).get("tick") if state else None
            time.sleep(2.0)  # a few frames to draw what was loaded
            png = browser.screenshot()
            requests = list(browser.requests)
        # The page asks nobody but this machine, except for the web font Rerun's own page
        # links (the browser here resolves no other name, so it fails); its examples list
        # is the empty one in its address, not app.rerun.io's.
        hosts = {urllib.parse.urlsplit(u).hostname for u in requests if not u.startswith("data:")}
        assert hosts <= {"127.0.0.1", "fonts.googleapis.com"}, requests
        assert "data:application/json,[]" in requests, requests
        (tmp_path / "viewer.png").write_bytes(png)
        picture = np.asarray(PILImage.open(io.BytesIO(png)).convert("RGB"))
        height, width = picture.shape[:2]
        assert width == 1280 and height > 500
        colours = len(np.unique(picture.reshape(-1, 3), axis=0))
        assert colours > 50, f"the page is blank (screenshot kept in {tmp_path})"
        assert _mask(picture, ROBOT_COLOR, 25).sum() > 30, f"no robot ({tmp_path})"
        assert _mask(picture, GRID_MAJOR_COLOR, 6).sum() > 200, f"no grid ({tmp_path})"
        # The corridor's long walls are rows of wall-coloured pixels, its ends columns: both
        # ends lie where the long walls end, and the scene is not a thin strip.
        walls = _mask(picture, WALL_COLOR, 12)
        runs = [_longest_run(row) for row in walls]
        rows = [y for y, (start, stop) in enumerate(runs) if stop - start > 150]
        assert len(rows) >= 2, f"no corridor walls drawn ({tmp_path})"
        left = min(runs[y][0] for y in rows)
        right = max(runs[y][1] for y in rows) - 1
        assert right - left > 0.35 * width, f"the scene is not fitted to the view ({tmp_path})"
        inside = walls[min(rows) : max(rows) + 1, left : right + 1]
        ends = left + np.flatnonzero(inside.sum(axis=0) > 20)
        assert ends.size and ends.min() <= left + 12 and ends.max() >= right - 12, (
            f"an end of the corridor is cut off ({tmp_path})"
        )
    finally:
        server.stdin.close()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        server.stdout.close()
        server.stderr.close()
