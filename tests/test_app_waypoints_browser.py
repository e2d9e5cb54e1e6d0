"""The waypoint panel in headless Chromium: record a waypoint, reload the page and still see it,
download it as CSV, and a malformed upload refused with the list unchanged."""

from __future__ import annotations

import re
import time

import pytest
from browser import (
    PAGE_LAG,
    LiveApp,
    browser,  # noqa: F401 (fixture)
    dropdown_value,
    open_page,
    wait_until,
)

from robin_viewer.app import AppOptions
from robin_viewer.waypoints import CSV_COLUMNS, load_session

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    session = tmp_path_factory.mktemp("session") / "session.json"
    app = LiveApp(AppOptions(port=0, session=session))
    try:
        yield app
    finally:
        app.stop()


def _text_box(page, label: str):  # type: ignore[no-untyped-def]
    """A text input by its label (viser's text inputs carry no id for the label's `for`)."""
    row = page.locator("label").filter(has_text=re.compile(f"^{re.escape(label)}$"))
    return row.locator('xpath=ancestor::div[contains(@class, "mantine-Flex-root")][1]//input')


def test_a_recorded_waypoint_survives_a_reload_and_downloads_as_csv(browser, live, tmp_path):  # noqa: F811
    panel = live.app.waypoints
    page = open_page(browser, live)
    try:
        box = _text_box(page, "Waypoint name")
        box.fill("weld start")
        assert wait_until(lambda: panel.name.value == "weld start"), "the name never reached the server"
        page.get_by_role("button", name="Record", exact=True).click()
        assert wait_until(lambda: len(panel.waypoints) == 1)
        assert panel.waypoints[0].name == "weld start"
        assert panel.waypoints[0].q == live.app.controller.state.q
        assert [w.name for w in load_session(panel.session).waypoints] == ["weld start"]  # autosaved

        page.reload()
        page.wait_for_selector("svg.tabler-icon-cloud-check", timeout=1e3 * PAGE_LAG)
        # the list lives on the server: the reloaded page shows it again
        page.locator("td", has_text="weld start").first.wait_for(timeout=1e3 * PAGE_LAG)  # the table row
        assert page.locator("td", has_text="weld start").count() == 1
        assert dropdown_value(page, "Waypoint") == "1: weld start"

        with page.expect_download(timeout=1e3 * PAGE_LAG) as download:
            page.get_by_role("button", name="Export CSV", exact=True).click()
        path = tmp_path / "waypoints.csv"
        download.value.save_as(path)
        assert download.value.suggested_filename == "waypoints.csv"
        lines = path.read_text().splitlines()
        assert lines[0] == ",".join(CSV_COLUMNS) == "name,q1,q2,q3,q4,q5,q6,q7,x,y,z,r3,r5,alpha"
        assert len(lines) == 2 and lines[1].startswith("weld start,")

        # a malformed upload: refused, named, and the list stays as it was
        before = panel.waypoints
        bad = tmp_path / "bad.csv"
        bad.write_text(lines[0] + "\nbroken,1,2,3\n")
        page.locator('input[type="file"]').set_input_files(str(bad))
        page.get_by_text("line 2", exact=False).first.wait_for(timeout=1e3 * PAGE_LAG)
        time.sleep(0.3)
        assert panel.waypoints is before
        assert "4 fields, expected 14" in panel.status.content
    finally:
        page.close()
