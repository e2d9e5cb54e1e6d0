"""The generated URDF and meshes: pinocchio and yourdfpy read them as the D-H model (eq. 3)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from robin_viewer import Robin
from robin_viewer.cli import main
from robin_viewer.meshes import robot_parts
from robin_viewer.urdf import (
    JOINTS,
    LINKS,
    committed_urdf_path,
    files_match,
    robot_files,
    urdf_text,
    write_robot_files,
)

REPO = Path(__file__).resolve().parent.parent
COMMITTED = REPO / "urdf" / "robin.urdf"
OTHER_LENGTHS = (0.5, 0.25, 0.35, 0.2)


def random_joints(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, size=(n, 7))


def pin_model(path: Path) -> tuple[pin.Model, pin.Data]:
    model = pin.buildModelFromUrdf(str(path))
    return model, model.createData()


def pin_q(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Our q (q1..q7) in pinocchio's order, mapped by joint name (pinocchio orders by the tree)."""
    out = np.zeros(model.nq)
    for k, name in enumerate(JOINTS):
        out[model.idx_qs[model.getJointId(name)]] = q[k]
    return out


def placements(model: pin.Model, data: pin.Data, q: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    pin.framesForwardKinematics(model, data, pin_q(model, q))
    return np.array([data.oMf[model.getFrameId(name)].homogeneous for name in names])


def assert_tcp_matches(path: Path, robin: Robin, n: int, seed: int) -> None:
    model, data = pin_model(path)
    for q in random_joints(n, seed):
        np.testing.assert_allclose(placements(model, data, q, ("tcp",))[0], robin.forward(q), rtol=0, atol=1e-12)


def load_all_meshes(path: Path) -> yourdfpy.URDF:
    """yourdfpy only logs a warning for a missing mesh: count that every visual became a geometry."""
    urdf = yourdfpy.URDF.load(str(path))
    visuals = [v for link in urdf.robot.links for v in link.visuals if v.geometry.mesh is not None]
    assert len(visuals) == len(robot_parts(Robin())) > 0
    assert len(urdf.scene.geometry) == len(visuals), "a mesh file was not found"
    for geometry in urdf.scene.geometry.values():
        assert len(geometry.faces) > 0
    return urdf


def test_committed_urdf_is_the_package_one() -> None:
    assert committed_urdf_path() == COMMITTED


def test_pinocchio_tcp_is_forward_kinematics() -> None:
    model, _ = pin_model(COMMITTED)
    assert model.nq == model.nv == 7
    assert sorted(model.names[1:]) == list(JOINTS)
    assert_tcp_matches(COMMITTED, Robin(), n=250, seed=1)


def test_pinocchio_link_frames_are_the_dh_frames() -> None:
    robin = Robin()
    model, data = pin_model(COMMITTED)
    for q in random_joints(200, seed=2):
        np.testing.assert_allclose(placements(model, data, q, LINKS), robin.frames(q), rtol=0, atol=1e-12)


def test_pinocchio_joint_limits_default_to_a_turn() -> None:
    model, _ = pin_model(COMMITTED)
    for name in JOINTS:
        i = model.idx_qs[model.getJointId(name)]
        assert (model.lowerPositionLimit[i], model.upperPositionLimit[i]) == (-np.pi, np.pi)


def test_joint_limits_come_from_the_model(tmp_path: Path) -> None:
    limits = tuple((-0.1 * k, 0.2 * k) for k in range(1, 8))
    path = write_robot_files(Robin(limits=limits), tmp_path)
    model, _ = pin_model(path)
    for name, (lo, hi) in zip(JOINTS, limits):
        i = model.idx_qs[model.getJointId(name)]
        assert (model.lowerPositionLimit[i], model.upperPositionLimit[i]) == (lo, hi)


def test_yourdfpy_finds_every_mesh_and_orders_joints_q1_to_q7(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="yourdfpy"):
        urdf = load_all_meshes(COMMITTED)
    assert not caplog.records
    assert urdf.actuated_joint_names == list(JOINTS)
    assert urdf.validate()


def test_yourdfpy_scene_follows_forward_kinematics() -> None:
    """The viewer draws through yourdfpy: its link frames must be the D-H frames too."""
    robin = Robin()
    urdf = yourdfpy.URDF.load(str(COMMITTED))
    for q in random_joints(20, seed=3):
        urdf.update_cfg(q)
        frames = robin.frames(q)
        for k, link in enumerate(LINKS):
            np.testing.assert_allclose(urdf.get_transform(link, "base"), frames[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(urdf.get_transform("tcp", "base"), frames[7], rtol=0, atol=1e-12)


def test_committed_files_equal_the_generator_output(tmp_path: Path) -> None:
    path = write_robot_files(Robin(), tmp_path)
    assert COMMITTED.read_bytes() == path.read_bytes()
    generated = sorted(p.name for p in (tmp_path / "meshes").iterdir())
    committed = sorted(p.name for p in (REPO / "meshes").iterdir() if p.suffix == ".stl")
    assert committed == generated, "meshes/ has missing or stale files"
    for name in generated:
        assert (REPO / "meshes" / name).read_bytes() == (tmp_path / "meshes" / name).read_bytes(), name
    assert files_match(Robin(), COMMITTED)
    assert not files_match(Robin(lengths=OTHER_LENGTHS), COMMITTED)


def test_generator_is_deterministic(tmp_path: Path) -> None:
    first = write_robot_files(Robin(lengths=OTHER_LENGTHS), tmp_path / "a")
    second = write_robot_files(Robin(lengths=OTHER_LENGTHS), tmp_path / "b")
    assert first.read_text() == second.read_text()
    for mesh in (tmp_path / "a" / "meshes").iterdir():
        assert mesh.read_bytes() == (tmp_path / "b" / "meshes" / mesh.name).read_bytes()


def test_cli_writes_a_urdf_for_other_lengths(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lengths = [str(v) for v in OTHER_LENGTHS]
    assert main(["urdf", "--lengths", *lengths, "--out", str(tmp_path)]) == 0
    path = tmp_path / "urdf" / "robin.urdf"
    assert str(path) in capsys.readouterr().out
    assert_tcp_matches(path, Robin(lengths=OTHER_LENGTHS), n=200, seed=4)
    load_all_meshes(path)


def test_cli_lengths_count_before_or_after_the_subcommand(capsys: pytest.CaptureFixture[str]) -> None:
    lengths = [str(v) for v in OTHER_LENGTHS]
    expected = Robin(lengths=OTHER_LENGTHS).r3_range
    for argv in (["--lengths", *lengths, "info"], ["info", "--lengths", *lengths]):
        assert main(argv) == 0
        assert f"[{expected[0]:.4f}, {expected[1]:.4f}]" in capsys.readouterr().out, argv
    assert main(["info"]) == 0
    assert "[0.4000, 0.5000]" in capsys.readouterr().out  # the report's lengths


def test_cli_rejects_an_output_that_is_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["urdf", "--out", str(blocker)]) == 2
    assert "error" in capsys.readouterr().err
    assert blocker.read_text() == "not a folder"


def test_robot_files_uses_the_committed_urdf_for_the_report_lengths() -> None:
    assert robot_files(Robin()) == COMMITTED


def test_robot_files_generates_other_lengths_once() -> None:
    robin = Robin(lengths=OTHER_LENGTHS)
    path = robot_files(robin)
    assert path != COMMITTED and path.read_text() == urdf_text(robin)
    assert robot_files(Robin(lengths=OTHER_LENGTHS)) == path
    load_all_meshes(path)
    assert_tcp_matches(path, robin, n=50, seed=5)


@pytest.mark.parametrize("lengths", [(0.4, 0.3, 0.3, 0.3), OTHER_LENGTHS, (1.0, 0.05, 0.6, 0.1)])
def test_meshes_sit_on_the_robot(lengths: tuple[float, float, float, float]) -> None:
    """Each tube lies along its segment O_{k-1} O_k, each housing on its cell, the probe tip at O7."""
    robin = Robin(lengths=lengths)
    parts = {part.name: part for part in robot_parts(robin)}
    assert all(part.mesh.is_watertight and part.mesh.volume > 0 for part in parts.values())
    link_index = {name: k for k, name in enumerate(LINKS)}
    for q in random_joints(5, seed=6):
        frames = robin.frames(q)
        origins = frames[:, :3, 3]

        def world(name: str) -> np.ndarray:
            part = parts[name]
            frame = frames[link_index[part.link]]
            return part.mesh.vertices @ frame[:3, :3].T + frame[:3, 3]

        def distance_to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
            t = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
            return np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1)

        for name, (a, b) in {"link3_tube": (2, 3), "link5_tube": (4, 5), "link7_tube": (6, 7)}.items():
            vertices = world(name)
            radius = distance_to_segment(vertices, origins[a], origins[b])
            on_axis = radius < 1e-9  # the two cap centres
            assert on_axis.sum() == 2 and np.ptp(radius[~on_axis]) < 1e-9  # a round tube on the segment
            assert radius.max() < 0.25 * min(lengths)  # slender, even next to a short link
        # the tubes reach the joints they join (the L4 tube stops at the probe)
        assert np.linalg.norm(world("link3_tube") - origins[3], axis=1).min() < 0.05 * lengths[1]
        for name, cell in {"link1_housing": 2, "link2_housing": 2, "link3_housing": 3, "link4_housing": 3,
                           "link5_housing": 5, "link6_housing": 5}.items():  # fmt: skip
            np.testing.assert_allclose(world(name).mean(axis=0), origins[cell], atol=1e-9)
        probe = world("link7_probe")
        z7 = frames[7][:3, 2]
        assert ((probe - origins[7]) @ z7).max() < 1e-12  # all behind the tip, along z7
        assert np.linalg.norm(probe - origins[7], axis=1).min() < 1e-9  # the tip is O7
        ring = world("base_ring")
        r = np.hypot(ring[:, 0], ring[:, 1])
        assert lengths[0] * 0.8 < r.min() and r.max() < lengths[0]  # around the pipe axis, inside O2


def test_mesh_budget() -> None:
    assert sum(len(part.mesh.faces) for part in robot_parts(Robin())) < 5000
