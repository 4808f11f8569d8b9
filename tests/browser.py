"""Headless Chromium for the viewer tests (Debian's ``chromium`` and ``chromium-driver``).

Driven by Selenium through ``/usr/bin/chromedriver``; no browser or driver is ever downloaded
(Selenium Manager is told to stay offline). Every session gets a fresh profile directory and
the flags that keep Chromium from talking to the network by itself; WebGL runs on SwiftShader
(software), so screenshots show the real rendering with no GPU.

Every :meth:`Browser.get` opens its page in a fresh tab, and :meth:`Browser.requested_urls`
reports only what that page asked for (:func:`page_requests`): Chromium's own start-up and
new-tab pages (``chrome://new-tab-page...``, a search engine's start page) load in another tab,
at their own pace, and are not counted.

Without the browser the tests that need it skip, except in CI (``CI`` set to anything but
``""``, ``0``, ``false``, ``no``): there they fail, so a CI run can never pass by not running them.
"""

from __future__ import annotations

import base64
import io
import json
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
#: Why the browser tests are skipped (or, in CI, fail) when they are.
SKIP_REASON = (
    f"{CHROMIUM} or {CHROMEDRIVER} is absent: install Debian's chromium and chromium-driver "
    "to run the browser tests (apt-get install -y chromium chromium-driver)"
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
    return os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)


def in_ci() -> bool:
    """The tests run in CI (``CI`` set, as GitHub, GitLab and ``.ci/run`` do)."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def require_browser() -> None:
    """Skip the calling test without the browser; in CI, fail it instead."""
    import pytest

    if have_browser():
        return
    if in_ci():
        pytest.fail(f"CI={os.environ['CI']!r} and {SKIP_REASON}", pytrace=False)
    pytest.skip(SKIP_REASON)


def page_requests(entries: list[dict], target: str, url: str | None = None) -> list[str]:
    """The URLs one page asked for, from a chromedriver performance log.

    The page is the first document at ``url`` (default: the first document) loaded in the
    main frame of the tab ``target`` (a tab's main frame id is its DevTools target id, which
    is chromedriver's window handle). Kept: the ``Network.requestWillBeSent`` of that
    document and of every later document of the main frame (navigations the page starts),
    requests of any loader of its child frames, requests with no frame (workers), WebSockets
    it opens and windows it opens (``Page.windowOpen``). Left out: entries of other tabs
    (``webview``), and requests of the main frame's earlier documents (their ``loaderId``),
    even when they arrive late.

    Args:
        entries: ``driver.get_log("performance")`` items, in log order.
        target: The tab's window handle.
        url: The page's address (compared percent-decoded).

    Raises:
        AssertionError: the page's document request is not in the log (nothing to check
            against: never a silent pass).
    """
    frames = {target}  # the main frame and its descendants
    loaders: set[str] = set()  # documents of the main frame from the page on
    urls: list[str] = []
    for entry in entries:
        envelope = json.loads(entry["message"])
        if envelope.get("webview", target) != target:
            continue
        msg = envelope["message"]
        method, params = msg.get("method"), msg.get("params", {})
        if method == "Page.frameAttached" and params.get("parentFrameId") in frames:
            frames.add(params["frameId"])
        elif method == "Page.frameNavigated":
            frame = params.get("frame", {})
            if frame.get("parentId") in frames:
                frames.add(frame["id"])
        if method == "Network.requestWillBeSent":
            frame = params.get("frameId")
            if frame == target:
                if params.get("type") == "Document" and (
                    loaders or url is None or _same_url(params["request"]["url"], url)
                ):
                    loaders.add(params.get("loaderId"))
                if params.get("loaderId") not in loaders:
                    continue  # an earlier document of the tab (about:blank, a start page)
            elif frame and frame not in frames:
                continue
            elif not loaders:
                continue  # before the page
            urls.append(params["request"]["url"])
        elif method in ("Network.webSocketCreated", "Page.windowOpen") and loaders:
            urls.append(params["url"])
    assert loaders, (
        f"{url or 'no document'} was not loaded in tab {target} ({len(entries)} log entries, "
        f"the last ones: {entries[-5:]!r})"
    )
    return urls


def _same_url(a: str, b: str) -> bool:
    from urllib.parse import unquote

    return unquote(a) == unquote(b)


class Browser:
    """A thin wrapper of a Selenium Chrome session."""

    def __init__(self, driver):
        self.driver = driver
        self._tab: str | None = None
        self._url: str | None = None
        self._log: list[dict] = []

    def get(self, url: str) -> None:
        """Open ``url`` in a fresh tab (the previous one opened here is closed), with the
        performance log drained first: what the log holds from now on is this page's, or
        another tab's."""
        previous = self._tab
        self.driver.switch_to.new_window("tab")
        self._tab = self.driver.current_window_handle
        if previous is not None and previous in self.driver.window_handles:
            self.driver.switch_to.window(previous)
            self.driver.close()
            self.driver.switch_to.window(self._tab)
        self.driver.get_log("performance")
        self._log = []
        self._url = url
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
        """Every URL the page opened by the last :meth:`get` asked for so far, itself
        included (:func:`page_requests` of the DevTools performance log)."""
        if self._tab is None:
            raise AssertionError("no page opened yet: call get() first")
        self._log.extend(self.driver.get_log("performance"))
        return page_requests(self._log, self._tab, self._url)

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
        driver.get_log("performance")  # start-up: the first tab's own loads are not a page's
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
