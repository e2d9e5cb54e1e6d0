"""Algorithms 2 and 3: the shape coordinates x, y, z, r3, r5, alpha and their inverse."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import pinocchio as pin
from eigenpy import PartialPivLU
from numpy.typing import ArrayLike

from robin_viewer.geometry import FloatArray, wrap_angle
from robin_viewer.model import Unreachable, joint_batch, joint_vector

if TYPE_CHECKING:
    from robin_viewer.model import Robin

SHAPE_NAMES = ("x", "y", "z", "r3", "r5", "alpha")
_FREE = np.array([0, 2, 3, 4, 5])  # Q_13456: the joints Newton-Raphson moves (eq. 21)
_EMBED = np.eye(7)[:, _FREE]  # Q_13456 step -> 7-joint step
_NEWTON_ROWS = [0, 1, 2, 4, 5]  # X_12356: x, y, z, r5, alpha
MAX_STEP = 2.0  # rad: a longer Newton step is scaled down (far from the solution it is not to be trusted)
DAMPING = 1e-3  # damped least squares where the Jacobian is (near) singular
SLACK = 1e-12  # m: a target on the boundary of the workspace, up to rounding, is inside it


@dataclass(frozen=True)
class ShapeSolution:
    """Result of Algorithm 3. `residual` is the max-abs error over x, y, z, r5, alpha (r3 is exact, eq. 20)."""

    q: FloatArray
    iterations: int
    residual: float
    converged: bool
    message: str = ""


def _alpha(o7: ArrayLike, z7: ArrayLike) -> float:
    """eq. (17)-(19): angle of z7 in the tangent plane at O7, from x_t towards the pipe axis."""
    phi = math.atan2(o7[1], o7[0])
    u = -math.sin(phi) * z7[0] + math.cos(phi) * z7[1]  # z7 . x_t
    return math.atan2(z7[2], u)  # eq. (19): z7 . y_t = z7[3], ERRATA 3


def shape_coordinates(robin: Robin, q: ArrayLike) -> FloatArray:
    """Algorithm 2: x, y, z (eq. 14), r3 (eq. 15), r5 (eq. 16), alpha (eq. 17-19); q7 plays no part."""
    t = robin.frames(joint_vector(q))
    o3, o5, o7, z7 = t[3, :3, 3], t[5, :3, 3], t[7, :3, 3], t[7, :3, 2]
    return np.array([o7[0], o7[1], o7[2], math.hypot(o3[0], o3[1]), math.hypot(o5[0], o5[1]), _alpha(o7, z7)])


def shape_coordinates_batch(robin: Robin, q: ArrayLike) -> FloatArray:
    """Algorithm 2 for N joint vectors: (N, 7) -> (N, 6) x, y, z, r3, r5, alpha.

    The same quantities as `Robin.shape_coordinates` (eq. 14-19), taken from `frames_batch`:
    r3, r5 are the distances of O3, O5 from z0; alpha = atan2(z7 . y_t, z7 . x_t) in the
    tangent plane at O7, with y_t = z0 (eq. 17, 19; ERRATA 3).
    """
    qb = joint_batch(q)
    if qb.shape[0] == 0:
        return np.zeros((0, 6))
    t = robin.frames_batch(qb)
    o3, o5, o7, z7 = t[:, 3, :3, 3], t[:, 5, :3, 3], t[:, 7, :3, 3], t[:, 7, :3, 2]
    phi = np.arctan2(o7[:, 1], o7[:, 0])
    u = -np.sin(phi) * z7[:, 0] + np.cos(phi) * z7[:, 1]
    out = np.empty((qb.shape[0], 6))
    out[:, :3] = o7
    out[:, 3] = np.hypot(o3[:, 0], o3[:, 1])
    out[:, 4] = np.hypot(o5[:, 0], o5[:, 1])
    out[:, 5] = np.arctan2(z7[:, 2], u)
    return out


def shape_difference(achieved: ArrayLike, target: ArrayLike) -> FloatArray:
    """achieved - target for (..., 6) shape coordinates, the alpha difference wrapped (ERRATA 8)."""
    diff = np.asarray(achieved, dtype=float) - np.asarray(target, dtype=float)
    diff[..., 5] = wrap_angle(diff[..., 5])
    return diff


_M_FIXED = np.hstack([np.eye(5, 3), np.zeros((5, 3))])
_M_VARIABLE = np.ravel_multi_index(
    ([0, 0, 1, 1, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 4], [4, 5, 3, 5, 3, 4, 0, 1, 3, 4, 0, 1, 3, 4, 5]), (5, 6)
)


class _NewtonModel:
    """F(Q_13456) of eq. (21) and its Jacobian G (eq. 22), from pinocchio's joint Jacobians.

    Scalars stay Python floats: on 5 numbers, numpy's per-call overhead would dominate.
    """

    def __init__(self, robin: Robin) -> None:
        rb = robin.rigid_body
        self.model, self.data = rb.model, rb.data
        self.l4 = robin.lengths[3]
        # views into data: pinocchio updates them in place, which saves two wrapper objects per call
        # joint 7's frame is T_6^0 Rz(q7): origin O6 = O5 (d6 = 0), z axis z6 = z7 (alpha7 = 0)
        placement = self.data.oMi[7]
        self._o5_view, self._z7_view = placement.translation, placement.rotation[:, 2]
        self._j_world = self.data.J
        self._jacobian_is_current = False

    def values(self, q: FloatArray, with_jacobian: bool = False) -> list[float]:
        """x, y, z, r5, alpha at q; with_jacobian also keeps what `jacobian` needs at this q."""
        if with_jacobian:
            pin.computeJointJacobians(self.model, self.data, q)  # forward kinematics included
        else:
            pin.forwardKinematics(self.model, self.data, q)
        self._jacobian_is_current = with_jacobian
        self._o5, self._z7 = o5, z7 = self._o5_view.tolist(), self._z7_view.tolist()
        o7 = [o5[0] + self.l4 * z7[0], o5[1] + self.l4 * z7[1], o5[2] + self.l4 * z7[2]]
        return [o7[0], o7[1], o7[2], math.hypot(o5[0], o5[1]), _alpha(o7, z7)]

    def jacobian(self, q: FloatArray | None = None) -> FloatArray:
        """G = dF/dQ_13456 (5 x 5) as M @ J, J the 5 free columns of pinocchio's joint Jacobians.

        J is in the world frame (data.J: each joint's twist (v, w) at the world origin), so a
        point P moves by v + w x P and an axis z by w x z. Without q: at the point of the
        last `values(q, with_jacobian=True)`.
        """
        if q is not None:
            self.values(q, with_jacobian=True)
        if not self._jacobian_is_current:
            raise RuntimeError("the Jacobian needs values(q, with_jacobian=True) at this q first")
        (p0, p1, p2), (a, b, c) = self._o5, self._z7
        l4 = self.l4
        x, y, z = p0 + l4 * a, p1 + l4 * b, p2 + l4 * c  # O7
        rho2 = x * x + y * y
        rho = math.sqrt(rho2)
        cphi, sphi = x / rho, y / rho
        u, v = -sphi * a + cphi * b, c  # alpha = atan2(v, u), eq. (19)
        w_t = cphi * a + sphi * b
        n2 = u * u + v * v
        r5 = math.hypot(p0, p1)
        n0, n1 = p0 / r5, p1 / r5  # d r5 = n . d O5
        # d alpha = a_o . d O7 + a_z . d z7 (a_o in the plane: z7 . y_t does not depend on phi)
        k = v * w_t / (rho2 * n2)
        ao0, ao1 = -k * y, k * x
        az0, az1, az2 = v * sphi / n2, -v * cphi / n2, u / n2
        # rows of M: [I, -[O7]x]; [n, O5 x n]; [a_o, O7 x a_o + z7 x a_z]; fixed entries in _M_FIXED
        m = _M_FIXED.copy()
        m.flat[_M_VARIABLE] = [
            z, -y, -z, x, y, -x,
            n0, n1, -p2 * n1, p2 * n0,
            ao0, ao1, -z * ao1 + b * az2 - c * az1, z * ao0 + c * az0 - a * az2, x * ao1 - y * ao0 + a * az1 - b * az0,
        ]  # fmt: skip
        return m.dot(self._j_world.take(_FREE, axis=1))


def _finite_difference_jacobian(newton: _NewtonModel, q: FloatArray, f0: list[float], step: float) -> FloatArray:
    """The report's one-step estimate of G (note under Algorithm 3)."""
    g = np.empty((5, 5))
    for col, joint in enumerate(_FREE):
        qh = q.copy()
        qh[joint] += step
        df = [fh - f for fh, f in zip(newton.values(qh), f0)]
        df[4] = wrap_angle(df[4])
        g[:, col] = df
    return g / step


def q2_from_r3(robin: Robin, r3: float, q2_init: float) -> float:
    """eq. (20), corrected (ERRATA 2): C2 = +-sqrt(L1^2 + L2^2 - r3^2) / L2, signs from q2_init."""
    l1, l2 = robin.lengths[0], robin.lengths[1]
    c2 = min(1.0, math.sqrt(max(0.0, l1 * l1 + l2 * l2 - r3 * r3)) / l2)
    c2 = c2 if math.cos(q2_init) >= 0 else -c2
    s2 = math.sqrt(max(0.0, 1.0 - c2 * c2))
    s2 = s2 if math.sin(q2_init) >= 0 else -s2
    return math.atan2(s2, c2)


def check_shape_target(robin: Robin, target: ArrayLike) -> list[float]:
    """The target as 6 floats; Unreachable for what no joint vector can reach."""
    arr = np.asarray(target, dtype=float)
    if arr.shape != (6,):
        raise ValueError(f"a shape target is x, y, z, r3, r5, alpha: 6 numbers, got shape {arr.shape}")
    x = arr.tolist()
    if not all(map(math.isfinite, x)):
        bad = [n for n, v in zip(SHAPE_NAMES, x) if not math.isfinite(v)]
        raise ValueError(f"shape target has non-finite {', '.join(bad)}")
    l1, l2, l3, l4 = robin.lengths
    r3, r5 = x[3], x[4]
    lo, hi = robin.r3_range
    if not lo - SLACK <= r3 <= hi + SLACK:
        raise Unreachable("r3", f"r3 = {r3:.4f} m is outside the reachable range [{lo:.4f}, {hi:.4f}] m (eq. 15)")
    if not max(0.0, r3 - l3) - SLACK <= r5 <= r3 + l3 + SLACK:
        raise Unreachable(
            "r5",
            f"r5 = {r5:.4f} m: O5 is L3 = {l3} m from O3, so with r3 = {r3:.4f} m it must lie in "
            f"[{max(0.0, r3 - l3):.4f}, {r3 + l3:.4f}] m",
        )
    r7 = math.hypot(x[0], x[1])
    if r7 < 1e-9:
        raise Unreachable("position", "position on the pipe axis (x = y = 0): alpha is undefined there (eq. 17)")
    if abs(r7 - r5) > l4 + SLACK:
        raise Unreachable(
            "r5",
            f"r5 = {r5:.4f} m: the probe is {r7:.4f} m from the axis and L4 = {l4} m from O5, "
            f"so r5 must lie in [{max(0.0, r7 - l4):.4f}, {r7 + l4:.4f}] m",
        )
    # O3 lies on the circle of radius r3 at height L2 C2 = +-sqrt(L1^2 + L2^2 - r3^2), eq. (15)
    z3 = math.sqrt(max(0.0, l1 * l1 + l2 * l2 - r3 * r3))
    gap = min(math.hypot(r7 - r3, x[2] - z3), math.hypot(r7 - r3, x[2] + z3))
    if gap > l3 + l4 + SLACK:
        raise Unreachable(
            "position",
            f"position ({x[0]:.4f}, {x[1]:.4f}, {x[2]:.4f}) m is {gap:.4f} m from the elbow O3, "
            f"beyond L3 + L4 = {l3 + l4:.4f} m",
        )
    return x


def solve_shape(
    robin: Robin,
    target: ArrayLike,
    q_init: ArrayLike,
    *,
    gain: float = 1.0,
    tolerance: float = 1e-10,
    max_iterations: int = 30,
    jacobian: Literal["analytic", "finite_difference"] = "analytic",
    fd_step: float = 1e-6,
    stop: Literal["max_abs", "squared"] = "max_abs",
) -> ShapeSolution:
    """Algorithm 3: q for x, y, z, r3, r5, alpha, from q_init (6 or 7 entries; q7 is set to 0).

    q2 is analytic from r3 (eq. 20, corrected); Newton-Raphson (eq. 23, with `gain`) moves
    q1, q3..q6 until the max-abs residual is <= `tolerance` (`stop="squared"`: the report's
    e = r^T r < tolerance). Raises Unreachable for targets outside the workspace.
    """
    x = check_shape_target(robin, target)
    try:
        q = joint_vector(q_init)
    except ValueError as exc:
        raise ValueError(f"q_init: {exc}") from None
    q[6] = 0.0  # Algorithm 3
    q[1] = q2_from_r3(robin, x[3], q[1])
    newton = robin.rigid_body.per_thread("newton", lambda: _NewtonModel(robin))
    goal = [x[i] for i in _NEWTON_ROWS]

    g0, g1, g2, g3, g4 = goal

    def residual_of(f: list[float]) -> list[float]:
        return [g0 - f[0], g1 - f[1], g2 - f[2], g3 - f[3], wrap_angle(g4 - f[4])]  # alpha wrapped, ERRATA 8

    def done(r: list[float], norm: float) -> bool:
        if stop == "squared":
            return norm * norm < tolerance
        return max(map(abs, r)) <= tolerance

    analytic = jacobian == "analytic"
    f = newton.values(q, with_jacobian=analytic)
    r = residual_of(f)
    norm = math.hypot(*r)  # |r|: the backtracking compares it, the report's stop squares it
    iterations = 0
    while not done(r, norm) and iterations < max_iterations:
        iterations += 1
        g = newton.jacobian() if analytic else _finite_difference_jacobian(newton, q, f, fd_step)
        step = _newton_step(g, r)
        if gain != 1.0:
            step = gain * step
        # backtrack until the squared residual drops; a step that cannot is the end
        for _ in range(10):
            q_new = q + _EMBED.dot(step)
            # the Jacobian is taken at each trial point: the accepted one needs it next
            f_new = newton.values(q_new, with_jacobian=analytic)
            r_new = residual_of(f_new)
            norm_new = math.hypot(*r_new)
            if norm_new < norm:
                break
            step = 0.5 * step
        else:
            break
        q, f, r, norm = q_new, f_new, r_new, norm_new
    # r3 is exact by construction (eq. 20); the others come from the iterations
    # q is the iterate with the lowest residual: it only ever decreases
    converged = done(r, norm)
    abs_r = [abs(v) for v in r]
    residual = max(abs_r)
    message = ""
    if not converged:
        worst = SHAPE_NAMES[_NEWTON_ROWS[abs_r.index(residual)]]
        message = (
            f"no convergence in {iterations} iterations: residual {residual:.2e} in {worst} "
            "(the target may be out of reach from this start)"
        )
    elif robin.limits is not None and (violation := robin.limit_violation(q)) is not None:
        converged, message = False, violation
    return ShapeSolution(wrap_angle(q), iterations, residual, converged, message)


def _newton_step(g: FloatArray, r: list[float]) -> FloatArray:
    """G^-1 r (eq. 23), or a damped least-squares step where G is near singular; length <= MAX_STEP."""
    # Eigen's LU (eigenpy ships with pinocchio): a third of np.linalg.solve's call overhead
    step = PartialPivLU(g).solve(np.asarray(r))
    norm = math.sqrt(step.dot(step))
    if not norm <= MAX_STEP:  # a singular G gives inf or NaN, which this catches too
        step = g.T @ np.linalg.solve(g @ g.T + DAMPING**2 * np.eye(5), r)
        norm = np.linalg.norm(step)
        if norm > MAX_STEP:
            step *= MAX_STEP / norm
    return step
