"""Waypoint files (CSV, JSON), their checks, the session file and joint interpolation."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robin_viewer import Robin
from robin_viewer import waypoints as wp
from robin_viewer.pose import branch_of
from robin_viewer.section4 import q_init
from robin_viewer.shape import shape_coordinates_batch
from robin_viewer.waypoints import (
    CSV_COLUMNS,
    MAX_FILE_BYTES,
    PoseTarget,
    Waypoint,
    WaypointFileError,
    ease,
    interpolate,
    load_session,
    load_waypoints,
    parse_waypoints,
    save_session,
    save_waypoints,
    set_aside,
    travel_time,
    waypoints_from_q,
)

ROBIN = Robin()
HEADER = "name,q1,q2,q3,q4,q5,q6,q7,x,y,z,r3,r5,alpha"


def random_q(n: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-math.pi, math.pi, (n, 7))


def sample_waypoints(robin: Robin = ROBIN) -> list[Waypoint]:
    names = ["start", 'comma, "quoted"', "unicode é ü", "pose one", "q7 set"]
    q = np.vstack([q_init(), random_q(4)])
    out = waypoints_from_q(names, q, robin)
    out[3] = Waypoint.from_q("pose one", q[3], robin, mode="pose")
    return out


def write_text(path: Path, text: str) -> Path:
    path.write_bytes(text.encode("utf-8"))
    return path


def good_csv(tmp_path: Path, n: int = 3) -> tuple[Path, list[str]]:
    path = tmp_path / "good.csv"
    save_waypoints(path, waypoints_from_q([f"w{i}" for i in range(n)], random_q(n), ROBIN))
    return path, path.read_text().splitlines()


# -- round trips ----------------------------------------------------------------------------
def test_csv_header_is_exactly_the_specified_one(tmp_path):
    path = tmp_path / "w.csv"
    save_waypoints(path, sample_waypoints())
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER == ",".join(CSV_COLUMNS)
    assert len(lines) == 6


def test_csv_round_trip_keeps_names_and_exact_values(tmp_path):
    original = sample_waypoints()
    path = tmp_path / "w.csv"
    save_waypoints(path, original)
    loaded = load_waypoints(path)
    assert loaded.format == "csv" and loaded.warnings == ()
    assert [w.name for w in loaded.waypoints] == [w.name for w in original]
    for a, b in zip(loaded.waypoints, original):
        assert a.q == b.q and a.shape_target == b.shape_target  # repr floats: bit for bit
        assert a.pose_target == b.pose_target  # rebuilt from q
    # CSV is the controller's format: the mode is not in it
    assert {w.mode for w in loaded.waypoints} == {"shape"}


def test_json_round_trip_is_lossless_and_carries_metadata(tmp_path):
    robin = Robin(lengths=(0.45, 0.3, 0.25, 0.3))
    original = sample_waypoints(robin)
    path = tmp_path / "w.json"
    save_waypoints(path, original, robin=robin, pipe_radius=0.36, weld_z=0.5612)
    loaded = load_waypoints(path)  # checked with the file's own lengths
    assert loaded.waypoints == tuple(original)
    assert loaded.warnings == ()
    assert (loaded.lengths, loaded.pipe_radius, loaded.weld_z) == ((0.45, 0.3, 0.25, 0.3), 0.36, 0.5612)
    meta = json.loads(path.read_text())
    assert meta["version"] == wp.FORMAT_VERSION and meta["units"] == {"length": "m", "angle": "rad"}
    assert [row["mode"] for row in meta["waypoints"]] == [w.mode for w in original]


NAMES = st.text(st.characters(blacklist_categories=("Cc", "Cs")), min_size=1, max_size=30).filter(str.strip)
ANGLES = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(names=st.lists(NAMES, min_size=1, max_size=4), data=st.data())
def test_round_trip_property(tmp_path_factory, names, data):
    """Any printable names (commas, quotes, unicode) and any angles come back bit for bit."""
    q = np.array([data.draw(st.lists(ANGLES, min_size=7, max_size=7)) for _ in names])
    original = waypoints_from_q(names, q, ROBIN, mode=data.draw(st.sampled_from(wp.MODES)))
    folder = tmp_path_factory.mktemp("rt")
    for name in ("w.csv", "w.json"):
        save_waypoints(folder / name, original)
        loaded = load_waypoints(folder / name, strict=True)
        assert [(w.name, w.q, w.shape_target) for w in loaded.waypoints] == [
            (w.name, w.q, w.shape_target) for w in original
        ]
    assert load_waypoints(folder / "w.json").waypoints == tuple(original)


def test_json_without_pipe_metadata_writes_null(tmp_path):
    path = tmp_path / "w.json"
    save_waypoints(path, sample_waypoints()[:1])
    loaded = load_waypoints(path)
    assert loaded.pipe_radius is None and loaded.weld_z is None and len(loaded.waypoints) == 1


def test_empty_lists_round_trip(tmp_path):
    for name in ("e.csv", "e.json"):
        save_waypoints(tmp_path / name, [])
        assert load_waypoints(tmp_path / name).waypoints == ()


def test_waypoint_from_q_targets_match_the_kinematics():
    q = random_q(1, seed=7)[0]
    w = Waypoint.from_q("a", q, ROBIN, mode="pose")
    np.testing.assert_allclose(w.shape_target, ROBIN.shape_coordinates(q), atol=1e-12)
    t = ROBIN.forward(q)
    np.testing.assert_allclose(w.pose_target.position, t[:3, 3], atol=1e-12)
    assert w.pose_target.q1 == q[0] and w.pose_target.branch == branch_of(q)
    assert w.mode == "pose" and w.q == tuple(q)


def test_shape_coordinates_batch_matches_algorithm_2():
    q = random_q(50, seed=3)
    batch = shape_coordinates_batch(ROBIN, q)
    for qi, row in zip(q, batch):
        expected = ROBIN.shape_coordinates(qi)
        assert np.max(np.abs(row - expected)) < 1e-12


def test_branch_of_gives_report_signs():
    q = np.zeros(7)
    q[2], q[3], q[5] = 0.1, 0.2, 0.3
    assert branch_of(q) == (1, 1, 1)
    q[2], q[3], q[5] = math.pi - 0.1, -0.2, 0.3
    assert branch_of(q) == (2, 2, 1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"name": ""}, "empty"),
        ({"name": "two\nlines"}, "control"),
        ({"name": "x" * 201}, "at most"),
        ({"q": (0.0,) * 6}, "7 numbers"),
        ({"q": (0.0,) * 6 + (math.nan,)}, "non-finite"),
        ({"mode": "joint"}, "mode"),
        ({"shape_target": (0.0,) * 5}, "6 numbers"),
    ],
)
def test_waypoint_rejects_bad_fields(kwargs, match):
    w = Waypoint.from_q("ok", q_init(), ROBIN)
    fields = {"name": w.name, "q": w.q, "mode": w.mode, "shape_target": w.shape_target, "pose_target": w.pose_target}
    fields.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Waypoint(**fields)


def test_pose_target_rejects_bad_branch():
    with pytest.raises(ValueError, match="branch"):
        PoseTarget((0, 0, 0), (0, 0, 0), 0.0, (1, 3, 1))


# -- saving --------------------------------------------------------------------------------
def test_save_refuses_a_waypoint_whose_joints_miss_its_target_and_keeps_the_old_file(tmp_path):
    path = tmp_path / "w.csv"
    save_waypoints(path, sample_waypoints())
    before = path.read_bytes()
    w = sample_waypoints()[0]
    bad = Waypoint(w.name, w.q, w.mode, (w.shape_target[0] + 1e-3, *w.shape_target[1:]), w.pose_target)
    with pytest.raises(ValueError, match=r"'start'.*x is .*off by 0.001"):
        save_waypoints(path, [*sample_waypoints(), bad])
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.csv"]  # no temporary file left


def test_save_refuses_unknown_extension(tmp_path):
    with pytest.raises(ValueError, match=r"\.csv or \.json"):
        save_waypoints(tmp_path / "w.txt", sample_waypoints())
    assert not (tmp_path / "w.txt").exists()


def test_interrupted_write_leaves_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "w.json"
    save_waypoints(path, sample_waypoints())
    before = path.read_bytes()

    def crash(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        save_waypoints(path, sample_waypoints()[:2])
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.json"]


# -- malformed files -------------------------------------------------------------------------
def csv_error(tmp_path: Path, text: str) -> WaypointFileError:
    with pytest.raises(WaypointFileError) as info:
        load_waypoints(write_text(tmp_path / "bad.csv", text))
    assert isinstance(info.value, ValueError)
    return info.value


def test_csv_missing_column_is_named(tmp_path):
    _, lines = good_csv(tmp_path)
    header = lines[0].replace(",q5", "")
    rows = [",".join(f for k, f in enumerate(r.split(",")) if k != 5) for r in lines[1:]]
    err = csv_error(tmp_path, "\n".join([header, *rows]) + "\n")
    assert err.line == 1 and "missing column(s) q5" in str(err)


def test_csv_unknown_and_reordered_columns(tmp_path):
    _, lines = good_csv(tmp_path)
    err = csv_error(tmp_path, "\n".join([lines[0] + ",extra", *(r + ",1" for r in lines[1:])]))
    assert err.line == 1 and "unknown column" in str(err)
    err = csv_error(tmp_path, "\n".join([lines[0].replace("q1,q2", "q2,q1"), *lines[1:]]))
    assert err.line == 1 and "out of order" in str(err)


@pytest.mark.parametrize(
    "value, problem",
    [
        ("abc", "'abc' is not a number"),
        ("", "'' is not a number"),
        ("nan", "not a finite number"),
        ("-inf", "not a finite number"),
    ],
)
def test_csv_bad_number_names_line_and_column(tmp_path, value, problem):
    _, lines = good_csv(tmp_path)
    fields = lines[2].split(",")
    fields[3] = value  # q3
    lines[2] = ",".join(fields)
    err = csv_error(tmp_path, "\n".join(lines) + "\n")
    assert err.line == 3 and "column q3" in str(err) and problem in str(err)


@pytest.mark.parametrize("change", ["drop", "add"])
def test_csv_wrong_number_of_fields(tmp_path, change):
    _, lines = good_csv(tmp_path)
    lines[3] = lines[3].rsplit(",", 1)[0] if change == "drop" else lines[3] + ",0.0"
    err = csv_error(tmp_path, "\n".join(lines) + "\n")
    assert err.line == 4 and ("13 fields" if change == "drop" else "15 fields") in str(err)


def test_csv_empty_file_and_header_only(tmp_path):
    err = csv_error(tmp_path, "")
    assert err.line == 1 and "empty file" in str(err)
    assert load_waypoints(write_text(tmp_path / "h.csv", HEADER + "\n")).waypoints == ()


def test_csv_blank_lines_and_crlf_are_accepted(tmp_path):
    path, lines = good_csv(tmp_path)
    text = "\r\n".join([lines[0], lines[1], "", lines[2], lines[3]]) + "\r\n\r\n"
    loaded = load_waypoints(write_text(tmp_path / "crlf.csv", text))
    assert loaded.waypoints == load_waypoints(path).waypoints


def test_csv_bad_quoting_and_name(tmp_path):
    _, lines = good_csv(tmp_path)
    err = csv_error(tmp_path, "\n".join([lines[0], lines[1], '"unterminated' + lines[2]]))
    assert err.line == 3 and "not valid CSV: unexpected end of data" in str(err)
    fields = lines[1].split(",")
    err = csv_error(tmp_path, "\n".join([lines[0], '"two\nlines",' + ",".join(fields[1:])]))
    assert err.line == 3 and "control characters" in str(err)


def test_binary_junk_is_refused_naming_the_line(tmp_path):
    junk = np.random.default_rng(5).integers(0, 256, 3 * 2**20, dtype=np.uint8).tobytes()  # 3 MB
    for name in ("junk.csv", "junk.json"):
        (tmp_path / name).write_bytes(junk)
        with pytest.raises(WaypointFileError) as info:
            load_waypoints(tmp_path / name)
        assert info.value.line is not None and ("UTF-8" in str(info.value) or "NUL" in str(info.value))


def test_megabytes_of_text_junk_fail_at_the_first_bad_line(tmp_path):
    junk = "lorem ipsum dolor sit amet\n" * 150_000  # 4 MB of text
    err = csv_error(tmp_path, junk)
    assert err.line == 1 and "header" in str(err)
    with pytest.raises(WaypointFileError, match="line 1: not valid JSON"):
        load_waypoints(write_text(tmp_path / "junk.json", junk))


def test_file_over_the_size_cap_is_refused_unread(tmp_path, monkeypatch):
    path = tmp_path / "huge.csv"
    with open(path, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)  # sparse: cheap to make

    def no_read(*args, **kwargs):
        raise AssertionError("the file was opened")

    monkeypatch.setattr("builtins.open", no_read)
    with pytest.raises(WaypointFileError, match="more than"):
        load_waypoints(path)
    monkeypatch.undo()
    with pytest.raises(WaypointFileError, match="more than"):
        parse_waypoints(b" " * (MAX_FILE_BYTES + 1), "json")


def test_failed_load_returns_nothing_of_the_good_rows(tmp_path):
    """All or nothing: 199 good rows and a bad last one give an error, not 199 waypoints."""
    path, lines = good_csv(tmp_path, n=200)
    assert len(load_waypoints(path).waypoints) == 200
    lines[-1] = lines[-1].replace(",", ",x", 1)
    with pytest.raises(WaypointFileError) as info:
        load_waypoints(write_text(tmp_path / "bad.csv", "\n".join(lines)))
    assert info.value.line == 201


def test_a_list_too_big_to_read_back_is_not_written(tmp_path, monkeypatch):
    """The writers keep to the readers' size cap: an autosave that could not be loaded again is refused."""
    wps = sample_waypoints()
    path = tmp_path / "s.json"
    save_session(path, wps[:1])
    kept = path.read_bytes()
    monkeypatch.setattr(wp, "MAX_FILE_BYTES", len(kept) + 10)
    for fmt, target in (("json", path), ("csv", tmp_path / "w.csv")):
        with pytest.raises(ValueError, match="more than the"):
            save_session(target, wps) if fmt == "json" else save_waypoints(target, wps)
    assert path.read_bytes() == kept and not (tmp_path / "w.csv").exists()
    assert len(load_session(path).waypoints) == 1


def json_doc(tmp_path: Path) -> dict:
    path = tmp_path / "good.json"
    save_waypoints(path, sample_waypoints(), pipe_radius=0.36, weld_z=0.5612)
    return json.loads(path.read_text())


def json_error(tmp_path: Path, doc: dict | str) -> WaypointFileError:
    text = doc if isinstance(doc, str) else json.dumps(doc, indent=1)
    with pytest.raises(WaypointFileError) as info:
        load_waypoints(write_text(tmp_path / "bad.json", text))
    return info.value


def test_json_unknown_version_and_format(tmp_path):
    doc = json_doc(tmp_path)
    doc["version"] = 2
    err = json_error(tmp_path, doc)
    assert "unknown format version 2" in str(err) and err.line == 3
    doc["version"] = "1"
    assert "unknown format version '1'" in str(json_error(tmp_path, doc))
    doc = json_doc(tmp_path)
    doc["format"] = "something-else"
    assert "not a robin-viewer-waypoints file" in str(json_error(tmp_path, doc))


def test_json_row_errors_name_the_row_line(tmp_path):
    doc = json_doc(tmp_path)
    text = (tmp_path / "good.json").read_text()
    row_lines = [n for n, line in enumerate(text.splitlines(), start=1) if line.lstrip().startswith('{"name"')]
    cases = [
        ("q3", None, "missing field(s) q3"),
        ("q3", "abc", "q3: 'abc' is not a finite number"),
        ("q3", True, "q3: True is not a finite number"),
        ("extra", 1.0, "unknown field(s) 'extra'"),
        ("mode", "joint", "mode is one of"),
        ("name", 5, "name: a waypoint name is a string"),
    ]
    for key, value, problem in cases:
        broken = text.splitlines()
        row = json.loads(broken[row_lines[2] - 1].rstrip(","))
        if value is None:
            del row[key]
        else:
            row[key] = value
        broken[row_lines[2] - 1] = "  " + json.dumps(row) + ","
        err = json_error(tmp_path, "\n".join(broken))
        assert err.line == row_lines[2], problem
        assert f"waypoints[2]: {problem}" in str(err)
    assert doc["waypoints"][2]["name"] == "unicode é ü"


def test_json_nan_literal_and_syntax_errors(tmp_path):
    text = json.dumps(json_doc(tmp_path), indent=1)
    err = json_error(tmp_path, text.replace('"q7": 0.0', '"q7": NaN', 1))
    assert "NaN is not a finite number" in str(err)
    err = json_error(tmp_path, text.replace('"weld_z": 0.5612', '"weld_z": 0.5612,,', 1))
    assert "not valid JSON" in str(err) and err.line == text.splitlines().index(' "weld_z": 0.5612,') + 1
    err = json_error(tmp_path, text[: len(text) // 2])
    assert "not valid JSON" in str(err)
    err = json_error(tmp_path, text + "\n[]")
    assert "text after the end" in str(err)
    err = json_error(tmp_path, "[1, 2]")
    assert "a JSON object" in str(err)


def test_json_duplicate_keys_and_bad_metadata(tmp_path):
    text = json.dumps(json_doc(tmp_path), indent=1)
    assert "duplicate key 'weld_z'" in str(
        json_error(tmp_path, text.replace('"weld_z": 0.5612', '"weld_z": 0.5612, "weld_z": 1', 1))
    )
    for key, value, problem in [
        ("lengths", [0.4, 0.3, 0.3], "four positive numbers"),
        ("lengths", [0.4, 0.3, 0.3, -1], "four positive numbers"),
        ("pipe_radius", 0, "positive number or null"),
        ("units", {"length": "mm", "angle": "rad"}, "units must be"),
        ("waypoints", {}, "waypoints must be a list"),
        ("comment", "hi", "unknown key(s) 'comment'"),
    ]:
        doc = json_doc(tmp_path)
        doc[key] = value
        assert problem in str(json_error(tmp_path, doc)), key
    doc = json_doc(tmp_path)
    del doc["weld_z"]
    assert "missing key(s) weld_z" in str(json_error(tmp_path, doc))


def test_json_bad_pose_target(tmp_path):
    doc = json_doc(tmp_path)
    doc["waypoints"][1]["pose"]["branch"] = [1, 2]
    assert "branch" in str(json_error(tmp_path, doc))
    doc = json_doc(tmp_path)
    doc["waypoints"][1]["pose"]["position"] = [0, 0]
    assert "pose position must be 3 finite numbers" in str(json_error(tmp_path, doc))


# -- joints that do not reproduce the stored targets -------------------------------------------
def test_csv_target_mismatch_is_a_warning_naming_line_and_coordinate(tmp_path):
    _, lines = good_csv(tmp_path)
    fields = lines[2].split(",")
    fields[8 + 4] = repr(float(fields[8 + 4]) + 2e-6)  # r5
    lines[2] = ",".join(fields)
    bad = write_text(tmp_path / "mismatch.csv", "\n".join(lines))
    loaded = load_waypoints(bad)
    assert len(loaded.waypoints) == 3 and loaded.mismatched == (1,)  # line 3 is the second waypoint
    assert load_waypoints(tmp_path / "good.csv").mismatched == ()
    assert (
        len(loaded.warnings) == 1
        and "line 3" in loaded.warnings[0]
        and "r5 is" in loaded.warnings[0]
        and "off by 2e-06" in loaded.warnings[0]
    )
    with pytest.raises(WaypointFileError, match=r"line 3: .*'w1'.*r5 is .*off by 2e-06") as info:
        load_waypoints(bad, strict=True)
    assert info.value.line == 3


def test_target_within_tolerance_is_accepted(tmp_path):
    _, lines = good_csv(tmp_path)
    fields = lines[1].split(",")
    fields[8] = repr(float(fields[8]) + 5e-7)  # x
    lines[1] = ",".join(fields)
    assert load_waypoints(write_text(tmp_path / "close.csv", "\n".join(lines)), strict=True).warnings == ()


def test_json_pose_mismatch_and_lengths_mismatch_are_reported(tmp_path):
    doc = json_doc(tmp_path)
    doc["waypoints"][0]["pose"]["euler_xyz"][2] += 1e-3
    (tmp_path / "pose.json").write_text(json.dumps(doc))
    loaded = load_waypoints(tmp_path / "pose.json")
    assert len(loaded.warnings) == 1 and "pose orientation differs" in loaded.warnings[0]
    other = Robin(lengths=(0.5, 0.3, 0.3, 0.3))
    loaded = load_waypoints(tmp_path / "good.json", robin=other)
    assert "written for link lengths [0.4, 0.3, 0.3, 0.3]" in loaded.warnings[0]
    assert len(loaded.warnings) > 1  # and the joints do not reach the targets on that arm
    with pytest.raises(WaypointFileError, match="written for link lengths"):
        load_waypoints(tmp_path / "good.json", robin=other, strict=True)


def test_many_mismatches_are_summarised(tmp_path):
    _, lines = good_csv(tmp_path, n=50)
    shifted = []
    for line in lines[1:]:
        f = line.split(",")
        f[10] = repr(float(f[10]) + 1e-3)  # z
        shifted.append(",".join(f))
    loaded = load_waypoints(write_text(tmp_path / "m.csv", "\n".join([lines[0], *shifted])))
    assert len(loaded.warnings) == wp.MAX_REPORTED + 1 and "50 waypoints" in loaded.warnings[-1]


# -- session ---------------------------------------------------------------------------------
def test_session_survives_a_restart(tmp_path):
    path = tmp_path / "state" / "robin-viewer" / "session.json"
    assert load_session(path).waypoints == ()  # first start: no file yet
    save_session(path, sample_waypoints(), pipe_radius=0.36, weld_z=0.5612)
    again = load_session(path)
    assert again.waypoints == tuple(sample_waypoints()) and again.pipe_radius == 0.36
    save_session(path, sample_waypoints()[:2])
    assert len(load_session(path).waypoints) == 2
    assert sorted(p.name for p in path.parent.iterdir()) == ["session.json"]


def test_broken_session_raises_and_can_be_set_aside(tmp_path):
    path = tmp_path / "session.json"
    path.write_text('{"format": "robin-viewer-waypoints", "version": 1, "waypo')
    with pytest.raises(WaypointFileError, match="not valid JSON"):
        load_session(path)
    moved = set_aside(path)
    assert (
        not path.exists() and moved.read_text().startswith('{"format"') and moved.name.startswith("session.json.bad-")
    )
    assert load_session(path).waypoints == ()
    path.write_text("junk")
    assert set_aside(path) != moved  # a second broken file does not overwrite the first


# -- motion ----------------------------------------------------------------------------------
def test_interpolate_takes_the_shorter_way_round():
    a = np.array([3.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    b = np.array([-3.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    mid = interpolate(a, b, 0.5)
    assert mid[0] == pytest.approx(math.pi) and mid[1] == pytest.approx(0.5)
    np.testing.assert_allclose(interpolate(a, b, 0.0), a, atol=1e-15)
    np.testing.assert_allclose(interpolate(a, b, 1.0), b, atol=1e-15)
    path = np.array([interpolate(a, b, s) for s in np.linspace(0, 1, 11)])
    steps = np.abs((np.diff(path, axis=0) + math.pi) % (2 * math.pi) - math.pi)
    assert steps[:, 0].max() == pytest.approx((2 * math.pi - 6.0) / 10)  # 0.028 rad a step, not 0.6


def test_interpolate_and_travel_time_reject_bad_input():
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        interpolate(np.zeros(7), np.ones(7), 1.5)
    with pytest.raises(ValueError):
        interpolate(np.zeros(7), np.ones(6), 0.5)
    with pytest.raises(ValueError, match="speed"):
        travel_time(np.zeros(7), np.ones(7), 0.0)


def test_ease_and_travel_time():
    assert ease(0.0) == 0.0 and ease(1.0) == 1.0 and ease(0.5) == 0.5 and ease(-1) == 0.0 and ease(2) == 1.0
    ts = np.linspace(0, 1, 101)
    assert np.all(np.diff([ease(t) for t in ts]) >= 0)
    assert ease(0.01) < 0.01  # starts slowly
    q_a = np.zeros(7)
    q_b = np.array([0.0, 0.5, -1.0, 0.0, 0.0, 0.0, 0.0])
    assert travel_time(q_a, q_b, 0.5) == pytest.approx(2.0)
