"""Visual meshes of ROBIN, built from the D-H frames (Table 1) so that they follow the link lengths.

Each mesh is expressed in the frame of the link that carries it: link k is the D-H frame F_k
(T_k^0), `base` is F0. The geometry is read off `robin.frames(q)` at q = 0:

- `base`: the ring clamped around the pipe, an annulus about z0 in the plane of O2;
- `link1`: the carriage riding on the ring (it turns with q1), and the housing of joint 2;
- `link2`, `link3`, `link5`, `link7`: the tubes O_{k-1} -> O_k (L1 stand-off, L2, L3, L4);
- joint k's housing is a short cylinder along its axis z_{k-1}, centred on the cell it belongs to
  (O2, O3 or O5), carried by link k-1 (it is round about that axis, so it looks the same on link k);
- `link7`: the probe, its tip exactly at O7 (F7's origin, the point that touches the weld).

Vertices are built with numpy (not trimesh's primitives) so the files are byte-identical from run to
run and across trimesh versions; trimesh only wraps and exports them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from robin_viewer.geometry import FloatArray
from robin_viewer.model import Robin

# rgba colours of the URDF materials; red is left free for the app's clearance warnings
MATERIALS: dict[str, tuple[float, float, float, float]] = {
    "ring": (0.55, 0.56, 0.6, 1.0),
    "carriage": (0.3, 0.32, 0.38, 1.0),
    "housing": (0.22, 0.42, 0.72, 1.0),
    "tube": (0.86, 0.86, 0.83, 1.0),
    "probe": (1.0, 0.72, 0.1, 1.0),
}

SEGMENTS = 24  # facets around a tube or housing
RING_SEGMENTS = 96  # facets around the ring (it is large)


@dataclass(frozen=True)
class Part:
    """One visual: a mesh in the frame of `link`, drawn with `material`, stored as `<name>.stl`."""

    name: str
    link: str
    material: str
    mesh: trimesh.Trimesh

    @property
    def file_name(self) -> str:
        return f"{self.name}.stl"


@dataclass(frozen=True)
class Sizes:
    """Cross-section sizes: proportional to the mean link length (but slender next to the shortest
    link, so the probe and housings fit on it); the ring's to L1."""

    tube: float  # tube radius
    collar: float  # radius of a housing along a tube (roll joints 2, 3, 5, 7)
    knuckle: float  # radius of a housing across the tubes (pivot joints 4, 6)
    housing_length: float
    ring_inner: float  # the ring sits on the pipe; 0.9 L1 is the section-4 pipe (0.36 m)
    ring_outer: float
    ring_half_height: float
    probe_length: float

    @classmethod
    def of(cls, robin: Robin) -> Sizes:
        l1 = robin.lengths[0]
        w = min(0.04 * sum(robin.lengths) / 4.0, 0.1 * min(robin.lengths))
        return cls(
            tube=w,
            collar=1.5 * w,
            knuckle=1.8 * w,
            housing_length=4.4 * w,
            ring_inner=0.9 * l1,
            ring_outer=0.94 * l1,
            ring_half_height=0.04 * l1,
            probe_length=4.5 * w,
        )


# -- primitives along the local z axis, faces wound outwards ------------------------------------
Primitive = tuple[FloatArray, np.ndarray]  # vertices (n, 3), faces (m, 3)


def _circle(radius: float, segments: int) -> FloatArray:
    angle = 2.0 * np.pi * np.arange(segments) / segments
    return np.stack((radius * np.cos(angle), radius * np.sin(angle)), axis=1)


def _cylinder(radius: float, z0: float, z1: float, segments: int = SEGMENTS) -> Primitive:
    """Closed cylinder from z0 to z1 (z0 < z1)."""
    ring = _circle(radius, segments)
    n = segments
    vertices = np.concatenate(
        (
            np.column_stack((ring, np.full(n, z0))),
            np.column_stack((ring, np.full(n, z1))),
            [[0.0, 0.0, z0], [0.0, 0.0, z1]],
        )
    )
    i = np.arange(n)
    j = (i + 1) % n
    bottom_centre, top_centre = 2 * n, 2 * n + 1
    faces = np.concatenate(
        (
            np.column_stack((i, j, n + j)),
            np.column_stack((i, n + j, n + i)),
            np.column_stack((np.full(n, bottom_centre), j, i)),
            np.column_stack((np.full(n, top_centre), n + i, n + j)),
        )
    )
    return vertices, faces


def _cone(radius: float, z0: float, z1: float, segments: int = SEGMENTS) -> Primitive:
    """Closed cone with its base (radius) at z0 and its apex at z1 > z0."""
    n = segments
    vertices = np.concatenate((np.column_stack((_circle(radius, n), np.full(n, z0))), [[0.0, 0.0, z0], [0.0, 0.0, z1]]))
    i = np.arange(n)
    j = (i + 1) % n
    faces = np.concatenate((np.column_stack((np.full(n, n), j, i)), np.column_stack((np.full(n, n + 1), i, j))))
    return vertices, faces


def _annulus(inner: float, outer: float, z0: float, z1: float, segments: int = RING_SEGMENTS) -> Primitive:
    """Flat ring about the z axis, rectangular cross-section [inner, outer] x [z0, z1]."""
    n = segments
    # four circles: inner bottom, outer bottom, outer top, inner top (the cross-section, in order)
    loops = [(inner, z0), (outer, z0), (outer, z1), (inner, z1)]
    vertices = np.concatenate([np.column_stack((_circle(r, n), np.full(n, z))) for r, z in loops])
    i = np.arange(n)
    j = (i + 1) % n
    faces = []
    for k in range(4):
        a, b = k * n, ((k + 1) % 4) * n
        faces.append(np.column_stack((b + i, a + i, a + j)))
        faces.append(np.column_stack((b + i, a + j, b + j)))
    return vertices, np.concatenate(faces)


def _box(lower: FloatArray, upper: FloatArray) -> Primitive:
    corners = np.array([[(upper if (v >> axis) & 1 else lower)[axis] for axis in range(3)] for v in range(8)])
    faces = np.array(
        [
            [0, 2, 1], [1, 2, 3],  # z = lower
            [4, 5, 6], [5, 7, 6],  # z = upper
            [0, 1, 4], [1, 5, 4],  # y = lower
            [2, 6, 3], [3, 6, 7],  # y = upper
            [0, 4, 2], [2, 4, 6],  # x = lower
            [1, 3, 5], [3, 7, 5],  # x = upper
        ]
    )  # fmt: skip
    return corners, faces


def _along(primitive: Primitive, start: FloatArray, direction: FloatArray) -> Primitive:
    """Place a primitive built along +z so that its z axis runs from `start` along `direction`."""
    vertices, faces = primitive
    z = np.asarray(direction, dtype=float)
    z = z / np.linalg.norm(z)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    rotation = np.column_stack((x, np.cross(z, x), z))
    return vertices @ rotation.T + start, faces


def _mesh(primitives: list[Primitive]) -> trimesh.Trimesh:
    vertices, faces, offset = [], [], 0
    for v, f in primitives:
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
    # snap away the ~1e-17 noise of cos(pi/2) and -0.0, so the bytes do not depend on it
    stacked = np.round(np.concatenate(vertices), 12) + 0.0
    return trimesh.Trimesh(stacked, np.concatenate(faces), process=False)


# -- the robot ---------------------------------------------------------------------------------
def _local(frame: FloatArray, point: FloatArray) -> FloatArray:
    """A world point (at q = 0) in the coordinates of `frame`."""
    return frame[:3, :3].T @ (point - frame[:3, 3])


def _local_direction(frame: FloatArray, direction: FloatArray) -> FloatArray:
    return frame[:3, :3].T @ direction


def robot_parts(robin: Robin) -> tuple[Part, ...]:
    """Every visual of the arm, each in its link's frame F_k (base: F0)."""
    sizes = Sizes.of(robin)
    frames = robin.frames(np.zeros(7))
    origin = frames[:, :3, 3]  # O_0 .. O_7
    axis = frames[:, :3, 2]  # z_0 .. z_7
    half = sizes.housing_length / 2.0

    def housing(joint: int, centre: int, radius: float) -> Primitive:
        """Joint `joint` turns about z_{joint-1}; its housing sits on cell point O_centre, in F_{joint-1}."""
        frame = frames[joint - 1]
        direction = _local_direction(frame, axis[joint - 1])
        start = _local(frame, origin[centre]) - half * direction
        return _along(_cylinder(radius, 0.0, sizes.housing_length), start, direction)

    def tube(link: int, start: FloatArray, end: FloatArray) -> Primitive:
        frame = frames[link]
        a, b = _local(frame, start), _local(frame, end)
        return _along(_cylinder(sizes.tube, 0.0, float(np.linalg.norm(b - a))), a, b - a)

    # the L1 stand-off: from the ring (on the pipe) out to O2, along z1
    ring_point = origin[1] + sizes.ring_inner * axis[1]
    # the carriage straddles the ring where the stand-off leaves it; in F1, z1 is radial, y1 = z0
    l1 = robin.lengths[0]
    carriage = _box(
        np.array([-0.12 * l1, -0.06 * l1, sizes.ring_inner]),
        np.array([0.12 * l1, 0.06 * l1, 0.97 * l1]),
    )
    ring = _annulus(sizes.ring_inner, sizes.ring_outer, -sizes.ring_half_height, sizes.ring_half_height)
    probe_base = origin[7] - sizes.probe_length * axis[7]
    probe = [
        _cylinder(1.4 * sizes.tube, -sizes.probe_length, -1.5 * sizes.tube),
        _cone(sizes.tube, -1.5 * sizes.tube, 0.0),  # apex at O7
    ]
    layout: list[tuple[str, str, str, list[Primitive]]] = [
        ("base_ring", "base", "ring", [ring]),
        ("link1_carriage", "link1", "carriage", [carriage]),
        ("link1_housing", "link1", "housing", [housing(2, 2, sizes.collar)]),
        ("link2_tube", "link2", "tube", [tube(2, ring_point, origin[2])]),
        ("link2_housing", "link2", "housing", [housing(3, 2, sizes.collar)]),
        ("link3_tube", "link3", "tube", [tube(3, origin[2], origin[3])]),
        ("link3_housing", "link3", "housing", [housing(4, 3, sizes.knuckle)]),
        ("link4_housing", "link4", "housing", [housing(5, 3, sizes.collar)]),
        ("link5_tube", "link5", "tube", [tube(5, origin[4], origin[5])]),
        ("link5_housing", "link5", "housing", [housing(6, 5, sizes.knuckle)]),
        ("link6_housing", "link6", "housing", [housing(7, 5, sizes.collar)]),
        ("link7_tube", "link7", "tube", [tube(7, origin[6], probe_base)]),
        ("link7_probe", "link7", "probe", probe),
    ]
    return tuple(Part(name, link, material, _mesh(prims)) for name, link, material, prims in layout)


def stl_bytes(mesh: trimesh.Trimesh) -> bytes:
    """Binary STL (trimesh writes an all-zero header, so equal meshes give equal bytes)."""
    return bytes(trimesh.exchange.stl.export_stl(mesh))
