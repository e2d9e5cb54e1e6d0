"""Weld-scan paths: geometry of the points, the solved joints, continuity, problems, and the CLI."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from angles import wrapped

from robin_viewer import Robin
from robin_viewer.cli import main
from robin_viewer.scan import (
    ScanSpec,
    continuity,
    inclusive_range,
    solve_scan,
)
from robin_viewer.section4 import START_SHAPE, q_init
from robin_viewer.waypoints import load_waypoints

REPO = Path(__file__).resolve().parents[1]
ROBIN = Robin()
WELD_Z = 0.5612
RADIUS = 0.36


def assert_on_path(robin: Robin, result, tol: float = 1e-9) -> None:
    """Each solved point's FK (robin.forward, one by one) is the requested point; the shape is held."""
    spec = result.spec
    assert result.reached.all()
    for i, q in enumerate(result.q):
        phi = math.radians(result.path.angles[i])
        want = np.array([spec.pipe_radius * math.cos(phi), spec.pipe_radius * math.sin(phi), result.path.z[i]])
        o7 = robin.forward(q)[:3, 3]
        assert np.max(np.abs(o7 - want)) <= tol, i
        assert abs(math.hypot(o7[0], o7[1]) - spec.pipe_radius) <= tol
        x = robin.shape_coordinates(q)
        assert abs(x[3] - spec.r3) <= tol and abs(x[4] - spec.r5) <= tol
        assert abs(wrapped(x[5] - spec.alpha)) <= tol


# -- the path's points ---------------------------------------------------------------------
def test_inclusive_range_includes_both_ends():
    r = inclusive_range(-30, 30, 1)
    assert len(r) == 61 and r[0] == -30 and r[-1] == 30
    np.testing.assert_allclose(np.diff(r), 1.0)
    np.testing.assert_allclose(inclusive_range(0, 1, 0.3), [0, 0.3, 0.6, 0.9, 1.0])  # a shorter last step
    np.testing.assert_allclose(inclusive_range(10, 0, 5), [10, 5, 0])
    assert list(inclusive_range(5, 5, 1)) == [5]
    assert len(inclusive_range(0, 359.9, 0.1)) == 3600
    with pytest.raises(ValueError, match="positive"):
        inclusive_range(0, 1, 0)
    with pytest.raises(ValueError, match="finite"):
        inclusive_range(0, math.nan, 1)


def test_raster_is_serpentine_rows_along_the_weld():
    spec = ScanSpec(-10, 10, 5, raster_width=0.004, index_step=0.002, offset=0.001)
    path = spec.path()
    assert len(path) == 15
    np.testing.assert_allclose(path.z, np.repeat(WELD_Z + 0.001 + np.array([-0.002, 0.0, 0.002]), 5), atol=1e-15)
    assert list(path.angles) == [-10, -5, 0, 5, 10, 10, 5, 0, -5, -10, -10, -5, 0, 5, 10]
    assert list(path.row) == [0] * 5 + [1] * 5 + [2] * 5
    np.testing.assert_allclose(np.hypot(path.points[:, 0], path.points[:, 1]), RADIUS, atol=1e-15)
    np.testing.assert_allclose(np.degrees(np.arctan2(path.points[:, 1], path.points[:, 0])), path.angles, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"step": 0.0}, "step must be positive"),
        ({"step": math.nan}, "finite"),
        ({"pipe_radius": -0.1}, "radius must be positive"),
        ({"raster_width": 0.01}, "needs an index step"),
        ({"index_step": 0.001}, "only applies to a raster"),
        ({"raster_width": -0.01}, ">= 0"),
        ({"raster_width": 0.01, "index_step": 0.0}, "index step must be"),
        ({"step": 1e-6}, "more than"),
        ({"max_joint_step": -1.0}, "max_joint_step"),
    ],
)
def test_spec_rejects_bad_input(kwargs, match):
    args = {"angle_from": -30.0, "angle_to": 30.0, "step": 1.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        ScanSpec(**args)


# -- the solved path -------------------------------------------------------------------------
@pytest.mark.parametrize("turn", [True, False])
def test_line_scan_points_lie_on_the_weld_circle(turn):
    spec = ScanSpec(-30, 30, 1, weld_z=WELD_Z, offset=0.003)
    result = solve_scan(ROBIN, spec, turn_warm_start=turn)
    assert result.all_ok and result.ok.all() and len(result.q) == 61
    assert_on_path(ROBIN, result)
    assert np.all(result.path.z == WELD_Z + 0.003)


def test_raster_points_lie_on_their_raster_points():
    spec = ScanSpec(-20, 20, 2, raster_width=0.01, index_step=0.002)
    result = solve_scan(ROBIN, spec)
    assert result.all_ok and len(result.q) == 21 * 6
    assert_on_path(ROBIN, result)


def test_other_link_lengths_and_shape():
    robin = Robin(lengths=(0.42, 0.3, 0.32, 0.3))
    spec = ScanSpec(100, 140, 2, r3=0.44, r5=0.46, alpha=math.radians(70), weld_z=0.6)
    result = solve_scan(robin, spec)
    assert result.all_ok
    assert_on_path(robin, result)


@pytest.mark.parametrize("turn", [True, False])
def test_joint_path_is_continuous(turn):
    spec = ScanSpec(-30, 30, 1)
    result = solve_scan(ROBIN, spec, turn_warm_start=turn)
    dq = np.abs(wrapped(np.diff(result.q, axis=0)))
    # the carriage carries the arm round: q1 moves with the angle, the body shape stays put
    np.testing.assert_allclose(wrapped(np.diff(result.q[:, 0])), math.radians(1.0), atol=1e-9)
    assert dq[:, 1:].max() < 1e-9
    np.testing.assert_allclose(result.joint_step[1:], dq.max(axis=1), atol=1e-15)
    for j, fn in ((1, np.cos), (1, np.sin), (3, np.sin), (5, np.sin)):
        assert len(set(np.sign(fn(result.q[:, j])))) == 1


def test_raster_moves_between_rows_are_small():
    spec = ScanSpec(-10, 10, 1, raster_width=0.004, index_step=0.001)
    result = solve_scan(ROBIN, spec)
    assert result.all_ok
    row_change = np.flatnonzero(np.diff(result.path.row)) + 1
    assert len(row_change) == 4
    assert np.all(result.joint_step[row_change] < 0.02)  # 1 mm across the weld
    assert np.nanmax(result.joint_step) <= spec.joint_step_limit


def test_first_point_is_solved_from_q_init():
    spec = ScanSpec(0, 2, 1)
    result = solve_scan(ROBIN, spec, turn_warm_start=False)
    first = ROBIN.solve_shape(spec.targets(spec.path())[0], q_init())
    np.testing.assert_array_equal(result.q[0], first.q)
    custom = q_init()
    custom[3] = -custom[3]  # the other elbow: S4 < 0
    other = solve_scan(ROBIN, spec, q_init=custom)
    assert other.all_ok and np.all(np.sin(other.q[:, 3]) < 0)


def test_whole_pipe_turn_crosses_plus_minus_pi_continuously():
    result = solve_scan(ROBIN, ScanSpec(-180, 180, 5))
    assert result.all_ok and len(result.q) == 73
    assert_on_path(ROBIN, result)
    assert np.nanmax(result.joint_step) == pytest.approx(math.radians(5), abs=1e-9)


def test_scan_far_from_q_init_needs_the_turned_warm_start():
    """Q_init's probe is at 0 deg; Newton-Raphson from it does not reach the far side of the pipe."""
    spec = ScanSpec(-180, -140, 20)
    assert solve_scan(ROBIN, spec).all_ok
    plain = solve_scan(ROBIN, spec, turn_warm_start=False)
    assert not plain.reached[0] and plain.problems[0].kind == "unsolved" and plain.problems[0].angle_first == -180


def test_finite_difference_jacobian_gives_the_same_path():
    spec = ScanSpec(-5, 5, 1)
    a = solve_scan(ROBIN, spec, turn_warm_start=False)
    b = solve_scan(ROBIN, spec, turn_warm_start=False, jacobian="finite_difference")
    assert b.all_ok and np.max(np.abs(wrapped(a.q - b.q))) < 1e-8


def test_progress_reports_up_to_the_total():
    calls = []
    solve_scan(ROBIN, ScanSpec(0, 359, 1), progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (360, 360) and 50 <= len(calls) <= 120
    assert all(b[0] > a[0] for a, b in itertools.pairwise(calls))


# -- problems ---------------------------------------------------------------------------------
def test_pipe_the_arm_cannot_reach_around_is_reported_with_angles():
    result = solve_scan(ROBIN, ScanSpec(-30, 30, 1, pipe_radius=0.05))
    assert not result.reached.any() and np.isnan(result.q).all()
    (problem,) = result.problems
    assert (problem.kind, problem.first, problem.last) == ("unreachable", 0, 60)
    assert (problem.angle_first, problem.angle_last) == (-30, 30)
    assert "-30 .. 30 deg" in str(problem) and "r5" in str(problem)


def test_unreachable_stretch_in_the_middle_of_the_path():
    """A carriage limited to |q1| <= 1 rad: the points beyond it form one stretch; the rest are solved."""
    limited = Robin(limits=[(-1.0, 1.0)] + [(-math.pi, math.pi)] * 6)
    result = solve_scan(limited, ScanSpec(-30, 30, 1))
    (problem,) = result.problems
    q1_at_zero = solve_scan(ROBIN, ScanSpec(0, 0, 1)).q[0, 0]
    first_bad = math.ceil(math.degrees(1.0 - q1_at_zero))  # q1 = q1(0) + phi
    assert problem.kind == "unsolved" and "limits" in problem.message
    assert (problem.angle_first, problem.angle_last) == (first_bad, 30)
    assert result.reached[: problem.first].all() and not result.reached[problem.first :].any()
    assert_on_path(limited, solve_scan(limited, ScanSpec(-30, first_bad - 1, 1)))


def test_raster_rows_out_of_reach_are_reported_per_row():
    spec = ScanSpec(-5, 5, 1, raster_width=1.2, index_step=0.3)  # rows from z = -0.04 to 1.16 m
    result = solve_scan(ROBIN, spec)
    bad_rows = sorted({int(result.path.row[p.first]) for p in result.problems if p.kind in ("unreachable", "unsolved")})
    assert bad_rows and 2 not in bad_rows  # the row at the weld is solved
    for p in result.problems:
        assert result.path.row[p.first] == result.path.row[p.last]
    good = result.reached
    assert good[result.path.row == 2].all()


def test_joint_step_limit_is_enforced():
    result = solve_scan(ROBIN, ScanSpec(-30, 30, 1, max_joint_step=0.01))
    (problem,) = result.problems
    assert problem.kind == "joint_step" and (problem.first, problem.last) == (1, 60)
    assert result.reached.all() and result.ok[0] and not result.ok[1:].any()
    assert "q1 moves 0.0175 rad" in problem.message


def test_continuity_flags_branch_flips_and_jumps_not_gaps():
    q = np.tile(q_init(), (6, 1))
    q[:, 0] += 0.01 * np.arange(6)
    q[:, 3] = [0.003, 0.001, -0.001, -0.003, -0.005, -0.007]  # S4 changes sign into point 2, in a small move
    q[4, 5] += 0.5  # a jump into point 4 (and out of it into 5, which is not reached)
    reached = np.array([True, True, True, True, True, False])
    step, problems = continuity(q, reached, np.zeros(6, dtype=int), 0.1)
    kinds = {(i, kind) for i, kind, _ in problems}
    assert (2, "branch_flip") in kinds and (4, "joint_step") in kinds
    assert not any(i == 5 for i, _, _ in problems) and np.isnan(step[5]) and np.isnan(step[0])
    assert "S4 changed sign" in next(m for i, k, m in problems if i == 2)


# -- waypoints and the CLI ----------------------------------------------------------------------
def test_result_as_waypoints():
    result = solve_scan(ROBIN, ScanSpec(-2, 2, 1))
    wps = result.waypoints(ROBIN)
    assert [w.name for w in wps] == [f"scan {i:04d} {a:+.3f} deg" for i, a in enumerate([-2, -1, 0, 1, 2])]
    np.testing.assert_array_equal(np.array([w.q for w in wps]), result.q)


def test_cli_writes_61_rows_the_loader_reads(tmp_path, capsys):
    out = tmp_path / "scan.csv"
    assert main(["scan", "--weld-z", "0.5612", "--from", "-30", "--to", "30", "--step", "1", "--out", str(out)]) == 0
    assert "61 points, 61 solved" in capsys.readouterr().out
    loaded = load_waypoints(out, strict=True)
    assert len(loaded.waypoints) == 61
    xyz = np.array([w.shape_target[:3] for w in loaded.waypoints])
    np.testing.assert_allclose(np.degrees(np.arctan2(xyz[:, 1], xyz[:, 0])), np.arange(-30, 31), atol=1e-9)
    np.testing.assert_allclose(xyz[:, 2], 0.5612, atol=1e-9)
    shape = np.array([w.shape_target[3:] for w in loaded.waypoints])
    np.testing.assert_allclose(shape, np.tile(START_SHAPE, (61, 1)), atol=1e-9)


def test_cli_raster_json_with_options(tmp_path):
    out = tmp_path / "raster.json"
    argv = [
        "scan",
        "--from",
        "10",
        "--to",
        "20",
        "--step",
        "2",
        "--raster-width",
        "0.006",
        "--index-step",
        "0.002",
        "--offset",
        "0.01",
        "--r3",
        "0.4337",
        "--r5",
        "0.4758",
        "--alpha",
        "80",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    loaded = load_waypoints(out, strict=True)
    assert len(loaded.waypoints) == 6 * 4 and loaded.pipe_radius == 0.36 and loaded.weld_z == 0.5612
    t = np.array([w.shape_target for w in loaded.waypoints])
    np.testing.assert_allclose(t[:, 3:], np.tile([0.4337, 0.4758, math.radians(80)], (24, 1)), atol=1e-9)
    np.testing.assert_allclose(
        sorted(set(np.round(t[:, 2], 9))), 0.5612 + 0.01 + np.array([-0.003, -0.001, 0.001, 0.003])
    )


def test_cli_unreachable_exits_1_naming_the_angles_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "scan.csv"
    assert main(["scan", "--from", "-30", "--to", "30", "--step", "1", "--pipe-radius", "0.05", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "points 0-60 (-30 .. 30 deg" in err and "unreachable" in err and "nothing written" in err
    assert not out.exists()


def test_cli_partial_path_is_written_with_gaps_and_exits_1(tmp_path, capsys):
    out = tmp_path / "raster.csv"
    argv = [
        "scan",
        "--from",
        "-5",
        "--to",
        "5",
        "--step",
        "1",
        "--raster-width",
        "1.2",
        "--index-step",
        "0.3",
        "--out",
        str(out),
    ]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "do not play it as one path" in err and "deg, z = " in err
    n = len(load_waypoints(out, strict=True).waypoints)
    assert 0 < n < 55


def test_cli_bad_input_exits_2_before_solving(tmp_path, capsys):
    assert main(["scan", "--from", "0", "--to", "10", "--step", "1", "--out", str(tmp_path / "scan.txt")]) == 2
    assert ".csv or .json" in capsys.readouterr().err
    assert (
        main(
            [
                "scan",
                "--from",
                "0",
                "--to",
                "10",
                "--step",
                "1",
                "--raster-width",
                "0.01",
                "--out",
                str(tmp_path / "s.csv"),
            ]
        )
        == 2
    )
    assert "index step" in capsys.readouterr().err
    assert main(["scan", "--from", "0", "--to", "10", "--step", "1", "--out", str(tmp_path / "nowhere" / "s.csv")]) == 2
    assert list(tmp_path.iterdir()) == []


def test_cli_as_a_subprocess(tmp_path):
    out = tmp_path / "scan.csv"
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "robin_viewer.cli",
            "scan",
            "--weld-z",
            "0.5612",
            "--from",
            "-30",
            "--to",
            "30",
            "--step",
            "1",
            "--out",
            str(out),
        ],
        check=False,
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "wrote 61 points" in proc.stdout
    lines = out.read_text().splitlines()
    assert lines[0] == "name,q1,q2,q3,q4,q5,q6,q7,x,y,z,r3,r5,alpha" and len(lines) == 62
    assert len(load_waypoints(out, strict=True).waypoints) == 61
