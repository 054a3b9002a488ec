"""``view --web`` in a real browser: headless Chromium (Debian's ``chromium``, driven by
Playwright) opens the printed address and shows the recording, not Rerun's welcome page.

Slow: the web viewer's 43 MB of wasm take a minute or more to load with software WebGL.
"""

from __future__ import annotations

import io
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from asterisk_logs.cli import view as view_cli
from recorder.record import RecordResult
from replay.views import LEG_COLORS
from tests.asterisk_logs.test_cli_viewer import free_port

REPO_ROOT = Path(__file__).resolve().parents[2]
#: How long the page may take to show the recording [s] (about 2 min measured on 2 busy cores).
LOAD_S = 300.0


#: Pixels in the legs' colours that show the recording: its legends alone have about 1,000.
SHOWN_PX = 500


def _leg_pixels(png: bytes) -> int:
    """Pixels drawn in the legs' colours: the traces and legends of Fig. 8-10 (the welcome page
    has none)."""
    from PIL import Image  # noqa: PLC0415

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    return int(sum(np.all(rgb == c, axis=-1).sum() for c in LEG_COLORS))


@pytest.mark.slow
def test_the_printed_address_shows_the_recording_in_chromium(
    tiny_log: RecordResult, tmp_path: Path
) -> None:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("no chromium (Debian: apt-get install chromium; .ci/run installs it)")
    sync_api = pytest.importorskip("playwright.sync_api")
    web, grpc = free_port(), free_port()
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    cmd = [sys.executable, "-m", "asterisk_logs", "view", str(tiny_log.path), "--web"]
    cmd += ["--web-port", str(web), "--grpc-port", str(grpc)]
    server = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)
    try:
        assert server.stdout is not None
        url = [server.stdout.readline() for _ in range(2)][1].strip()
        assert url == view_cli.web_url(web, grpc)
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(
                executable_path=chromium,
                args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
            )
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(url, timeout=LOAD_S * 1e3)
            deadline = time.monotonic() + LOAD_S
            shown = 0
            while time.monotonic() < deadline and shown < SHOWN_PX:
                time.sleep(5)
                png = page.screenshot()
                shown = _leg_pixels(png)
            (tmp_path / "web-viewer.png").write_bytes(png)
            browser.close()
        assert shown >= SHOWN_PX, f"the recording's traces never showed ({shown} px): {tmp_path}"
    finally:
        server.send_signal(signal.SIGTERM)
        server.wait(30)
