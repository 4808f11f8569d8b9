"""Headless Chromium for the viewer tests (Debian's ``chromium`` and ``chromium-driver``).

Driven by Selenium through ``/usr/bin/chromedriver``; no browser or driver is ever downloaded
(Selenium Manager is told to stay offline). Every session gets a fresh profile directory and
the flags that keep Chromium from talking to the network by itself; WebGL runs on SwiftShader
(software), so screenshots show the real rendering with no GPU.
"""

from __future__ import annotations

import base64
import io
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
#: Why the browser tests are skipped when they are.
SKIP_REASON = (
    f"{CHROMIUM} is absent: install Debian's chromium and chromium-driver to run the "
    "browser tests (apt-get install -y chromium chromium-driver)"
)
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--disable-dev-shm-usage",
    # WebGL with --disable-gpu: software rendering through ANGLE's SwiftShader backend
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)
ARTIFACTS = Path(__file__).resolve().parent / "artifacts"


def have_browser() -> bool:
    return os.path.exists(CHROMIUM)


class Browser:
    """A thin wrapper of a Selenium Chrome session."""

    def __init__(self, driver):
        self.driver = driver

    def get(self, url: str) -> None:
        self.driver.get(url)

    def js(self, script: str, *args):
        """Run ``script`` (a function body: use ``return``) in the page."""
        return self.driver.execute_script(script, *args)

    def wait_for(self, expression: str, timeout: float = 20.0):
        """Wait until the JavaScript ``expression`` is truthy; return its value."""
        deadline = time.monotonic() + timeout
        last_error = None
        while time.monotonic() < deadline:
            try:
                value = self.js(f"return ({expression});")
                if value:
                    return value
            except Exception as exc:  # the page may still be loading
                last_error = exc
            time.sleep(0.1)
        raise TimeoutError(f"'{expression}' not true after {timeout} s (last error: {last_error})")

    def next_frames(self, count: int = 3) -> None:
        """Let the page render ``count`` animation frames."""
        self.driver.execute_async_script(
            "var done = arguments[arguments.length - 1], n = arguments[0];"
            "function f() { if (--n <= 0) done(true); else requestAnimationFrame(f); }"
            "requestAnimationFrame(f);",
            count,
        )

    def screenshot(self, path: Path) -> np.ndarray:
        """Save a PNG of the window to ``path`` and return it as an (h, w, 3) uint8 array."""
        path.parent.mkdir(parents=True, exist_ok=True)
        png = self.driver.get_screenshot_as_png()
        path.write_bytes(png)
        return _rgb(png)

    def canvas(self) -> np.ndarray:
        """The WebGL canvas alone, freshly rendered by meshcat (``viewer.capture_image()``),
        as an (h, w, 3) uint8 array (the GUI and overlay are not in it)."""
        url = self.js("return viewer.capture_image();")
        return _rgb(base64.b64decode(url.partition(",")[2]))

    def requested_urls(self) -> list[str]:
        """URLs the page asked for since the last call (from the DevTools performance log)."""
        import json

        urls = []
        for entry in self.driver.get_log("performance"):
            msg = json.loads(entry["message"])["message"]
            if msg.get("method") == "Network.requestWillBeSent":
                urls.append(msg["params"]["request"]["url"])
        return urls

    def console_errors(self) -> list[str]:
        return [e["message"] for e in self.driver.get_log("browser") if e["level"] == "SEVERE"]


def _rgb(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


@contextmanager
def chromium(width: int = 1200, height: int = 800) -> Iterator[Browser]:
    """A headless Chromium session with a fresh profile, closed (and its profile removed) on
    exit."""
    os.environ.setdefault("SE_OFFLINE", "true")  # Selenium Manager: never download
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="macpherson-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in FLAGS:
        opts.add_argument(flag)
    opts.add_argument(f"--user-data-dir={profile}")
    opts.add_argument(f"--window-size={width},{height}")
    opts.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=opts)
    try:
        yield Browser(driver)
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def pixel_stats(img: np.ndarray, background=None, tol: int = 24) -> dict:
    """Statistics telling a rendered scene from a blank canvas.

    Args:
        img: (h, w, 3) uint8.
        background: RGB of the empty scene (default: the most frequent colour).
        tol: Sum of absolute channel differences above which a pixel is not background.

    Returns:
        ``std`` of the pixel values, ``colours``: distinct colours (4 bits per channel) that
        cover at least 0.05 % of the image, ``foreground``: fraction of non-background pixels.
    """
    flat = img.reshape(-1, 3).astype(int)
    q = (flat >> 4) @ np.array([256, 16, 1])
    counts = np.bincount(q, minlength=4096)
    if background is None:
        mode = int(np.argmax(counts))
        background = flat[q == mode].mean(axis=0)
    diff = np.abs(flat - np.asarray(background, float)).sum(axis=1)
    return {
        "std": float(img.std()),
        "colours": int(np.sum(counts >= 5e-4 * flat.shape[0])),
        "foreground": float(np.mean(diff > tol)),
    }


def changed_fraction(a: np.ndarray, b: np.ndarray, tol: int = 24) -> float:
    """Fraction of pixels that differ by more than ``tol`` (sum over channels)."""
    return float(np.mean(np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > tol))
