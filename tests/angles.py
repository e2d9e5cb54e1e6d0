"""Angle arithmetic for the tests, written apart from `robin_viewer.geometry.wrap_angle`, which they check."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def wrapped(a: ArrayLike) -> np.ndarray:
    """a modulo 2 pi, in [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def angle_gap(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """|a - b| modulo 2 pi, entry by entry: pi and -pi are the same joint angle."""
    return np.abs(wrapped(np.asarray(a) - np.asarray(b)))


def angle_distance(a: ArrayLike, b: ArrayLike) -> float:
    """The largest `angle_gap` of two joint vectors."""
    return float(np.max(angle_gap(a, b)))
