"""Browser test harness: the app on a viser server at 127.0.0.1:<free port>, and Playwright
pages on Debian's chromium (recipe and selectors: shared/BROWSER_TESTS.md).

Import the fixtures into a test module: `from browser import browser, live_app, open_page`.
"""

from __future__ import annotations

import io
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import viser

from robin_viewer.app import AppOptions, RobinApp

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
]
VIEWPORT = {"width": 1400, "height": 850}
# How long a page may lag behind the server: while another page on the same machine starts
# (shader compiles, mesh uploads in software WebGL), a page was measured 5-10 s behind.
PAGE_LAG = 30.0


def chromium_path() -> str | None:
    for candidate in (CHROMIUM, "/usr/lib/chromium/chromium-headless-shell", shutil.which("chromium")):
        if candidate and Path(candidate).exists():
            return candidate
    return None


def wait_until(predicate: Callable[[], bool], timeout: float = PAGE_LAG, interval: float = 0.01) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


class LiveApp:
    """A RobinApp on its own server; counts connected clients."""

    def __init__(self, options: AppOptions | None = None) -> None:
        self.server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        self.clients: set[int] = set()
        self._lock = threading.Lock()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        try:
            self.app = RobinApp(options or AppOptions(port=0), self.server)
        except BaseException:  # a half-built app must not keep its port
            self.server.stop()
            raise

    def _connect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self.clients.add(client.client_id)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self.clients.discard(client.client_id)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.get_port()}/"

    def stop(self) -> None:
        self.app.close()
        self.server.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    path = chromium_path()
    if path is None:
        pytest.skip("no chromium: apt-get install -y --no-install-recommends chromium")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=path, headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="module")
def live_app() -> Iterator[LiveApp]:
    live = LiveApp()
    try:
        yield live
    finally:
        live.stop()


def open_page(  # type: ignore[no-untyped-def]
    browser: object,
    live: LiveApp,
    settle: float = 3.5,
    viewport: dict[str, int] = VIEWPORT,
    timeout: float = PAGE_LAG,
):
    """A new page on the app, connected (icon in the page, client on the server) and settled:
    software WebGL stalls once, ~2-3 s after connecting. `timeout` (s) for the page to connect."""
    before = len(live.clients)
    page = browser.new_page(viewport=viewport)  # type: ignore[attr-defined]
    page.goto(live.url)
    page.wait_for_selector("svg.tabler-icon-cloud-check", timeout=1e3 * timeout)
    assert wait_until(lambda: len(live.clients) > before), "the server never saw the client connect"
    time.sleep(settle)
    return page


def input_id(page, label: str) -> str:  # type: ignore[no-untyped-def]
    """The id a GUI label points at (exact label text; hidden folders are not in the page)."""
    labels = page.locator(f'label:text-is("{label}")')
    # a folder the server just showed takes a moment to reach the page
    assert wait_until(lambda: labels.count() == 1), f"{labels.count()} labels {label!r} in the page"
    return labels.get_attribute("for")


def number_box(page, label: str):  # type: ignore[no-untyped-def]
    """The number input of a slider (next to it) or of a number field."""
    uid = input_id(page, label)
    target = page.locator(f'[id="{uid}"]')
    if target.evaluate("e => e.tagName") == "INPUT":
        return target
    return target.locator("xpath=..").locator("input.mantine-NumberInput-input")


def slider_thumb(page, label: str):  # type: ignore[no-untyped-def]
    return page.locator(f'[id="{input_id(page, label)}"] [role="slider"]')


def set_number(page, label: str, value: float) -> None:  # type: ignore[no-untyped-def]
    box = number_box(page, label)
    box.fill(repr(value))
    box.press("Enter")


def read_number(page, label: str) -> float:  # type: ignore[no-untyped-def]
    return float(number_box(page, label).input_value())


def choose(page, label: str, option: str) -> None:  # type: ignore[no-untyped-def]
    """Pick an option of a dropdown (a Mantine Select)."""
    page.locator(f'[id="{input_id(page, label)}"]').click()
    page.get_by_role("option", name=option, exact=True).click()


def dropdown_value(page, label: str) -> str:  # type: ignore[no-untyped-def]
    return page.locator(f'[id="{input_id(page, label)}"]').input_value()


def canvas_pixels(page):  # type: ignore[no-untyped-def]
    """The 3D canvas as an (H, W, 3) uint8 array."""
    import numpy as np
    from PIL import Image

    png = page.locator("canvas").first.screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def screenshot(out: Path) -> None:
    """The README's screenshot: the app at its start pose, notices closed."""
    from playwright.sync_api import sync_playwright

    live = LiveApp()
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=chromium_path(), headless=True, args=CHROMIUM_ARGS)
            try:
                page = open_page(b, live, settle=4.0)
                for button in page.locator(".mantine-Notification-root button").all():
                    button.click()  # the "software WebGL" notice
                time.sleep(1.5)
                out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(out))
            finally:
                b.close()
    finally:
        live.stop()


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="Take the README's screenshot of the app in headless chromium")
    parser.add_argument(
        "out", type=Path, nargs="?", default=Path(__file__).resolve().parent.parent / "docs" / "screenshot.png"
    )
    screenshot(parser.parse_args().out)
