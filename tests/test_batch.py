"""The batch API (issue 5, item 2) equals the single-pose functions to 1e-12.

`forward_batch` against `forward`, `solve_pose_batch` against `solve_pose` (q and the valid
mask), on random poses: reachable ones, unreachable ones (O5 beyond reach, or a q1 that cannot
reach the pose), with and without joint limits, on the report's arm and on other geometries.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from angles import angle_gap

from robin_viewer import BRANCHES, Robin
from robin_viewer.geometry import matrix_to_euler_xyz

TOL = 1e-12
GEOMETRIES = [(0.4, 0.3, 0.3, 0.3), (0.5, 0.25, 0.35, 0.2), (0.05, 1.0, 0.07, 0.6)]
LIMITS = [(-math.pi, math.pi), (-1.2, 1.2), (-math.pi, math.pi), (0.1, 2.8), (-2.0, 2.0), (-math.pi, 0.0), (-1.0, 3.0)]


def mixed_poses(robin: Robin, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """positions, euler_xyz, q1 of n poses: a third FK of random joints with their q1, a third the
    same poses with an unrelated q1 (often out of reach), a third random poses anywhere."""
    q = rng.uniform(-math.pi, math.pi, (n, 7))
    t = robin.forward_batch(q)
    positions = t[:, :3, 3].copy()
    euler = np.array([matrix_to_euler_xyz(m[:3, :3]) for m in t])
    q1 = q[:, 0].copy()
    third = n // 3
    q1[third : 2 * third] = rng.uniform(-math.pi, math.pi, third)
    positions[2 * third :] = rng.uniform(-1.5, 1.5, (n - 2 * third, 3)) * robin.reach
    euler[2 * third :] = rng.uniform(-math.pi, math.pi, (n - 2 * third, 3))
    return positions, euler, q1


@pytest.mark.parametrize("lengths", GEOMETRIES)
def test_forward_batch_equals_forward(lengths):
    robin = Robin(lengths=lengths)
    rng = np.random.default_rng(11)
    q = np.vstack([rng.uniform(-math.pi, math.pi, (300, 7)), rng.uniform(-50.0, 50.0, (20, 7)), np.zeros((1, 7))])
    batch = robin.forward_batch(q)
    assert batch.shape == (len(q), 4, 4)
    single = np.array([robin.forward(qi) for qi in q])
    np.testing.assert_allclose(batch, single, rtol=0, atol=TOL)
    # row order is kept: a shuffled batch gives the shuffled transforms
    order = rng.permutation(len(q))
    np.testing.assert_allclose(robin.forward_batch(q[order]), batch[order], rtol=0, atol=TOL)


@pytest.mark.parametrize("limits", [None, LIMITS], ids=["no limits", "limits"])
@pytest.mark.parametrize("lengths", GEOMETRIES)
def test_solve_pose_batch_equals_solve_pose(lengths, limits):
    robin = Robin(lengths=lengths, limits=limits)
    rng = np.random.default_rng(12)
    positions, euler, q1 = mixed_poses(robin, rng, 600)
    q, valid = robin.solve_pose_batch(positions, euler, q1)
    assert q.shape == (600, 8, 7) and valid.shape == (600, 8) and valid.dtype == bool
    assert np.all(np.isnan(q[~valid])) and np.all(np.isfinite(q[valid]))
    for n in range(len(q1)):
        solutions = robin.solve_pose(positions[n], euler[n], q1[n])
        assert list(solutions) == list(BRANCHES)
        for b, branch in enumerate(BRANCHES):
            single = solutions[branch]
            assert valid[n, b] == (single is not None), (n, branch, solutions.reasons.get(branch))
            if single is not None:
                assert np.max(angle_gap(q[n, b], single)) <= TOL, (n, branch, q[n, b], single)
    # the mix covers the cases: no branch, and all 8 (without limits) or some (with them)
    counts = valid.sum(axis=1)
    assert (counts == 0).any()
    assert (counts == 8).any() if limits is None else ((counts > 0) & (counts < 8)).any()


@pytest.mark.parametrize("joint, value", [(3, 0.0), (3, math.pi), (5, 0.0), (5, math.pi)])
def test_solve_pose_batch_equals_solve_pose_at_singular_configurations(joint, value):
    """S4 = 0 or S6 = 0: both leave the free joint at 0 (solve_pose without q_ref)."""
    robin = Robin()
    rng = np.random.default_rng(14)
    q = rng.uniform(-math.pi, math.pi, (200, 7))
    q[:, joint] = value
    t = robin.forward_batch(q)
    euler = np.array([matrix_to_euler_xyz(m[:3, :3]) for m in t])
    qb, valid = robin.solve_pose_batch(t[:, :3, 3], euler, q[:, 0])
    for n in range(len(q)):
        solutions = robin.solve_pose(t[n, :3, 3], euler[n], q[n, 0])
        for b, branch in enumerate(BRANCHES):
            assert valid[n, b] == (solutions[branch] is not None)
            if valid[n, b]:
                assert np.max(angle_gap(qb[n, b], solutions[branch])) <= TOL


def test_limits_only_remove_branches():
    """With limits, a branch is valid iff it is valid without them and its q lies inside them."""
    free, limited = Robin(), Robin(limits=LIMITS)
    rng = np.random.default_rng(13)
    positions, euler, q1 = mixed_poses(free, rng, 300)
    q_free, valid_free = free.solve_pose_batch(positions, euler, q1)
    q_lim, valid_lim = limited.solve_pose_batch(positions, euler, q1)
    lo, hi = np.array(LIMITS).T
    with np.errstate(invalid="ignore"):
        inside = np.all((q_free >= lo) & (q_free <= hi), axis=2)
    np.testing.assert_array_equal(valid_lim, valid_free & inside)
    np.testing.assert_array_equal(q_lim[valid_lim], q_free[valid_lim])


def test_batch_of_one_and_empty_batch():
    robin = Robin()
    q = np.array([[0.3, -0.4, 0.5, 1.2, 0.7, 0.9, 0.2]])
    t = robin.forward_batch(q)
    np.testing.assert_allclose(t[0], robin.forward(q[0]), rtol=0, atol=TOL)
    qs, valid = robin.solve_pose_batch(t[:, :3, 3], [matrix_to_euler_xyz(t[0, :3, :3])], q[:, 0])
    assert qs.shape == (1, 8, 7) and valid.all()
    assert robin.forward_batch(np.zeros((0, 7))).shape == (0, 4, 4)
    qs, valid = robin.solve_pose_batch(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    assert qs.shape == (0, 8, 7) and valid.shape == (0, 8)


@pytest.mark.parametrize(
    "args",
    [
        (np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(2)),  # q1 of the wrong length
        (np.zeros((3, 2)), np.zeros((3, 3)), np.zeros(3)),  # positions not (N, 3)
        (np.zeros(3), np.zeros(3), np.zeros(1)),  # one pose without the batch axis
        (np.array([[0.1, np.nan, 0.2]]), np.zeros((1, 3)), np.zeros(1)),
        (np.zeros((1, 3)), np.array([[0.0, np.inf, 0.0]]), np.zeros(1)),
    ],
)
def test_solve_pose_batch_refuses_bad_input(args):
    with pytest.raises(ValueError):
        Robin().solve_pose_batch(*args)


@pytest.mark.parametrize("q", [np.zeros((4, 6)), np.zeros(7), np.array([[0.0] * 6 + [np.nan]])])
def test_forward_batch_refuses_bad_input(q):
    with pytest.raises(ValueError):
        Robin().forward_batch(q)
