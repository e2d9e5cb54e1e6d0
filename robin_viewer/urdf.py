"""URDF of ROBIN generated from the D-H table (Table 1), with the visual meshes of `meshes.py`.

Link k's frame is the D-H frame F_k (T_k^0), `base` is F0, and the fixed link `tcp` is F7.
Row k of Table 1 is T_k^{k-1} = Rz(q_k) Tz(d_k) Tx(a_k) Rx(alpha_k). URDF puts a joint's motion
after its constant origin, so joint `q_k` (parent link k-1, child link k) gets

    origin = Tz(d_k) Rx(alpha_k),   axis = Rx(alpha_k)^T z = (0, sin alpha_k, cos alpha_k):

Tz(d) Rx(alpha) R_axis(q) = Tz(d) Rz(q) Rx(alpha) = Rz(q) Tz(d) Rx(alpha), because Tz commutes
with Rz. So the child frame is exactly F_k and the axis is z_{k-1}, the D-H joint axis, seen from
F_k. This needs a_k = 0 (O_k on the axis z_{k-1}), which holds for every row of Table 1.
Joints are `revolute` (not `continuous`) so that pinocchio's q is the 7 angles.
"""

from __future__ import annotations

import atexit
import html
import math
import shutil
import tempfile
import threading
from collections.abc import Sequence
from pathlib import Path

from robin_viewer.meshes import MATERIALS, Part, robot_parts, stl_bytes
from robin_viewer.model import N_JOINTS, Robin, dh_columns

ROBOT_NAME = "robin"
LINKS = ("base",) + tuple(f"link{k}" for k in range(1, N_JOINTS + 1))
JOINTS = tuple(f"q{k}" for k in range(1, N_JOINTS + 1))
URDF_NAME = "robin.urdf"


def _num(value: float) -> str:
    """Shortest repr that round-trips (so 1e-12 comparisons hold); -0.0 printed as 0.0."""
    return repr(float(value) + 0.0)


def _vec(values: tuple[float, ...]) -> str:
    return " ".join(_num(v) for v in values)


def urdf_text(robin: Robin, mesh_dir: str = "../meshes", parts: Sequence[Part] | None = None) -> str:
    """The URDF of `robin`; mesh file names are `<mesh_dir>/<part>.stl` (relative to the URDF).

    `parts`: `robot_parts(robin)`, where the caller has made them already.
    """
    limits = robin.limits or ((-math.pi, math.pi),) * N_JOINTS
    mesh_dir = html.escape(mesh_dir, quote=True)
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- ROBIN from its D-H table (Table 1), lengths L1..L4 = {_vec(robin.lengths)} m.",
        "     Written by robin_viewer.urdf (the robin-viewer urdf command); do not edit by hand.",
        "     Link k's frame is the D-H frame F_k; tcp is F7. The report gives no effort or",
        "     velocity limits: URDF requires the attributes, 0.0 here means not given. -->",
        f'<robot name="{ROBOT_NAME}">',
    ]
    for name, rgba in MATERIALS.items():
        lines += [f'  <material name="{name}">', f'    <color rgba="{_vec(rgba)}"/>', "  </material>"]

    parts = robot_parts(robin) if parts is None else parts
    for link in LINKS + ("tcp",):
        visuals = [part for part in parts if part.link == link]
        if not visuals:
            lines.append(f'  <link name="{link}"/>')
            continue
        lines.append(f'  <link name="{link}">')
        for part in visuals:
            lines += [
                f'    <visual name="{part.name}">',
                '      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>',
                f'      <geometry><mesh filename="{mesh_dir}/{part.file_name}"/></geometry>',
                f'      <material name="{part.material}"/>',
                "    </visual>",
            ]
        lines.append("  </link>")

    _, _, cos_alpha, sin_alpha = dh_columns(robin.dh)  # cos(+-pi/2) is the exact 0 there
    for k, (row, (lower, upper)) in enumerate(zip(robin.dh, limits), start=1):
        if row.a != 0.0:
            raise ValueError(f"D-H row {k} has a = {row.a}: link frames equal F_k only when every a_k = 0 (Table 1)")
        sa, ca = float(sin_alpha[k - 1]), float(cos_alpha[k - 1])
        lines += [
            f'  <joint name="{JOINTS[k - 1]}" type="revolute">',
            f'    <parent link="{LINKS[k - 1]}"/>',
            f'    <child link="{LINKS[k]}"/>',
            f'    <origin xyz="{_vec((0.0, 0.0, row.d))}" rpy="{_vec((row.alpha, 0.0, 0.0))}"/>',
            f'    <axis xyz="{_vec((0.0, sa, ca))}"/>',
            f'    <limit lower="{_num(lower)}" upper="{_num(upper)}" effort="0.0" velocity="0.0"/>',
            "  </joint>",
        ]
    lines += [
        '  <joint name="tcp_fixed" type="fixed">',
        f'    <parent link="{LINKS[-1]}"/>',
        '    <child link="tcp"/>',
        '    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>',
        "  </joint>",
        "</robot>",
    ]
    return "\n".join(lines) + "\n"


def _mesh_files(parts: Sequence[Part]) -> dict[str, bytes]:
    return {part.file_name: stl_bytes(part.mesh) for part in parts}


def write_robot_files(robin: Robin, out_dir: Path) -> Path:
    """Write `out_dir/urdf/robin.urdf` and `out_dir/meshes/*.stl`; returns the URDF's path."""
    out_dir = Path(out_dir)
    parts = robot_parts(robin)
    text = urdf_text(robin, parts=parts)  # before touching the disk: a bad model writes nothing
    meshes = _mesh_files(parts)
    urdf_dir, mesh_dir = out_dir / "urdf", out_dir / "meshes"
    urdf_dir.mkdir(parents=True, exist_ok=True)
    mesh_dir.mkdir(parents=True, exist_ok=True)
    for name, data in meshes.items():
        (mesh_dir / name).write_bytes(data)
    path = urdf_dir / URDF_NAME
    path.write_text(text, encoding="utf-8", newline="\n")
    return path


def committed_urdf_path() -> Path | None:
    """The repository's `urdf/robin.urdf` when the package runs from a checkout (editable install)."""
    path = Path(__file__).resolve().parent.parent / "urdf" / URDF_NAME
    return path if path.is_file() else None


def files_match(robin: Robin, urdf_path: Path) -> bool:
    """Whether `urdf_path` and its `../meshes/` hold exactly what the generator writes for `robin`."""
    urdf_path = Path(urdf_path)
    parts = robot_parts(robin)
    try:
        if urdf_path.read_text(encoding="utf-8") != urdf_text(robin, parts=parts):
            return False
        mesh_dir = urdf_path.parent.parent / "meshes"
        return all((mesh_dir / name).read_bytes() == data for name, data in _mesh_files(parts).items())
    except OSError:
        return False


_cache: dict[tuple[object, ...], Path] = {}
_cache_lock = threading.Lock()


def robot_files(robin: Robin) -> Path:
    """A URDF of `robin` on disk: the committed one if it is current, else one generated into a
    temporary folder (made once per lengths and limits, removed at exit)."""
    key = (robin.lengths, robin.limits)
    with _cache_lock:
        path = _cache.get(key)
        if path is not None and path.is_file():
            return path
        committed = committed_urdf_path()
        if committed is not None and files_match(robin, committed):
            path = committed
        else:
            out_dir = Path(tempfile.mkdtemp(prefix="robin-viewer-urdf-"))
            atexit.register(shutil.rmtree, out_dir, ignore_errors=True)
            path = write_robot_files(robin, out_dir)
        _cache[key] = path
        return path
