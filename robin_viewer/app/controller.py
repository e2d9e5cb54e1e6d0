"""The one robot state of the app, behind a lock (no viser here).

Data flows one way: a GUI value becomes a change of the current mode's target, the solver
turns the target into a joint vector, the joint vector is checked by the direct model and
only then committed and handed to the listeners (scene, GUI readouts).

Concurrency: viser runs plain callbacks on a thread pool, concurrently and out of order.
A request only merges its coordinates into one pending target (under `_lock`) and then
drains: whichever thread holds `_solve_lock` solves the pending target, commits and
notifies, and loops while new requests arrived meanwhile; a thread that finds the solver
busy returns at once, its change is in the pending target. A burst therefore costs one
solve in progress plus one for the latest target. Listeners run in the draining thread,
one commit at a time, in commit order.
"""

from __future__ import annotations

import enum
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from robin_viewer.geometry import euler_xyz_to_matrix, matrix_to_euler_xyz, rotation_error, wrap_angle
from robin_viewer.model import Robin, Unreachable, joint_angles
from robin_viewer.pose import BRANCHES, Branch, PoseTarget, branch_label
from robin_viewer.shape import SHAPE_NAMES, shape_difference

FK_TOLERANCE = 1e-9  # m and rad: a joint vector is shown only if the direct model reproduces its target
CONTINUATION_STEPS = 8  # sub-targets tried when Newton-Raphson does not converge in one go
POSE_NAMES = ("x", "y", "z", "euler_x", "euler_y", "euler_z", "q1")


class Mode(str, enum.Enum):
    """The three ways to command the arm; the values are the GUI's `Mode` choices."""

    SHAPE = "Shape"
    POSE = "Full pose"
    JOINTS = "Joints"


@dataclass(frozen=True)
class Status:
    """What the last request did. `coordinate` names the coordinate a failed target broke."""

    ok: bool
    text: str
    coordinate: str | None = None
    iterations: int | None = None
    residual: float | None = None
    solve_ms: float | None = None


@dataclass(frozen=True)
class RobotState:
    """One immutable snapshot. `q` is always finite and FK-confirmed; targets are what was asked."""

    q: tuple[float, ...]
    mode: Mode
    shape_target: tuple[float, ...]  # x, y, z, r3, r5, alpha
    pose_target: PoseTarget
    joint_target: tuple[float, ...]
    reachable: tuple[Branch, ...]  # branches of Algorithm 1 that reach pose_target
    status: Status
    version: int = 0
    source: str = "start"  # what made this state: start, shape, pose, joints, mode, preset
    changed: tuple[tuple[str, str], ...] = ()  # (coordinate, origin) the last request changed
    shape_of_q: tuple[float, ...] | None = None  # Algorithm 2 of q when the FK check computed it

    @property
    def changed_by(self) -> dict[str, str]:
        return dict(self.changed)

    @property
    def joints(self) -> np.ndarray:
        return np.array(self.q)


@dataclass
class _Pending:
    mode: Mode
    target: object  # tuple for shape/joints, PoseTarget for pose
    changed: dict[str, str] = field(default_factory=dict)  # coordinate -> origin of its latest change


def _tuple(values: ArrayLike) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(values, dtype=float).tolist())


def _joints(q: ArrayLike) -> tuple[float, ...]:
    """q as a tuple in (-pi, pi]; angles already there are kept bit for bit (wrap_angle rounds them)."""
    return tuple(v if -math.pi < v <= math.pi else float(wrap_angle(v)) for v in _tuple(q))


def _finite(value: object, name: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def shape_error(robin: Robin, q: ArrayLike, target: ArrayLike, achieved: np.ndarray | None = None) -> np.ndarray:
    """|Algorithm 2 of q - target| per coordinate, alpha wrapped."""
    return np.abs(shape_difference(robin.shape_coordinates(q) if achieved is None else achieved, target))


def pose_error(robin: Robin, q: ArrayLike, target: PoseTarget) -> tuple[float, float]:
    """Position (m) and rotation (rad) error of FK(q) against a pose target."""
    t = robin.forward(q)
    return (
        float(np.max(np.abs(t[:3, 3] - np.asarray(target.position)))),
        rotation_error(t[:3, :3], euler_xyz_to_matrix(target.euler_xyz)),
    )


def pose_of(robin: Robin, q: ArrayLike) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """O7 and the XYZ Euler angles of R_7^0 (eq. 3) for q."""
    t = robin.forward(q)
    return _tuple(t[:3, 3]), _tuple(matrix_to_euler_xyz(t[:3, :3]))  # type: ignore[return-value]


def matching_branch(
    robin: Robin, q: ArrayLike, pose: tuple[tuple[float, ...], tuple[float, ...]] | None = None
) -> tuple[Branch, float, tuple[Branch, ...]]:
    """The branch of Algorithm 1 that reproduces q, its max joint distance, and the reachable branches.

    `pose`: q's `pose_of`, where the caller has it already.
    """
    qv = np.asarray(q, dtype=float)
    position, euler = pose_of(robin, qv) if pose is None else pose
    sols = robin.solve_pose(position, euler, qv[0], q_ref=qv)
    reachable = tuple(b for b in BRANCHES if sols[b] is not None)
    best, best_d = BRANCHES[0], math.inf
    for b in reachable:
        d = float(np.max(np.abs(wrap_angle(sols[b] - qv))))
        if d < best_d:
            best, best_d = b, d
    return best, best_d, reachable


class Controller:
    """The robot state of one app: requests in, committed states out to listeners."""

    def __init__(
        self, robin: Robin, q_start: ArrayLike, presets: Mapping[str, Callable[[Robin], np.ndarray]] | None = None
    ) -> None:
        q = joint_angles(q_start, "q_start")
        self.robin = robin
        self._lock = threading.Lock()  # guards _state and _pending
        self._solve_lock = threading.Lock()  # one drainer at a time
        self._local = threading.local()
        self._pending: _Pending | None = None
        self._listeners: list[Callable[[RobotState], None]] = []
        self.solves = 0  # solver runs, for the coalescing tests and the benchmark
        self.requests = 0
        qt = _joints(q)
        self._state = self._reloaded(
            RobotState(
                qt, Mode.SHAPE, (), PoseTarget((0.0,) * 3, (0.0,) * 3, 0.0, BRANCHES[0]), qt, (), Status(True, "")
            ),
            Mode.SHAPE,
            Status(True, "start pose"),
            source="start",
            bump=False,
        )

    # -- reading ----------------------------------------------------------------------
    @property
    def state(self) -> RobotState:
        with self._lock:
            return self._state

    def subscribe(self, listener: Callable[[RobotState], None]) -> None:
        """Call listener(state) after every commit, in the committing thread, in commit order."""
        self._listeners.append(listener)

    # -- requests (coalesced) -----------------------------------------------------------
    def request_shape(self, origin: str = "api", **changes: float) -> bool:
        """Change shape coordinates (x, y, z, r3, r5, alpha; metres and radians).

        `origin` tags the change (e.g. "gui", "gizmo") so listeners know what to write back.
        Returns False for a request of a mode that is not the current one (it is dropped).
        """
        bad = set(changes) - set(SHAPE_NAMES)
        if bad:
            raise ValueError(f"unknown shape coordinates {sorted(bad)}; expected {SHAPE_NAMES}")
        values = {k: _finite(v, k) for k, v in changes.items()}

        def merge(target: object) -> object:
            t = list(target)  # type: ignore[call-overload]
            for name, v in values.items():
                t[SHAPE_NAMES.index(name)] = v
            return tuple(t)

        return self._request(Mode.SHAPE, merge, list(values), origin)

    def request_pose(
        self,
        position: ArrayLike | None = None,
        euler_xyz: ArrayLike | None = None,
        q1: float | None = None,
        branch: Branch | None = None,
        origin: str = "api",
        **coordinates: float,
    ) -> bool:
        """Change the full-pose target: whole vectors, or single coordinates x, y, z, euler_x.. (rad)."""
        bad = set(coordinates) - set(POSE_NAMES)
        if bad:
            raise ValueError(f"unknown pose coordinates {sorted(bad)}; expected {POSE_NAMES}")
        if branch is not None and tuple(branch) not in BRANCHES:
            raise ValueError(f"branch must be one of {BRANCHES}, got {branch!r}")
        vec: dict[int, float] = {i: _finite(v, POSE_NAMES[i]) for i, v in enumerate(_vec(position, 3, "position"))}
        vec.update({3 + i: _finite(v, POSE_NAMES[3 + i]) for i, v in enumerate(_vec(euler_xyz, 3, "euler_xyz"))})
        if q1 is not None:
            vec[6] = _finite(q1, "q1")
        vec.update({POSE_NAMES.index(k): _finite(v, k) for k, v in coordinates.items()})
        changed = [POSE_NAMES[i] for i in sorted(vec)] + (["branch"] if branch is not None else [])

        def merge(target: object) -> object:
            assert isinstance(target, PoseTarget)
            v = list(target.values())
            for i, value in vec.items():
                v[i] = value
            return PoseTarget(tuple(v[:3]), tuple(v[3:6]), v[6], tuple(branch) if branch else target.branch)  # type: ignore[arg-type]

        return self._request(Mode.POSE, merge, changed, origin)

    def request_joints(self, origin: str = "api", **changes: float) -> bool:
        """Change joints q1..q7 (radians) directly."""
        names = [f"q{i}" for i in range(1, 8)]
        bad = set(changes) - set(names)
        if bad:
            raise ValueError(f"unknown joints {sorted(bad)}; expected q1..q7")
        values = {names.index(k): _finite(v, k) for k, v in changes.items()}

        def merge(target: object) -> object:
            t = list(target)  # type: ignore[call-overload]
            for i, v in values.items():
                t[i] = v
            return tuple(t)

        return self._request(Mode.JOINTS, merge, [names[i] for i in sorted(values)], origin)

    def _request(self, mode: Mode, merge: Callable[[object], object], changed: list[str], origin: str) -> bool:
        with self._lock:
            if mode != self._state.mode:
                return False  # a late event from a mode that is no longer shown
            self.requests += 1
            if self._pending is None:
                base = {
                    Mode.SHAPE: self._state.shape_target,
                    Mode.POSE: self._state.pose_target,
                    Mode.JOINTS: self._state.joint_target,
                }[mode]
                self._pending = _Pending(mode, merge(base))
            else:
                self._pending.target = merge(self._pending.target)
            for name in changed:
                self._pending.changed.pop(name, None)  # keep the order of the latest changes
                self._pending.changed[name] = origin
        self._drain()
        return True

    def _drain(self) -> None:
        if getattr(self._local, "draining", False):
            return  # a listener wrote a GUI value: the outer loop picks up its pending change
        while True:
            if not self._solve_lock.acquire(blocking=False):
                return  # the drainer in progress will see our pending target
            try:
                self._local.draining = True
                while (job := self._take()) is not None:
                    self._run(job)
            finally:
                self._local.draining = False
                self._solve_lock.release()
            with self._lock:
                if self._pending is None:
                    return
            # a request merged after our last take and before the release: drain again

    def wait_idle(self, timeout: float = 5.0) -> bool:
        """Block until no request is pending or being solved (tests, benchmarks)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self._solve_lock.acquire(timeout=max(0.0, end - time.monotonic())):
                self._solve_lock.release()
                with self._lock:
                    if self._pending is None:
                        return True
            time.sleep(0.001)
        return False

    def _take(self) -> _Pending | None:
        with self._lock:
            job, self._pending = self._pending, None
            return job

    # -- commands (blocking, serialised with the solves) -------------------------------
    def set_mode(self, mode: Mode | str) -> RobotState:
        """Switch modes without moving the robot: the new mode's target is loaded from q."""
        new_mode = Mode(mode)

        def command(state: RobotState) -> RobotState:
            if new_mode == state.mode:
                return state
            return self._reloaded(state, new_mode, Status(True, f"mode {new_mode.value}"), source="mode")

        return self._command(command)

    def apply_preset(self, name: str, q_from: ArrayLike, target: ArrayLike | None = None) -> RobotState:
        """Preset `name`: q_from itself, or Algorithm 3 for shape `target` solved from q_from.

        The current mode stays; its target is loaded from the new joints. A target that
        cannot be reached leaves the robot where it is.
        """
        q0 = joint_angles(q_from, f"preset {name!r}: q_from")

        def command(state: RobotState) -> RobotState:
            q, text = q0, f"preset {name}"
            if target is not None:
                try:
                    sol = self.robin.solve_shape(target, q0)
                except Unreachable as exc:
                    coordinate = _coordinate_of(exc, [])
                    return replace(
                        state, status=Status(False, f"preset {name}: {exc}", coordinate), source="preset", changed=()
                    )
                err = shape_error(self.robin, sol.q, target)
                if not sol.converged or not float(err.max()) <= FK_TOLERANCE:
                    name_ = SHAPE_NAMES[int(np.argmax(err))]
                    return replace(
                        state,
                        status=Status(False, f"preset {name}: {name_} not reached ({sol.message})", name_),
                        source="preset",
                        changed=(),
                    )
                q = sol.q
                text += f": {sol.iterations} iterations from Q_init, residual {float(err.max()):.1e}"
            if not np.all(np.isfinite(self.robin.frames(q))):
                return replace(
                    state, status=Status(False, f"preset {name}: FK not finite"), source="preset", changed=()
                )
            return self._reloaded(replace(state, q=_joints(q)), state.mode, Status(True, text), source="preset")

        return self._command(command)

    def go_to(self, q: ArrayLike, text: str, *, if_version: int | None = None) -> int | None:
        """Move to the joints q (waypoint playback) and reload the current mode's target from them.

        Serialised like apply_preset, and a reload like it (source "preset": the GUI loads every
        input). `if_version`: move only if the state is still that version, so that a request made
        meanwhile (the operator's input) wins. Returns the version committed, or None: not moved
        (another commit came first; or q breaks a limit or its FK is not finite, said in the status).
        """
        qv = joint_angles(q, "go_to: q")
        moved: list[int] = []

        def command(state: RobotState) -> RobotState:
            if if_version is not None and state.version != if_version:
                return state
            problem = self.robin.limit_violation(qv)
            if problem is None and not np.all(np.isfinite(self.robin.frames(qv))):
                problem = "FK not finite"
            if problem is not None:
                return replace(state, status=Status(False, f"{text}: {problem}"), source="preset", changed=())
            moved.append(state.version + 1)  # _commit numbers it
            return self._reloaded(replace(state, q=_joints(qv)), state.mode, Status(True, text), source="preset")

        self._command(command)
        return moved[0] if moved else None

    def _command(self, command: Callable[[RobotState], RobotState]) -> RobotState:
        if getattr(self._local, "draining", False):
            raise RuntimeError("a state listener must not issue commands (it would wait for itself)")
        with self._solve_lock:
            self._local.draining = True
            try:
                while (job := self._take()) is not None:
                    self._run(job)  # requests made before the command go first
                with self._lock:
                    before = self._state
                after = command(before)
                if after is not before:
                    self._commit(after)
            finally:
                self._local.draining = False
        self._drain()  # requests that arrived during the command
        return self.state

    # -- solving -----------------------------------------------------------------------
    def _run(self, job: _Pending) -> None:
        with self._lock:
            state = self._state
        if job.mode != state.mode:
            return
        self.solves += 1
        t0 = time.perf_counter()
        changed = list(job.changed)
        if job.mode == Mode.SHAPE:
            new = self._solve_shape(state, job.target, changed)  # type: ignore[arg-type]
        elif job.mode == Mode.POSE:
            new = self._solve_pose(state, job.target, changed)  # type: ignore[arg-type]
        else:
            new = self._solve_joints(state, job.target)  # type: ignore[arg-type]
        ms = (time.perf_counter() - t0) * 1e3
        self._commit(replace(new, status=replace(new.status, solve_ms=ms), changed=tuple(job.changed.items())))

    def _commit(self, state: RobotState) -> None:
        if state.shape_of_q is not None and state.source != "shape":
            state = replace(state, shape_of_q=None)  # computed for another q (a held pose keeps it, see _solve_shape)
        q = np.asarray(state.q)
        assert q.shape == (7,) and np.all(np.isfinite(q)), "only finite joint vectors are committed"
        with self._lock:
            state = replace(state, version=self._state.version + 1)
            self._state = state
        for listener in self._listeners:
            listener(state)

    def _solve_shape(self, state: RobotState, target: tuple[float, ...], changed: list[str]) -> RobotState:
        robin = self.robin
        asked = replace(state, shape_target=target, source="shape")
        what = ", ".join(changed)
        try:
            sol = robin.solve_shape(target, state.q)
            q, iterations, converged = sol.q, sol.iterations, sol.converged  # the residual is re-measured below
            if not converged:
                q, iterations, converged = self._continuation(state.q, target, q, iterations)
        except Unreachable as exc:
            coordinate = _coordinate_of(exc, changed)
            return replace(
                asked,
                status=Status(False, f"{coordinate} out of reach: {exc}; holding the last valid pose", coordinate),
            )
        except ValueError as exc:
            return replace(
                asked,
                status=Status(False, f"{what}: {exc}; holding the last valid pose", changed[0] if changed else None),
            )
        finite = bool(np.all(np.isfinite(q)))
        achieved = robin.shape_coordinates(q) if finite else None
        err = shape_error(robin, q, target, achieved) if finite else np.full(6, np.inf)
        worst = int(np.argmax(err))
        residual = float(err[worst])
        if not converged or not residual <= FK_TOLERANCE:
            name = SHAPE_NAMES[worst]
            text = (
                f"{name} not reached: no convergence from the current joints (residual {residual:.1e} in {name}); "
                "holding the last valid pose"
            )
            return replace(asked, status=Status(False, text, name, iterations, residual))
        text = f"ok: {iterations} iterations, residual {residual:.1e}"
        return replace(
            asked,
            q=_tuple(q),
            joint_target=_tuple(q),
            status=Status(True, text, None, iterations, residual),
            shape_of_q=_tuple(achieved),
        )

    def _continuation(
        self, q0: tuple[float, ...], target: tuple[float, ...], q_best: np.ndarray, iterations: int
    ) -> tuple[np.ndarray, int, bool]:
        """Walk from the current shape to the target in sub-targets, each solved from the last."""
        robin = self.robin
        start = robin.shape_coordinates(q0)
        delta = np.asarray(target) - start
        delta[5] = wrap_angle(delta[5])
        q = np.asarray(q0, dtype=float)
        for k in range(1, CONTINUATION_STEPS + 1):
            sub = start + delta * (k / CONTINUATION_STEPS)
            try:
                sol = robin.solve_shape(sub, q)
            except Unreachable:
                return q_best, iterations, False
            iterations += sol.iterations
            if not sol.converged:
                return q_best, iterations, False
            q = sol.q
        return q, iterations, True

    def _solve_pose(self, state: RobotState, target: PoseTarget, changed: list[str]) -> RobotState:
        robin = self.robin
        asked = replace(state, pose_target=target, source="pose")
        what = ", ".join(changed) or "pose"
        try:
            sols = robin.solve_pose(target.position, target.euler_xyz, target.q1, q_ref=state.q)
        except ValueError as exc:
            return replace(
                asked,
                reachable=(),
                status=Status(False, f"{what}: {exc}; holding the last valid pose", changed[0] if changed else None),
            )
        reachable, why = [], dict(sols.reasons)
        for b in BRANCHES:
            q = sols[b]
            if q is None:
                continue
            dp, dr = pose_error(robin, q, target)
            if np.all(np.isfinite(q)) and dp <= FK_TOLERANCE and dr <= FK_TOLERANCE:
                reachable.append(b)
            else:
                why[b] = f"FK check failed (position error {dp:.1e} m, rotation {dr:.1e} rad) near a singularity"
        asked = replace(asked, reachable=tuple(reachable))
        label = " ".join(map(str, target.branch))
        if target.branch not in reachable:
            coordinate = next((c for c in changed if c != "branch"), changed[0] if changed else None)
            reason = why.get(target.branch, "unreachable")
            text = f"{what}: branch {label} cannot reach this pose: {reason}; holding the last valid pose"
            return replace(asked, status=Status(False, text, coordinate))
        q = sols[target.branch]
        return replace(
            asked,
            q=_tuple(q),
            joint_target=_tuple(q),
            status=Status(True, f"ok: branch {label}, {len(reachable)} of 8 branches reach the pose"),
        )

    def _solve_joints(self, state: RobotState, target: tuple[float, ...]) -> RobotState:
        robin = self.robin
        asked = replace(state, joint_target=target, source="joints")
        q = np.asarray(target, dtype=float)
        violation = robin.limit_violation(q)
        if violation is not None:
            name = violation.split(" ", 1)[0]
            return replace(asked, status=Status(False, f"{violation}; holding the last valid pose", name))
        if not np.all(np.isfinite(robin.frames(q))):
            return replace(asked, status=Status(False, "FK not finite; holding the last valid pose"))
        return replace(asked, q=_joints(q), status=Status(True, "ok: joints set"))

    # -- loading targets from the joints -------------------------------------------------
    def _reloaded(self, state: RobotState, mode: Mode, status: Status, *, source: str, bump: bool = True) -> RobotState:
        """state in `mode`, every target loaded from state.q (the robot does not move)."""
        q = state.q
        position, euler = pose_of(self.robin, q)
        branch, distance, reachable = matching_branch(self.robin, q, (position, euler))
        if mode == Mode.POSE:
            status = replace(status, text=status.text + f", branch {branch_label(branch)}")
            if distance > FK_TOLERANCE:
                status = replace(
                    status, text=status.text + f" (the nearest; no branch within {distance:.1e} rad of the joints)"
                )
        return replace(
            state,
            mode=mode,
            shape_target=_tuple(self.robin.shape_coordinates(q)),
            pose_target=PoseTarget(position, euler, q[0], branch),
            joint_target=q,
            reachable=reachable,
            status=status,
            source=source,
            changed=(),
        )


def _coordinate_of(exc: Unreachable, changed: list[str]) -> str:
    """The shape coordinate to blame: the solver's, or for "position" the x, y, z just changed."""
    if exc.coordinate in SHAPE_NAMES:
        return exc.coordinate
    moved = [c for c in changed if c in ("x", "y", "z")]
    return ", ".join(moved) if exc.coordinate == "position" and moved else exc.coordinate


def _vec(values: ArrayLike | None, n: int, name: str) -> list[float]:
    if values is None:
        return []
    arr = np.asarray(values, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"{name} has {n} entries, got shape {arr.shape}")
    return arr.tolist()
