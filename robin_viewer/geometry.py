"""Angles and rotations shared by the kinematic models (no robot data here)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def _wrap_float(angle: float) -> float:
    return angle if -math.pi < angle <= math.pi else math.pi - (math.pi - angle) % (2.0 * math.pi)


def wrap_angle(angle: ArrayLike) -> FloatArray | float:
    """Wrap angles to (-pi, pi]; angles already there come back bit for bit."""
    if isinstance(angle, float):  # the solvers' scalar path: no numpy call
        return _wrap_float(angle)
    a = np.asarray(angle, dtype=float)
    if a.ndim == 1 and a.size <= 8:  # a joint vector: a float loop beats three numpy temporaries
        return np.array([_wrap_float(v) for v in a.tolist()])
    wrapped = np.where((a > -np.pi) & (a <= np.pi), a, np.pi - np.mod(np.pi - a, 2.0 * np.pi))
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def _euler_entries(ca, cb, cg, sa, sb, sg):  # type: ignore[no-untyped-def]
    """Rows of Rx(a) Ry(b) Rz(g) from the cosines and sines; floats or arrays alike."""
    return (
        (cb * cg, -cb * sg, sb),
        (ca * sg + sa * sb * cg, ca * cg - sa * sb * sg, -sa * cb),
        (sa * sg - ca * sb * cg, sa * cg + ca * sb * sg, ca * cb),
    )


def euler_xyz_to_matrix(euler_xyz: ArrayLike) -> FloatArray:
    """XYZ Euler angles (eq. 1, 4): R = Rx(a) Ry(b) Rz(g); works on (..., 3)."""
    e = np.asarray(euler_xyz, dtype=float)
    c, s = np.cos(e), np.sin(e)
    rows = _euler_entries(c[..., 0], c[..., 1], c[..., 2], s[..., 0], s[..., 1], s[..., 2])
    r = np.empty(e.shape[:-1] + (3, 3))
    for i, row in enumerate(rows):
        for j, entry in enumerate(row):
            r[..., i, j] = entry
    return r


def euler_xyz_to_rows(a: float, b: float, g: float) -> tuple[tuple[float, float, float], ...]:
    """The same rotation as `euler_xyz_to_matrix`, for one set of angles, as nested tuples."""
    return _euler_entries(math.cos(a), math.cos(b), math.cos(g), math.sin(a), math.sin(b), math.sin(g))


def matrix_to_euler_xyz(rotation: ArrayLike) -> FloatArray:
    """Inverse of `euler_xyz_to_matrix` for one (3, 3) matrix.

    At the representation singularity (beta = +-90 deg) only alpha +- gamma is
    defined: alpha is set to 0 and gamma carries the whole rotation.
    """
    r = np.asarray(rotation, dtype=float)
    beta = np.arctan2(r[0, 2], np.hypot(r[0, 0], r[0, 1]))
    if np.hypot(r[0, 0], r[0, 1]) < 1e-12:
        return np.array([0.0, beta, np.arctan2(r[1, 0], r[1, 1])])
    return np.array([np.arctan2(-r[1, 2], r[2, 2]), beta, np.arctan2(-r[0, 1], r[0, 0])])


def rotation_error(r_a: ArrayLike, r_b: ArrayLike) -> FloatArray | float:
    """Angle (rad) of the rotation that takes r_b to r_a; (..., 3, 3) stacks give (...) angles."""
    r = np.asarray(r_a, dtype=float) @ np.swapaxes(np.asarray(r_b, dtype=float), -1, -2)
    # atan2 of |sin| and cos stays accurate near 0 where arccos does not.
    axis = np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], axis=-1)
    sin = 0.5 * np.linalg.norm(axis, axis=-1)
    cos = 0.5 * (np.trace(r, axis1=-2, axis2=-1) - 1.0)
    angle = np.arctan2(sin, cos)
    return float(angle) if angle.ndim == 0 else angle


def finite_tuple(values: object, n: int, what: str) -> tuple[float, ...]:
    """`values` as n finite floats, or a ValueError that names `what`."""
    if type(values) is tuple and len(values) == n and all(type(v) is float for v in values):
        out: tuple[float, ...] = values  # the common cases, without numpy's per-call cost
    elif type(values) is np.ndarray and values.shape == (n,) and values.dtype == np.float64:
        out = tuple(values.tolist())
    else:
        try:
            arr = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{what} must be {n} numbers, got {values!r}") from None
        if arr.shape != (n,):
            raise ValueError(f"{what} must be {n} numbers, got shape {arr.shape}")
        out = tuple(arr.tolist())
    if not all(map(math.isfinite, out)):
        raise ValueError(f"{what} has non-finite entries: {out}")
    return out
