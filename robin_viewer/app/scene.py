"""The 3D scene: the robot from its URDF, the pipe, the weld ring, the target marker, frames F0..F7."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
import viser
import viser.transforms as vtf
import yourdfpy
from viser import _messages
from viser.extras import ViserUrdf

from robin_viewer.app.clearance import BODY_LINKS, Clearance
from robin_viewer.model import Robin

ROOT = "/robin"
PIPE_COLOUR = (150, 156, 166)
WELD_COLOUR = (196, 110, 40)
TARGET_OK = (40, 200, 90)
TARGET_BAD = (230, 40, 40)
WARNING_COLOUR = (235, 30, 30)  # a link inside the pipe (meshes.py keeps red free for this)
PIPE_OPACITY = 0.45
WELD_BEAD = 0.008  # m: radius of the weld bead's cross-section


def _quat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def matrix_to_wxyz(rotation: np.ndarray) -> np.ndarray:
    return vtf.SO3.from_matrix(np.asarray(rotation, dtype=float)).wxyz


def _set_wxyz(handle: viser.SceneNodeHandle, wxyz: tuple[float, float, float, float]) -> None:
    """handle.wxyz = wxyz without the setter's np.allclose (40 us of the 45 us it takes).

    Uses viser 1.1.1's internals (the node state and its scene-message queue); falls back
    to the public setter if they change.
    """
    impl = getattr(handle, "_impl", None)
    queue = getattr(getattr(impl, "api", None), "_queue_scene_message", None)
    current = getattr(impl, "wxyz", None)
    if queue is None or not isinstance(current, np.ndarray) or current.shape != (4,):
        handle.wxyz = wxyz
        return
    if tuple(current.tolist()) == wxyz:
        return
    current[:] = wxyz
    queue(_messages.SetOrientationMessage(impl.name, wxyz))


@dataclass(frozen=True)
class _Joint:
    """A revolute joint of the URDF: T_parent_child(q) = origin Rot(axis, q)."""

    index: int  # position of its angle in q1..q7
    frame: viser.SceneNodeHandle
    origin_wxyz: tuple[float, float, float, float]
    axis: tuple[float, float, float]


class RobotUrdf:
    """The URDF through ViserUrdf; posed from our q by joint name.

    ViserUrdf.update_cfg runs yourdfpy's scene-graph update (about 2.5 ms for 7 joints).
    Each revolute joint's parent-to-child transform is origin * Rot(axis, q) and the
    child's position does not depend on q, so posing sets only 7 quaternions (about
    0.1 ms). It uses ViserUrdf's joint frame handles (`_joint_frames`, viser 1.1.1); when
    they are not there it falls back to `update_cfg`.
    """

    def __init__(self, server: viser.ViserServer, urdf_path: Path) -> None:
        server.scene.add_frame(ROOT, show_axes=False)
        self.urdf = yourdfpy.URDF.load(str(urdf_path))  # a str: yourdfpy then resolves the meshes next to it
        self.viser_urdf = ViserUrdf(server, self.urdf, root_node_name=ROOT)
        names = list(self.urdf.actuated_joint_names)
        expected = [f"q{i}" for i in range(1, 8)]
        if sorted(names) != expected:
            raise ValueError(f"{urdf_path}: the URDF must actuate joints q1..q7, it has {names}")
        self._order = [expected.index(n) for n in names]  # yourdfpy's order -> index in q
        self._joints: list[_Joint] | None = None
        frames = getattr(self.viser_urdf, "_joint_frames", None)
        joints = list(self.urdf.joint_map.values())
        if frames is not None and len(frames) == len(joints):
            self._joints = []
            for joint, frame in zip(joints, frames):
                if joint.type == "fixed":
                    continue
                if joint.type != "revolute" or joint.name not in expected:
                    self._joints = None
                    break
                origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin)
                frame.position = origin[:3, 3]
                axis = np.asarray(joint.axis, dtype=float)
                axis = axis / np.linalg.norm(axis)
                self._joints.append(
                    _Joint(expected.index(joint.name), frame, tuple(matrix_to_wxyz(origin[:3, :3])), tuple(axis))
                )
        self.mesh_names = [m.name for m in getattr(self.viser_urdf, "_meshes", [])]
        self.missing_meshes = self._missing_meshes()

    def _missing_meshes(self) -> list[str]:
        """Visual mesh files the URDF names that yourdfpy did not load (it only logs them)."""
        wanted = {v.name for link in self.urdf.robot.links for v in link.visuals if v.geometry.mesh is not None}
        loaded = set(self.urdf.scene.geometry) if self.urdf.scene is not None else set()
        return sorted(wanted - loaded)

    def pose(self, q: tuple[float, ...]) -> None:
        if self._joints is None:
            self.viser_urdf.update_cfg(np.array([q[i] for i in self._order]))
            return
        for joint in self._joints:
            half = 0.5 * q[joint.index]
            s = math.sin(half)
            ax, ay, az = joint.axis
            _set_wxyz(joint.frame, _quat_mul(joint.origin_wxyz, (math.cos(half), ax * s, ay * s, az * s)))

    def link_node(self, link: str) -> str | None:
        """The scene path of a link's frame, from the names of its meshes."""
        for name in self.mesh_names:
            parent = name.rsplit("/", 1)[0]
            if parent.rsplit("/", 1)[-1] == link:
                return parent
        return None

    def link_meshes(self, link: str) -> list[trimesh.Trimesh]:
        """A link's visual meshes in its own frame."""
        scene = self.urdf.scene
        out = []
        for name, mesh in scene.geometry.items():  # geometry names are the scene-graph nodes (as in ViserUrdf)
            if scene.graph.transforms.parents.get(name) == link:
                mesh = mesh.copy()
                mesh.apply_transform(self.urdf.get_transform(name, link))
                out.append(mesh)
        return out


def pipe_mesh(radius: float, z_min: float, z_max: float) -> trimesh.Trimesh:
    """The pipe: an open cylinder about z0 from z_min to z_max."""
    mesh = trimesh.creation.cylinder(radius=radius, height=z_max - z_min, sections=96)
    mesh.apply_translation((0.0, 0.0, 0.5 * (z_min + z_max)))
    return mesh


def weld_mesh(radius: float, z: float) -> trimesh.Trimesh:
    """The weld: a bead (torus) around the pipe surface at height z."""
    mesh = trimesh.creation.torus(major_radius=radius, minor_radius=WELD_BEAD, major_sections=128, minor_sections=16)
    mesh.apply_translation((0.0, 0.0, z))
    return mesh


class RobotScene:
    """Everything in the 3D view; `show` poses it from one committed state."""

    def __init__(
        self,
        server: viser.ViserServer,
        robin: Robin,
        urdf_path: Path,
        pipe_radius: float,
        weld_z: float,
        q_start: tuple[float, ...],
    ) -> None:
        self.server = server
        self.robin = robin
        scene = server.scene
        scene.set_up_direction("+z")
        reach = robin.reach
        z_min, z_max = min(0.0, weld_z) - 0.3 * reach, max(0.0, weld_z) + 0.4 * reach
        pipe = pipe_mesh(pipe_radius, z_min, z_max)
        # see-through, so the parts of the arm behind the pipe stay visible
        self.pipe = scene.add_mesh_simple(
            "/pipe",
            pipe.vertices,
            pipe.faces,
            color=PIPE_COLOUR,
            opacity=PIPE_OPACITY,
            material="toon3",
            cast_shadow=False,
            receive_shadow=False,
        )
        weld = weld_mesh(pipe_radius, weld_z)
        self.weld = scene.add_mesh_simple("/weld", weld.vertices, weld.faces, color=WELD_COLOUR, cast_shadow=False)
        self.robot = RobotUrdf(server, urdf_path)
        self.target = scene.add_icosphere("/target", radius=0.012, color=TARGET_OK, subdivisions=2, cast_shadow=False)
        self._target_shown: tuple[float, ...] | None = None
        self._colour_shown: tuple[int, int, int] = TARGET_OK
        self.frames = [
            scene.add_frame(f"/frames/F{i}", axes_length=0.08, axes_radius=0.004, visible=False) for i in range(8)
        ]
        self.frame_labels = [scene.add_label(f"/frames/F{i}/label", f"F{i}", visible=False) for i in range(8)]
        self._frames_visible = False
        self.warnings: dict[str, viser.SceneNodeHandle] = {}
        for link in BODY_LINKS:
            node, meshes = self.robot.link_node(link), self.robot.link_meshes(link)
            if node is None or not meshes:
                continue
            mesh = trimesh.util.concatenate(meshes)
            # 3 % larger than the link, so it covers the link's own colour
            mesh.apply_transform(trimesh.transformations.scale_matrix(1.03, mesh.centroid))
            self.warnings[link] = scene.add_mesh_simple(
                f"{node}/clearance_warning",
                mesh.vertices,
                mesh.faces,
                color=WARNING_COLOUR,
                visible=False,
                cast_shadow=False,
            )
        self.camera_position, self.camera_look_at = self.camera_start(q_start, pipe_radius, weld_z)
        server.initial_camera.position = self.camera_position
        server.initial_camera.look_at = self.camera_look_at
        server.initial_camera.up = (0.0, 0.0, 1.0)

    def camera_start(
        self, q: tuple[float, ...], pipe_radius: float, weld_z: float
    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """A camera that sees the arm at q, the carriage ring and the weld ring.

        It looks at the middle of those points from outside the pipe, on the side the arm is
        on (its mean azimuth), 25 deg above, far enough for their bounding sphere to fit
        the client's 75 deg field of view.
        """
        body = self.robin.frames(q)[2:, :3, 3]
        angles = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        ring = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
        points = np.concatenate([body, ring * pipe_radius + (0.0, 0.0, weld_z), ring * self.robin.lengths[0]])
        low, high = points.min(axis=0), points.max(axis=0)
        look = 0.5 * (low + high)
        radius = float(np.max(np.linalg.norm(points - look, axis=1)))
        mean = body.mean(axis=0)
        azimuth = math.atan2(mean[1], mean[0]) - 0.35  # a little to the side, to see the arm's depth
        elevation = math.radians(25.0)
        distance = 1.6 * radius / math.sin(math.radians(75.0) / 2)
        direction = np.array(
            [math.cos(azimuth) * math.cos(elevation), math.sin(azimuth) * math.cos(elevation), math.sin(elevation)]
        )
        return tuple((look + distance * direction).tolist()), tuple(look.tolist())

    def show_frames(self, visible: bool, q: tuple[float, ...]) -> None:
        self._frames_visible = visible
        if visible:
            self._pose_frames(self.robin.frames(q))
        for handle in (*self.frames, *self.frame_labels):
            handle.visible = visible

    def _pose_frames(self, frames: np.ndarray) -> None:
        for handle, t in zip(self.frames, frames):
            handle.position = t[:3, 3]
            handle.wxyz = matrix_to_wxyz(t[:3, :3])

    def show(
        self,
        q: tuple[float, ...],
        frames: np.ndarray,
        target_position: tuple[float, ...],
        target_ok: bool,
        clearance: Clearance,
    ) -> None:
        """Pose the robot at q (finite, FK-confirmed by the controller; `frames` its T_0^0 .. T_7^0)
        and the marker at the target."""
        self.robot.pose(q)
        if target_position != self._target_shown:
            self._target_shown = target_position
            self.target.position = target_position
        colour = TARGET_OK if target_ok else TARGET_BAD
        if colour != self._colour_shown:
            self._colour_shown = colour
            self.target.color = colour
        inside = set(clearance.inside)
        for link, handle in self.warnings.items():
            handle.visible = link in inside  # viser sends nothing when unchanged
        if self._frames_visible:
            self._pose_frames(frames)
