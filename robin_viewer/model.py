"""The ROBIN arm: its Denavit-Hartenberg table (Table 1) and the direct model, eq. (3)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from robin_viewer.geometry import FloatArray

if TYPE_CHECKING:
    from robin_viewer.pose import PoseSolutions
    from robin_viewer.rigid_body import RigidBodyModel
    from robin_viewer.shape import ShapeSolution

REPORT_LENGTHS = (0.4, 0.3, 0.3, 0.3)  # xi = [L1 L2 L3 L4], section 4
N_JOINTS = 7


class Unreachable(ValueError):
    """A target the arm cannot reach; `coordinate` names the offending coordinate."""

    def __init__(self, coordinate: str, message: str) -> None:
        super().__init__(message)
        self.coordinate = coordinate


@dataclass(frozen=True)
class DHRow:
    """One row of Table 1 (standard D-H): T = Rz(theta) Tz(d) Tx(a) Rx(alpha)."""

    d: float
    a: float
    alpha: float


def dh_table(lengths: tuple[float, float, float, float]) -> tuple[DHRow, ...]:
    """Table 1 for link lengths L1..L4."""
    l1, l2, l3, l4 = lengths
    half = math.pi / 2
    return (
        DHRow(0.0, 0.0, half),
        DHRow(l1, 0.0, -half),
        DHRow(l2, 0.0, -half),
        DHRow(0.0, 0.0, half),
        DHRow(l3, 0.0, -half),
        DHRow(0.0, 0.0, half),
        DHRow(l4, 0.0, 0.0),
    )


def dh_columns(table: tuple[DHRow, ...]) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """d, a, cos(alpha), sin(alpha) of each row; alpha = +-pi/2 gives exact 0 and +-1."""
    d = np.array([row.d for row in table])
    a = np.array([row.a for row in table])
    ca = np.array([round(math.cos(row.alpha), 15) for row in table])
    sa = np.array([round(math.sin(row.alpha), 15) for row in table])
    return d, a, ca, sa


def dh_transforms(theta: FloatArray, columns: tuple[FloatArray, ...]) -> FloatArray:
    """T_i^{i-1} for every joint, eq. (3) with entry (2,4) corrected to a_i s_theta_i.

    theta: (..., 7), columns from `dh_columns` -> (..., 7, 4, 4).
    """
    d, a, ca, sa = columns
    c, s = np.cos(theta), np.sin(theta)
    t = np.zeros(theta.shape + (4, 4))
    t[..., 0, 0] = c
    t[..., 0, 1] = -s * ca
    t[..., 0, 2] = s * sa
    t[..., 0, 3] = a * c
    t[..., 1, 0] = s
    t[..., 1, 1] = c * ca
    t[..., 1, 2] = -c * sa
    t[..., 1, 3] = a * s
    t[..., 2, 1] = sa
    t[..., 2, 2] = ca
    t[..., 2, 3] = d
    t[..., 3, 3] = 1.0
    return t


def joint_vector(q: ArrayLike) -> FloatArray:
    """q as the 7 joint angles: 7 entries, or 6 with q7 = 0 (Algorithm 2/3 convention)."""
    arr = np.asarray(q, dtype=float)
    if arr.shape == (6,):
        arr = np.concatenate((arr, [0.0]))
    elif arr.shape != (N_JOINTS,):
        raise ValueError(f"a joint vector has 6 or 7 entries, got shape {arr.shape}")
    else:
        arr = arr.copy()
    if not all(map(math.isfinite, arr.tolist())):
        raise ValueError(f"joint vector has non-finite entries: {arr.tolist()}")
    return arr


def joint_angles(q: ArrayLike, what: str) -> FloatArray:
    """q as exactly 7 finite joint angles (a copy), or a ValueError that names `what`."""
    arr = np.array(q, dtype=float)
    if arr.shape != (N_JOINTS,) or not all(map(math.isfinite, arr.tolist())):
        raise ValueError(f"{what} must be 7 finite joint angles, got {q!r}")
    return arr


def joint_batch(q: ArrayLike) -> FloatArray:
    """(N, 7) joint vectors, checked like `joint_vector`."""
    arr = np.asarray(q, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != N_JOINTS:
        raise ValueError(f"a batch of joint vectors has shape (N, 7), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("batch of joint vectors has non-finite entries")
    return arr


def _rotate_x(y: FloatArray, z: FloatArray, ca: float, sa: float) -> tuple[FloatArray, FloatArray]:
    """Columns y, z turned by Rx(alpha); Table 1's alphas are 0 and +-pi/2, so skip the zeros."""
    if ca == 0.0:
        return (z, -y) if sa == 1.0 else (-z, y) if sa == -1.0 else (sa * z, -sa * y)
    if sa == 0.0 and ca == 1.0:
        return y, z
    return ca * y + sa * z, ca * z - sa * y


@dataclass(frozen=True)
class Robin:
    """The ROBIN arm with link lengths L1..L4 (metres) and optional joint limits (radians).

    `limits` is None (the report gives none) or seven (lower, upper) pairs.
    """

    lengths: tuple[float, float, float, float] = REPORT_LENGTHS
    limits: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        lengths = tuple(float(v) for v in self.lengths)
        if len(lengths) != 4 or not all(math.isfinite(v) and v > 0 for v in lengths):
            raise ValueError(f"lengths must be four positive numbers L1..L4, got {self.lengths}")
        object.__setattr__(self, "lengths", lengths)
        if self.limits is not None:
            limits = tuple((float(lo), float(hi)) for lo, hi in self.limits)
            if len(limits) != N_JOINTS or not all(lo <= hi for lo, hi in limits):
                raise ValueError("limits must be seven (lower, upper) pairs with lower <= upper")
            object.__setattr__(self, "limits", limits)

    # -- the D-H model ---------------------------------------------------------------
    @functools.cached_property
    def dh(self) -> tuple[DHRow, ...]:
        return dh_table(self.lengths)

    @functools.cached_property
    def _dh_columns(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        return dh_columns(self.dh)

    @functools.cached_property
    def rigid_body(self) -> RigidBodyModel:
        """The same arm as a pinocchio model (Jacobians for Algorithm 3)."""
        from robin_viewer.rigid_body import build_rigid_body_model

        return build_rigid_body_model(self.dh)

    @property
    def r3_range(self) -> tuple[float, float]:
        """Reachable distances of O3 from the pipe axis: [L1, sqrt(L1^2 + L2^2)], eq. (15)."""
        l1, l2 = self.lengths[0], self.lengths[1]
        return l1, math.hypot(l1, l2)

    @property
    def reach(self) -> float:
        """Upper bound on |O7|: the arm stretched out."""
        return float(sum(self.lengths))

    def frames_batch(self, q: ArrayLike, *, last_only: bool = False) -> FloatArray:
        """(N, 7) -> (N, 8, 4, 4): T_0^0 .. T_7^0 for each joint vector (eq. 3).

        The product of eq. (3) is taken column by column: with R_i = R_{i-1} Rz(theta) Rx(alpha),
        x_i = c x + s y, y_i = ca (-s x + c y) + sa z, z_i = -sa (-s x + c y) + ca z and
        O_i = O_{i-1} + d z + a x_i, where x, y, z are the columns of R_{i-1}. On (N, 3)
        arrays that is far cheaper than N products of 4 x 4 matrices.
        """
        qb = joint_batch(q)
        n = qb.shape[0]
        c, s = np.cos(qb)[:, :, None], np.sin(qb)[:, :, None]
        x, y, z = (np.broadcast_to(np.eye(3)[k], (n, 3)) for k in range(3))
        o = np.zeros((n, 3))
        out = np.zeros((n, 1 if last_only else N_JOINTS + 1, 4, 4))
        out[:, :, 3, 3] = 1.0
        if not last_only:
            out[:, 0, :3, :3] = np.eye(3)
        _, _, cos_alpha, sin_alpha = self._dh_columns
        for i, row in enumerate(self.dh):
            ca, sa = float(cos_alpha[i]), float(sin_alpha[i])
            if row.d:
                o = o + row.d * z
            x, y_rz = c[:, i] * x + s[:, i] * y, c[:, i] * y - s[:, i] * x
            y, z = _rotate_x(y_rz, z, ca, sa)
            if row.a:
                o = o + row.a * x
            if not last_only or i == N_JOINTS - 1:
                frame = out[:, -1 if last_only else i + 1]
                frame[:, :3, 0], frame[:, :3, 1], frame[:, :3, 2], frame[:, :3, 3] = x, y, z, o
        return out

    def frames(self, q: ArrayLike) -> FloatArray:
        """(8, 4, 4): T_0^0 .. T_7^0, the products of eq. (3) matrix by matrix."""
        local = dh_transforms(joint_vector(q), self._dh_columns)
        out = np.empty((N_JOINTS + 1, 4, 4))
        out[0] = np.eye(4)
        for i in range(N_JOINTS):
            out[i + 1] = out[i] @ local[i]
        return out

    def forward(self, q: ArrayLike) -> FloatArray:
        """T_7^0 = T_1^0 ... T_7^6, eq. (3)."""
        local = dh_transforms(joint_vector(q), self._dh_columns)
        out = local[0]
        for i in range(1, N_JOINTS):
            out = out @ local[i]
        return out

    def forward_batch(self, q: ArrayLike) -> FloatArray:
        """(N, 7) -> (N, 4, 4) of T_7^0."""
        return self.frames_batch(q, last_only=True)[:, 0]

    def within_limits(self, q: ArrayLike) -> bool:
        if self.limits is None:
            return True
        qv = joint_vector(q)
        return all(lo <= v <= hi for v, (lo, hi) in zip(qv, self.limits))

    def limit_violation(self, q: ArrayLike) -> str | None:
        """Why q breaks the joint limits, or None."""
        if self.limits is None:
            return None
        for i, (v, (lo, hi)) in enumerate(zip(joint_vector(q), self.limits)):
            if not lo <= v <= hi:
                return (
                    f"q{i + 1} = {math.degrees(v):.2f} deg is outside its limits "
                    f"[{math.degrees(lo):.2f}, {math.degrees(hi):.2f}] deg"
                )
        return None

    # -- the report's algorithms (implemented in pose.py and shape.py) ----------------
    def shape_coordinates(self, q: ArrayLike) -> FloatArray:
        """x, y, z, r3, r5, alpha of q (Algorithm 2)."""
        from robin_viewer.shape import shape_coordinates

        return shape_coordinates(self, q)

    def shape_coordinates_batch(self, q: ArrayLike) -> FloatArray:
        """(N, 7) -> (N, 6): Algorithm 2 for N joint vectors."""
        from robin_viewer.shape import shape_coordinates_batch

        return shape_coordinates_batch(self, q)

    def solve_pose(
        self,
        position: ArrayLike,
        euler_xyz: ArrayLike,
        q1: float,
        q_ref: ArrayLike | None = None,
        branches: tuple[tuple[int, int, int], ...] | None = None,
    ) -> PoseSolutions:
        """The 8 branches (or those given) of the analytic inverse model (Algorithm 1)."""
        from robin_viewer.pose import BRANCHES, solve_pose

        return solve_pose(
            self, position, euler_xyz, q1, q_ref=q_ref, branches=BRANCHES if branches is None else branches
        )

    def solve_pose_batch(
        self, positions: ArrayLike, euler_xyz: ArrayLike, q1: ArrayLike
    ) -> tuple[FloatArray, np.ndarray]:
        """Algorithm 1 for N poses: (N, 3), (N, 3), (N,) -> q (N, 8, 7), valid (N, 8)."""
        from robin_viewer.pose import solve_pose_batch

        return solve_pose_batch(self, positions, euler_xyz, q1)

    def solve_shape(self, target: ArrayLike, q_init: ArrayLike, **options: object) -> ShapeSolution:
        """Iterative inverse model for x, y, z, r3, r5, alpha (Algorithm 3)."""
        from robin_viewer.shape import solve_shape

        return solve_shape(self, target, q_init, **options)  # type: ignore[arg-type]
