"""RobinApp: the controller, the scene and the GUI on one viser server."""

from __future__ import annotations

import math
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import viser

from robin_viewer.app.clearance import BODY_LINKS, PROBE_LINK, Clearance, body_clearance
from robin_viewer.app.controller import Controller, Mode, RobotState
from robin_viewer.app.controls import Controls, StateView
from robin_viewer.app.scene import RobotScene
from robin_viewer.app.waypoint_panel import WaypointPanel
from robin_viewer.geometry import matrix_to_euler_xyz
from robin_viewer.meshes import Sizes
from robin_viewer.model import REPORT_LENGTHS, Robin
from robin_viewer.section4 import PIPE_RADIUS, WELD_Z, q_init
from robin_viewer.urdf import robot_files


@dataclass(frozen=True)
class AppOptions:
    """What `robin-viewer` starts with (see `robin-viewer --help`)."""

    host: str = "127.0.0.1"  # viser has no authentication: 0.0.0.0 only on a trusted network
    port: int = 8080
    lengths: tuple[float, float, float, float] = REPORT_LENGTHS
    pipe_radius: float = PIPE_RADIUS
    weld_z: float = WELD_Z
    session: Path | None = None  # waypoint autosave file (stored for the waypoint panel)

    def __post_init__(self) -> None:
        if not (isinstance(self.port, int) and 0 <= self.port <= 65535):
            raise ValueError(f"port must be an integer in [0, 65535], got {self.port!r}")
        if not (math.isfinite(self.pipe_radius) and self.pipe_radius > 0):
            raise ValueError(f"pipe radius must be a positive number of metres, got {self.pipe_radius!r}")
        if not math.isfinite(self.weld_z):
            raise ValueError(f"weld z must be finite, got {self.weld_z!r}")
        object.__setattr__(self, "lengths", tuple(float(v) for v in self.lengths))
        if self.session is not None:
            object.__setattr__(self, "session", Path(self.session))


@dataclass
class _Commits:
    """Latest commit, for tests and benchmarks that wait for the server to move."""

    cond: threading.Condition = field(default_factory=threading.Condition)
    version: int = -1
    at: float = 0.0  # time.perf_counter() when the scene had it


class RobinApp:
    """The app on a given viser server (tests: port 0) or on a new one from the options."""

    def __init__(self, options: AppOptions, server: viser.ViserServer | None = None) -> None:
        self.options = options
        self.robin = Robin(lengths=options.lengths)  # validates the lengths
        self.urdf_path = robot_files(self.robin)
        self.server = server if server is not None else viser.ViserServer(host=options.host, port=options.port)
        self._owns_server = server is None
        try:
            self._build()
        except BaseException:
            if self._owns_server:  # a half-built app must not keep its port
                self.server.stop()
            raise

    def _build(self) -> None:
        options = self.options
        self.controller = Controller(self.robin, q_init())
        self.scene = RobotScene(
            self.server, self.robin, self.urdf_path, options.pipe_radius, options.weld_z, self.controller.state.q
        )
        if self.scene.robot.missing_meshes:
            raise OSError(f"{self.urdf_path}: meshes not loaded: {', '.join(self.scene.robot.missing_meshes)}")
        self.controls = Controls(self.server, self.controller, self.scene)
        self.waypoints = WaypointPanel(
            self.server,
            self.controller,
            self.robin,
            session=options.session,
            pipe_radius=options.pipe_radius,
            weld_z=options.weld_z,
        )
        self._radii = self._body_radii()
        self.commits = _Commits()
        self.clearance: Clearance | None = None
        self.controller.subscribe(self._show)
        self._show(self.controller.state)
        self.controls.settle()

    def _body_radii(self) -> dict[str, float]:
        """Tube radius of the body links; 0 for the probe link, whose tip touches the pipe by design."""
        tube = Sizes.of(self.robin).tube
        return {link: 0.0 if link == PROBE_LINK else tube for link in BODY_LINKS}

    def _show(self, state: RobotState) -> None:
        q = state.q
        frames = self.robin.frames(q)
        view = StateView(
            state,
            frames,
            state.shape_of_q or tuple(self.robin.shape_coordinates(q)),
            tuple(frames[7, :3, 3]),
            tuple(matrix_to_euler_xyz(frames[7, :3, :3])),
            body_clearance(frames, self.options.pipe_radius, self._radii),
        )
        if state.mode == Mode.SHAPE:
            target, ok = state.shape_target[:3], state.status.ok
        elif state.mode == Mode.POSE:
            target, ok = state.pose_target.position, state.status.ok
        else:
            target, ok = view.position, True
        with self.server.atomic():
            self.scene.show(q, frames, target, ok, view.clearance)
            self.controls.show(view)
        self.clearance = view.clearance
        with self.commits.cond:
            self.commits.version, self.commits.at = state.version, time.perf_counter()
            self.commits.cond.notify_all()

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}/"

    @property
    def joints(self) -> np.ndarray:
        return self.controller.state.joints

    def wait_for_version(self, version: int, timeout: float = 5.0) -> bool:
        """Block until a state with at least `version` is on screen."""
        with self.commits.cond:
            return self.commits.cond.wait_for(lambda: self.commits.version >= version, timeout)

    def settle(self, timeout: float = 5.0) -> bool:
        """Block until nothing is pending and the GUI readouts show the latest state."""
        return self.controller.wait_idle(timeout) and self.controls.settle(timeout)

    def close(self) -> None:
        """Stop the app's threads, and its server if it made it (call before stopping a given server)."""
        self.waypoints.close()
        self.controls.close()
        if self._owns_server:
            self.server.stop()


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def run(options: AppOptions) -> None:
    """Start the app, print its URL and serve until Ctrl-C."""
    app = RobinApp(options)
    if threading.current_thread() is threading.main_thread():
        # `kill` (SIGTERM) stops it as cleanly as Ctrl-C
        signal.signal(signal.SIGTERM, _interrupt)
    print(f"robin-viewer: open {app.url} (Ctrl-C to stop)", flush=True)
    if options.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            "robin-viewer: warning: viser has no authentication; anyone who can reach this address controls the view",
            flush=True,
        )
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        app.close()
