"""Distance between the robot's body and the pipe surface (no viser here).

The pipe is the cylinder of radius R about z0. The body is the chain of link centre lines
O2-O3 (link3, length L2), O4-O5 (link5, L3) and O6-O7 (link7, L4); O1-O2 is the carriage's
stand-off, which rides on the pipe by construction. The distance of a segment from the axis
is the norm of an affine function of its parameter, so its minimum has a closed form.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

# link name -> (start frame, end frame): O_{k-1} -> O_k for link k (D-H rows with d != 0)
BODY_LINKS: dict[str, tuple[int, int]] = {"link3": (2, 3), "link5": (4, 5), "link7": (6, 7)}
PROBE_LINK = "link7"  # ends at the probe, which touches the pipe by design
INSIDE_TOLERANCE = 1e-3  # m: the probe touches the surface; going in by more than this is a collision


@dataclass(frozen=True)
class Clearance:
    """Per-link clearance (m, negative: inside the pipe); `link`, `value`: the smallest one
    over the body without the probe link (which touches the pipe by design)."""

    per_link: dict[str, float]
    link: str
    value: float

    @property
    def probe(self) -> float:
        return self.per_link[PROBE_LINK]

    @property
    def inside(self) -> tuple[str, ...]:
        """Links that go into the pipe by more than INSIDE_TOLERANCE."""
        return tuple(name for name, v in self.per_link.items() if v < -INSIDE_TOLERANCE)


def segment_axis_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Smallest distance of the segment a-b from the z axis."""
    ax, ay = float(a[0]), float(a[1])
    dx, dy = float(b[0]) - ax, float(b[1]) - ay
    dd = dx * dx + dy * dy
    t = 0.0 if dd == 0.0 else min(1.0, max(0.0, -(ax * dx + ay * dy) / dd))
    return math.hypot(ax + t * dx, ay + t * dy)


def body_clearance(frames: ArrayLike, pipe_radius: float, radii: Mapping[str, float] | None = None) -> Clearance:
    """Clearance of each body link from a pipe of `pipe_radius`, from T_0^0..T_7^0 (8, 4, 4).

    `radii` gives each link's tube radius (default 0: the centre line).
    """
    t = np.asarray(frames, dtype=float)
    if t.shape != (8, 4, 4):
        raise ValueError(f"frames must be T_0^0..T_7^0 with shape (8, 4, 4), got {t.shape}")
    radii = radii or {}
    per_link = {
        name: segment_axis_distance(t[i, :3, 3], t[j, :3, 3]) - pipe_radius - radii.get(name, 0.0)
        for name, (i, j) in BODY_LINKS.items()
    }
    body = [name for name in per_link if name != PROBE_LINK]
    link = min(body, key=per_link.__getitem__)
    return Clearance(per_link, link, per_link[link])
