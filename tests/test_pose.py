"""Algorithm 1: the 8 analytic branches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from angles import angle_distance

from robin_viewer import BRANCHES, Robin
from robin_viewer.geometry import matrix_to_euler_xyz, rotation_error

rng = np.random.default_rng(7)


def pose_of(robin: Robin, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = robin.forward(q)
    return t[:3, 3], matrix_to_euler_xyz(t[:3, :3])


def assert_reproduces(robin: Robin, q: np.ndarray, t: np.ndarray, tol: float = 1e-10) -> None:
    t2 = robin.forward(q)
    assert np.max(np.abs(t2[:3, 3] - t[:3, 3])) < tol
    assert rotation_error(t2[:3, :3], t[:3, :3]) < tol


@pytest.mark.parametrize("lengths", [(0.4, 0.3, 0.3, 0.3), (0.5, 0.25, 0.35, 0.2)])
def test_all_branches_reproduce_random_poses(lengths):
    robin = Robin(lengths=lengths)
    for q in rng.uniform(-math.pi, math.pi, (1000, 7)):
        position, euler = pose_of(robin, q)
        solutions = robin.solve_pose(position, euler, q[0])
        assert list(solutions) == list(BRANCHES)
        t = robin.forward(q)
        for qs in solutions.values():
            assert qs is not None, solutions.reasons
            assert qs.shape == (7,) and np.all(np.isfinite(qs))
            assert np.all(qs > -math.pi) and np.all(qs <= math.pi)
            assert_reproduces(robin, qs, t)
        assert min(angle_distance(qs, q) for qs in solutions.values()) < 1e-8


def test_branch_signs_follow_the_report():
    """sol = [i j k]: i the sign of C3, j of S4, k of S6 (1 is +, 2 is -)."""
    robin = Robin()
    q = np.array([0.3, -0.4, 0.5, 1.2, 0.7, 0.9, 0.2])
    for branch, qs in robin.solve_pose(*pose_of(robin, q), q[0]).items():
        i, j, k = branch
        assert (math.cos(qs[2]) > 0) == (i == 1)
        assert (math.sin(qs[3]) > 0) == (j == 1)
        assert (math.sin(qs[5]) > 0) == (k == 1)


def test_out_of_reach_gives_none_with_a_reason():
    robin = Robin()
    solutions = robin.solve_pose([2.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0)
    assert all(q is None for q in solutions.values())
    assert set(solutions.reasons) == set(BRANCHES)
    assert all("C4" in r for r in solutions.reasons.values())
    assert solutions.reachable == []


def test_s3_beyond_one_gives_none_with_a_reason():
    """O5 straight out along z1 from O2: |C4| <= 1, but L3 |S4| cannot span it (eq. 7)."""
    robin = Robin()
    l1, _, _, l4 = robin.lengths
    o5 = np.array([0.0, -(l1 + 0.5), 0.0])  # q1 = 0: z1 = (0, -1, 0) and O2 = L1 z1
    solutions = robin.solve_pose(o5 + [0.0, 0.0, l4], [0.0, 0.0, 0.0], 0.0)
    assert solutions.reachable == []
    assert all(r.startswith("|S3| =") and "eq. 7" in r for r in solutions.reasons.values())


@pytest.mark.parametrize("q4", [0.0, math.pi])
def test_stretched_arm_s4_zero(q4):
    """S4 = 0: eq. (7) would divide by zero; q3 is free and taken from q_ref."""
    robin = Robin()
    q = np.array([0.4, -0.3, 0.8, q4, 0.5, 1.1, -0.2])
    position, euler = pose_of(robin, q)
    q_ref = np.array([0, 0, 0.25, 0, 0, 0, 0])
    solutions = robin.solve_pose(position, euler, q[0], q_ref=q_ref)
    t = robin.forward(q)
    for qs in solutions.values():
        assert qs is not None, solutions.reasons
        assert_reproduces(robin, qs, t, tol=1e-9)
    assert any(abs(qs[2] - 0.25) < 1e-12 for qs in solutions.values())


@pytest.mark.parametrize("q6", [0.0, math.pi])
def test_aligned_wrist_s6_zero(q6):
    """S6 = 0: only q5 +- q7 is defined; q5 is taken from q_ref and q7 gets the rest."""
    robin = Robin()
    q = np.array([0.4, -0.3, 0.8, 1.0, 0.5, q6, -0.2])
    position, euler = pose_of(robin, q)
    q_ref = np.array([0, 0, 0, 0, -0.7, 0, 0])
    solutions = robin.solve_pose(position, euler, q[0], q_ref=q_ref)
    t = robin.forward(q)
    for qs in solutions.values():
        assert qs is not None, solutions.reasons
        assert_reproduces(robin, qs, t, tol=1e-9)
    # the branches with the wrist aligned (the others reach the pose with another q6) keep q5
    aligned = [qs for qs in solutions.values() if abs(math.sin(qs[5])) < 1e-9]
    assert len(aligned) >= 2
    assert all(qs[4] == pytest.approx(-0.7, abs=1e-12) for qs in aligned)


def test_near_singular_poses_stay_accurate():
    robin = Robin()
    for eps in (1e-5, 1e-7, 1e-9, 1e-11):
        for q in (
            np.array([0.1, 0.2, 0.3, eps, 0.5, 0.6, 0.7]),
            np.array([0.1, 0.2, 0.3, 0.4, 0.5, eps, 0.7]),
            np.array([0.1, 0.2, 0.3, math.pi - eps, 0.5, math.pi - eps, 0.7]),
        ):
            solutions = robin.solve_pose(*pose_of(robin, q), q[0], q_ref=q)
            t = robin.forward(q)
            for qs in solutions.values():
                assert qs is not None, solutions.reasons
                assert_reproduces(robin, qs, t, tol=1e-8)


def test_joint_limits_exclude_branches():
    q = np.array([0.3, -0.4, 0.5, 1.2, 0.7, 0.9, 0.2])
    free = Robin().solve_pose(*pose_of(Robin(), q), q[0])
    limited = Robin(limits=[(-math.pi, math.pi)] * 3 + [(0.0, math.pi)] + [(-math.pi, math.pi)] * 3)
    solutions = limited.solve_pose(*pose_of(limited, q), q[0])
    for branch, qs in solutions.items():
        if branch[1] == 1:
            np.testing.assert_allclose(qs, free[branch])
        else:
            assert qs is None and "q4" in solutions.reasons[branch]


@pytest.mark.parametrize(
    "args",
    [([0.1, 0.2], [0, 0, 0], 0.0), ([0.1, 0.2, 0.3], [0, np.nan, 0], 0.0), ([0.1, 0.2, 0.3], [0, 0, 0], np.inf)],
)
def test_bad_input_raises_value_error(args):
    with pytest.raises(ValueError):
        Robin().solve_pose(*args)


def test_a_subset_of_branches_equals_the_full_solve():
    robin = Robin()
    q = np.array([0.3, -0.4, 0.5, 1.2, 0.7, 0.9, 0.2])
    full = robin.solve_pose(*pose_of(robin, q), q[0])
    for chosen in ((BRANCHES[5],), (BRANCHES[0], BRANCHES[7]), BRANCHES[2:6]):
        part = robin.solve_pose(*pose_of(robin, q), q[0], branches=chosen)
        assert list(part) == list(chosen)
        for branch in chosen:
            np.testing.assert_array_equal(part[branch], full[branch])
    far = robin.solve_pose([2.0, 0, 0], [0, 0, 0], 0.0, branches=(BRANCHES[3],))
    assert far[BRANCHES[3]] is None and "C4" in far.reasons[BRANCHES[3]]
    for bad in (((3, 1, 1),), ([1, 1, 1],), ()):
        with pytest.raises(ValueError, match="branches"):
            robin.solve_pose(*pose_of(robin, q), q[0], branches=bad)
    listed = robin.solve_pose(*pose_of(robin, q), q[0], branches=[BRANCHES[5], BRANCHES[1]])  # a list will do
    assert list(listed) == [BRANCHES[5], BRANCHES[1]]
