"""The app's waypoint workflow: record, list, go to, play, files, ghost overlays, weld scans.

GUI labels (the browser tests find them by these):
- folder `Waypoints`: `Waypoint name`, `Record`, `Waypoint` (the list), `Go to`, `Play all`,
  `Stop`, `Speed [deg/s]`, `Delete`, `Clear list`, `Export CSV`, `Export JSON`,
  `Import CSV/JSON`, `Load as`;
- folder `Overlays`: `Add ghost`, `Ghost all`, `Fig. 5 overlay`, `Fig. 6 overlay`,
  `Fig. 7 overlay`, `Clear overlay`, `Save PNG`;
- folder `Weld scan`: `scan from [deg]`, `scan to [deg]`, `scan step [deg]`, `scan offset [m]`,
  `raster width [m]`, `index step [m]`, `scan r3 [m]`, `scan r5 [m]`, `scan alpha [deg]`,
  `Solve scan`.

The list lives here, on the server (every tab shows it, a reload shows it again) and is saved
to the session file (`AppOptions.session`) after every change, atomically (`save_session`).
Moves go through `Controller.go_to`, one interpolated joint vector at a time, so every step is
FK-checked and committed like any other state, and an operator's input wins over the playback.
"""

from __future__ import annotations

import contextlib
import io
import math
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import viser
from viser import uplot

from robin_viewer.app.controller import Controller, Mode
from robin_viewer.app.ghosts import MAX_GHOSTS, Ghost, GhostLayer
from robin_viewer.app.scene import WELD_BEAD
from robin_viewer.model import Robin
from robin_viewer.scan import ScanResult, ScanSpec, solve_scan, summary
from robin_viewer.section4 import CASES, START_SHAPE, q_init
from robin_viewer.waypoints import (
    Waypoint,
    WaypointFileError,
    dump_waypoints,
    ease,
    interpolate,
    load_session,
    parse_waypoints,
    save_session,
    set_aside,
    target_mismatches,
    travel_time,
    waypoint_format,
    waypoints_from_q,
)

NO_WAYPOINTS = "(no waypoints)"
LOAD_APPEND = "Append to the list"
LOAD_REPLACE = "Replace the list"
PLAYBACK_RATE = 30.0  # joint vectors a second sent during a move (the readouts refresh at 30 Hz too)
DEFAULT_SPEED = 45.0  # deg/s of the joint that moves furthest
TABLE_ROWS = 12  # waypoints listed in the table; the dropdown has them all
PROBLEM_ROWS = 10
PNG_SIZE = (800, 1280)  # height, width of "Save PNG"
PNG_TIMEOUT = 20.0  # s: software WebGL is slow
PATH_LIFT = WELD_BEAD + 0.004  # m: the scan path is drawn this far outside the pipe surface, over the weld bead
PATH_OK, PATH_BAD = (40, 200, 90), (230, 40, 40)
PLOT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#7f7f7f")


class _Closed(Exception):
    """The panel is closing: ends a scan from its progress callback."""


def consistent(
    robin: Robin, waypoints: Sequence[Waypoint], mismatched: Sequence[int] | None = None
) -> tuple[list[Waypoint], list[int]]:
    """The waypoints with the targets of those whose joints do not reproduce them recomputed from
    the joints (what the robot is sent), and the indices of those. The autosave refuses a list
    with such waypoints, so an imported one must be made consistent (and the user told).
    `mismatched`: those indices, where a file's check (`WaypointFile.mismatched`) found them already."""
    out = list(waypoints)
    bad = [i for i, _ in target_mismatches(robin, out)] if mismatched is None else list(mismatched)
    if bad:
        fixed = waypoints_from_q([out[i].name for i in bad], [out[i].q for i in bad], robin)
        for i, w in zip(bad, fixed):
            out[i] = Waypoint(w.name, w.q, out[i].mode, w.shape_target, w.pose_target)
    return out, bad


def _md(text: str) -> str:
    """Text shown literally in markdown (names come from users and files)."""
    out = text
    for c in "\\`*_[]<>|#":
        out = out.replace(c, "\\" + c)
    return out


def _lines(items: Sequence[str], limit: int) -> str:
    shown = [f"- {_md(s)}" for s in items[:limit]]
    if len(items) > limit:
        shown.append(f"- … and {len(items) - limit} more")
    return "\n".join(shown)


class WaypointPanel:
    """The folders `Waypoints`, `Overlays` and `Weld scan` on one app's server."""

    def __init__(
        self,
        server: viser.ViserServer,
        controller: Controller,
        robin: Robin,
        *,
        session: Path | None,
        pipe_radius: float,
        weld_z: float,
    ) -> None:
        self.server = server
        self.controller = controller
        self.robin = robin
        self.session = session
        self.pipe_radius = pipe_radius
        self.weld_z = weld_z
        self._lock = threading.RLock()  # the list and its GUI; held while autosaving
        self._waypoints: tuple[Waypoint, ...] = ()
        self._options: tuple[str, ...] = (NO_WAYPOINTS,)
        self._player: threading.Thread | None = None
        self._cancel = threading.Event()
        self._scan: threading.Thread | None = None
        self._closed = False
        self._startup_notice: str | None = None
        self._figure_ghosts: dict[int, list[Ghost]] = {}
        self.last_scan: ScanResult | None = None
        self.ghosts = GhostLayer(server, robin)
        self._path_nodes: list[viser.SceneNodeHandle] = []
        self.plot: viser.GuiUplotHandle | None = None
        self._build_gui()
        self._load_session()
        server.on_client_connect(self._on_connect)

    # -- GUI -------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Waypoints") as self.folder:
            self.name = gui.add_text("Waypoint name", "", hint="empty: wp <n>")
            self.record_button = gui.add_button(
                "Record", icon=viser.Icon.PLUS, hint="the current joints, mode and targets"
            )
            self.selector = gui.add_dropdown("Waypoint", self._options)
            self.go_button = gui.add_button("Go to", hint="smooth joint interpolation from the current joints")
            self.play_button = gui.add_button("Play all", hint="every waypoint in order")
            self.stop_button = gui.add_button("Stop")
            self.speed = gui.add_slider("Speed [deg/s]", min=5.0, max=180.0, step=5.0, initial_value=DEFAULT_SPEED)
            self.delete_button = gui.add_button("Delete", hint="the selected waypoint")
            self.clear_button = gui.add_button("Clear list", color="red")
            self.export_csv = gui.add_button("Export CSV", icon=viser.Icon.DOWNLOAD)
            self.export_json = gui.add_button("Export JSON", icon=viser.Icon.DOWNLOAD)
            self.upload = gui.add_upload_button(
                "Import CSV/JSON", icon=viser.Icon.UPLOAD, mime_type=".csv,.json,text/csv,application/json"
            )
            self.load_as = gui.add_dropdown("Load as", (LOAD_APPEND, LOAD_REPLACE), initial_value=LOAD_APPEND)
            self.status = gui.add_markdown("")
            self.table = gui.add_markdown("")
        with gui.add_folder("Overlays", expand_by_default=False):
            self.ghost_button = gui.add_button("Add ghost", hint="the selected waypoint as a translucent robot")
            self.ghost_all_button = gui.add_button("Ghost all", hint=f"up to {MAX_GHOSTS}, evenly spread over the list")
            self.figure_buttons = {f: gui.add_button(f"Fig. {f} overlay") for f in (5, 6, 7)}
            self.clear_overlay_button = gui.add_button("Clear overlay")
            self.png_button = gui.add_button("Save PNG", icon=viser.Icon.PHOTO, hint="the current view as robin.png")
            self.overlay_text = gui.add_markdown("")
        r3, r5, alpha = START_SHAPE
        with gui.add_folder("Weld scan", expand_by_default=False) as self.scan_folder:
            self.scan_about = gui.add_markdown(
                f"Probe path on the pipe (radius {self.pipe_radius:g} m) around the weld at z = {self.weld_z:g} m, "
                "body shape held; angles like atan2(y, x). Raster width 0: a line scan."
            )
            self.scan_from = gui.add_number("scan from [deg]", -30.0, step=0.1)
            self.scan_to = gui.add_number("scan to [deg]", 30.0, step=0.1)
            self.scan_step = gui.add_number("scan step [deg]", 1.0, min=0.01, step=0.01)
            self.scan_offset = gui.add_number("scan offset [m]", 0.0, step=0.001)
            self.raster_width = gui.add_number("raster width [m]", 0.0, min=0.0, step=0.001)
            self.index_step = gui.add_number("index step [m]", 0.005, min=0.0001, step=0.0001)
            self.scan_r3 = gui.add_number("scan r3 [m]", r3, step=0.0001)
            self.scan_r5 = gui.add_number("scan r5 [m]", r5, step=0.0001)
            self.scan_alpha = gui.add_number("scan alpha [deg]", round(math.degrees(alpha), 4), step=0.1)
            self.scan_button = gui.add_button(
                "Solve scan", hint="solve_shape point by point; the result is loaded as waypoints"
            )
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.scan_text = gui.add_markdown("")

        def on(button: viser.GuiButtonHandle, action: Callable[[viser.ClientHandle | None], object]) -> None:
            button.on_click(lambda event: self._guard(action, event.client))

        on(self.record_button, lambda c: self.record(client=c))
        on(self.go_button, lambda c: self.go_to(self.selected(), client=c))
        on(self.play_button, lambda c: self.play_all(client=c))
        on(self.stop_button, lambda c: self.stop())
        on(self.delete_button, lambda c: self.delete(self.selected(), client=c))
        on(self.clear_button, lambda c: self.clear(client=c))
        on(self.export_csv, lambda c: self.export("csv", c))
        on(self.export_json, lambda c: self.export("json", c))
        on(self.ghost_button, lambda c: self.add_ghost(self.selected(), client=c))
        on(self.ghost_all_button, lambda c: self.ghost_all(client=c))
        for f, button in self.figure_buttons.items():
            on(button, lambda c, f=f: self.overlay_figure(f, client=c))
        on(self.clear_overlay_button, lambda c: self.clear_overlay())
        on(self.png_button, lambda c: self.save_png(c))
        on(self.scan_button, lambda c: self.start_scan(client=c))
        self.upload.on_upload(
            lambda event: self._guard(
                lambda c: self.import_file(self.upload.value.name, self.upload.value.content, client=c), event.client
            )
        )

    def _guard(self, action: Callable[[viser.ClientHandle | None], object], client: viser.ClientHandle | None) -> None:
        """Run a button's action; an unexpected error is shown, not only printed by viser's pool."""
        try:
            action(client)
        except Exception as exc:  # noqa: BLE001 (shown to the user; the panel stays usable)
            traceback.print_exc()
            self._say(client, f"{type(exc).__name__}: {exc}", ok=False)

    def _say(self, client: viser.ClientHandle | None, text: str, *, ok: bool = True, title: str | None = None) -> None:
        """The panel's status line, and a notification (to `client`, or every tab when None)."""
        self.status.content = ("" if ok else "⚠️ ") + _md(text)
        clients = [client] if client is not None else list(self.server.get_clients().values())
        for c in clients:
            with contextlib.suppress(Exception):  # a tab that just went away
                c.add_notification(
                    title or ("Waypoints" if ok else "Waypoints: refused"),
                    text,
                    color=None if ok else "red",
                    auto_close_seconds=4.0 if ok else 10.0,
                )

    def _on_connect(self, client: viser.ClientHandle) -> None:
        notice = self._startup_notice
        if notice is not None:
            client.add_notification("Session", notice, color="yellow", auto_close_seconds=15.0)

    # -- the list --------------------------------------------------------------------------
    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        return self._waypoints

    def selected(self) -> int | None:
        """Index of the waypoint picked in the `Waypoint` dropdown."""
        with self._lock:
            value = self.selector.value
            if value == NO_WAYPOINTS or value not in self._options:
                return None
            return self._options.index(value)

    def _set(self, waypoints: Sequence[Waypoint], select: int | None = None) -> str | None:
        """Replace the list, autosave it, refresh the GUI; the autosave's error, if any."""
        new = tuple(waypoints)
        with self._lock:
            error = self._autosave(new)  # first: whoever sees the new list can find it on disk
            self._waypoints = new
            self._startup_notice = None
            self._refresh(select)
            return error

    def _autosave(self, waypoints: tuple[Waypoint, ...]) -> str | None:
        if self.session is None:
            return None
        try:
            save_session(self.session, waypoints, robin=self.robin, pipe_radius=self.pipe_radius, weld_z=self.weld_z)
        except (OSError, ValueError) as exc:
            return f"autosave to {self.session} failed: {exc}"
        return None

    def _refresh(self, select: int | None) -> None:
        wps = self._waypoints
        self._options = tuple(f"{i + 1}: {w.name}" for i, w in enumerate(wps)) or (NO_WAYPOINTS,)
        self.selector.options = self._options
        if wps:
            i = len(wps) - 1 if select is None else min(max(select, 0), len(wps) - 1)
            self.selector.value = self._options[i]
        else:
            self.selector.value = NO_WAYPOINTS
        where = (
            f"autosaved to `{_md(str(self.session))}`" if self.session is not None else "not saved (no session file)"
        )
        head = f"**{len(wps)} waypoint{'s' if len(wps) != 1 else ''}** · {where}"
        if not wps:
            self.table.content = head
            return
        rows = [
            f"| {i + 1} | {_md(w.name)} | {w.mode} | {' '.join(f'{math.degrees(v):.0f}' for v in w.q)} |"
            for i, w in enumerate(wps[:TABLE_ROWS])
        ]
        more = f"\n\n… and {len(wps) - TABLE_ROWS} more (all in the `Waypoint` list)" if len(wps) > TABLE_ROWS else ""
        self.table.content = (
            f"{head}\n\n| # | name | mode | q1 … q7 [deg] |\n|--:|:--|:--|:--|\n" + "\n".join(rows) + more
        )

    def _load_session(self) -> None:
        """Start with the saved session; a broken file is set aside (kept) and the list starts empty."""
        if self.session is None:
            self._refresh(None)
            return
        notice = None
        try:
            loaded = load_session(self.session, robin=self.robin)
        except WaypointFileError as exc:
            try:
                kept = f"; it was kept as {set_aside(self.session)}"
            except OSError as err:
                kept = f"; setting it aside failed too ({err})"
            notice = f"the session file could not be read, starting with an empty list: {exc}{kept}"
            wps: list[Waypoint] = []
        except OSError as exc:  # a folder, no permission: not ours to rename or overwrite
            notice = f"the session file could not be opened ({exc}): starting with an empty list, autosave off"
            self.session = None
            wps = []
        else:
            wps, fixed = consistent(self.robin, loaded.waypoints, loaded.mismatched)
            if loaded.warnings:  # a target mismatch (then fixed) or other link lengths
                head = (
                    f"{len(fixed)} saved waypoint(s) did not reproduce their targets; the targets were "
                    "recomputed from the joints"
                    if fixed
                    else "the session file was loaded with warnings"
                )
                notice = f"{head}:\n" + "\n".join(loaded.warnings[:5])
        with self._lock:
            self._waypoints = tuple(wps)
            self._refresh(None)
            if notice is not None:
                print(f"robin-viewer: {notice}", file=sys.stderr, flush=True)
                self.status.content = "⚠️ " + _md(notice)
                self._startup_notice = notice

    def record(self, name: str | None = None, client: viser.ClientHandle | None = None) -> Waypoint:
        """Record the current joints (and both modes' targets, from them) under `name` (or the name box)."""
        state = self.controller.state
        with self._lock:
            text = (self.name.value if name is None else name).strip() or f"wp {len(self._waypoints) + 1}"
            mode = "pose" if state.mode == Mode.POSE else "shape"  # Joints mode has no target of its own
            wp = Waypoint.from_q(text, state.q, self.robin, mode)
            error = self._set((*self._waypoints, wp))
            if name is None:
                self.name.value = ""
        self._report(client, f"recorded {wp.name!r} ({len(self._waypoints)} waypoints)", error)
        return wp

    def delete(self, index: int | None, client: viser.ClientHandle | None = None) -> None:
        with self._lock:
            if index is None or not 0 <= index < len(self._waypoints):
                self._say(client, "pick a waypoint to delete", ok=False)
                return
            gone = self._waypoints[index]
            error = self._set(self._waypoints[:index] + self._waypoints[index + 1 :], select=index)
        self._report(client, f"deleted {gone.name!r}", error)

    def clear(self, client: viser.ClientHandle | None = None) -> None:
        with self._lock:
            n = len(self._waypoints)
            error = self._set(())
        self._report(client, f"cleared {n} waypoints", error)

    def add(self, waypoints: Sequence[Waypoint], *, replace: bool) -> str | None:
        """Append waypoints to the list, or replace it with them; the autosave's error, if any."""
        with self._lock:
            new = tuple(waypoints) if replace else (*self._waypoints, *waypoints)
            return self._set(new, select=0 if replace else len(self._waypoints))

    def _report(self, client: viser.ClientHandle | None, text: str, error: str | None) -> None:
        if error is None:
            self._say(client, text)
        else:
            self._say(client, f"{text}, but {error}", ok=False)

    # -- files -----------------------------------------------------------------------------
    def export(self, fmt: str, client: viser.ClientHandle | None) -> bytes:
        """The list as a CSV or JSON file, sent to the tab as a download (`waypoints.csv` / `.json`)."""
        with self._lock:
            wps = self._waypoints
        data = dump_waypoints(wps, fmt, robin=self.robin, pipe_radius=self.pipe_radius, weld_z=self.weld_z)  # type: ignore[arg-type]
        name = f"waypoints.{fmt}"
        if client is None:
            self.server.send_file_download(name, data, save_immediately=True)
        else:
            client.send_file_download(name, data, save_immediately=True)
        self._say(client, f"exported {len(wps)} waypoints as {name}")
        return data

    def import_file(self, name: str, content: bytes, client: viser.ClientHandle | None = None) -> bool:
        """Load an uploaded CSV/JSON file (by its extension) as `Load as` says. A malformed file is
        refused naming the line and the problem, and the list stays exactly as it was."""
        try:
            fmt = waypoint_format(name)
            loaded = parse_waypoints(content, fmt, source=Path(name).name, robin=self.robin)
        except ValueError as exc:  # WaypointFileError names the line
            self._say(client, f"import refused, the list is unchanged: {exc}", ok=False, title="Import refused")
            return False
        wps, fixed = consistent(self.robin, loaded.waypoints, loaded.mismatched)
        replace = self.load_as.value == LOAD_REPLACE
        error = self.add(wps, replace=replace)
        how = "replacing" if replace else "appended to"
        text = f"imported {len(wps)} waypoints from {Path(name).name} ({how} the list)"
        if loaded.warnings:  # a target mismatch (then fixed) or other link lengths
            head = (
                f"{text}; {len(fixed)} did not reproduce their stored targets (targets recomputed from the joints)"
                if fixed
                else text
            )
            warning = f"{head}:\n" + "\n".join(loaded.warnings[:5])
            self._say(client, warning if error is None else f"{warning}\n{error}", ok=False, title="Import: warnings")
        else:
            self._report(client, text, error)
        return True

    # -- moves -----------------------------------------------------------------------------
    @property
    def playing(self) -> bool:
        player = self._player
        return player is not None and player.is_alive()

    def go_to(self, index: int | None, client: viser.ClientHandle | None = None) -> threading.Thread | None:
        with self._lock:
            if index is None or not 0 <= index < len(self._waypoints):
                self._say(client, "pick a waypoint to go to", ok=False)
                return None
            return self._start([self._waypoints[index]], client)

    def play_all(self, client: viser.ClientHandle | None = None) -> threading.Thread | None:
        with self._lock:
            if not self._waypoints:
                self._say(client, "no waypoints to play", ok=False)
                return None
            return self._start(list(self._waypoints), client)

    def stop(self) -> None:
        """Stop a playback (the robot stays where it is)."""
        self._cancel.set()
        player = self._player
        if player is not None and player is not threading.current_thread():
            player.join(timeout=5.0)

    def _start(self, targets: list[Waypoint], client: viser.ClientHandle | None) -> threading.Thread:
        self.stop()
        self._cancel = cancel = threading.Event()
        self._player = threading.Thread(
            target=self._play, args=(targets, cancel, client), name="robin-viewer-playback", daemon=True
        )
        self._player.start()
        return self._player

    def _play(self, targets: list[Waypoint], cancel: threading.Event, client: viser.ClientHandle | None) -> None:
        try:
            self._play_moves(targets, cancel, client)
        except Exception as exc:  # noqa: BLE001 (a thread's error is shown, not lost)
            traceback.print_exc()
            self._say(client, f"playback failed: {type(exc).__name__}: {exc}", ok=False)

    def _play_moves(self, targets: list[Waypoint], cancel: threading.Event, client: viser.ClientHandle | None) -> None:
        state = self.controller.state
        version, q_from = state.version, np.array(state.q)
        n = len(targets)
        for i, wp in enumerate(targets, start=1):
            q_to = wp.q_array
            where = f"{wp.name!r}" + (f" ({i}/{n})" if n > 1 else "")
            self.status.content = f"▶ moving to {_md(where)}"
            speed = math.radians(float(self.speed.value))
            steps = max(1, math.ceil(travel_time(q_from, q_to, speed) * PLAYBACK_RATE))
            t0 = time.monotonic()
            for k in range(1, steps + 1):
                # the last step is the waypoint itself, not an interpolate() of it (float rounding)
                q = q_to if k == steps else interpolate(q_from, q_to, ease(k / steps))
                if cancel.wait(max(0.0, t0 + k / PLAYBACK_RATE - time.monotonic())) or self._closed:
                    self._say(client, f"stopped on the way to {where}")
                    return
                committed = self.controller.go_to(q, f"waypoint {where}: {k}/{steps}", if_version=version)
                if committed is None:
                    status = self.controller.state.status
                    if not status.ok and status.text.startswith(f"waypoint {where}"):
                        self._say(client, f"stopped: {status.text}", ok=False)
                    else:
                        self._say(client, f"stopped on the way to {where}: the robot was moved by another input")
                    return
                version = committed
            q_from = np.array(self.controller.state.q)
        self._say(client, f"at {targets[-1].name!r}" + (f", played {n} waypoints" if n > 1 else ""))

    # -- overlays --------------------------------------------------------------------------
    def _ghost_of(self, index: int) -> Ghost:
        w = self._waypoints[index]
        return Ghost(f"{index + 1}: {w.name}", w.q)

    def add_ghost(self, index: int | None, client: viser.ClientHandle | None = None) -> None:
        with self._lock:
            if index is None or not 0 <= index < len(self._waypoints):
                self._say(client, "pick a waypoint to show as a ghost", ok=False)
                return
            ghost = self._ghost_of(index)
        shown = [g for g in self.ghosts.shown if g.label != ghost.label]
        if len(shown) >= MAX_GHOSTS:
            self._say(client, f"at most {MAX_GHOSTS} ghosts: clear the overlay first", ok=False)
            return
        self._show_ghosts([*shown, ghost], client)

    def ghost_all(self, client: viser.ClientHandle | None = None) -> None:
        with self._lock:
            n = len(self._waypoints)
            if n == 0:
                self._say(client, "no waypoints to show", ok=False)
                return
            picks = np.unique(np.round(np.linspace(0, n - 1, min(n, MAX_GHOSTS))).astype(int))
            ghosts = [self._ghost_of(int(i)) for i in picks]
        self._show_ghosts(ghosts, client)

    def figure_ghosts(self, figure: int) -> list[Ghost]:
        """The three configurations of the report's figure 5, 6 or 7, each solved from Q_init (Algorithm 3)."""
        if figure not in (5, 6, 7):
            raise ValueError(f"the report's configuration figures are 5, 6 and 7, not {figure}")
        if figure not in self._figure_ghosts:
            ghosts = []
            for case in (c for c in CASES if c.figure == figure):
                sol = self.robin.solve_shape(case.target, q_init())
                if not sol.converged:
                    raise ValueError(f"{case.label}: not solved from Q_init ({sol.message})")
                # "r5 = 0.4758 m": short, so the three labels near one elbow stay readable
                ghosts.append(Ghost(case.label.split(": ", 1)[1], tuple(sol.q.tolist())))
            self._figure_ghosts[figure] = ghosts
        return self._figure_ghosts[figure]

    def overlay_figure(self, figure: int, client: viser.ClientHandle | None = None) -> None:
        self._show_ghosts(self.figure_ghosts(figure), client, f"Fig. {figure}: ")

    def _show_ghosts(self, ghosts: list[Ghost], client: viser.ClientHandle | None, what: str = "") -> None:
        self.ghosts.show(ghosts)
        self.overlay_text.content = f"{what}{len(ghosts)} ghost(s):\n" + _lines([g.label for g in ghosts], MAX_GHOSTS)
        self.status.content = _md(f"overlay: {what}{len(ghosts)} ghost(s)")

    def clear_overlay(self) -> None:
        """Remove the ghosts and the drawn scan path."""
        self.ghosts.clear()
        with self.server.atomic():
            self._remove_path()
        self.overlay_text.content = ""

    def _remove_path(self) -> None:
        for node in self._path_nodes:
            node.remove()
        self._path_nodes = []

    def save_png(self, client: viser.ClientHandle | None) -> bytes | None:
        """The tab's current view as robin.png, sent to it as a download."""
        from PIL import Image

        if client is None:
            self._say(None, "Save PNG needs the tab that asked for it", ok=False)
            return None
        height, width = PNG_SIZE
        image = client.get_render(height=height, width=width, transport_format="png", timeout=PNG_TIMEOUT)
        buf = io.BytesIO()
        Image.fromarray(np.asarray(image, dtype=np.uint8)).save(buf, format="PNG")
        data = buf.getvalue()
        client.send_file_download("robin.png", data, save_immediately=True)
        self._say(client, f"saved the view as robin.png ({width} x {height})")
        return data

    # -- weld scan -------------------------------------------------------------------------
    def scan_spec(self) -> ScanSpec:
        """The ScanSpec of the folder's values (ValueError for bad ones)."""
        width = float(self.raster_width.value)
        return ScanSpec(
            angle_from=float(self.scan_from.value),
            angle_to=float(self.scan_to.value),
            step=float(self.scan_step.value),
            pipe_radius=self.pipe_radius,
            weld_z=self.weld_z,
            offset=float(self.scan_offset.value),
            raster_width=width,
            index_step=float(self.index_step.value) if width > 0 else None,
            r3=float(self.scan_r3.value),
            r5=float(self.scan_r5.value),
            alpha=math.radians(float(self.scan_alpha.value)),
        )

    def start_scan(self, client: viser.ClientHandle | None = None) -> threading.Thread | None:
        """Solve the folder's scan in a background thread; the solved points are loaded as `Load as` says."""
        with self._lock:
            if self._scan is not None and self._scan.is_alive():
                self._say(client, "a scan is being solved already", ok=False)
                return None
            try:
                spec = self.scan_spec()
            except ValueError as exc:
                self._say(client, f"scan refused: {exc}", ok=False, title="Weld scan")
                return None
            self.scan_button.disabled = True
            self.progress.value = 0.0
            self.progress.visible = True
            self.scan_text.content = f"solving {len(spec.path())} points …"
            self._scan = threading.Thread(
                target=self._run_scan, args=(spec, client), name="robin-viewer-scan", daemon=True
            )
            self._scan.start()
            return self._scan

    def _progress(self, done: int, total: int) -> None:
        if self._closed:
            raise _Closed
        self.progress.value = 100.0 * done / total

    def _run_scan(self, spec: ScanSpec, client: viser.ClientHandle | None) -> None:
        try:
            result = solve_scan(self.robin, spec, progress=self._progress)
            self._show_scan(result, client)
        except _Closed:
            return
        except Exception as exc:  # noqa: BLE001 (shown, and the button comes back)
            traceback.print_exc()
            self.scan_text.content = f"⚠️ scan failed: {_md(str(exc))}"
            self._say(client, f"scan failed: {exc}", ok=False, title="Weld scan")
        finally:
            if not self._closed:
                self.progress.visible = False
                self.scan_button.disabled = False

    def _show_scan(self, result: ScanResult, client: viser.ClientHandle | None) -> None:
        self.last_scan = result
        self._draw_path(result)
        self._plot(result)
        wps = result.waypoints(self.robin)
        replace = self.load_as.value == LOAD_REPLACE
        error = self.add(wps, replace=replace) if wps else None
        loaded = f"{len(wps)} waypoints {'replace the list' if replace else 'appended to the list'}"
        text = f"{_md(summary(result))}.\n\n**{loaded}.**"
        if result.problems:
            text += f"\n\n⚠️ **{len(result.problems)} problem(s)** (do not play it as one path):\n" + _lines(
                [str(p) for p in result.problems], PROBLEM_ROWS
            )
        self.scan_text.content = text
        message = f"scan: {len(wps)} of {len(result.path)} points solved; {loaded}"
        if result.problems:
            message += f"; {len(result.problems)} problem(s), first: {result.problems[0]}"
        if error is not None:
            message += f"; {error}"
        self._say(client, message, ok=not result.problems and error is None, title="Weld scan")

    def _draw_path(self, result: ScanResult) -> None:
        p = np.array(result.points, dtype=float)
        p[:, :2] *= (self.pipe_radius + PATH_LIFT) / self.pipe_radius
        colours = np.where(result.ok[:, None], PATH_OK, PATH_BAD).astype(np.uint8)
        scene = self.server.scene
        with self.server.atomic():
            self._remove_path()
            self._path_nodes = [
                scene.add_point_cloud("/scan/points", p, colours, point_size=0.006, point_shape="circle")
            ]
            if len(p) > 1:
                segments = np.stack([p[:-1], p[1:]], axis=1)
                seg_colours = np.repeat(colours[1:, None, :], 2, axis=1)  # a move is coloured by where it goes
                self._path_nodes.append(scene.add_line_segments("/scan/path", segments, seg_colours, thickness=0.002))

    def _plot(self, result: ScanResult) -> None:
        idx = np.flatnonzero(result.reached)
        if self.plot is not None:
            self.plot.remove()
            self.plot = None
        if len(idx) == 0:
            return
        q = np.degrees(np.unwrap(result.q[idx, :6], axis=0))  # unwrapped: q1 may pass +-180 deg
        series = [uplot.Series(label="point")] + [
            uplot.Series(label=f"q{j + 1}", stroke=PLOT_COLOURS[j], width=1.5) for j in range(6)
        ]
        with self.scan_folder:
            self.plot = self.server.gui.add_uplot(
                (idx.astype(float), *(q[:, j] for j in range(6))),
                tuple(series),
                title="joint angles [deg] along the path",
                scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
                aspect=1.3,
            )

    # -- lifetime --------------------------------------------------------------------------
    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until no playback and no scan run (tests)."""
        end = time.monotonic() + timeout
        for thread in (self._player, self._scan):
            if thread is not None:
                thread.join(max(0.0, end - time.monotonic()))
                if thread.is_alive():
                    return False
        return True

    def close(self) -> None:
        """Stop the playback and the scan (before the server stops)."""
        self._closed = True
        self.stop()
        scan = self._scan
        if scan is not None:
            scan.join(timeout=10.0)
