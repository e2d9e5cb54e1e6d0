"""The app's GUI and scene on a live viser server, driven from Python (no browser).

Setting `handle.value` from Python runs its on_update in this thread, as a browser event
would on viser's thread pool, so these tests follow the whole path
GUI value -> target -> solver -> joints -> scene.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from browser import LiveApp

from robin_viewer.app import AppOptions, RobinApp
from robin_viewer.app.controls import PRESET_NONE, PRESET_START, branch_option
from robin_viewer.section4 import CASES, q_init
from robin_viewer.shape import SHAPE_NAMES
from robin_viewer.urdf import committed_urdf_path

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def app():
    live = LiveApp()
    yield live.app
    live.stop()


def _shape(app: RobinApp, name: str):
    return next(i.handle for i in app.controls.shape_inputs if i.key == name)


def _scene_quaternions(app: RobinApp) -> np.ndarray:
    return np.array([j.frame.wxyz for j in app.scene.robot._joints or []])


def test_labels_and_units(app: RobinApp) -> None:
    c = app.controls
    assert [i.handle.label for i in c.shape_inputs] == list(SHAPE_NAMES)
    assert [h.label for h in c.readouts] == [f"q{i}" for i in range(1, 8)] and all(h.disabled for h in c.readouts)
    assert [i.handle.label for i in c.joint_inputs] == [f"q{i}" for i in range(1, 8)]
    assert c.mode.label == "Mode" and c.mode.options == ("Shape", "Full pose", "Joints")
    assert c.preset.options == (PRESET_NONE, PRESET_START, *(case.label for case in CASES))
    r3, alpha = _shape(app, "r3"), _shape(app, "alpha")
    assert (r3.min, r3.max, r3.step) == (0.4, 0.5, 0.001)  # [L1, sqrt(L1^2 + L2^2)], 1 mm
    assert alpha.step == 0.1 and alpha.value == pytest.approx(math.degrees(app.controller.state.shape_target[5]))
    # the read-only readouts show the start pose in degrees
    assert [h.value for h in c.readouts] == [round(math.degrees(v), 2) for v in q_init()]
    labels = [i.handle.label for i in (*c.shape_inputs, *c.pose_inputs)] + [
        c.branch.label,
        c.mode.label,
        c.preset.label,
    ]
    assert len(labels) == len(set(labels))


def test_a_slider_change_is_one_solve_from_the_previous_joints(app: RobinApp) -> None:
    before = app.controller.state
    solves = app.controller.solves
    quats = _scene_quaternions(app)
    _shape(app, "r3").value = 0.45
    state = app.controller.state
    target = list(before.shape_target)
    target[3] = 0.45
    np.testing.assert_array_equal(state.joints, app.robin.solve_shape(target, before.q).q)
    assert app.controller.solves == solves + 1  # the write-back of readouts triggered nothing
    assert app.settle()  # the readouts are refreshed off the solve path
    assert [h.value for h in app.controls.readouts] == [round(math.degrees(v), 2) for v in state.q]
    # the scene drew this state, and its joint frames turned
    assert app.commits.version == state.version
    assert not np.allclose(_scene_quaternions(app), quats)
    assert "iterations" in app.controls.status.content


def test_mode_switches_write_the_new_controls_and_do_not_move(app: RobinApp) -> None:
    c = app.controls
    _shape(app, "r5").value = 0.45
    q0 = app.controller.state.q
    solves = app.controller.solves
    for mode in ("Full pose", "Joints", "Shape", "Joints", "Full pose", "Shape", "Full pose"):
        c.mode.value = mode
        state = app.controller.state
        assert state.mode.value == mode and state.q == q0
        assert c.shape_folder.visible == (mode == "Shape") and c.pose_folder.visible == (mode == "Full pose")
        assert c.joint_folder.visible == (mode == "Joints") and c.readout_folder.visible == (mode != "Joints")
    assert app.controller.solves == solves  # loading the controls solved nothing
    pose = app.controller.state.pose_target
    values = [i.handle.value for i in c.pose_inputs]
    np.testing.assert_allclose(values[:3], pose.position, atol=1e-12)
    np.testing.assert_allclose(values[3:], np.degrees([*pose.euler_xyz, pose.q1]), atol=1e-9)
    assert c.branch.value == branch_option(pose.branch, True)


def test_branch_dropdown_moves_to_that_branch(app: RobinApp) -> None:
    c = app.controls
    c.mode.value = "Full pose"
    state = app.controller.state
    pose = state.pose_target
    other = (2, 2, 1) if pose.branch != (2, 2, 1) else (1, 1, 1)
    c.branch.value = branch_option(other, True)
    after = app.controller.state
    np.testing.assert_array_equal(
        after.joints, app.robin.solve_pose(pose.position, pose.euler_xyz, pose.q1, q_ref=state.q)[other]
    )
    assert c.branch.value == branch_option(other, True)


def test_the_gizmo_drags_the_target_and_the_sliders_follow(app: RobinApp) -> None:
    c = app.controls
    start = app.controller.state
    new = np.array(start.shape_target[:3]) + (0.0, 0.01, 0.02)
    c.gizmo.position = new  # what a drag does to the handle; viser then runs on_update
    c._on_gizmo(None)  # type: ignore[arg-type]
    state = app.controller.state
    assert state.status.ok and state.changed_by == {"x": "gizmo", "y": "gizmo", "z": "gizmo"}
    np.testing.assert_allclose(app.robin.forward(state.q)[:3, 3], new, atol=1e-9)
    assert [_shape(app, n).value for n in ("x", "y", "z")] == pytest.approx(new.tolist(), abs=1e-12)
    # a slider moves the gizmo, which fires nothing back
    solves = app.controller.solves
    _shape(app, "z").value = 0.55
    assert app.controller.solves == solves + 1
    assert c.gizmo.position[2] == pytest.approx(0.55)


def test_pose_mode_gizmo_turns_the_target(app: RobinApp) -> None:
    import viser.transforms as vtf

    c = app.controls
    c.mode.value = "Full pose"
    before = app.controller.state
    turn = vtf.SO3(np.asarray(c.gizmo.wxyz)) @ vtf.SO3.from_x_radians(0.05)
    c.gizmo.wxyz = turn.wxyz
    c._on_gizmo(None)  # type: ignore[arg-type]
    state = app.controller.state
    assert state.status.ok and state.q != before.q
    np.testing.assert_allclose(app.robin.forward(state.q)[:3, :3], turn.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(app.robin.forward(state.q)[:3, 3], before.pose_target.position, atol=1e-9)


def test_presets_solve_from_q_init_and_reset_the_dropdown(app: RobinApp) -> None:
    c = app.controls
    _shape(app, "r3").value = 0.47
    case = CASES[1]
    c.preset.value = case.label
    assert app.controller.state.q == tuple(app.robin.solve_shape(case.target, q_init()).q)
    assert c.preset.value == PRESET_NONE
    assert _shape(app, "r3").value == pytest.approx(case.target[3], abs=1e-9)  # the sliders show the preset
    c.preset.value = PRESET_START
    assert app.controller.state.q == tuple(q_init())


def test_an_unreachable_slider_value_holds_the_pose_and_the_scene(app: RobinApp) -> None:
    before = app.controller.state
    quats = _scene_quaternions(app)
    _shape(app, "r5").value = 0.79
    state = app.controller.state
    assert state.q == before.q and not state.status.ok and state.status.coordinate == "r5"
    assert app.settle()
    assert "r5" in app.controls.status.content and "holding the last valid pose" in app.controls.status.content
    np.testing.assert_array_equal(_scene_quaternions(app), quats)
    assert app.scene.target.color == (230, 40, 40)
    _shape(app, "r5").value = 0.43  # moved back: the robot follows again
    assert app.controller.state.status.ok and app.scene.target.color == (40, 200, 90)
    assert np.all(np.isfinite(_scene_quaternions(app)))


def test_a_link_in_the_pipe_is_shown_in_the_warning_colour(app: RobinApp) -> None:
    app.controls.mode.value = "Joints"
    assert not any(h.visible for h in app.scene.warnings.values())
    for name, deg in (("q1", 0.0), ("q2", 0.0), ("q3", 90.0), ("q4", 90.0), ("q5", 0.0), ("q6", 0.0)):
        next(i.handle for i in app.controls.joint_inputs if i.key == name).value = deg
    assert set(app.clearance.inside) == {"link5", "link7"}
    assert {k for k, h in app.scene.warnings.items() if h.visible} == {"link5", "link7"}
    assert app.settle()
    assert "inside the pipe" in app.controls.clearance.content
    app.controls.preset.value = PRESET_START
    assert not any(h.visible for h in app.scene.warnings.values())


def test_frames_toggle(app: RobinApp) -> None:
    app.controls.show_frames.value = True
    frames = app.robin.frames(app.controller.state.q)
    assert all(h.visible for h in app.scene.frames)
    np.testing.assert_allclose([h.position for h in app.scene.frames], frames[:, :3, 3], atol=1e-9)
    app.controls.show_frames.value = False
    assert not any(h.visible for h in app.scene.frames)


def test_other_lengths_regenerate_the_urdf_and_load_every_mesh() -> None:
    live = LiveApp(AppOptions(port=0, lengths=(0.45, 0.3, 0.25, 0.3), pipe_radius=0.4))
    try:
        a = live.app
        assert a.urdf_path != committed_urdf_path() and a.scene.robot.missing_meshes == []
        assert a.controls.shape_inputs[3].handle.max == pytest.approx(math.hypot(0.45, 0.3), abs=1e-3)
    finally:
        live.stop()


def test_bad_options_are_refused() -> None:
    for bad in ({"pipe_radius": -1.0}, {"pipe_radius": float("nan")}, {"weld_z": float("inf")}, {"port": 70000}):
        with pytest.raises(ValueError):
            AppOptions(**bad)
    with pytest.raises(ValueError):
        RobinApp(AppOptions(port=0, lengths=(0.4, -0.3, 0.3, 0.3)), None)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "kill"])
def test_the_command_serves_the_page_until_stopped(stop: int) -> None:
    port = _free_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "robin_viewer.cli", "--port", str(port)],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        url = None
        end = time.monotonic() + 60
        while url is None and time.monotonic() < end:
            line = proc.stdout.readline()
            if line.startswith("robin-viewer: open "):
                url = line.split()[2]
        assert url == f"http://127.0.0.1:{port}/"
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        proc.send_signal(stop)
        assert proc.wait(timeout=20) == 0
        assert "Server stopped" in proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
