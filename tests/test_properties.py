"""Property tests (issue 5, item 3): the kinematics on inputs hypothesis chooses.

Deterministic (derandomize, no example database) and bounded, so the file runs in seconds.
- Algorithm 1 round trips FK -> IK on random geometries (each link 0.05-1 m).
- The singular configurations: q4 = 0 or pi (arm stretched), q6 = 0 or pi (wrist aligned),
  Euler beta = +-90 deg: no exception, no NaN, a valid solution wherever one exists.
- Algorithm 3 from warm starts 0.05 rad away converges to 1e-10.
- Unreachable shape targets raise Unreachable naming the coordinate.
- The GUI controller under random event sequences never shows a NaN and holds FK-confirmed joints.
"""

from __future__ import annotations

import math

import numpy as np
from angles import angle_distance
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from robin_viewer import BRANCHES, SHAPE_NAMES, Robin, Unreachable
from robin_viewer.geometry import euler_xyz_to_matrix, matrix_to_euler_xyz, rotation_error, wrap_angle

PROPERTY = settings(
    derandomize=True, database=None, deadline=None, max_examples=150, suppress_health_check=[HealthCheck.too_slow]
)
# m per metre of reach, and rad: "~1e-9". The library takes |S4|, |S6| < 1e-9 as singular and keeps
# the reference q3 / q5 there, so the branch of the other sign is off by up to 2 |S| = 2e-9.
POSE_TOL = 3e-9
SHAPE_TOL = 1e-10

angles = st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)
joints = st.lists(angles, min_size=7, max_size=7).map(np.array)
link = st.floats(0.05, 1.0, allow_nan=False, allow_infinity=False)
geometries = st.tuples(link, link, link, link)
half_pi = st.sampled_from([math.pi / 2, -math.pi / 2])


def pose_gap(robin: Robin, q: np.ndarray, position: np.ndarray, rotation: np.ndarray) -> tuple[float, float]:
    """Position error relative to the arm's reach, and rotation error (rad), of q against a pose."""
    t = robin.forward(q)
    return float(np.linalg.norm(t[:3, 3] - position)) / max(1.0, robin.reach), rotation_error(t[:3, :3], rotation)


def assert_sound(robin: Robin, solutions, position: np.ndarray, rotation: np.ndarray) -> list[np.ndarray]:
    """Every branch is a finite, wrapped q reproducing the pose, or None with a reason."""
    assert list(solutions) == list(BRANCHES)
    found = []
    for branch, q in solutions.items():
        if q is None:
            assert solutions.reasons.get(branch), branch
            continue
        assert q.shape == (7,) and np.all(np.isfinite(q)), (branch, q)
        assert np.all(q > -math.pi) and np.all(q <= math.pi), (branch, q)
        gap = pose_gap(robin, q, position, rotation)
        assert max(gap) < POSE_TOL, (branch, q, gap)
        found.append(q)
    return found


def assert_batch_agrees(robin: Robin, position: np.ndarray, euler: np.ndarray, q1: float, solutions) -> None:
    q, valid = robin.solve_pose_batch(position[None], euler[None], np.array([q1]))
    assert not np.isnan(q[valid]).any()
    assert list(valid[0]) == [solutions[b] is not None for b in BRANCHES]


# -- Algorithm 1 ------------------------------------------------------------------------
@PROPERTY
@given(geometries, joints)
def test_fk_ik_round_trip_on_random_geometries(lengths, q):
    robin = Robin(lengths=lengths)
    t = robin.forward(q)
    euler = matrix_to_euler_xyz(t[:3, :3])
    solutions = robin.solve_pose(t[:3, 3], euler, q[0], q_ref=q)
    found = assert_sound(robin, solutions, t[:3, 3], t[:3, :3])
    assert found, solutions.reasons  # FK of a joint vector: the pose exists with this q1
    # away from the singularities the joints themselves come back as one of the branches
    if abs(math.sin(q[3])) > 1e-3 and abs(math.sin(q[5])) > 1e-3:
        assert min(angle_distance(qs, wrap_angle(q)) for qs in found) < 1e-6


@PROPERTY
@given(
    geometries,
    joints,
    st.sampled_from(["q4", "q6", "both"]),
    st.sampled_from([0.0, math.pi]),
    st.sampled_from([0.0, math.pi]),
    st.booleans(),
)
def test_singular_configurations_give_valid_solutions(lengths, q, which, q4, q6, with_reference):
    """q4 = 0 or pi (S4 = 0), q6 = 0 or pi (S6 = 0): eqs. (7) and (10) would divide by zero."""
    robin = Robin(lengths=lengths)
    q = q.copy()
    if which in ("q4", "both"):
        q[3] = q4
    if which in ("q6", "both"):
        q[5] = q6
    t = robin.forward(q)
    euler = matrix_to_euler_xyz(t[:3, :3])
    solutions = robin.solve_pose(t[:3, 3], euler, q[0], q_ref=q if with_reference else None)
    found = assert_sound(robin, solutions, t[:3, 3], t[:3, :3])
    assert found, solutions.reasons
    assert_batch_agrees(robin, t[:3, 3], euler, q[0], robin.solve_pose(t[:3, 3], euler, q[0]))


@PROPERTY
@given(geometries, joints, angles, half_pi, angles)
def test_euler_beta_90_degrees(lengths, q, alpha, beta, gamma):
    """beta = +-90 deg, where XYZ Euler angles leave only alpha +- gamma defined.

    The pose is built to be reachable: O5 from q1..q4, then O7 = O5 + L4 z7 (the spherical
    wrist reaches every orientation).
    """
    robin = Robin(lengths=lengths)
    euler = np.array([alpha, beta, gamma])
    rotation = euler_xyz_to_matrix(euler)
    o5 = robin.frames(q)[5, :3, 3]  # O5 depends on q1..q4 only
    position = o5 + robin.lengths[3] * rotation[:, 2]
    solutions = robin.solve_pose(position, euler, q[0])
    found = assert_sound(robin, solutions, position, rotation)
    assert found, solutions.reasons
    assert_batch_agrees(robin, position, euler, q[0], solutions)
    # the Euler angles read back from a solution describe the same rotation
    back = matrix_to_euler_xyz(robin.forward(found[0])[:3, :3])
    assert np.all(np.isfinite(back))
    assert rotation_error(euler_xyz_to_matrix(back), rotation) < POSE_TOL


@PROPERTY
@given(
    geometries,
    st.lists(st.floats(-5.0, 5.0, allow_nan=False), min_size=3, max_size=3).map(np.array),
    st.lists(angles, min_size=3, max_size=3).map(np.array),
    angles,
)
def test_any_pose_gives_valid_branches_or_reasons(lengths, position, euler, q1):
    """Poses anywhere, mostly out of reach: never an exception or a NaN."""
    robin = Robin(lengths=lengths)
    solutions = robin.solve_pose(position, euler, q1)
    assert_sound(robin, solutions, position, euler_xyz_to_matrix(euler))
    assert_batch_agrees(robin, position, euler, q1, solutions)


# -- Algorithm 3 ------------------------------------------------------------------------
def well_posed_shape(robin: Robin, q: np.ndarray, start: np.ndarray) -> bool:
    """Whether Newton-Raphson from `start` is meant to reach the target of q quadratically.

    - eq. (20) takes the signs of C2 and S2 from the start: a start in another quadrant of q2
      (q within 0.05 rad of q2 = k pi/2) aims at the mirror configuration, not at q;
    - G (eq. 22) must be regular at q, and the probe off the pipe axis (eq. 17 needs phi).
    """
    from robin_viewer.shape import _NewtonModel

    if np.sign(math.cos(q[1])) != np.sign(math.cos(start[1])) or np.sign(math.sin(q[1])) != np.sign(math.sin(start[1])):
        return False
    target = robin.shape_coordinates(q)
    if math.hypot(target[0], target[1]) < 1e-3 or target[4] < 1e-3:
        return False
    sigma = np.linalg.svd(_NewtonModel(robin).jacobian(q), compute_uv=False)
    return sigma[-1] > 1e-2 * max(1.0, sigma[0])


@PROPERTY
@given(
    st.one_of(st.just((0.4, 0.3, 0.3, 0.3)), geometries),
    joints,
    st.lists(st.sampled_from([-1.0, 1.0]), min_size=6, max_size=6).map(np.array),
)
def test_solve_shape_converges_from_warm_starts(lengths, q, signs):
    """A start 0.05 rad away on every joint, from a reachable target: Newton converges to 1e-10."""
    robin = Robin(lengths=lengths)
    q = q.copy()
    q[6] = 0.0
    start = q.copy()
    start[:6] += 0.05 * signs
    assume(well_posed_shape(robin, q, start))
    target = robin.shape_coordinates(q)
    solution = robin.solve_shape(target, start)
    assert solution.converged, solution.message
    assert solution.residual <= SHAPE_TOL
    assert np.all(np.isfinite(solution.q)) and solution.q[6] == 0.0
    reached = robin.shape_coordinates(solution.q) - target
    reached[5] = wrap_angle(reached[5])
    assert np.max(np.abs(reached)) <= 10 * SHAPE_TOL, reached


@PROPERTY
@given(joints, st.lists(st.sampled_from([-1.0, 1.0]), min_size=6, max_size=6).map(np.array))
def test_solve_shape_from_any_warm_start_is_finite(q, signs):
    """Without the preconditions above (singular targets, q2 near k pi/2): no exception, no NaN,
    and what it calls converged is converged."""
    robin = Robin()
    q = q.copy()
    q[6] = 0.0
    target = robin.shape_coordinates(q)
    assume(math.hypot(target[0], target[1]) >= 1e-9)  # on the axis alpha is undefined: Unreachable
    start = q.copy()
    start[:6] += 0.05 * signs
    solution = robin.solve_shape(target, start)
    assert np.all(np.isfinite(solution.q)) and math.isfinite(solution.residual)
    reached = robin.shape_coordinates(solution.q) - target
    reached[5] = wrap_angle(reached[5])
    assert abs(np.max(np.abs(reached)) - solution.residual) < 1e-12, (reached, solution.residual)
    assert solution.converged == (solution.residual <= SHAPE_TOL), solution.message


@st.composite
def unreachable_shape_targets(draw):
    """(lengths, target, coordinate): a target outside the workspace and the coordinate to blame."""
    lengths = draw(geometries)
    l1, l2, l3, l4 = lengths
    lo, hi = l1, math.hypot(l1, l2)
    kind = draw(st.sampled_from(["r3 low", "r3 high", "r5 low", "r5 high", "axis", "z"]))
    r3 = draw(st.floats(lo, hi))
    alpha = draw(angles)
    phi = draw(angles)
    r7 = draw(st.floats(0.01, 3.0))
    z = draw(st.floats(-3.0, 3.0))
    r5 = draw(st.floats(max(0.0, r3 - l3), r3 + l3))
    coordinate = {"axis": "position", "z": "position"}.get(kind, kind.split()[0])
    if kind == "r3 low":
        r3 = draw(st.floats(0.0, lo * (1 - 1e-6)))
    elif kind == "r3 high":
        r3 = draw(st.floats(hi * (1 + 1e-6), 10.0))
    elif kind == "r5 low":
        assume(r3 - l3 > 1e-6)
        r5 = draw(st.floats(0.0, (r3 - l3) * (1 - 1e-6)))
    elif kind == "r5 high":
        r5 = draw(st.floats((r3 + l3) * (1 + 1e-6), 10.0))
    elif kind == "axis":
        r7 = 0.0
    else:  # r3, r5 and r7 agree, but the probe is beyond L3 + L4 of the elbow O3
        r7 = draw(st.floats(max(0.0, r5 - l4) + 1e-3, r5 + l4))
        z3 = math.sqrt(max(0.0, l1 * l1 + l2 * l2 - r3 * r3))
        z = z3 + l3 + l4 + draw(st.floats(1e-3, 3.0))
        z = z if draw(st.booleans()) else -z
    target = [r7 * math.cos(phi), r7 * math.sin(phi), z, r3, r5, alpha]
    return lengths, target, coordinate


@PROPERTY
@given(unreachable_shape_targets(), joints)
def test_unreachable_shape_targets_name_the_coordinate(case, q_init):
    lengths, target, coordinate = case
    robin = Robin(lengths=lengths)
    try:
        robin.solve_shape(target, q_init)
    except Unreachable as error:
        assert error.coordinate == coordinate, (error.coordinate, str(error))
        assert isinstance(error, ValueError) and str(error)
    else:
        raise AssertionError(f"no Unreachable for {target} ({coordinate})")


# -- the GUI controller (robin_viewer/app/controller.py) ----------------------------------
slider = st.floats(-4.0, 4.0, allow_nan=False)  # any slider value, most of them out of reach
small = st.floats(-0.01, 0.01, allow_nan=False)  # one slider step / one gizmo increment
controller_events = st.one_of(
    st.tuples(st.just("shape"), st.sampled_from(SHAPE_NAMES), slider),
    st.tuples(st.just("shape step"), st.sampled_from(SHAPE_NAMES), small),
    st.tuples(st.just("pose"), st.integers(0, 6), slider),
    st.tuples(st.just("pose step"), st.integers(0, 6), small),
    st.tuples(st.just("joint"), st.integers(1, 7), slider),
    st.tuples(st.just("branch"), st.sampled_from(BRANCHES)),
    st.tuples(st.just("gizmo drag"), st.lists(st.tuples(small, small, small), min_size=1, max_size=5)),
    st.tuples(st.just("gizmo jump"), st.tuples(slider, slider, slider), st.tuples(angles, angles, angles)),
    st.tuples(st.just("non-finite"), st.sampled_from(["shape", "pose", "joints"])),
)
# a session: stretches of events, each after a mode switch (events of a hidden mode are dropped)
sessions = st.lists(
    st.tuples(st.sampled_from(["Shape", "Full pose", "Joints"]), st.lists(controller_events, max_size=6)),
    min_size=1,
    max_size=5,
).map(lambda stretches: [e for mode, events in stretches for e in [("mode", mode), *events]])


def _send(controller, event) -> None:
    """One GUI event, as app/controls.py sends it."""
    from robin_viewer.app.controller import POSE_NAMES, Mode

    state, kind = controller.state, event[0]
    if kind == "mode":
        controller.set_mode(event[1])
    elif kind == "shape":
        controller.request_shape(origin="gui", **{event[1]: event[2]})
    elif kind == "shape step":
        value = state.shape_target[SHAPE_NAMES.index(event[1])] + event[2]
        controller.request_shape(origin="gui", **{event[1]: value})
    elif kind == "pose":
        controller.request_pose(origin="gui", **{POSE_NAMES[event[1]]: event[2]})
    elif kind == "pose step":
        value = state.pose_target.values()[event[1]] + event[2]
        controller.request_pose(origin="gui", **{POSE_NAMES[event[1]]: value})
    elif kind == "joint":
        controller.request_joints(origin="gui", **{f"q{event[1]}": event[2]})
    elif kind == "branch":
        controller.request_pose(branch=event[1], origin="gui")
    elif kind == "gizmo drag":  # the updates of one drag, each from the target the last one left
        for dx, dy, dz in event[1]:
            now = controller.state
            if now.mode == Mode.SHAPE:
                x, y, z = now.shape_target[:3]
                controller.request_shape(origin="gizmo", x=x + dx, y=y + dy, z=z + dz)
            else:
                p = now.pose_target.position
                controller.request_pose(position=(p[0] + dx, p[1] + dy, p[2] + dz), origin="gizmo")
    elif kind == "gizmo jump":
        if state.mode == Mode.SHAPE:
            controller.request_shape(origin="gizmo", x=event[1][0], y=event[1][1], z=event[1][2])
        else:
            controller.request_pose(position=event[1], euler_xyz=event[2], origin="gizmo")
    else:  # a NaN or infinity from anywhere is refused and changes nothing
        send = {
            "shape": lambda: controller.request_shape(r5=math.nan),
            "pose": lambda: controller.request_pose(q1=math.inf),
            "joints": lambda: controller.request_joints(q4=-math.inf),
        }[event[1]]
        try:
            send()
        except ValueError:
            pass
        else:
            raise AssertionError(f"a non-finite {event[1]} value was accepted")
        assert controller.state == state


def _confirmed(robin: Robin, state, before) -> None:
    """The state holds finite joints that FK confirms against the target that produced them."""
    from robin_viewer.app.controller import FK_TOLERANCE, Mode

    q = np.array(state.q)
    assert q.shape == (7,) and np.all(np.isfinite(q)) and np.all(np.isfinite(robin.frames(q)))
    if not state.status.ok:  # an unreachable target: the last valid pose is held, the coordinate named
        assert state.q == before.q, state.status.text
        assert state.status.text
        return
    if state.source == "mode":
        assert state.q == before.q  # switching modes never moves the arm
    elif state.source == "shape":
        assert state.mode == Mode.SHAPE
        d = robin.shape_coordinates(q) - np.array(state.shape_target)
        d[5] = wrap_angle(d[5])
        assert np.max(np.abs(d)) <= FK_TOLERANCE, (d, state.status.text)
    elif state.source == "pose":
        assert state.mode == Mode.POSE
        target = state.pose_target
        gap = pose_gap(robin, q, np.array(target.position), euler_xyz_to_matrix(target.euler_xyz))
        assert max(gap) <= FK_TOLERANCE and abs(wrap_angle(q[0] - target.q1)) <= 1e-12
        assert target.branch in state.reachable
    elif state.source == "joints":
        assert np.max(np.abs(wrap_angle(q - np.array(state.joint_target)))) <= 1e-12


@settings(derandomize=True, database=None, deadline=None, max_examples=80, suppress_health_check=[HealthCheck.too_slow])
@given(sessions)
def test_gui_controller_under_random_events(events):
    """Any slider value (reachable or not), mode switches, branch changes, gizmo drags: the scene
    (every state a listener receives) never gets a NaN, and the held pose is one FK confirms."""
    from robin_viewer.app.controller import Controller
    from robin_viewer.section4 import q_init

    robin = Robin()
    controller = Controller(robin, q_init())
    shown = []
    controller.subscribe(shown.append)
    for event in events:
        before = controller.state
        _send(controller, event)
        assert controller.wait_idle(5.0)
        _confirmed(robin, controller.state, before)
    for state in shown:
        assert np.all(np.isfinite(state.q)) and np.all(np.isfinite(robin.frames(state.q)))
    versions = [state.version for state in shown]
    assert versions == sorted(set(versions))  # one commit at a time, in order
