"""Algorithm 3: the iterative inverse model for x, y, z, r3, r5, alpha."""

from __future__ import annotations

import json
import math
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from angles import wrapped

from robin_viewer import Robin, Unreachable
from robin_viewer.section4 import CASES, END_EFFECTOR, Q_INIT_PRINTED, q_init
from robin_viewer.shape import _finite_difference_jacobian, _NewtonModel, q2_from_r3

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "section4.json"


def shape_error(robin: Robin, q: np.ndarray, target) -> float:
    x = robin.shape_coordinates(q)
    err = np.abs(x - np.asarray(target))
    err[5] = abs(wrapped(x[5] - target[5]))
    return float(err.max())


@pytest.mark.skipif(not SHARED_DATA.exists(), reason="shared/data/section4.json is not beside the repo")
def test_package_section4_data_matches_the_shared_numbers():
    data = json.loads(SHARED_DATA.read_text())
    assert tuple(data["q_init"]) == Q_INIT_PRINTED
    assert tuple(data["end_effector_position"]) == END_EFFECTOR
    assert [c["target"] for c in data["cases"]] == [list(c.target) for c in CASES]
    assert [c["figure"] for c in data["cases"]] == [c.figure for c in CASES]


@pytest.mark.parametrize("jacobian", ["analytic", "finite_difference"])
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.label)
def test_section4_targets_from_q_init(case, jacobian):
    robin = Robin()
    solution = robin.solve_shape(case.target, Q_INIT_PRINTED, jacobian=jacobian)
    assert solution.converged, solution.message
    assert solution.residual <= 1e-10
    assert shape_error(robin, solution.q, case.target) <= 1e-10
    assert solution.q[6] == 0.0
    assert solution.iterations <= 6, f"{solution.iterations} iterations"


def test_analytic_jacobian_matches_finite_differences():
    robin = Robin(lengths=(0.5, 0.25, 0.35, 0.2))
    newton = _NewtonModel(robin)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-math.pi, math.pi, (50, 7)):
        q[6] = 0.0
        g = newton.jacobian(q)
        g_fd = _finite_difference_jacobian(newton, q, newton.values(q), 1e-7)
        np.testing.assert_allclose(g, g_fd, atol=2e-6 * max(1.0, np.abs(g).max()))


def test_q2_is_analytic_from_r3_eq20_corrected():
    robin = Robin()
    for r3 in np.linspace(*robin.r3_range, 11):
        for q2_init in (-2.5, -0.5, 0.5, 2.5):
            q2 = q2_from_r3(robin, r3, q2_init)
            o3 = robin.frames([0.3, q2, 0, 0, 0, 0, 0])[3, :3, 3]
            assert math.hypot(o3[0], o3[1]) == pytest.approx(r3, abs=1e-12)
            assert math.cos(q2) * math.cos(q2_init) >= -1e-15  # the sign of C2 follows q2_init
            assert math.sin(q2) * math.sin(q2_init) >= 0


def test_warm_start_after_a_slider_step_converges_fast():
    robin = Robin()
    start = robin.solve_shape(CASES[0].target, q_init())
    q, target = start.q, np.array(CASES[0].target)
    for step in range(40):  # 1 mm steps of x, then r3, then 0.1 deg of alpha
        target[[0, 3, 5][step % 3]] += [0.001, 0.001, math.radians(0.1)][step % 3]
        solution = robin.solve_shape(target, q)
        assert solution.converged and solution.iterations <= 3
        assert shape_error(robin, solution.q, target) <= 1e-10
        assert np.max(np.abs(solution.q - q)) < 0.05  # the robot moves a little, no jump
        q = solution.q


def test_report_stop_condition_is_looser():
    robin = Robin()
    loose = robin.solve_shape(CASES[4].target, q_init(), jacobian="finite_difference", stop="squared", tolerance=1e-4)
    tight = robin.solve_shape(CASES[4].target, q_init())
    assert loose.converged and tight.converged
    assert loose.iterations <= tight.iterations
    assert loose.residual < 1e-2  # e = r^T r < 1e-4
    assert tight.residual <= 1e-10


def test_gain_below_one_still_converges():
    robin = Robin()
    fast = robin.solve_shape(CASES[2].target, q_init())
    slow = robin.solve_shape(CASES[2].target, q_init(), gain=0.5, max_iterations=100)
    assert slow.converged and slow.iterations > fast.iterations


@pytest.mark.parametrize(
    ("index", "value", "coordinate"),
    [(3, 0.39, "r3"), (3, 0.51, "r3"), (4, 0.95, "r5"), (4, -0.1, "r5"), (2, 3.0, "position")],
)
def test_unreachable_targets_name_the_coordinate(index, value, coordinate):
    target = list(CASES[0].target)
    target[index] = value
    with pytest.raises(Unreachable, match=coordinate) as info:
        Robin().solve_shape(target, q_init())
    assert info.value.coordinate == coordinate
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("target", [[0.3, 0, 0.5, 0.45, 0.45], [0.3, 0, np.nan, 0.45, 0.45, 1.0], "abc"])
def test_malformed_targets_raise_value_error(target):
    with pytest.raises(ValueError):
        Robin().solve_shape(target, q_init())


def test_no_convergence_returns_the_best_finite_q():
    robin = Robin()
    target = np.array(CASES[2].target)
    start = q_init()
    start[1] = q2_from_r3(robin, target[3], start[1])  # where the iterations begin (eq. 20)

    def squared_error(q):
        r = robin.shape_coordinates(q) - target
        r[5] = wrapped(r[5])
        return float(r @ r)

    solution = robin.solve_shape(target, q_init(), max_iterations=1)
    assert not solution.converged and "no convergence" in solution.message
    assert np.all(np.isfinite(solution.q))
    assert solution.iterations == 1
    # the one step taken lowered the error, never raised it
    assert squared_error(solution.q) < squared_error(start)


def test_singular_start_takes_a_damped_step():
    """From the stretched arm (q4 = 0, q6 = 0) the Jacobian is singular: no blow-up, no NaN."""
    robin = Robin()
    solution = robin.solve_shape(CASES[0].target, [0.6, -0.2, 0.5, 0.0, 0.0, 0.0])
    assert np.all(np.isfinite(solution.q))
    if solution.converged:
        assert shape_error(robin, solution.q, CASES[0].target) <= 1e-10


def test_joint_limits_are_reported():
    limits = [(-math.pi, math.pi)] * 4 + [(-1.0, 1.0)] + [(-math.pi, math.pi)] * 2
    solution = Robin(limits=limits).solve_shape(CASES[0].target, q_init())
    # section 4's solution has q5 = 2.85 rad, outside [-1, 1]
    assert not solution.converged and "q5" in solution.message


def test_threads_solving_at_once_get_what_one_thread_gets():
    """viser calls back from a thread pool: each thread has its own pinocchio Data and Newton model."""
    robin = Robin()
    rng = np.random.default_rng(11)
    q_true = rng.uniform(-math.pi, math.pi, (64, 7))
    q_true[:, 6] = 0.0
    problems = [(robin.shape_coordinates(q), q + rng.normal(0.0, 0.05, 7)) for q in q_true]
    expected = [robin.solve_shape(t, q0).q for t, q0 in problems]
    barrier = threading.Barrier(4)

    def solve_all(offset: int) -> list[np.ndarray]:
        barrier.wait()  # all four start together
        order = problems[offset:] + problems[:offset]
        return [robin.solve_shape(t, q0).q for t, q0 in order for _ in range(3)][::3]

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads inside the solves, not between them
    try:
        with ThreadPoolExecutor(4) as pool:
            results = list(pool.map(solve_all, (0, 16, 32, 48)))
    finally:
        sys.setswitchinterval(interval)
    for offset, got in zip((0, 16, 32, 48), results):
        want = expected[offset:] + expected[:offset]
        for a, b in zip(got, want):
            np.testing.assert_array_equal(a, b)
