"""Weld-scan paths: the probe O7 on the pipe surface along (or across) the weld ring, body shape held.

The pipe's axis is z0 (the carriage q1 turns about it) and the weld is the ring z = weld_z on the
surface of radius R. A path point at angle phi (degrees, measured like atan2(y, x)) and height z is
O7 = (R cos phi, R sin phi, z); with r3, r5, alpha held it is the shape target of eq. (13):
X = [x y z r3 r5 alpha]. Each point is solved by Algorithm 3 (`Robin.solve_shape`) warm-started from
the previous solution, the first from section 4's Q_init (q7 = 0), each turned about z0 to the
point's angle (see `solve_scan`).

- Line scan: z = weld_z + offset, phi from `angle_from` to `angle_to` (both included).
- Raster: rows along the weld at z = weld_z + offset + w, w from -width/2 to +width/2 in
  `index_step`s (both edges included), serpentine: every other row runs back.

The solved path is verified in one batch (`frames_batch`: every point's x..alpha to 1e-9) and checked
for continuity: no branch flip (a sign change of C2 or S2, eq. 20's choice, or of S4 or S6, the
singular crossings of Algorithm 1's branches j, k) and no joint step above `max_joint_step`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robin_viewer import section4
from robin_viewer.geometry import FloatArray, wrap_angle
from robin_viewer.model import Robin, Unreachable
from robin_viewer.shape import shape_coordinates_batch, shape_difference
from robin_viewer.waypoints import Waypoint, save_waypoints, waypoint_format, waypoints_from_q

VERIFY_TOLERANCE = 1e-9  # m / rad: every solved point's x..alpha against its target
MAX_POINTS = 200_000
DEFAULT_MIN_JOINT_STEP = 0.1  # rad; the default limit is this or twice the angle step, the larger
_RANGE_EPS = 1e-9  # relative: (to - from) / step this close to an integer hits `to` exactly

# sign checks for the continuity test: (label, joint index, cos or sin)
BRANCH_SIGNS = (("C2", 1, np.cos), ("S2", 1, np.sin), ("S4", 3, np.sin), ("S6", 5, np.sin))


def inclusive_range(start: float, stop: float, step: float) -> FloatArray:
    """start, start +- step, ... towards stop, with stop itself as the last value (a shorter last
    step when (stop - start) / step is not a whole number). step > 0; stop < start runs down."""
    if not (math.isfinite(start) and math.isfinite(stop) and math.isfinite(step)):
        raise ValueError(f"range needs finite numbers, got from {start}, to {stop}, step {step}")
    if step <= 0:
        raise ValueError(f"step must be positive, got {step}")
    span = abs(stop - start)
    steps = span / step
    if steps > MAX_POINTS:
        raise ValueError(f"{span:g} in steps of {step:g} is over {MAX_POINTS} points")
    n = math.floor(steps + _RANGE_EPS)
    direction = 1.0 if stop >= start else -1.0
    values = start + direction * step * np.arange(n + 1)
    if abs(values[-1] - stop) > _RANGE_EPS * max(1.0, step):
        values = np.append(values, stop)
    values[-1] = stop
    return values


@dataclass(frozen=True)
class ScanSpec:
    """A weld-scan path. Angles in degrees around z0 (like atan2(y, x)); lengths in m; alpha in rad.

    `raster_width` 0 is a line scan; > 0 needs `index_step`. `max_joint_step` (rad) is the largest
    joint move allowed between neighbouring points; None: the larger of 0.1 rad and twice `step`.
    """

    angle_from: float
    angle_to: float
    step: float
    pipe_radius: float = section4.PIPE_RADIUS
    weld_z: float = section4.WELD_Z
    offset: float = 0.0
    raster_width: float = 0.0
    index_step: float | None = None
    r3: float = section4.START_SHAPE[0]
    r5: float = section4.START_SHAPE[1]
    alpha: float = section4.START_SHAPE[2]
    max_joint_step: float | None = None

    def __post_init__(self) -> None:
        for name in (
            "angle_from",
            "angle_to",
            "step",
            "pipe_radius",
            "weld_z",
            "offset",
            "raster_width",
            "r3",
            "r5",
            "alpha",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name} must be a finite number, got {v!r}")
        if self.step <= 0:
            raise ValueError(f"the angle step must be positive, got {self.step} deg")
        if self.pipe_radius <= 0:
            raise ValueError(f"the pipe radius must be positive, got {self.pipe_radius} m")
        if self.raster_width < 0:
            raise ValueError(f"the raster width must be >= 0 (0: line scan), got {self.raster_width} m")
        if self.raster_width > 0:
            if self.index_step is None:
                raise ValueError("a raster (raster width > 0) needs an index step (--index-step)")
            if not (math.isfinite(self.index_step) and self.index_step > 0):
                raise ValueError(f"the index step must be a positive number of m, got {self.index_step}")
        elif self.index_step is not None:
            raise ValueError("an index step only applies to a raster: give a raster width > 0 too")
        if self.max_joint_step is not None and not (math.isfinite(self.max_joint_step) and self.max_joint_step > 0):
            raise ValueError(f"max_joint_step must be a positive number of rad, got {self.max_joint_step}")
        n_angles = abs(self.angle_to - self.angle_from) / self.step + 2
        n_rows = self.raster_width / self.index_step + 2 if self.raster_width > 0 else 1  # type: ignore[operator]
        if n_angles * n_rows > MAX_POINTS:
            raise ValueError(f"the path would have about {int(n_angles * n_rows)} points, more than {MAX_POINTS}")

    @property
    def joint_step_limit(self) -> float:
        if self.max_joint_step is not None:
            return self.max_joint_step
        return max(DEFAULT_MIN_JOINT_STEP, 2.0 * math.radians(self.step))

    @property
    def is_raster(self) -> bool:
        return self.raster_width > 0

    def path(self) -> ScanPath:
        angles = inclusive_range(self.angle_from, self.angle_to, self.step)
        if self.is_raster:
            half = 0.5 * self.raster_width
            heights = self.weld_z + self.offset + inclusive_range(-half, half, self.index_step)  # type: ignore[arg-type]
        else:
            heights = np.array([self.weld_z + self.offset])
        phi = np.concatenate([angles if k % 2 == 0 else angles[::-1] for k in range(len(heights))])
        z = np.repeat(heights, len(angles))
        row = np.repeat(np.arange(len(heights)), len(angles))
        rad = np.radians(phi)
        points = np.stack([self.pipe_radius * np.cos(rad), self.pipe_radius * np.sin(rad), z], axis=1)
        return ScanPath(_frozen(phi), _frozen(z), _frozen(row), _frozen(points))

    def targets(self, path: ScanPath) -> FloatArray:
        """(N, 6) shape targets x, y, z, r3, r5, alpha (eq. 13) of the path's points."""
        t = np.empty((len(path.angles), 6))
        t[:, :3] = path.points
        t[:, 3:] = (self.r3, self.r5, self.alpha)
        return t


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ScanPath:
    """The points in path order: angle (deg), z (m), raster row, and O7 (N, 3)."""

    angles: np.ndarray
    z: np.ndarray
    row: np.ndarray
    points: np.ndarray

    def __len__(self) -> int:
        return len(self.angles)


@dataclass(frozen=True)
class ScanProblem:
    """A stretch of consecutive path points (`first`..`last`, in one raster row) with one kind of
    problem: "unreachable" (outside the workspace), "unsolved" (no convergence, joint limits),
    "verification" (FK misses the target), "branch_flip", "joint_step" (the move into each point)."""

    kind: str
    first: int
    last: int
    angle_first: float  # deg
    angle_last: float
    z: float
    message: str

    def __str__(self) -> str:
        points = f"point {self.first}" if self.first == self.last else f"points {self.first}-{self.last}"
        angles = (
            f"{self.angle_first:g} deg"
            if self.first == self.last
            else f"{self.angle_first:g} .. {self.angle_last:g} deg"
        )
        return f"{points} ({angles}, z = {self.z:.4f} m): {self.kind}: {self.message}"


@dataclass(frozen=True)
class ScanResult:
    """The solved path. q (N, 7) is NaN where a point was not reached; `reached`: solved and
    verified; `ok`: reached and the move into it is continuous (the first point: reached)."""

    spec: ScanSpec
    path: ScanPath
    q: np.ndarray
    reached: np.ndarray
    ok: np.ndarray
    iterations: np.ndarray
    error: np.ndarray  # max-abs x..alpha error of each reached point (NaN elsewhere)
    joint_step: np.ndarray  # largest joint move into each point, rad (NaN at the first, around gaps)
    problems: tuple[ScanProblem, ...] = field(default=())

    @property
    def points(self) -> np.ndarray:
        return self.path.points

    @property
    def all_ok(self) -> bool:
        return not self.problems

    def waypoint_names(self) -> list[str]:
        raster = self.spec.is_raster
        return [
            f"scan {i:04d} {a:+.3f} deg" + (f" z {z:.4f} m" if raster else "")
            for i, (a, z) in enumerate(zip(self.path.angles.tolist(), self.path.z.tolist()))
        ]

    def waypoints(self, robin: Robin) -> list[Waypoint]:
        """The reached points as waypoints (mode "shape"), in path order."""
        idx = np.flatnonzero(self.reached)
        names = self.waypoint_names()
        return waypoints_from_q([names[i] for i in idx], self.q[idx], robin, "shape")


def solve_scan(
    robin: Robin,
    spec: ScanSpec,
    q_init: np.ndarray | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    turn_warm_start: bool = True,
    **solver_options: object,
) -> ScanResult:
    """Solve every point of `spec`'s path with Algorithm 3, warm-started from the previous solution
    (the first from `q_init`, default section 4's Q_init with q7 = 0); verify and check continuity.

    `turn_warm_start`: the warm start is turned about z0 by the change of angle around the pipe
    (q1 += delta phi). q1 turns the whole arm about the pipe axis and x, y, z, r3, r5, alpha
    are invariant under that turn except for phi itself, so this carries the previous solution
    (or Q_init, whose probe is at phi = atan2(y7, x7)) to the next point's angle exactly; Newton-
    Raphson then only corrects the change of z (raster rows). False: the previous solution as it is.

    `progress(done, total)` is called about 100 times (for a progress bar). `solver_options` go to
    `Robin.solve_shape` (e.g. jacobian="finite_difference"). Nothing is raised for unreachable
    points: they are in `problems`.
    """
    path = spec.path()
    targets = spec.targets(path)
    n = len(path)
    q = np.full((n, 7), np.nan)
    iterations = np.zeros(n, dtype=int)
    status: list[tuple[str, str] | None] = [None] * n
    q_prev = section4.q_init() if q_init is None else np.asarray(q_init, dtype=float)
    o7 = robin.forward(q_prev)[:3, 3]
    phi_prev = math.atan2(o7[1], o7[0])  # where the warm start's probe is around the pipe
    phi = np.radians(path.angles).tolist()
    every = max(1, n // 100)
    for i, target in enumerate(targets):
        start = q_prev
        if turn_warm_start:
            start = q_prev.copy()
            start[0] += phi[i] - phi_prev
        try:
            sol = robin.solve_shape(target, start, **solver_options)
        except Unreachable as exc:
            status[i] = ("unreachable", str(exc))
        else:
            iterations[i] = sol.iterations
            if sol.converged:
                q[i] = sol.q
                q_prev, phi_prev = sol.q, phi[i]  # the next warm start; a failed point leaves it as it was
            else:
                status[i] = ("unsolved", sol.message)
        if progress is not None and ((i + 1) % every == 0 or i + 1 == n):
            progress(i + 1, n)

    solved = ~np.isnan(q[:, 0])
    error = np.full(n, np.nan)
    if solved.any():
        diff = shape_difference(shape_coordinates_batch(robin, q[solved]), targets[solved])
        error[solved] = np.max(np.abs(diff), axis=1)
    reached = solved & (error <= VERIFY_TOLERANCE)
    for i in np.flatnonzero(solved & ~reached):
        status[i] = ("verification", f"FK misses the target by {error[i]:.3g} (tolerance {VERIFY_TOLERANCE:g})")

    joint_step, moves = continuity(q, reached, path.row, spec.joint_step_limit)
    ok = reached.copy()
    for i, kind, message in moves:
        ok[i] = False
        if status[i] is None:
            status[i] = (kind, message)
    return ScanResult(
        spec,
        path,
        _frozen(q),
        _frozen(reached),
        _frozen(ok),
        _frozen(iterations),
        _frozen(error),
        _frozen(joint_step),
        stretches(status, path),
    )


def continuity(
    q: np.ndarray, reached: np.ndarray, row: np.ndarray, max_step: float
) -> tuple[np.ndarray, list[tuple[int, str, str]]]:
    """Largest joint move into each point (shorter way round, NaN where it or the previous point
    is unreached) and the discontinuous moves: (index, "branch_flip" | "joint_step", message)."""
    n = len(q)
    step = np.full(n, np.nan)
    problems: list[tuple[int, str, str]] = []
    if n < 2:
        return step, problems
    pair = reached[1:] & reached[:-1]
    dq = np.abs(wrap_angle(q[1:] - q[:-1]))
    step[1:] = np.where(pair, np.max(np.where(pair[:, None], dq, 0.0), axis=1), np.nan)
    sign = {label: fn(q[:, j]) >= 0 for label, j, fn in BRANCH_SIGNS}
    for k in np.flatnonzero(pair):
        i = k + 1
        flipped = [label for label, s in sign.items() if s[i] != s[k]]
        if flipped:
            joints = sorted({j for label, j, _ in BRANCH_SIGNS if label in flipped})
            moved = ", ".join(f"q{j + 1} {q[k, j]:.4f} -> {q[i, j]:.4f} rad" for j in joints)
            problems.append((i, "branch_flip", f"{' and '.join(flipped)} changed sign ({moved})"))
        elif step[i] > max_step:
            j = int(np.argmax(dq[k]))
            problems.append(
                (i, "joint_step", f"q{j + 1} moves {dq[k, j]:.4f} rad between neighbours (limit {max_step:.4f} rad)")
            )
    return step, problems


def stretches(status: list[tuple[str, str] | None], path: ScanPath) -> tuple[ScanProblem, ...]:
    """Group consecutive points of one row with the same kind of problem; the first one's message."""
    out: list[ScanProblem] = []
    angles, z, row = path.angles.tolist(), path.z.tolist(), path.row.tolist()
    i, n = 0, len(status)
    while i < n:
        here = status[i]
        if here is None:
            i += 1
            continue
        kind, message = here
        j = i
        while j + 1 < n and (nxt := status[j + 1]) is not None and nxt[0] == kind and row[j + 1] == row[i]:
            j += 1
        out.append(ScanProblem(kind, i, j, angles[i], angles[j], z[i], message))
        i = j + 1
    return tuple(out)


def summary(result: ScanResult) -> str:
    spec, path = result.spec, result.path
    n, n_ok = len(path), int(result.reached.sum())
    kind = (
        f"raster {len(np.unique(path.row))} rows over {spec.raster_width:g} m (index step {spec.index_step:g} m)"
        if spec.is_raster
        else "line scan"
    )
    text = (
        f"{kind} at z = {spec.weld_z + spec.offset:.4f} m on a pipe of radius {spec.pipe_radius:g} m, "
        f"{spec.angle_from:g} .. {spec.angle_to:g} deg in steps of {spec.step:g} deg: "
        f"{n} points, {n_ok} solved"
    )
    if n_ok:
        its = result.iterations[result.reached]
        text += f", max FK error {np.nanmax(result.error):.1e}, {its.mean():.1f} iterations a point"
        if np.any(~np.isnan(result.joint_step)):
            text += f", largest joint step {np.nanmax(result.joint_step):.4f} rad"
    return text


def run_scan_command(args: argparse.Namespace) -> int:
    """`robin-viewer scan`: solve the path, write the solved points (CSV or JSON by --out's extension).

    Exit status 0: every point solved and the path continuous. 1: the path has problems (listed on
    stderr); the points that were solved are still written, in path order, named by index and angle
    so the gaps show (nothing is written if none was). Bad input raises ValueError (cli: status 2)
    before anything is solved.
    """
    robin = Robin(lengths=tuple(args.lengths))
    r3, r5, alpha = section4.START_SHAPE
    spec = ScanSpec(
        angle_from=args.angle_from,
        angle_to=args.angle_to,
        step=args.step,
        pipe_radius=args.pipe_radius,
        weld_z=args.weld_z,
        offset=args.offset,
        raster_width=args.raster_width,
        index_step=args.index_step,
        r3=r3 if args.r3 is None else args.r3,
        r5=r5 if args.r5 is None else args.r5,
        alpha=alpha if args.alpha is None else math.radians(args.alpha),
        max_joint_step=None if args.max_joint_step is None else math.radians(args.max_joint_step),
    )
    out = Path(args.out)
    waypoint_format(out)  # a bad extension fails before the solve
    if not out.parent.is_dir():
        raise FileNotFoundError(f"output folder {out.parent} does not exist")
    result = solve_scan(robin, spec)
    print(summary(result))
    waypoints = result.waypoints(robin)
    if waypoints:
        save_waypoints(out, waypoints, robin=robin, pipe_radius=spec.pipe_radius, weld_z=spec.weld_z)
    if result.all_ok:
        print(f"wrote {len(waypoints)} points to {out}")
        return 0
    for problem in result.problems:
        print(f"robin-viewer scan: {problem}", file=sys.stderr)
    if waypoints:
        gaps = "; the missing points leave gaps" if len(waypoints) < len(result.path) else ""
        print(
            f"robin-viewer scan: the path has {len(result.problems)} problem(s); wrote the {len(waypoints)} "
            f"solved of {len(result.path)} points to {out}{gaps}: do not play it as one path",
            file=sys.stderr,
        )
    else:
        print(f"robin-viewer scan: no point could be solved; nothing written to {out}", file=sys.stderr)
    return 1
