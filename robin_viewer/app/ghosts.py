"""Ghost robots: translucent copies of the arm at other joint vectors, drawn beside the live one.

A ghost is one mesh: every visual part of `meshes.robot_parts` (each in its link's frame F_k)
placed by T_k^0 from `Robin.frames(q)` (eq. 3), since link k of the URDF is the D-H frame F_k.
The base ring is left out: it does not move with q and the live robot already shows it.
One node per ghost, toon-shaded like the pipe (the standard transparent material is too slow in
software WebGL).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import viser

from robin_viewer.meshes import robot_parts
from robin_viewer.model import Robin, joint_angles
from robin_viewer.urdf import LINKS

ROOT = "/ghosts"
MAX_GHOSTS = 12
OPACITY = 0.4
LABEL_POINTS = (3, 5, 2)  # elbows O3, O5, then O2
LABEL_STAGGER = 0.03  # m
# distinct from the live robot's colours, the pipe, the weld, and red (clearance warnings)
PALETTE = (
    (60, 130, 240),
    (40, 180, 110),
    (170, 90, 220),
    (240, 150, 30),
    (30, 170, 190),
    (200, 190, 40),
    (120, 120, 255),
    (90, 200, 60),
    (220, 110, 180),
    (150, 110, 60),
    (70, 160, 230),
    (130, 180, 150),
)


@dataclass(frozen=True)
class Ghost:
    """What the overlay shows: a label and the joints it is drawn at."""

    label: str
    q: tuple[float, ...]


class GhostModel:
    """The arm's moving visual parts, ready to be placed at any q (no viser here)."""

    def __init__(self, robin: Robin) -> None:
        parts = [p for p in robot_parts(robin) if p.link != "base"]
        self.links = np.array([LINKS.index(p.link) for p in parts])  # k of F_k for each part
        self._vertices = [np.asarray(p.mesh.vertices, dtype=float) for p in parts]
        faces, offset = [], 0
        for p in parts:
            faces.append(np.asarray(p.mesh.faces) + offset)
            offset += len(p.mesh.vertices)
        self.faces = np.concatenate(faces).astype(np.int32)

    def vertices(self, frames: np.ndarray) -> np.ndarray:
        """All parts' vertices in F0 for `robin.frames(q)`: v0 = R_k^0 v + O_k^0 for a part on link k."""
        out = [v @ frames[k, :3, :3].T + frames[k, :3, 3] for k, v in zip(self.links, self._vertices)]
        return np.concatenate(out)


def label_anchor(origins: Sequence[np.ndarray]) -> int:
    """The body point O_k (k in 3, 5, 2) where the ghosts are furthest apart, for their labels:
    the report's figures share O7, and fig. 5 and 7 also share O5."""
    best, best_gap = LABEL_POINTS[0], -1.0
    for k in LABEL_POINTS:
        points = np.array([o[k] for o in origins])
        if len(points) < 2:
            return k
        gaps = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
        gap = float(np.min(gaps[np.triu_indices(len(points), 1)]))
        if gap > best_gap + 1e-9:
            best, best_gap = k, gap
    return best


class GhostLayer:
    """The ghosts in the scene; `show` replaces them all, `clear` removes them."""

    def __init__(self, server: viser.ViserServer, robin: Robin) -> None:
        self.server = server
        self.robin = robin
        self.model = GhostModel(robin)
        self._lock = threading.Lock()
        self._handles: list[viser.SceneNodeHandle] = []
        self.shown: tuple[Ghost, ...] = ()

    def show(self, ghosts: Sequence[Ghost]) -> None:
        ghosts = tuple(ghosts)
        if len(ghosts) > MAX_GHOSTS:
            raise ValueError(f"at most {MAX_GHOSTS} ghosts at once, got {len(ghosts)}")
        meshes = []
        for g in ghosts:  # everything computed before the scene changes: a bad q changes nothing
            q = joint_angles(g.q, f"ghost {g.label!r}: q")
            frames = self.robin.frames(q)
            if not np.all(np.isfinite(frames)):
                raise ValueError(f"ghost {g.label!r}: FK is not finite")
            meshes.append((self.model.vertices(frames), frames[:, :3, 3]))
        anchor = label_anchor([origins for _, origins in meshes])
        scene = self.server.scene
        with self._lock, self.server.atomic():
            self._remove()
            for i, (g, (vertices, origins)) in enumerate(zip(ghosts, meshes)):
                colour = PALETTE[i % len(PALETTE)]
                self._handles.append(
                    scene.add_mesh_simple(
                        f"{ROOT}/g{i}",
                        vertices,
                        self.model.faces,
                        color=colour,
                        opacity=OPACITY,
                        material="toon3",
                        cast_shadow=False,
                        receive_shadow=False,
                    )
                )
                # staggered up the pipe axis, so labels of ghosts that nearly coincide do not overlap
                position = tuple((origins[anchor] + (0.0, 0.0, LABEL_STAGGER * i)).tolist())
                self._handles.append(scene.add_label(f"{ROOT}/label{i}", g.label, position=position))
            self.shown = ghosts

    def clear(self) -> None:
        with self._lock, self.server.atomic():
            self._remove()
            self.shown = ()

    def _remove(self) -> None:
        for handle in self._handles:
            handle.remove()
        self._handles = []
