"""The app's waypoint panel on a live viser server, driven from Python (no browser): the list and
its autosave, files, moves through the controller, ghost overlays, PNG, weld scans."""

from __future__ import annotations

import io
import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from browser import LiveApp, wait_until

from robin_viewer import Robin
from robin_viewer.app import AppOptions, Mode, RobinApp
from robin_viewer.app.ghosts import MAX_GHOSTS, GhostModel, label_anchor
from robin_viewer.app.waypoint_panel import LOAD_REPLACE, NO_WAYPOINTS, consistent
from robin_viewer.scan import ScanSpec, solve_scan
from robin_viewer.section4 import CASES, q_init
from robin_viewer.urdf import robot_files
from robin_viewer.waypoints import (
    CSV_COLUMNS,
    Waypoint,
    dump_waypoints,
    interpolate,
    load_session,
    parse_waypoints,
    waypoints_from_q,
)


class FakeClient:
    """Stands in for a browser tab: keeps downloads and notifications; renders a fixed image."""

    def __init__(self, image: np.ndarray | None = None) -> None:
        self.downloads: list[tuple[str, bytes]] = []
        self.notes: list[tuple[str, str]] = []
        self.image = image

    def send_file_download(self, name: str, content: bytes, save_immediately: bool = False) -> None:
        self.downloads.append((name, content))

    def add_notification(self, title: str, body: str, **_: object) -> None:
        self.notes.append((title, body))

    def get_render(self, height: int, width: int, **_: object) -> np.ndarray:
        assert self.image is not None
        return self.image[:height, :width]


def make_app(session: Path | None) -> RobinApp:
    return LiveApp(AppOptions(port=0, session=session)).app


def stop_app(app: RobinApp) -> None:
    app.close()
    app.server.stop()


@pytest.fixture
def session(tmp_path: Path) -> Path:
    return tmp_path / "state" / "session.json"


@pytest.fixture
def app(session: Path):
    a = make_app(session)
    yield a
    stop_app(a)


ROBIN = Robin()


def fig_q(label: str) -> np.ndarray:
    """The joints of one of the report's figure 5-7 configurations, solved from Q_init."""
    case = next(c for c in CASES if c.label == label)
    return ROBIN.solve_shape(case.target, q_init()).q


FAR = "Fig. 5: r3 = 0.492 m"  # a configuration well away from the start pose


class Recorder:
    """Every committed state, in commit order."""

    def __init__(self, app: RobinApp) -> None:
        self.states = []
        self._lock = threading.Lock()
        app.controller.subscribe(self._on)

    def _on(self, state) -> None:
        with self._lock:
            self.states.append(state)


# -- the list and its autosave ---------------------------------------------------------------
def test_record_delete_clear_and_every_change_is_autosaved(app: RobinApp, session: Path) -> None:
    panel, robin = app.waypoints, app.robin
    assert panel.waypoints == () and panel.selector.value == NO_WAYPOINTS
    assert not session.exists()  # nothing to save yet

    a = panel.record("A")
    assert a == Waypoint.from_q("A", app.controller.state.q, robin, "shape")
    app.controller.apply_preset("far", fig_q(FAR))
    panel.name.value = "B from the box"
    b = panel.record()  # the name box, then emptied
    assert b.name == "B from the box" and panel.name.value == ""
    assert b.q == app.controller.state.q
    panel.name.value = "   "
    c = panel.record()
    assert c.name == "wp 3"  # an empty name gets a number
    assert [w.name for w in panel.waypoints] == ["A", "B from the box", "wp 3"]
    assert panel.selector.options == ("1: A", "2: B from the box", "3: wp 3")
    assert panel.selected() == 2  # the new one
    assert "B from the box" in panel.table.content and "3 waypoints" in panel.table.content
    assert load_session(session, robin=robin).waypoints == panel.waypoints

    panel.delete(0)
    assert [w.name for w in panel.waypoints] == ["B from the box", "wp 3"]
    assert panel.selected() == 0
    assert load_session(session, robin=robin).waypoints == panel.waypoints

    before = panel.waypoints
    panel.delete(None)  # nothing selected: refused
    panel.delete(7)
    assert panel.waypoints == before

    panel.clear()
    assert panel.waypoints == () and panel.selector.options == (NO_WAYPOINTS,)
    assert load_session(session, robin=robin).waypoints == ()


def test_a_bad_name_is_refused_and_changes_nothing(app: RobinApp) -> None:
    panel = app.waypoints
    panel.record("keep")
    with pytest.raises(ValueError, match="control characters"):
        panel.record("two\nlines")
    assert [w.name for w in panel.waypoints] == ["keep"]


def test_the_recorded_mode_is_the_app_mode(app: RobinApp) -> None:
    panel = app.waypoints
    app.controller.set_mode(Mode.POSE)
    assert panel.record("p").mode == "pose"
    app.controller.set_mode(Mode.JOINTS)
    assert panel.record("j").mode == "shape"  # Joints mode has no target of its own
    w = panel.waypoints[0]
    assert w.pose_target.position == pytest.approx(app.robin.forward(w.q)[:3, 3], abs=1e-15)


def test_the_session_survives_a_restart_of_the_server(session: Path) -> None:
    first = make_app(session)
    try:
        first.waypoints.record("start")
        first.controller.apply_preset("far", fig_q(FAR))
        first.controller.set_mode(Mode.POSE)
        first.waypoints.record("far, in pose mode")
        saved = first.waypoints.waypoints
    finally:
        stop_app(first)
    data = json.loads(session.read_text())
    assert data["pipe_radius"] == 0.36 and data["weld_z"] == 0.5612 and len(data["waypoints"]) == 2

    second = make_app(session)  # a new server on the same session file
    try:
        assert second.waypoints.waypoints == saved  # names, joints, modes, both targets: exactly
        assert second.waypoints.selector.options == ("1: start", "2: far, in pose mode")
        second.waypoints.delete(0)
    finally:
        stop_app(second)
    third = make_app(session)
    try:
        assert third.waypoints.waypoints == saved[1:]
    finally:
        stop_app(third)


def test_autosave_is_atomic_a_failed_write_keeps_the_old_file(app: RobinApp, session: Path, monkeypatch) -> None:
    panel = app.waypoints
    panel.record("A")
    old = session.read_bytes()

    def crash(src, dst):  # the rename of the finished temporary file fails
        raise OSError("disk on fire")

    monkeypatch.setattr("robin_viewer.waypoints.os.replace", crash)
    client = FakeClient()
    panel.record("B", client=client)
    assert session.read_bytes() == old  # never a half-written file
    assert sorted(p.name for p in session.parent.iterdir()) == ["session.json"]  # no temporary left
    assert [w.name for w in panel.waypoints] == ["A", "B"]  # the list itself still changed ...
    assert "autosave" in client.notes[-1][1] and "disk on fire" in client.notes[-1][1]  # ... and the user is told
    monkeypatch.undo()
    panel.record("C")
    assert [w.name for w in load_session(session).waypoints] == ["A", "B", "C"]


def test_a_broken_session_file_is_set_aside_and_the_app_starts_empty(session: Path) -> None:
    session.parent.mkdir(parents=True)
    session.write_text('{"format": "robin-viewer-waypoints", "version": 99}')
    a = make_app(session)
    try:
        panel = a.waypoints
        assert panel.waypoints == ()
        kept = [p for p in session.parent.iterdir() if p.name.startswith("session.json.bad-")]
        assert len(kept) == 1 and '"version": 99' in kept[0].read_text()  # kept for the user
        assert not session.exists()
        assert "could not be read" in panel.status.content and "version" in panel.status.content
        panel.record("new")
        assert [w.name for w in load_session(session).waypoints] == ["new"]
    finally:
        stop_app(a)


def test_without_a_session_path_nothing_is_written(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    a = make_app(None)
    try:
        a.waypoints.record("A")
        assert "not saved" in a.waypoints.table.content
        assert list(tmp_path.iterdir()) == []
    finally:
        stop_app(a)


# -- files -----------------------------------------------------------------------------------
def _recorded(app: RobinApp) -> tuple[Waypoint, ...]:
    app.waypoints.record("start")
    app.controller.apply_preset("far", fig_q(FAR))
    app.waypoints.record("far")
    return app.waypoints.waypoints


def test_export_csv_and_json_as_downloads(app: RobinApp) -> None:
    wps = _recorded(app)
    client = FakeClient()
    app.waypoints.export("csv", client)
    app.waypoints.export("json", client)
    (csv_name, csv_data), (json_name, json_data) = client.downloads
    assert (csv_name, json_name) == ("waypoints.csv", "waypoints.json")
    assert csv_data.decode().splitlines()[0] == ",".join(CSV_COLUMNS)
    assert parse_waypoints(csv_data, "csv").waypoints == tuple(
        Waypoint.from_q(w.name, w.q, app.robin, "shape") for w in wps
    )  # CSV: mode and pose target are rebuilt from q
    loaded = parse_waypoints(json_data, "json")
    assert loaded.waypoints == wps and loaded.pipe_radius == 0.36 and loaded.weld_z == 0.5612


MALFORMED = {
    "missing column": ("w.csv", b"name,q1,q2,q3,q4,q5,q6,q7,x,y,z,r3,r5\nA,0,0,0,0,0,0,0,0,0,0,0,0\n", "line 1"),
    "not a number": ("w.csv", None, "line 3"),
    "NaN": ("w.csv", None, "line 2"),
    "wrong number of fields": ("w.csv", None, "line 2"),
    "unknown version": ("w.json", None, "version"),
    "megabytes of junk": ("w.csv", None, "line 2"),
    "wrong extension": ("w.txt", b"hello", ".txt"),
}


def _malformed(case: str, good_csv: bytes, good_json: bytes) -> tuple[str, bytes, str]:
    name, data, where = MALFORMED[case]
    lines = good_csv.decode().splitlines()
    if case == "not a number":
        fields = lines[2].split(",")
        fields[3] = "abc"
        data = "\n".join([lines[0], lines[1], ",".join(fields)]).encode()
    elif case == "NaN":
        fields = lines[1].split(",")
        fields[4] = "nan"
        data = "\n".join([lines[0], ",".join(fields)]).encode()
    elif case == "wrong number of fields":
        data = "\n".join([lines[0], lines[1] + ",0.5"]).encode()
    elif case == "unknown version":
        data = good_json.replace(b'"version": 1', b'"version": 2')
    elif case == "megabytes of junk":
        data = (lines[0] + "\n" + "junk;" * 400_000).encode()
    return name, data, where


@pytest.mark.parametrize("case", list(MALFORMED))
def test_a_malformed_import_is_refused_naming_the_line_and_the_list_stays_as_it_was(
    app: RobinApp, session: Path, case: str
) -> None:
    wps = _recorded(app)
    good_csv = dump_waypoints(wps, "csv")
    good_json = dump_waypoints(wps, "json")
    saved = session.read_bytes()
    name, data, where = _malformed(case, good_csv, good_json)
    client = FakeClient()
    for load_as in ("Append to the list", LOAD_REPLACE):
        app.waypoints.load_as.value = load_as
        assert app.waypoints.import_file(name, data, client=client) is False
        assert app.waypoints.waypoints is wps  # not a copy: untouched
        assert session.read_bytes() == saved
        title, body = client.notes[-1]
        assert title == "Import refused" and "the list is unchanged" in body and where in body


def test_import_appends_or_replaces_and_reports_joints_that_miss_their_targets(app: RobinApp) -> None:
    wps = _recorded(app)
    other = waypoints_from_q(["x1", "x2"], [fig_q("Fig. 6: r5 = 0.5678 m"), fig_q("Fig. 7: alpha = 45 deg")], app.robin)
    text = dump_waypoints(other, "csv").decode().splitlines()
    fields = text[2].split(",")
    fields[8] = repr(float(fields[8]) + 0.01)  # x of 'x2' no longer what its joints give
    data = "\n".join([text[0], text[1], ",".join(fields)]).encode()

    client = FakeClient()
    assert app.waypoints.import_file("more.csv", data, client=client)
    assert [w.name for w in app.waypoints.waypoints] == ["start", "far", "x1", "x2"]
    title, body = client.notes[-1]
    assert title == "Import: warnings" and "line 3" in body and "'x2'" in body and "x is" in body
    # accepted with its joints (what the robot is sent); its targets recomputed from them
    assert app.waypoints.waypoints[3] == other[1]

    app.waypoints.load_as.value = LOAD_REPLACE
    assert app.waypoints.import_file("exported.json", dump_waypoints(wps, "json"), client=client)
    assert app.waypoints.waypoints == wps
    assert client.notes[-1][0] == "Waypoints" and "replacing" in client.notes[-1][1]


def test_consistent_recomputes_only_the_waypoints_that_miss() -> None:
    robin = ROBIN
    good = Waypoint.from_q("good", q_init(), robin, "pose")
    bad = Waypoint("bad", good.q, "pose", (0.0, 0.0, 0.0, 0.45, 0.45, 0.0), good.pose_target)
    out, fixed = consistent(robin, [good, bad])
    assert fixed == [1] and out[0] is good
    assert out[1] == Waypoint("bad", good.q, "pose", good.shape_target, good.pose_target)


# -- moves -----------------------------------------------------------------------------------
def _on_segment(q_a: np.ndarray, q_b: np.ndarray, q: np.ndarray) -> bool:
    """q is interpolate(q_a, q_b, s) for some s in [0, 1]."""
    d = np.pi - np.mod(np.pi - (q_b - q_a), 2 * np.pi)
    j = int(np.argmax(np.abs(d)))
    dq = np.pi - np.mod(np.pi - (q[j] - q_a[j]), 2 * np.pi)
    s = float(np.clip(dq / d[j], 0.0, 1.0))
    return bool(np.max(np.abs(np.pi - np.mod(np.pi - (interpolate(q_a, q_b, s) - q), 2 * np.pi))) < 1e-12)


def test_go_to_moves_smoothly_through_fk_confirmed_joints_and_ends_exactly_at_the_waypoint(app: RobinApp) -> None:
    panel, robin = app.waypoints, app.robin
    app.controller.apply_preset("far", fig_q(FAR))
    panel.record("far")
    app.controller.apply_preset("start", q_init())
    start = app.joints
    recorder = Recorder(app)
    panel.speed.value = 90.0
    panel.go_to(0)
    assert panel.wait_idle(10.0)
    states = recorder.states
    target = panel.waypoints[0]
    assert states[-1].q == target.q  # exactly, not an interpolation that lands near it
    assert len(states) >= 5  # a move, not a jump
    previous = start
    for state in states:
        q = state.joints
        assert np.all(np.isfinite(q)) and state.status.ok and state.source == "preset"
        # FK-confirmed: the reloaded target is Algorithm 2 of the committed joints
        np.testing.assert_allclose(state.shape_target, robin.shape_coordinates(q), rtol=0, atol=1e-12)
        assert _on_segment(start, target.q_array, q)
        assert np.max(np.abs(np.pi - np.mod(np.pi - (q - previous), 2 * np.pi))) < 0.2  # no big jump
        previous = q
    assert [s.version for s in states] == list(range(states[0].version, states[0].version + len(states)))
    assert "at 'far'" in panel.status.content


def test_play_all_visits_every_waypoint_in_order(app: RobinApp) -> None:
    panel = app.waypoints
    labels = ["Fig. 6: r5 = 0.5678 m", FAR, "Fig. 7: alpha = 45 deg"]
    panel.add(waypoints_from_q(labels, [fig_q(label) for label in labels], app.robin), replace=True)
    recorder = Recorder(app)
    panel.speed.value = 180.0
    panel.play_all()
    assert panel.wait_idle(20.0)
    qs = [s.q for s in recorder.states]
    hits = [qs.index(w.q) for w in panel.waypoints]
    assert hits == sorted(hits) and qs[-1] == panel.waypoints[-1].q
    assert "played 3 waypoints" in panel.status.content


def test_operator_input_during_playback_cancels_it_and_wins(app: RobinApp) -> None:
    panel = app.waypoints
    app.controller.apply_preset("far", fig_q(FAR))
    panel.record("far")
    app.controller.apply_preset("start", q_init())
    recorder = Recorder(app)
    panel.speed.value = 5.0  # slow: seconds to get there
    panel.go_to(0)
    assert wait_until(lambda: len(recorder.states) >= 3, 10.0), "the move never started"
    moving = app.controller.state
    r3 = round(moving.shape_target[3] + 0.005, 4)
    assert app.controller.request_shape(origin="gui", r3=r3)
    assert panel.wait_idle(5.0)
    final = app.controller.state
    assert final.source == "shape" and final.status.ok and final.shape_target[3] == r3
    assert final.q != panel.waypoints[0].q
    assert "another input" in panel.status.content
    version = final.version
    time.sleep(0.3)
    assert app.controller.state.version == version  # nothing moved after the operator


def test_stop_button_stops_and_a_new_go_to_replaces_a_running_one(app: RobinApp) -> None:
    panel = app.waypoints
    app.controller.apply_preset("far", fig_q(FAR))
    panel.record("far")
    app.controller.apply_preset("start", q_init())
    panel.record("start")
    panel.speed.value = 5.0
    panel.go_to(0)
    time.sleep(0.2)
    panel.stop()
    assert not panel.playing and "stopped" in panel.status.content
    stopped = app.controller.state.q
    assert stopped != panel.waypoints[0].q and stopped != panel.waypoints[1].q
    panel.speed.value = 180.0
    panel.go_to(0)
    panel.go_to(1)  # replaces the first
    assert panel.wait_idle(10.0)
    assert app.controller.state.q == panel.waypoints[1].q


def test_controller_go_to_refuses_bad_joints_and_changes_nothing(app: RobinApp) -> None:
    c = app.controller
    before = c.state
    with pytest.raises(ValueError, match="7 finite"):
        c.go_to([0.0, np.nan, 0, 0, 0, 0, 0], "x")
    assert c.go_to(q_init(), "x", if_version=before.version - 1) is None  # stale: another commit came first
    assert c.state is before
    version = c.go_to(fig_q(FAR), "there", if_version=before.version)
    assert version == before.version + 1 and c.state.status.text == "there"


# -- overlays --------------------------------------------------------------------------------
def test_ghost_meshes_are_the_robot_posed_by_yourdfpy(app: RobinApp) -> None:
    """The ghost's vertices at q are the URDF's visual meshes posed by yourdfpy's own FK at q."""
    model = GhostModel(app.robin)
    urdf = yourdfpy.URDF.load(str(robot_files(app.robin)))
    q = fig_q("Fig. 7: alpha = 135 deg")
    urdf.update_cfg({f"q{i + 1}": v for i, v in enumerate(q)})
    expected = []
    for name, mesh in urdf.scene.geometry.items():
        if urdf.scene.graph.transforms.parents.get(name) == "base":
            continue  # the ring does not move with q
        t = urdf.scene.graph.get(name)[0]
        expected.append(np.asarray(mesh.vertices) @ t[:3, :3].T + t[:3, 3])
    got = model.vertices(app.robin.frames(q))
    want = np.concatenate(expected)
    # the same point sets (STL stores float32, and loading it merges duplicate vertices)
    d = np.linalg.norm(got[:, None, :] - want[None, :, :], axis=2)
    assert d.min(axis=1).max() < 1e-6 and d.min(axis=0).max() < 1e-6
    assert abs(len(got) - len(want)) <= 2


def test_figure_overlays_are_the_report_configurations_solved_from_q_init(app: RobinApp) -> None:
    panel = app.waypoints
    for figure in (5, 6, 7):
        panel.overlay_figure(figure)
        shown = panel.ghosts.shown
        cases = [c for c in CASES if c.figure == figure]
        assert [f"Fig. {figure}: {g.label}" for g in shown] == [c.label for c in cases]
        for g, c in zip(shown, cases):
            np.testing.assert_allclose(app.robin.shape_coordinates(g.q), c.target, rtol=0, atol=1e-9)
        assert f"Fig. {figure}: 3 ghost(s)" in panel.overlay_text.content
    panel.clear_overlay()
    assert panel.ghosts.shown == () and panel.overlay_text.content == ""
    with pytest.raises(ValueError, match="5, 6 and 7"):
        panel.figure_ghosts(4)


def test_waypoint_ghosts(app: RobinApp) -> None:
    panel = app.waypoints
    panel.add_ghost(None)  # nothing picked
    assert panel.ghosts.shown == ()
    qs = [interpolate(q_init(), fig_q(FAR), s) for s in np.linspace(0, 1, 20)]
    panel.add(waypoints_from_q([f"p{i}" for i in range(20)], qs, app.robin), replace=True)
    panel.add_ghost(3)
    panel.add_ghost(5)
    panel.add_ghost(3)  # already shown: not twice
    assert [g.label for g in panel.ghosts.shown] == ["6: p5", "4: p3"]
    panel.ghost_all()
    labels = [g.label for g in panel.ghosts.shown]
    assert len(labels) == MAX_GHOSTS and labels[0] == "1: p0" and labels[-1] == "20: p19"


def test_labels_go_where_the_ghosts_differ() -> None:
    base = np.zeros((8, 3))
    moved = base.copy()
    moved[5] = (0.1, 0.0, 0.0)  # only O5 differs
    assert label_anchor([base, moved]) == 5
    moved[3] = (0.2, 0.0, 0.0)
    assert label_anchor([base, moved]) == 3


def test_save_png_downloads_the_rendered_view(app: RobinApp) -> None:
    from PIL import Image

    image = np.zeros((800, 1280, 3), dtype=np.uint8)
    image[:, :640] = (10, 200, 30)
    client = FakeClient(image)
    data = app.waypoints.save_png(client)
    assert client.downloads == [("robin.png", data)]
    decoded = np.asarray(Image.open(io.BytesIO(data)))
    np.testing.assert_array_equal(decoded, image)
    assert app.waypoints.save_png(None) is None  # no tab to render


# -- weld scan -------------------------------------------------------------------------------
def test_scan_from_the_gui_loads_its_points_as_waypoints(app: RobinApp) -> None:
    panel = app.waypoints
    panel.record("before")
    panel.scan_from.value, panel.scan_to.value, panel.scan_step.value = -5.0, 5.0, 1.0
    spec = panel.scan_spec()
    assert spec == ScanSpec(-5.0, 5.0, 1.0, pipe_radius=0.36, weld_z=0.5612)
    thread = panel.start_scan()
    assert thread is not None and panel.wait_idle(30.0)
    expected = solve_scan(app.robin, spec).waypoints(app.robin)
    assert len(expected) == 11
    assert panel.waypoints == (panel.waypoints[0], *expected)  # appended (the default)
    assert "11 points, 11 solved" in panel.scan_text.content and "appended" in panel.scan_text.content
    assert panel.progress.value == 100.0 and not panel.progress.visible and not panel.scan_button.disabled
    assert panel.plot is not None and len(panel._path_nodes) == 2

    panel.load_as.value = LOAD_REPLACE
    panel.raster_width.value, panel.index_step.value = 0.01, 0.005  # 3 rows of 11
    panel.start_scan()
    assert panel.wait_idle(30.0)
    assert len(panel.waypoints) == 33 and panel.waypoints[0].name.startswith("scan 0000")


def test_scan_problems_are_shown_with_their_angles(app: RobinApp) -> None:
    panel = app.waypoints
    panel.scan_r3.value = 0.45
    panel.scan_r5.value = 0.75  # beyond r3 + L3: unreachable
    panel.scan_from.value, panel.scan_to.value, panel.scan_step.value = 0.0, 2.0, 1.0
    client = FakeClient()
    panel.start_scan(client=client)
    assert panel.wait_idle(30.0)
    assert panel.waypoints == ()  # nothing solved, nothing loaded
    assert "unreachable" in panel.scan_text.content and "0 .. 2 deg" in panel.scan_text.content
    assert client.notes[-1][0] == "Weld scan" and "0 of 3 points solved" in client.notes[-1][1]


def test_bad_scan_parameters_are_refused_before_solving(app: RobinApp) -> None:
    panel = app.waypoints
    panel.record("keep")
    panel.scan_step.value = 0.0
    client = FakeClient()
    assert panel.start_scan(client=client) is None
    assert "step must be positive" in client.notes[-1][1]
    assert [w.name for w in panel.waypoints] == ["keep"]


def test_close_stops_a_running_scan(session: Path) -> None:
    a = make_app(session)
    panel = a.waypoints
    panel.scan_from.value, panel.scan_to.value, panel.scan_step.value = -180.0, 180.0, 0.01  # 36001 points
    panel.start_scan()
    stop_app(a)
    assert not panel._scan.is_alive()
    assert panel.waypoints == ()
    assert math.isfinite(panel.progress.value)


def test_a_session_path_that_cannot_be_opened_is_left_alone(tmp_path: Path) -> None:
    folder = tmp_path / "session.json"
    folder.mkdir()  # a folder where the file should be: not renamed, not overwritten
    (folder / "mine.txt").write_text("keep")
    a = make_app(folder)
    try:
        panel = a.waypoints
        assert panel.waypoints == () and panel.session is None
        assert "autosave off" in panel.status.content
        panel.record("A")
        assert sorted(p.name for p in tmp_path.iterdir()) == ["session.json"]
        assert [p.name for p in folder.iterdir()] == ["mine.txt"]
    finally:
        stop_app(a)
