"""Algorithm 1: the analytic inverse model for a full pose, with q1 as the free parameter.

Two implementations of the same equations: `solve_pose` on Python floats for one pose
(numpy's per-call overhead would cost ten times the arithmetic), `solve_pose_batch`
vectorised over N poses x 8 branches. tests/test_pose.py holds them equal to 1e-12.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from robin_viewer.geometry import FloatArray, euler_xyz_to_matrix, euler_xyz_to_rows, finite_tuple, wrap_angle

if TYPE_CHECKING:
    from robin_viewer.model import Robin

Branch = tuple[int, int, int]
# sol = [i j k]: i picks the sign of C3, j of S4, k of S6; 1 is +, 2 is - (ERRATA 9).
BRANCHES: tuple[Branch, ...] = tuple(itertools.product((1, 2), repeat=3))  # type: ignore[assignment]
_BRANCH_SET = frozenset(BRANCHES)
_SIGN = {1: 1.0, 2: -1.0}

SINGULAR = 1e-9  # |S4| or |S6| below this: eq. (7) / (10) would divide by (almost) zero
C4_ROUNDING = 1e-12  # |C4| up to 1 + this is the boundary of the workspace, not beyond it
# |S3 S4| may exceed the S4 of eq. (6) by this much in S4^2: near S4 = 0, sqrt(1 - C4^2)
# carries an error of sqrt(eps), and raising S4 that little moves O5 by ~1e-14 m.
S4_SQUARED_ROUNDING = 1e-14


@functools.lru_cache(maxsize=256)  # branch subsets repeat (the operator's pick): worth not rebuilding
def _wrists_of(branches: tuple[Branch, ...]) -> dict[tuple[int, int], tuple[int, ...]]:
    """The arm solutions (i, j) the branches need, each with its wrist signs k."""
    return {(i, j): tuple(b[2] for b in branches if b[:2] == (i, j)) for i, j in sorted({b[:2] for b in branches})}


def branch_label(branch: Branch) -> str:
    """sol = [i j k] as the GUI shows it: "1 2 1"."""
    return " ".join(str(v) for v in branch)


def branch_of(q: ArrayLike) -> Branch:
    """Algorithm 1's branch sol = [i j k] of q: signs of C3, S4, S6, 1 for + and 2 for - (ERRATA 9)."""
    q3, q4, q6 = float(q[2]), float(q[3]), float(q[5])  # type: ignore[index]
    return tuple(1 if v >= 0 else 2 for v in (math.cos(q3), math.sin(q4), math.sin(q6)))  # type: ignore[return-value]


@dataclass(frozen=True)
class PoseTarget:
    """Algorithm 1's input: O7 (m), XYZ Euler angles of R_7^0 (rad, eq. 1), the carriage q1 (rad), a branch."""

    position: tuple[float, float, float]
    euler_xyz: tuple[float, float, float]
    q1: float
    branch: Branch

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", finite_tuple(self.position, 3, "pose position"))
        object.__setattr__(self, "euler_xyz", finite_tuple(self.euler_xyz, 3, "pose euler_xyz"))
        object.__setattr__(self, "q1", finite_tuple((self.q1,), 1, "pose q1")[0])
        branch = tuple(self.branch)
        if len(branch) != 3 or not all(type(v) is int and v in (1, 2) for v in branch):
            raise ValueError(f"a branch is three of 1 or 2 (sol = [i j k]), got {self.branch!r}")
        object.__setattr__(self, "branch", branch)

    def values(self) -> tuple[float, ...]:
        """x, y, z, the three Euler angles and q1."""
        return (*self.position, *self.euler_xyz, self.q1)


class PoseSolutions(dict[Branch, "FloatArray | None"]):
    """{(i, j, k): q (7,) or None}; `reasons[(i, j, k)]` says why a branch is None."""

    def __init__(self, solutions: dict[Branch, FloatArray | None], reasons: dict[Branch, str]) -> None:
        super().__init__(solutions)
        self.reasons = reasons

    @property
    def reachable(self) -> list[Branch]:
        return [b for b, q in self.items() if q is not None]


def solve_pose(
    robin: Robin,
    position: ArrayLike,
    euler_xyz: ArrayLike,
    q1: float,
    q_ref: ArrayLike | None = None,
    branches: tuple[Branch, ...] = BRANCHES,
) -> PoseSolutions:
    """Algorithm 1 for one pose: {(i, j, k): q (7,) or None}, with the reasons.

    q_ref (7,) gives the joints kept where the pose leaves one free: q3 where S4 = 0 (arm
    stretched), q5 where S6 = 0 (wrist aligned); the current joints, in the app. Default 0.
    `branches` limits the work (and the result) to those branches.
    """
    branches = tuple(branches)  # hashable, for the cached wrist table
    try:
        known = bool(branches) and _BRANCH_SET.issuperset(branches)
    except TypeError:  # unhashable entries, e.g. lists: not branches either
        known = False
    if not known:
        raise ValueError(f"branches must be some of {BRANCHES}, got {branches!r}")
    x, y, z = finite_tuple(position, 3, "position")
    alpha, beta, gamma = finite_tuple(euler_xyz, 3, "euler_xyz")
    q1 = float(q1)
    if not math.isfinite(q1):
        raise ValueError(f"q1 must be finite, got {q1}")
    q1 = wrap_angle(q1)  # q1 and the kept q_ref angles go into q as they are; the rest come from atan2
    ref = (0.0,) * 7 if q_ref is None else finite_tuple(q_ref, 7, "q_ref")
    l1, l2, l3, l4 = robin.lengths
    (r00, _, r02), (r10, _, r12), (r20, _, r22) = euler_xyz_to_rows(alpha, beta, gamma)  # eq. (4): x7, z7
    x7, z7 = (r00, r10, r20), (r02, r12, r22)

    # eq. (5): the wrist centre O5 in F0, then in F1
    o5 = (x - l4 * r02, y - l4 * r12, z - l4 * r22)
    c1, s1 = math.cos(q1), math.sin(q1)
    p0, p1, p2 = s1 * o5[1] + c1 * o5[0], o5[2], s1 * o5[0] - c1 * o5[1]

    # eq. (6), its p2^2 + L1^2 - 2 L1 p2 kept as (p2 - L1)^2: expanded, it cancels to ~1e-16 of L1^2,
    # which is 1e-13 of C4 when L1 >> L2, L3 (and S4 = sqrt(1 - C4^2) turns that into 3e-7)
    h = p2 - l1
    c4 = 0.5 * (p0 * p0 + p1 * p1 + h * h - l2 * l2 - l3 * l3) / (l3 * l2)
    if abs(c4) > 1.0 + C4_ROUNDING:
        reason = (
            f"C4 = {c4:.4f}, |C4| > 1: the wrist centre O5 is out of the arm's reach "
            f"with q1 = {math.degrees(q1):.1f} deg (eq. 6)"
        )
        return PoseSolutions(dict.fromkeys(branches), dict.fromkeys(branches, reason))
    c4 = max(-1.0, min(1.0, c4))
    s4_abs = math.sqrt(1.0 - c4 * c4)
    s3s4 = -h / l3  # eq. (7): S3 S4
    if s3s4 * s3s4 > s4_abs * s4_abs + S4_SQUARED_ROUNDING:
        reason = (
            f"|S3| = {abs(s3s4) / max(s4_abs, 1e-300):.4f} > 1: O5 is {abs(h):.4f} m off the plane "
            f"q3 can reach with q1 = {math.degrees(q1):.1f} deg (eq. 7)"
        )
        return PoseSolutions(dict.fromkeys(branches), dict.fromkeys(branches, reason))
    s4_abs = max(s4_abs, abs(s3s4))

    rows: dict[Branch, list[float]] = {}
    wrists = _wrists_of(branches)
    for (i, j), ks in wrists.items():
        s4 = _SIGN[j] * s4_abs
        # S4 = 0: the arm is stretched and q3 turns nothing; keep the reference q3
        s3 = math.sin(ref[2]) if s4_abs < SINGULAR else max(-1.0, min(1.0, s3s4 / s4))
        c3 = _SIGN[i] * math.sqrt(1.0 - s3 * s3)
        # eq. (8)
        den = (l3 * c4 + l2) ** 2 + (l3 * c3 * s4) ** 2
        if den < SINGULAR * SINGULAR:  # O5 on the q2 axis: q2 turns nothing
            q2 = wrap_angle(ref[1])
        else:
            q2 = math.atan2(-l3 * p0 * c4 + c3 * s4 * p1 * l3 - p0 * l2, l3 * p1 * c4 + c3 * s4 * p0 * l3 + p1 * l2)
        c2, s2 = math.cos(q2), math.sin(q2)
        # R_4^0 by the D-H recursion of Table 1: x_i = c x + s y, and y_i, z_i by the sign of alpha_i
        x1, z1 = (c1, s1, 0.0), (s1, -c1, 0.0)
        x2 = (c2 * x1[0], c2 * x1[1], s2)
        y2 = (-z1[0], -z1[1], 0.0)
        z2 = (-s2 * x1[0], -s2 * x1[1], c2)
        x3 = (c3 * x2[0] + s3 * y2[0], c3 * x2[1] + s3 * y2[1], c3 * x2[2])
        y3 = (-z2[0], -z2[1], -z2[2])
        z3 = (-s3 * x2[0] + c3 * y2[0], -s3 * x2[1] + c3 * y2[1], -s3 * x2[2])
        x4 = (c4 * x3[0] + s4 * y3[0], c4 * x3[1] + s4 * y3[1], c4 * x3[2] + s4 * y3[2])
        y4 = z3
        z4 = (s4 * x3[0] - c4 * y3[0], s4 * x3[1] - c4 * y3[1], s4 * x3[2] - c4 * y3[2])
        # eq. (9): the entries of R_7^4 = (R_4^0)^T R_7^0 the wrist needs
        c6 = max(-1.0, min(1.0, z4[0] * z7[0] + z4[1] * z7[1] + z4[2] * z7[2]))
        r47_02 = x4[0] * z7[0] + x4[1] * z7[1] + x4[2] * z7[2]
        r47_12 = y4[0] * z7[0] + y4[1] * z7[1] + y4[2] * z7[2]
        a = x4[0] * x7[0] + x4[1] * x7[1] + x4[2] * x7[2]
        b = y4[0] * x7[0] + y4[1] * x7[1] + y4[2] * x7[2]
        c = z4[0] * x7[0] + z4[1] * x7[1] + z4[2] * x7[2]
        s6_abs = math.hypot(r47_02, r47_12)  # |S6| from column 3 of eq. (9): no cancellation near C6 = +-1
        q3, q4 = math.atan2(s3, c3), math.atan2(s4, c4)
        for k in ks:
            sk = _SIGN[k]
            s6 = sk * s6_abs
            # eq. (10): S5 = R[2,3] / S6, C5 = R[1,3] / S6; only the sign of S6 matters.
            # S6 = 0: only q5 +- q7 is defined, so keep the reference q5.
            q5 = wrap_angle(ref[4]) if s6_abs < SINGULAR else math.atan2(sk * r47_12, sk * r47_02)
            c5, s5 = math.cos(q5), math.sin(q5)
            # q7 from x7 against x6 and y6 rather than R[3, 1:2] / S6: exact as S6 -> 0
            q7 = math.atan2(-s5 * a + c5 * b, c6 * (c5 * a + s5 * b) - s6 * c)
            rows[(i, j, k)] = [q1, q2, q3, q4, q5, math.atan2(s6, c6), q7]
    q_all = np.array([rows[b] for b in branches])
    q_all[q_all == -math.pi] = math.pi  # atan2's -pi is pi in (-pi, pi]
    solutions: dict[Branch, FloatArray | None] = dict(zip(branches, q_all))
    reasons: dict[Branch, str] = {}
    if robin.limits is not None:
        for branch, q in solutions.items():
            if q is not None and (violation := robin.limit_violation(q)) is not None:
                solutions[branch], reasons[branch] = None, violation
    return PoseSolutions(solutions, reasons)


_SIGNS = np.array([[_SIGN[v] for v in b] for b in BRANCHES]).T  # (3, 8): signs of C3, S4, S6


def solve_pose_batch(
    robin: Robin, positions: ArrayLike, euler_xyz: ArrayLike, q1: ArrayLike
) -> tuple[FloatArray, np.ndarray]:
    """Algorithm 1 on N poses: q (N, 8, 7), NaN where a branch is invalid, and valid (N, 8).

    Column b is `BRANCHES[b]`; where the pose leaves a joint free (S4 = 0, S6 = 0) it is 0,
    as in `solve_pose` without q_ref.
    """
    o7 = np.asarray(positions, dtype=float)
    euler = np.asarray(euler_xyz, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    if o7.ndim != 2 or o7.shape[1] != 3 or euler.shape != o7.shape or q1.shape != o7.shape[:1]:
        raise ValueError(
            f"expected positions (N, 3), euler_xyz (N, 3), q1 (N,); got {o7.shape}, {euler.shape}, {q1.shape}"
        )
    if not (np.isfinite(o7).all() and np.isfinite(euler).all() and np.isfinite(q1).all()):
        raise ValueError("positions, euler_xyz and q1 must be finite")
    l1, l2, l3, l4 = robin.lengths
    sign_i, sign_j, sign_k = _SIGNS
    rot = euler_xyz_to_matrix(euler)
    x7, z7 = rot[:, None, :, 0], rot[:, None, :, 2]  # (N, 1, 3)

    o5 = o7 - l4 * rot[:, :, 2]  # eq. (5)
    c1, s1 = np.cos(q1), np.sin(q1)
    p0 = (s1 * o5[:, 1] + c1 * o5[:, 0])[:, None]
    p1 = o5[:, 2:3]
    p2 = (s1 * o5[:, 0] - c1 * o5[:, 1])[:, None]

    h = p2 - l1
    c4 = 0.5 * (p0**2 + p1**2 + h**2 - l2**2 - l3**2) / (l3 * l2)  # eq. (6), as in solve_pose
    reachable = np.abs(c4) <= 1.0 + C4_ROUNDING
    c4 = np.clip(c4, -1.0, 1.0)
    s4_abs = np.sqrt(1.0 - c4**2)
    s3s4 = -h / l3  # eq. (7)
    reachable &= s3s4**2 <= s4_abs**2 + S4_SQUARED_ROUNDING
    s4_abs = np.maximum(s4_abs, np.abs(s3s4))
    s4 = sign_j * s4_abs
    with np.errstate(divide="ignore", invalid="ignore"):
        s3 = np.where(s4_abs < SINGULAR, 0.0, np.clip(s3s4 / s4, -1.0, 1.0))
    c3 = sign_i * np.sqrt(1.0 - s3**2)

    den = (l3 * c4 + l2) ** 2 + (l3 * c3 * s4) ** 2  # eq. (8)
    q2 = np.where(
        den < SINGULAR**2,
        0.0,
        np.arctan2(-l3 * p0 * c4 + c3 * s4 * p1 * l3 - p0 * l2, l3 * p1 * c4 + c3 * s4 * p0 * l3 + p1 * l2),
    )
    c2, s2 = np.cos(q2), np.sin(q2)
    c1, s1 = c1[:, None], s1[:, None]
    zero = np.zeros_like(c2)
    # R_4^0 columns as (N, 8, 3), by the same recursion as solve_pose
    x2 = np.stack([c2 * c1, c2 * s1, s2], axis=2)
    y2 = np.stack(np.broadcast_arrays(-s1, c1, zero), axis=2)
    z2 = np.stack([-s2 * c1, -s2 * s1, c2], axis=2)
    x3 = c3[..., None] * x2 + s3[..., None] * y2
    y3 = -z2
    z3 = -s3[..., None] * x2 + c3[..., None] * y2
    x4 = c4[..., None] * x3 + s4[..., None] * y3
    y4 = z3
    z4 = s4[..., None] * x3 - c4[..., None] * y3

    c6 = np.clip(np.sum(z4 * z7, axis=2), -1.0, 1.0)  # eq. (9)
    r47_02, r47_12 = np.sum(x4 * z7, axis=2), np.sum(y4 * z7, axis=2)
    s6_abs = np.hypot(r47_02, r47_12)
    s6 = sign_k * s6_abs
    q5 = np.where(s6_abs < SINGULAR, 0.0, np.arctan2(sign_k * r47_12, sign_k * r47_02))  # eq. (10)
    c5, s5 = np.cos(q5), np.sin(q5)
    a, b, c = np.sum(x4 * x7, axis=2), np.sum(y4 * x7, axis=2), np.sum(z4 * x7, axis=2)
    q7 = np.arctan2(-s5 * a + c5 * b, c6 * (c5 * a + s5 * b) - s6 * c)

    q1b = np.broadcast_to(q1[:, None], q2.shape)
    q = np.stack([q1b, q2, np.arctan2(s3, c3), np.arctan2(s4, c4), q5, np.arctan2(s6, c6), q7], axis=2)
    q = wrap_angle(q)
    valid = np.broadcast_to(reachable, q2.shape).copy()
    if robin.limits is not None:
        lo, hi = np.array(robin.limits).T
        valid &= np.all((q >= lo) & (q <= hi), axis=2)
    q[~valid] = np.nan
    return q, valid
