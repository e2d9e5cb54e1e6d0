"""The app's controller without a browser: one state, modes, bad targets, bursts."""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robin_viewer import BRANCHES, Robin
from robin_viewer.app.clearance import body_clearance, segment_axis_distance
from robin_viewer.app.controller import FK_TOLERANCE, Controller, Mode, RobotState, shape_error
from robin_viewer.geometry import wrap_angle
from robin_viewer.section4 import CASES, q_init
from robin_viewer.shape import SHAPE_NAMES, ShapeSolution

ROBIN = Robin()
MODES = list(Mode)


def _checked(robin: Robin, state: RobotState) -> None:
    """What every committed state must satisfy: finite joints the direct model accepts."""
    q = np.array(state.q)
    assert q.shape == (7,) and np.all(np.isfinite(q))
    assert np.all(np.isfinite(robin.frames(q)))


@pytest.fixture
def controller() -> Controller:
    c = Controller(ROBIN, q_init())
    c.subscribe(lambda s: _checked(ROBIN, s))
    return c


def _states() -> list[tuple[str, np.ndarray]]:
    """Start pose and the nine section-4 configurations, solved from Q_init."""
    out = [("start", q_init())]
    out += [(case.label, ROBIN.solve_shape(case.target, q_init()).q) for case in CASES]
    return out


@pytest.mark.parametrize(("name", "q"), _states(), ids=[n for n, _ in _states()])
def test_every_mode_switch_sequence_keeps_the_joints_bit_for_bit(name: str, q: np.ndarray) -> None:
    c = Controller(ROBIN, q)
    q0 = c.state.q
    for path in itertools.permutations(MODES):
        for mode in (*path, path[0]):
            state = c.set_mode(mode)
            assert state.mode == mode and state.q == q0, f"{name}: moved on the switch to {mode}"
            np.testing.assert_allclose(state.joints, q0, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("name", "q"), _states(), ids=[n for n, _ in _states()])
def test_pose_mode_preselects_the_branch_that_reproduces_the_joints(name: str, q: np.ndarray) -> None:
    c = Controller(ROBIN, q)
    state = c.set_mode(Mode.POSE)
    pose = state.pose_target
    sols = ROBIN.solve_pose(pose.position, pose.euler_xyz, pose.q1, q_ref=state.q)
    assert np.max(np.abs(wrap_angle(sols[pose.branch] - state.joints))) < 1e-9
    assert set(state.reachable) == {b for b in BRANCHES if sols[b] is not None}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(-math.pi, math.pi), min_size=7, max_size=7))
def test_any_joint_vector_survives_pose_mode_and_back(q: list[float]) -> None:
    c = Controller(ROBIN, q)
    q0 = c.state.q
    state = c.set_mode(Mode.POSE)
    assert state.q == q0
    pose = state.pose_target
    sols = ROBIN.solve_pose(pose.position, pose.euler_xyz, pose.q1, q_ref=state.q)
    found = sols[pose.branch]
    # away from the singularities (S4 = 0, S6 = 0) the preselected branch gives the joints back
    if abs(math.sin(q0[3])) > 1e-3 and abs(math.sin(q0[5])) > 1e-3:
        assert found is not None and np.max(np.abs(wrap_angle(found - state.joints))) < 1e-8
    assert c.set_mode(Mode.SHAPE).q == q0 and c.set_mode(Mode.JOINTS).q == q0


def test_a_shape_request_is_solve_shape_from_the_previous_joints(controller: Controller) -> None:
    before = controller.state
    assert controller.request_shape(r3=0.45, origin="gui")
    after = controller.state
    target = list(before.shape_target)
    target[3] = 0.45
    np.testing.assert_array_equal(after.joints, ROBIN.solve_shape(target, before.q).q)
    assert after.status.ok and after.changed_by == {"r3": "gui"}
    assert np.max(shape_error(ROBIN, after.q, target)) <= FK_TOLERANCE
    # the other coordinates keep their full precision, not the sliders' 1 mm
    assert after.shape_target[:3] == before.shape_target[:3]


@pytest.mark.parametrize(
    ("changes", "coordinate"),
    [
        ({"r3": 0.3}, "r3"),
        ({"r3": 0.51}, "r3"),
        ({"r5": 0.79}, "r5"),
        ({"z": 1.25}, "z"),
        ({"x": 0.0, "y": 0.0}, "x, y"),
    ],
)
def test_an_unreachable_shape_target_holds_the_pose_and_names_the_coordinate(
    controller: Controller, changes, coordinate
) -> None:
    before = controller.state
    controller.request_shape(**changes)
    state = controller.state
    assert state.q == before.q
    assert not state.status.ok and state.status.coordinate == coordinate
    assert coordinate in state.status.text and "holding the last valid pose" in state.status.text
    # the slider can be moved back: a reachable value moves the robot again
    controller.request_shape(**{k: before.shape_target[SHAPE_NAMES.index(k)] for k in changes})
    assert controller.state.status.ok


def test_an_unreachable_pose_holds_and_names_the_coordinate(controller: Controller) -> None:
    controller.set_mode(Mode.POSE)
    before = controller.state
    controller.request_pose(x=2.0)
    state = controller.state
    assert state.q == before.q and not state.status.ok
    assert state.status.coordinate == "x" and "eq. 6" in state.status.text
    assert state.reachable == ()
    controller.request_pose(x=before.pose_target.position[0])
    assert controller.state.status.ok and len(controller.state.reachable) == 8


def test_another_branch_is_that_branch_of_algorithm_1(controller: Controller) -> None:
    before = controller.set_mode(Mode.POSE)
    pose = before.pose_target
    for branch in BRANCHES:
        state_before = controller.state
        controller.request_pose(branch=branch)
        state = controller.state
        expected = ROBIN.solve_pose(pose.position, pose.euler_xyz, pose.q1, q_ref=state_before.q)[branch]
        np.testing.assert_array_equal(state.joints, expected)
        assert state.pose_target.branch == branch


@dataclass(frozen=True)
class _BrokenSolver(Robin):
    """A Robin whose Algorithm 3 claims success with NaN joints: nothing of it may be shown."""

    def solve_shape(self, target, q_init, **options):  # type: ignore[no-untyped-def]
        return ShapeSolution(np.full(7, np.nan), 3, float("nan"), True, "")


@dataclass(frozen=True)
class _NeverConverges(Robin):
    def solve_shape(self, target, q_init, **options):  # type: ignore[no-untyped-def]
        return ShapeSolution(np.asarray(q_init, dtype=float), 30, 1e-3, False, "no convergence")


@pytest.mark.parametrize("robin_type", [_BrokenSolver, _NeverConverges])
def test_no_nan_or_unconfirmed_joints_reach_the_state(robin_type) -> None:
    robin = robin_type()
    c = Controller(robin, q_init())
    shown: list[RobotState] = []
    c.subscribe(shown.append)
    before = c.state
    c.request_shape(r3=0.45)
    assert shown and shown[-1].q == before.q
    _checked(robin, shown[-1])
    assert not shown[-1].status.ok and shown[-1].status.coordinate in SHAPE_NAMES


def test_bad_input_is_an_error_and_changes_nothing(controller: Controller) -> None:
    before = controller.state
    for bad in ({"r3": float("nan")}, {"r3": "wide"}, {"r4": 0.4}):
        with pytest.raises(ValueError):
            controller.request_shape(**bad)
    with pytest.raises(ValueError):
        controller.request_pose(branch=(3, 1, 1))
    with pytest.raises(ValueError):
        controller.set_mode("Sideways")
    with pytest.raises(ValueError):
        Controller(ROBIN, [0.0] * 6 + [float("inf")])
    assert controller.state == before


def test_requests_of_a_hidden_mode_are_dropped(controller: Controller) -> None:
    before = controller.state
    assert not controller.request_pose(x=0.3)
    assert not controller.request_joints(q1=0.3)
    assert controller.state == before and controller.solves == 0


def test_joint_mode_sets_the_joints(controller: Controller) -> None:
    controller.set_mode(Mode.JOINTS)
    before = controller.state
    controller.request_joints(q3=0.25)
    q = list(before.q)
    q[2] = 0.25
    assert controller.state.q == tuple(q)


def test_presets_are_solved_from_q_init() -> None:
    c = Controller(ROBIN, q_init())
    c.request_shape(r3=0.47)  # somewhere else first
    for case in CASES:
        state = c.apply_preset(case.label, q_init(), case.target)
        np.testing.assert_array_equal(state.joints, ROBIN.solve_shape(case.target, q_init()).q)
        assert np.max(shape_error(ROBIN, state.q, case.target)) <= FK_TOLERANCE
    assert c.apply_preset("start", q_init()).q == tuple(q_init())


def test_a_preset_in_pose_mode_reloads_the_pose_target() -> None:
    c = Controller(ROBIN, q_init())
    c.set_mode(Mode.POSE)
    state = c.apply_preset(CASES[2].label, q_init(), CASES[2].target)
    assert state.mode == Mode.POSE
    pose = state.pose_target
    found = ROBIN.solve_pose(pose.position, pose.euler_xyz, pose.q1, q_ref=state.q)[pose.branch]
    assert np.max(np.abs(wrap_angle(found - state.joints))) < 1e-9


def test_a_burst_is_coalesced_to_the_latest_target() -> None:
    c = Controller(ROBIN, q_init())
    gate, entered = threading.Event(), threading.Event()

    def slow_listener(state: RobotState) -> None:
        if state.version == 1:
            entered.set()
            gate.wait(5.0)  # the first solve is still on screen while the burst arrives

    c.subscribe(slow_listener)
    first = threading.Thread(target=c.request_shape, kwargs={"r3": 0.41})
    first.start()
    assert entered.wait(5.0)
    values = np.linspace(0.42, 0.46, 20)
    for v in values:
        c.request_shape(r3=float(v))  # each returns at once: the solver is busy
    c.request_shape(alpha=1.4)  # another coordinate in the same burst is merged, not lost
    gate.set()
    first.join(5.0)
    assert c.wait_idle()
    state = c.state
    assert c.requests == 22 and c.solves == 2
    assert state.shape_target[3] == values[-1] and state.shape_target[5] == 1.4
    assert state.status.ok and np.max(shape_error(ROBIN, state.q, state.shape_target)) <= FK_TOLERANCE


def test_concurrent_requests_from_many_threads_end_on_the_last_target() -> None:
    c = Controller(ROBIN, q_init())
    versions: list[int] = []
    c.subscribe(lambda s: (_checked(ROBIN, s), versions.append(s.version)))
    barrier = threading.Barrier(16)

    def operator(k: int) -> None:
        barrier.wait()
        for i in range(25):
            c.request_shape(r3=0.41 + 0.001 * ((k * 25 + i) % 60), origin="gui")

    threads = [threading.Thread(target=operator, args=(k,)) for k in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30.0)
    assert c.wait_idle()
    state = c.state
    assert c.requests == 400 and c.solves <= c.requests
    assert versions == sorted(versions) and versions[-1] == state.version  # listeners see commits in order
    assert state.status.ok and np.max(shape_error(ROBIN, state.q, state.shape_target)) <= FK_TOLERANCE


def test_a_listener_cannot_issue_a_command() -> None:
    c = Controller(ROBIN, q_init())
    errors: list[Exception] = []

    def listener(state: RobotState) -> None:
        try:
            c.set_mode(Mode.POSE)
        except RuntimeError as exc:
            errors.append(exc)

    c.subscribe(listener)
    c.request_shape(r3=0.45)
    assert errors and c.state.mode == Mode.SHAPE


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
)
def test_segment_axis_distance_is_the_minimum_over_the_segment(a: list[float], b: list[float]) -> None:
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    points = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
    sampled = np.min(np.hypot(points[:, 0], points[:, 1]))
    exact = segment_axis_distance(a, b)
    assert exact <= sampled + 1e-12
    assert sampled - exact <= 1e-3 * max(1.0, np.linalg.norm(np.subtract(b, a)))


def test_clearance_finds_the_link_inside_the_pipe() -> None:
    frames = ROBIN.frames([0.0, 0.0, math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0])
    c = body_clearance(frames, 0.36)
    assert set(c.inside) == {"link5", "link7"} and c.link == "link5" and c.value < 0
    start = body_clearance(ROBIN.frames(q_init()), 0.36)
    assert start.inside == () and start.value > 0 and abs(start.probe) < 1e-4  # the probe touches
    with pytest.raises(ValueError):
        body_clearance(frames[:7], 0.36)
