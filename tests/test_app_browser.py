"""End to end: the app in headless Chromium, driven like an operator would (Playwright)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from browser import (
    PAGE_LAG,
    browser,  # noqa: F401 (fixture)
    canvas_pixels,
    choose,
    dropdown_value,
    live_app,  # noqa: F401 (fixture)
    open_page,
    read_number,
    set_number,
    wait_until,
)

from robin_viewer.app import Mode
from robin_viewer.app.controls import branch_option, parse_branch
from robin_viewer.pose import BRANCHES

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def page(browser, live_app):  # noqa: F811
    p = open_page(browser, live_app)
    yield p
    p.close()


def _to_mode(page, live_app, mode: Mode) -> None:  # noqa: F811
    if live_app.app.controller.state.mode != mode:
        choose(page, "Mode", mode.value)
        assert wait_until(lambda: live_app.app.controller.state.mode == mode)


def _wait_version(live_app, version: int) -> None:  # noqa: F811
    assert live_app.app.wait_for_version(version + 1, PAGE_LAG), "the server did not move"
    assert live_app.app.settle()


def test_r3_from_the_browser_runs_solve_shape_from_the_previous_joints(page, live_app):  # noqa: F811
    app = live_app.app
    _to_mode(page, live_app, Mode.SHAPE)
    before = app.controller.state
    r3 = round(before.shape_target[3] + 0.02, 3)
    set_number(page, "r3", r3)
    _wait_version(live_app, before.version)
    after = app.controller.state
    assert after.status.ok, after.status.text
    target = list(before.shape_target)
    target[3] = r3
    expected = app.robin.solve_shape(target, before.q).q
    np.testing.assert_allclose(after.joints, expected, rtol=0, atol=1e-12)
    assert np.max(np.abs(after.joints - before.joints)) > 1e-3  # it did move
    # the page's read-only readouts follow the server (2 decimals of a degree)
    assert wait_until(lambda: abs(read_number(page, "q3") - math.degrees(after.q[2])) < 0.006)


def test_unreachable_r5_holds_the_pose_and_says_why(page, live_app):  # noqa: F811
    app = live_app.app
    _to_mode(page, live_app, Mode.SHAPE)
    before = app.controller.state
    set_number(page, "r5", 0.79)  # beyond r3 + L3 for r3 < 0.49
    _wait_version(live_app, before.version)
    state = app.controller.state
    assert not state.status.ok and state.status.coordinate == "r5"
    assert state.q == before.q
    assert wait_until(lambda: "r5" in page.get_by_text("holding the last valid pose").first.inner_text())
    set_number(page, "r5", round(before.shape_target[4], 3))  # and back
    _wait_version(live_app, state.version)
    assert app.controller.state.status.ok


def test_pose_mode_preselects_the_branch_and_another_branch_moves_there(page, live_app):  # noqa: F811
    app = live_app.app
    _to_mode(page, live_app, Mode.SHAPE)
    q_shape = app.controller.state.q
    _to_mode(page, live_app, Mode.POSE)
    state = app.controller.state
    assert state.q == q_shape  # the switch did not move the robot
    assert wait_until(lambda: parse_branch(dropdown_value(page, "Branch")) == state.pose_target.branch)
    other = next(b for b in BRANCHES if b != state.pose_target.branch and b in state.reachable)
    choose(page, "Branch", branch_option(other, True))
    _wait_version(live_app, state.version)
    after = app.controller.state
    pose = state.pose_target
    expected = app.robin.solve_pose(pose.position, pose.euler_xyz, pose.q1, q_ref=state.q)[other]
    assert after.pose_target.branch == other and after.status.ok
    np.testing.assert_allclose(after.joints, expected, rtol=0, atol=1e-12)
    _to_mode(page, live_app, Mode.SHAPE)
    assert app.controller.state.q == after.q


def test_the_3d_canvas_shows_the_scene_and_follows_the_robot(page, live_app):  # noqa: F811
    app = live_app.app
    _to_mode(page, live_app, Mode.SHAPE)
    first = canvas_pixels(page).astype(float)
    assert first.std() > 10.0, "the 3D canvas is blank"
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 200  # shaded meshes, not a flat fill
    before = app.controller.state
    set_number(page, "r3", 0.48 if before.shape_target[3] < 0.46 else 0.42)
    _wait_version(live_app, before.version)

    def moved() -> bool:  # software WebGL draws a few frames a second, fewer on a busy machine
        second = canvas_pixels(page).astype(float)
        return bool(np.mean(np.any(np.abs(second - first) > 30, axis=2)) > 0.002)

    assert wait_until(moved, interval=0.5), "the robot did not move on screen"


def test_two_pages_show_the_same_robot(browser, page, live_app):  # noqa: F811
    app = live_app.app
    _to_mode(page, live_app, Mode.SHAPE)
    other = open_page(browser, live_app)
    try:
        before = app.controller.state
        r3 = 0.43 if abs(before.shape_target[3] - 0.43) > 0.005 else 0.45
        set_number(page, "r3", r3)
        _wait_version(live_app, before.version)
        q = app.controller.state.q
        for p in (page, other):
            assert wait_until(lambda p=p: abs(read_number(p, "r3") - r3) < 1e-9)
            assert wait_until(
                lambda p=p: all(abs(read_number(p, f"q{i + 1}") - math.degrees(q[i])) < 0.006 for i in range(7))
            )
        # and a change from the second page shows on the first
        choose(other, "Mode", Mode.POSE.value)
        assert wait_until(lambda: app.controller.state.mode == Mode.POSE)
        assert wait_until(lambda: dropdown_value(page, "Mode") == Mode.POSE.value)
        assert app.controller.state.q == q
    finally:
        other.close()
