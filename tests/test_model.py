"""The direct model (eq. 3, 14-16) and the model's input checks."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from robin_viewer import Robin
from robin_viewer.geometry import euler_xyz_to_matrix, matrix_to_euler_xyz, rotation_error, wrap_angle
from robin_viewer.section4 import q_init

rng = np.random.default_rng(20261213)


def dh_product(q: np.ndarray, lengths: tuple[float, ...]) -> np.ndarray:
    """Table 1 and eq. (3) written out independently of the package, row by row."""
    l1, l2, l3, l4 = lengths
    table = [(0, math.pi / 2), (l1, -math.pi / 2), (l2, -math.pi / 2), (0, math.pi / 2), (l3, -math.pi / 2), (0, math.pi / 2), (l4, 0)]
    t = np.eye(4)
    for theta, (d, alpha) in zip(q, table):
        rz = np.array([[math.cos(theta), -math.sin(theta), 0, 0], [math.sin(theta), math.cos(theta), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        tz = np.eye(4)
        tz[2, 3] = d
        rx = np.array([[1, 0, 0, 0], [0, math.cos(alpha), -math.sin(alpha), 0], [0, math.sin(alpha), math.cos(alpha), 0], [0, 0, 0, 1]])
        t = t @ rz @ tz @ rx
    return t


@pytest.mark.parametrize("lengths", [(0.4, 0.3, 0.3, 0.3), (0.5, 0.25, 0.35, 0.2)])
def test_forward_is_the_dh_product(lengths):
    robin = Robin(lengths=lengths)
    for q in rng.uniform(-math.pi, math.pi, (200, 7)):
        np.testing.assert_allclose(robin.forward(q), dh_product(q, lengths), atol=1e-14)
        frames = robin.frames(q)
        np.testing.assert_allclose(frames[7], robin.forward(q), atol=1e-15)
        np.testing.assert_allclose(frames[0], np.eye(4))


def test_batch_forward_and_frames_equal_single():
    robin = Robin()
    q = rng.uniform(-math.pi, math.pi, (300, 7))
    fb, tb = robin.frames_batch(q), robin.forward_batch(q)
    for n in range(len(q)):
        np.testing.assert_allclose(fb[n], robin.frames(q[n]), atol=1e-14)
        np.testing.assert_allclose(tb[n], robin.forward(q[n]), atol=1e-14)


def test_pinocchio_model_agrees_with_dh():
    robin = Robin(lengths=(0.5, 0.25, 0.35, 0.2))
    rb = robin.rigid_body
    for q in rng.uniform(-math.pi, math.pi, (100, 7)):
        pin.framesForwardKinematics(rb.model, rb.data, q)
        np.testing.assert_allclose(rb.data.oMf[rb.tcp].homogeneous, robin.forward(q), atol=1e-12)
        frames = robin.frames(q)
        for k in range(1, 8):  # pinocchio joint k sits at O_{k-1}, turned about z_{k-1}
            np.testing.assert_allclose(rb.data.oMi[k].translation, frames[k - 1][:3, 3], atol=1e-12)
            np.testing.assert_allclose(rb.data.oMi[k].rotation[:, 2], frames[k - 1][:3, 2], atol=1e-12)


def test_section4_q_init_reproduces_the_figures_first_values():
    """ERRATA: FK of Q_init gives O7 = (0.35999, -0.0000148, 0.56121), r3 0.40514, r5 0.42236, alpha 1.57088."""
    robin = Robin()
    x = robin.shape_coordinates(q_init())
    np.testing.assert_allclose(x[:3], [0.36, 0.0, 0.5612], atol=2e-5)  # the report's rounding
    np.testing.assert_allclose(x[:3], [0.35999, -0.0000148, 0.56121], atol=1e-5)
    assert x[3] == pytest.approx(0.4051, abs=1e-4)  # figure 5
    assert x[4] == pytest.approx(0.4224, abs=1e-4)  # figure 6
    assert x[5] == pytest.approx(math.pi / 2, abs=1e-3)  # figure 7
    # the printed 7th entry of Q_init does not change the shape coordinates (q7 turns the probe only)
    printed = q_init()
    printed[6] = 1.9692
    np.testing.assert_allclose(robin.shape_coordinates(printed), x, atol=1e-15)


def test_eq14_to_16_expanded_products_match_fk():
    """Eqs. (14)-(16) as printed, term by term (ERRATA 10)."""
    robin = Robin()
    l1, l2, l3, l4 = robin.lengths
    for q in rng.uniform(-math.pi, math.pi, (200, 7)):
        q[6] = 0.0
        c = np.cos(q)
        s = np.sin(q)
        C1, C2, C3, C4, C5, C6 = c[:6]
        S1, S2, S3, S4, S5, S6 = s[:6]
        x = (
            (((C1 * C2 * C3 - S1 * S3) * C4 + C1 * S2 * S4) * C5 + (-C1 * C2 * S3 - S1 * C3) * S5) * S6
            - (-(C1 * C2 * C3 - S1 * S3) * S4 + C1 * S2 * C4) * C6
        ) * l4 + ((C1 * C2 * C3 - S1 * S3) * S4 - C1 * S2 * C4) * l3 - C1 * S2 * l2 + S1 * l1
        y = (
            (((S1 * C2 * C3 + C1 * S3) * C4 + S1 * S2 * S4) * C5 + (-S1 * C2 * S3 + C1 * C3) * S5) * S6
            - (-(S1 * C2 * C3 + C1 * S3) * S4 + S1 * S2 * C4) * C6
        ) * l4 + ((S1 * C2 * C3 + C1 * S3) * S4 - S1 * S2 * C4) * l3 - S1 * S2 * l2 - C1 * l1
        z = (((S2 * C3 * C4 - C2 * S4) * C5 - S2 * S3 * S5) * S6 - (-S2 * C3 * S4 - C2 * C4) * C6) * l4 + (
            S2 * C3 * S4 + C2 * C4
        ) * l3 + C2 * l2
        r3 = math.sqrt(l1**2 + l2**2 - l2**2 * C2**2)
        r5 = math.sqrt(
            -2 * l3 * S4 * C2 * C3 * S2 * l2
            - 2 * l3**2 * S4 * C2 * C3 * S2 * C4
            + l3**2 + l2**2 + l1**2 - l2**2 * C2**2 - l3**2 * C3**2
            - l3**2 * C2**2 * C3**2 * C4**2
            - 2 * l3 * C4 * l2 * C2**2
            + l3**2 * C4**2 * C3**2 - l3**2 * C4**2 * C2**2 + l3**2 * C2**2 * C3**2
            + 2 * l3 * C4 * l2 - 2 * l3 * S4 * S3 * l1
        )
        np.testing.assert_allclose(robin.shape_coordinates(q)[:5], [x, y, z, r3, r5], atol=1e-13)


def test_alpha_is_the_angle_of_the_last_link_in_the_tangent_plane():
    """eq. (17)-(19): alpha = atan2(z7 . y_t, z7 . x_t), y_t the pipe axis, x_t the circumferential direction."""
    robin = Robin()
    for q in rng.uniform(-math.pi, math.pi, (100, 7)):
        t = robin.forward(q)
        phi = math.atan2(t[1, 3], t[0, 3])
        x_t = np.array([-math.sin(phi), math.cos(phi), 0.0])
        y_t = np.array([0.0, 0.0, 1.0])
        expected = math.atan2(t[:3, 2] @ y_t, t[:3, 2] @ x_t)
        assert robin.shape_coordinates(q)[5] == pytest.approx(expected, abs=1e-14)


def test_joint_vector_inputs():
    robin = Robin()
    q6 = q_init()[:6]
    np.testing.assert_allclose(robin.forward(q6), robin.forward(q_init()))  # 6 entries: q7 = 0
    with pytest.raises(ValueError, match="6 or 7"):
        robin.forward(np.zeros(5))
    with pytest.raises(ValueError, match="non-finite"):
        robin.forward([0, 0, np.nan, 0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"\(N, 7\)"):
        robin.forward_batch(np.zeros((3, 6)))


@pytest.mark.parametrize("lengths", [(0.4, 0.3, 0.3), (0.4, -0.3, 0.3, 0.3), (0.4, 0.3, float("nan"), 0.3)])
def test_bad_lengths_are_refused(lengths):
    with pytest.raises(ValueError, match="lengths"):
        Robin(lengths=lengths)


def test_limits():
    assert Robin().limits is None
    robin = Robin(limits=[(-1.0, 1.0)] * 7)
    assert robin.within_limits(np.zeros(7))
    assert not robin.within_limits([0, 0, 1.5, 0, 0, 0, 0])
    assert "q3" in robin.limit_violation([0, 0, 1.5, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="limits"):
        Robin(limits=[(1.0, -1.0)] * 7)


def test_wrap_angle_range():
    a = np.array([-3 * math.pi, -math.pi, -1e-16, 0.0, math.pi, 3 * math.pi, 7.0])
    w = wrap_angle(a)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-15)
    assert wrap_angle(-math.pi) == math.pi


def test_rotation_error_of_stacks_is_the_angle_of_each_pair():
    a = euler_xyz_to_matrix(rng.uniform(-math.pi, math.pi, (50, 3)))
    turn = rng.uniform(0.0, math.pi, 50)  # each b is a turned by a known angle about an axis
    axis = rng.normal(size=(50, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    b = np.array([_axis_angle(k, t) @ r for k, t, r in zip(axis, turn, a)])
    stacked = rotation_error(b, a)
    assert stacked.shape == (50,)
    np.testing.assert_allclose(stacked, turn, atol=1e-12)
    assert [rotation_error(x, y) for x, y in zip(b, a)] == pytest.approx(list(stacked), abs=1e-15)


def _axis_angle(k: np.ndarray, t: float) -> np.ndarray:
    """Rodrigues: the rotation by t about the unit axis k."""
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(t) * kx + (1.0 - math.cos(t)) * kx @ kx


def test_euler_round_trip_including_the_singularity():
    for e in rng.uniform(-math.pi, math.pi, (200, 3)):
        e[1] /= 2
        r = euler_xyz_to_matrix(e)
        assert rotation_error(euler_xyz_to_matrix(matrix_to_euler_xyz(r)), r) < 1e-12
    for beta in (math.pi / 2, -math.pi / 2):
        r = euler_xyz_to_matrix([0.3, beta, -0.7])
        e = matrix_to_euler_xyz(r)
        assert rotation_error(euler_xyz_to_matrix(e), r) < 1e-12
    # eq. (1): rotate about x, then the new y, then the new z
    a, b, g = 0.3, -0.5, 1.1
    rx = euler_xyz_to_matrix([a, 0, 0])
    ry = euler_xyz_to_matrix([0, b, 0])
    rz = euler_xyz_to_matrix([0, 0, g])
    np.testing.assert_allclose(euler_xyz_to_matrix([a, b, g]), rx @ ry @ rz, atol=1e-15)
    assert rx[1, 2] == pytest.approx(-math.sin(a))
