"""The GUI: one folder of inputs per mode, joint readouts, presets, status, the gizmo.

GUI labels (the browser tests find inputs by them; hidden folders are not in the page):
- `Mode` (Shape / Full pose / Joints), `Preset`, `Frames F0..F7`;
- Shape: `x`, `y`, `z`, `r3`, `r5` (m, 1 mm steps), `alpha` (deg, 0.1 deg steps);
- Full pose: `pose x`, `pose y`, `pose z` (m), `Euler X`, `Euler Y`, `Euler Z` (deg, XYZ
  Euler angles of eq. 1), `carriage q1` (deg), `Branch` (the 8 branches `i j k` of Algorithm 1);
- Joints mode: sliders `q1` .. `q7` (deg); in the other modes, read-only numbers `q1` .. `q7`.

Write-back rule (no feedback loops): a value written from here is tagged (thread-local
`syncing` flag, since viser runs the handle's on_update synchronously in this thread) and
remembered; an event carrying exactly the remembered value is an echo and is dropped. A
coordinate the GUI itself changed is never written back: its slider already shows it, and
may already show a newer value than the one just solved.
"""

from __future__ import annotations

import math
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser
import viser.transforms as vtf

from robin_viewer.app.clearance import Clearance
from robin_viewer.app.controller import Controller, Mode, RobotState
from robin_viewer.app.scene import RobotScene, matrix_to_wxyz
from robin_viewer.geometry import euler_xyz_to_matrix, matrix_to_euler_xyz
from robin_viewer.pose import BRANCHES, Branch, branch_label
from robin_viewer.section4 import CASES, q_init

PRESET_NONE = "(pick a preset)"
PRESET_START = "Start pose: Q_init (section 4, q7 = 0)"
MM, DECI_DEG = 0.001, 0.1
RELOADS = ("start", "mode", "preset")  # states whose every target was loaded from the joints
READOUT_RATE = 30.0  # Hz: joint readouts, status line and markdown refresh at most this often


def branch_option(branch: Branch, reachable: bool) -> str:
    return f"{branch_label(branch)} ({'reachable' if reachable else 'unreachable'})"


def parse_branch(option: str) -> Branch:
    parts = option.split(" ", 3)[:3]
    branch = tuple(int(p) for p in parts)
    if branch not in BRANCHES:
        raise ValueError(f"not a branch option: {option!r}")
    return branch  # type: ignore[return-value]


def _grid(lo: float, hi: float, step: float) -> tuple[float, float]:
    """The step multiples inside [lo, hi] (slider ends on the step grid)."""
    # rounded: float noise such as 0.6100000000000001 would make viser show more digits
    return round(math.ceil(lo / step - 1e-9) * step, 10), round(math.floor(hi / step + 1e-9) * step, 10)


def _snap(value: float, step: float) -> float:
    return round(round(value / step) * step, 10)


@dataclass(frozen=True)
class StateView:
    """A committed state with what the GUI and scene show of it, computed once per commit."""

    state: RobotState
    frames: np.ndarray  # T_0^0 .. T_7^0
    shape: tuple[float, ...]  # Algorithm 2 of q
    position: tuple[float, ...]  # O7
    euler_xyz: tuple[float, ...]  # of R_7^0
    clearance: Clearance


@dataclass(frozen=True)
class _Input:
    """One GUI input bound to one coordinate: GUI value = scale * state value."""

    key: str  # coordinate name in the controller
    handle: viser.GuiInputHandle  # type: ignore[type-arg]
    scale: float  # 1 for metres, degrees per radian for angles
    step: float


class Controls:
    def __init__(self, server: viser.ViserServer, controller: Controller, scene: RobotScene) -> None:
        self.server = server
        self.controller = controller
        self.scene = scene
        robin = controller.robin
        state = controller.state
        self._sync = threading.local()
        self._written: dict[int, object] = {}  # id(handle) -> value last written from here
        self._gizmo_written: tuple[np.ndarray, np.ndarray] | None = None
        self._shown_mode: Mode | None = None
        self._last_error: str | None = None
        self._view_cond = threading.Condition()
        self._latest_view: StateView | None = None
        self._shown_view: StateView | None = None
        self._closed = False
        self._refresher = threading.Thread(target=self._refresh_loop, name="robin-viewer-readouts", daemon=True)
        self._branch_options: tuple[str, ...] = ()
        gui = server.gui
        deg = math.degrees(1.0)
        reach = round(math.ceil(robin.reach * 10) / 10, 10)
        l1, l2, l3, _ = robin.lengths

        self.mode = gui.add_dropdown("Mode", tuple(m.value for m in Mode), initial_value=Mode.SHAPE.value)
        self.preset = gui.add_dropdown(
            "Preset", (PRESET_NONE, PRESET_START, *(c.label for c in CASES)), initial_value=PRESET_NONE
        )
        self.status = gui.add_markdown("")

        def slider(label: str, key: str, lo: float, hi: float, step: float, scale: float, value: float) -> _Input:
            lo, hi = _grid(lo, hi, step)
            handle = gui.add_slider(
                label, min=lo, max=hi, step=step, initial_value=min(hi, max(lo, _snap(value * scale, step)))
            )
            return _Input(key, handle, scale, step)

        shape = state.shape_target
        with gui.add_folder("Shape coordinates (Algorithm 3)") as self.shape_folder:
            self.shape_inputs = [
                slider("x", "x", -reach, reach, MM, 1.0, shape[0]),
                slider("y", "y", -reach, reach, MM, 1.0, shape[1]),
                slider("z", "z", -reach, reach, MM, 1.0, shape[2]),
                slider("r3", "r3", *robin.r3_range, MM, 1.0, shape[3]),
                slider("r5", "r5", 0.0, math.hypot(l1, l2) + l3, MM, 1.0, shape[4]),
                slider("alpha", "alpha", -180.0, 180.0, DECI_DEG, deg, shape[5]),
            ]
        pose = state.pose_target
        with gui.add_folder("Full pose (Algorithm 1)", visible=False) as self.pose_folder:
            self.pose_inputs = [
                slider("pose x", "x", -reach, reach, MM, 1.0, pose.position[0]),
                slider("pose y", "y", -reach, reach, MM, 1.0, pose.position[1]),
                slider("pose z", "z", -reach, reach, MM, 1.0, pose.position[2]),
                slider("Euler X", "euler_x", -180.0, 180.0, DECI_DEG, deg, pose.euler_xyz[0]),
                slider("Euler Y", "euler_y", -90.0, 90.0, DECI_DEG, deg, pose.euler_xyz[1]),
                slider("Euler Z", "euler_z", -180.0, 180.0, DECI_DEG, deg, pose.euler_xyz[2]),
                slider("carriage q1", "q1", -180.0, 180.0, DECI_DEG, deg, pose.q1),
            ]
            self._branch_options = tuple(branch_option(b, b in state.reachable) for b in BRANCHES)
            self.branch = gui.add_dropdown(
                "Branch", self._branch_options, initial_value=branch_option(pose.branch, pose.branch in state.reachable)
            )
        with gui.add_folder("Joint sliders [deg]", visible=False) as self.joint_folder:
            self.joint_inputs = [
                slider(f"q{i + 1}", f"q{i + 1}", -180.0, 180.0, DECI_DEG, deg, state.q[i]) for i in range(7)
            ]
        with gui.add_folder("Joint angles [deg]") as self.readout_folder:
            self.readouts = [
                gui.add_number(f"q{i + 1}", round(math.degrees(state.q[i]), 2), step=0.01, disabled=True)
                for i in range(7)
            ]
        with gui.add_folder("Readouts"):
            self.coordinates = gui.add_markdown("")
            self.clearance = gui.add_markdown("")
        with gui.add_folder("View"):
            self.show_frames = gui.add_checkbox("Frames F0..F7", False)

        self.gizmo = server.scene.add_transform_controls(
            "/gizmo", scale=0.1, line_width=3.0, disable_rotations=True, depth_test=False, position=pose.position
        )

        for inp in self.shape_inputs:
            inp.handle.on_update(
                self._input_callback(inp, lambda k, v: controller.request_shape(origin="gui", **{k: v}))
            )
        for inp in self.pose_inputs:
            inp.handle.on_update(
                self._input_callback(inp, lambda k, v: controller.request_pose(origin="gui", **{k: v}))
            )
        for inp in self.joint_inputs:
            inp.handle.on_update(
                self._input_callback(inp, lambda k, v: controller.request_joints(origin="gui", **{k: v}))
            )
        self.mode.on_update(self._on_mode)
        self.preset.on_update(self._on_preset)
        self.branch.on_update(self._on_branch)
        self.show_frames.on_update(
            lambda _: None if self._syncing() else scene.show_frames(self.show_frames.value, controller.state.q)
        )
        self.gizmo.on_update(self._on_gizmo)
        self._refresher.start()

    # -- guards ------------------------------------------------------------------------
    def _syncing(self) -> bool:
        return getattr(self._sync, "active", False)

    def _write(self, handle: viser.GuiInputHandle, value: object) -> None:  # type: ignore[type-arg]
        """Set a GUI value from the state without triggering a request."""
        self._written[id(handle)] = value
        if handle.value == value:
            return
        self._sync.active = True
        try:
            handle.value = value
        finally:
            self._sync.active = False

    def _is_echo(self, inp: _Input, value: float) -> bool:
        written = self._written.get(id(inp.handle))
        if written is None:
            return False
        # exactly what we wrote, or the browser's slider snapping it onto its step grid
        return value == written or (abs(value - written) < 0.5 * inp.step and value == _snap(written, inp.step))  # type: ignore[operator]

    def _input_callback(self, inp: _Input, request: Callable[[str, float], bool]) -> Callable[[object], None]:
        def callback(_: object) -> None:
            if self._syncing():
                return
            value = float(inp.handle.value)  # read now: the latest value when events arrive out of order
            if self._is_echo(inp, value):
                return
            self._written.pop(id(inp.handle), None)  # the operator owns this value now
            request(inp.key, value / inp.scale)

        return callback

    # -- events ------------------------------------------------------------------------
    def _on_mode(self, _: object) -> None:
        if self._syncing():
            return
        self.controller.set_mode(self.mode.value)

    def _on_preset(self, _: object) -> None:
        if self._syncing():
            return
        name = self.preset.value
        if name == PRESET_NONE:
            return
        target = None if name == PRESET_START else next(c.target for c in CASES if c.label == name)
        try:
            self.controller.apply_preset(name, q_init(), target)
        finally:
            self._write(self.preset, PRESET_NONE)  # so the same preset can be picked again

    def _on_branch(self, _: object) -> None:
        if self._syncing():
            return
        value = self.branch.value
        if value == self._written.get(id(self.branch)):
            return
        branch = parse_branch(value)
        if branch != self.controller.state.pose_target.branch:
            self.controller.request_pose(branch=branch, origin="gui")

    def _on_gizmo(self, event: viser.TransformControlsEvent) -> None:
        mode = self.controller.state.mode
        position = np.asarray(self.gizmo.position, dtype=float)
        wxyz = np.asarray(self.gizmo.wxyz, dtype=float)
        if self._gizmo_written is not None:
            p0, w0 = self._gizmo_written
            moved = not np.array_equal(position, p0)
            turned = not (np.allclose(wxyz, w0, atol=1e-12, rtol=0) or np.allclose(wxyz, -w0, atol=1e-12, rtol=0))
        else:
            moved = turned = True
        if mode == Mode.SHAPE and moved:
            x, y, z = position.tolist()
            self.controller.request_shape(origin="gizmo", x=x, y=y, z=z)
        elif mode == Mode.POSE and (moved or turned):
            euler = matrix_to_euler_xyz(vtf.SO3(wxyz).as_matrix()) if turned else None
            self.controller.request_pose(position=position if moved else None, euler_xyz=euler, origin="gizmo")

    # -- state -> GUI ------------------------------------------------------------------
    def show(self, view: StateView) -> None:
        """Write one committed state into the GUI (called in the committing thread)."""
        state = view.state
        reload = state.source in RELOADS or state.mode != self._shown_mode
        changed = state.changed_by
        if state.mode != self._shown_mode:
            self._shown_mode = state.mode
            self._write(self.mode, state.mode.value)
            self.shape_folder.visible = state.mode == Mode.SHAPE
            self.pose_folder.visible = state.mode == Mode.POSE
            self.joint_folder.visible = state.mode == Mode.JOINTS
            self.readout_folder.visible = state.mode != Mode.JOINTS
            self.gizmo.visible = state.mode != Mode.JOINTS
            self.gizmo.disable_rotations = state.mode != Mode.POSE

        def write_back(inputs: list[_Input], values: tuple[float, ...]) -> None:
            for inp, v in zip(inputs, values):
                if reload or changed.get(inp.key, "gui") != "gui":
                    h = inp.handle
                    self._write(h, min(h.max, max(h.min, v * inp.scale)))

        if state.mode == Mode.SHAPE:
            write_back(self.shape_inputs, state.shape_target)
        elif state.mode == Mode.POSE:
            write_back(self.pose_inputs, state.pose_target.values())
            options = tuple(branch_option(b, b in state.reachable) for b in BRANCHES)
            if options != self._branch_options:
                self._branch_options = options
                self._sync.active = True
                try:
                    self.branch.options = options
                finally:
                    self._sync.active = False
            self._write(
                self.branch, branch_option(state.pose_target.branch, state.pose_target.branch in state.reachable)
            )
        else:
            write_back(self.joint_inputs, state.joint_target)
        if state.mode != Mode.JOINTS and (reload or changed_by_other(changed, "gizmo")):
            self._write_gizmo(state)
        self._notify(state)
        with self._view_cond:
            self._latest_view = view
            self._view_cond.notify_all()

    def _write_gizmo(self, state: RobotState) -> None:
        if state.mode == Mode.SHAPE:
            position, wxyz = np.array(state.shape_target[:3]), np.array([1.0, 0.0, 0.0, 0.0])
        else:
            pose = state.pose_target
            position, wxyz = np.array(pose.position), matrix_to_wxyz(euler_xyz_to_matrix(pose.euler_xyz))
        if (
            self._gizmo_written is not None
            and np.array_equal(position, self._gizmo_written[0])
            and np.array_equal(wxyz, self._gizmo_written[1])
        ):
            return
        self._gizmo_written = (position, wxyz)
        self.gizmo.position = position  # fires no callback (viser)
        self.gizmo.wxyz = wxyz

    def _set_text(self, handle: viser.GuiMarkdownHandle, text: str) -> None:
        if handle.content != text:
            handle.content = text

    def _notify(self, state: RobotState) -> None:
        """A notification to every tab when a target fails (once per coordinate and reason)."""
        s = state.status
        if s.ok:
            self._last_error = None
            return
        key = f"{s.coordinate}:{s.text.split(':', 1)[0]}"
        if key != self._last_error:
            self._last_error = key
            for client in self.server.get_clients().values():
                client.add_notification(
                    f"{s.coordinate or 'Target'}: target not reached", s.text, color="red", auto_close_seconds=6.0
                )

    # -- readouts, refreshed off the solve path ----------------------------------------
    def _refresh_loop(self) -> None:
        """Write the latest state's readouts, at most READOUT_RATE times a second.

        Joint readouts, status and the markdown take ~0.3 ms; done in the committing thread
        they would add that to every slider event, for a page that draws at most 60 frames
        a second anyway. The latest state wins; intermediate ones are skipped.
        """
        while True:
            with self._view_cond:
                self._view_cond.wait_for(lambda: self._closed or self._latest_view is not self._shown_view)
                if self._closed:
                    return
                view = self._latest_view
            try:
                assert view is not None
                self._write_readouts(view)
            except Exception:  # noqa: BLE001 (a failed refresh must not end the refresher; the next state retries)
                traceback.print_exc()
            with self._view_cond:
                self._shown_view = view
                self._view_cond.notify_all()
            time.sleep(1.0 / READOUT_RATE)

    def settle(self, timeout: float = 5.0) -> bool:
        """Block until the readouts show the latest committed state."""
        with self._view_cond:
            return self._view_cond.wait_for(lambda: self._closed or self._shown_view is self._latest_view, timeout)

    def close(self) -> None:
        """Stop the readout refresher (before the server stops)."""
        with self._view_cond:
            self._closed = True
            self._view_cond.notify_all()
        self._refresher.join(timeout=5.0)

    def _write_readouts(self, view: StateView) -> None:
        state, clearance = view.state, view.clearance
        for handle, v in zip(self.readouts, state.q):
            handle.value = round(math.degrees(v), 2)  # read-only: no callbacks
        s = state.status
        timing = f" · {s.solve_ms:.2f} ms" if s.solve_ms is not None else ""
        if s.ok:
            self._set_text(self.status, f"**{state.mode.value}** · {s.text}{timing}")
        else:
            self._set_text(self.status, f"**{state.mode.value}** · ⚠️ **{s.coordinate or 'target'}**: {s.text}{timing}")
        sc, p = view.shape, view.position
        e = [math.degrees(v) for v in view.euler_xyz]
        branch = f" · branch {branch_label(state.pose_target.branch)}" if state.mode == Mode.POSE else ""
        self._set_text(
            self.coordinates,
            f"**Shape** x {sc[0]:.4f} · y {sc[1]:.4f} · z {sc[2]:.4f} · r3 {sc[3]:.4f} · r5 {sc[4]:.4f} m"
            f" · alpha {math.degrees(sc[5]):.2f}°  \n"
            f"**Pose** O7 ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) m"
            f" · Euler XYZ ({e[0]:.2f}, {e[1]:.2f}, {e[2]:.2f})°{branch}",
        )
        parts = " · ".join(f"{link} {_mm(v)}" for link, v in clearance.per_link.items())
        head = f"⚠️ **{', '.join(clearance.inside)} inside the pipe**" if clearance.inside else "**Clearance**"
        text = (
            f"{head} min {_mm(clearance.value)} mm ({clearance.link}); probe {_mm(clearance.probe)} mm"
            f" from the surface  \nper link [mm]: {parts}"
        )
        self._set_text(self.clearance, text)


def _mm(metres: float) -> str:
    text = f"{1e3 * metres:.1f}"
    return "0.0" if text == "-0.0" else text


def changed_by_other(changed: dict[str, str], origin: str) -> bool:
    """Whether any coordinate was changed by something other than `origin`."""
    return any(o != origin for o in changed.values())
