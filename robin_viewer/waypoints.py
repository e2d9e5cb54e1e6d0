"""Waypoints: the list the app records, the CSV/JSON files handed to the robot controller, the session file.

A waypoint is a joint vector q (7,) plus the targets of both control modes at that q: the shape
coordinates x, y, z, r3, r5, alpha of Algorithm 2 (eq. 13) and the pose target of Algorithm 1
(O7, XYZ Euler angles, q1, branch). `Waypoint.from_q` derives both from q, so a recorded waypoint
is consistent by construction; saving refuses waypoints whose q does not reproduce their targets,
and loading reports (or with `strict=True` refuses) rows whose joints do not reproduce the stored
x..alpha within `TARGET_TOLERANCE`.

Files (chosen by extension):
- CSV: header exactly `name,q1,...,q7,x,y,z,r3,r5,alpha` (radians, metres), one waypoint a row.
  It is the controller's format: mode and pose target are not stored (rebuilt from q on loading).
- JSON: the same rows as objects, plus `mode` and `pose` per row and the metadata: format name,
  version, units, link lengths, pipe radius, weld z. Lossless.
Loading is all-or-nothing: it returns a new `WaypointFile` or raises `WaypointFileError` naming the
line and the problem, so whatever the caller held is untouched. Writing is atomic (a temporary
file in the same folder, then `os.replace`), so a crash never leaves half a file.
"""

from __future__ import annotations

import bisect
import csv
import io
import json
import math
import os
import re
import tempfile
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from robin_viewer.geometry import (
    FloatArray,
    euler_xyz_to_matrix,
    finite_tuple,
    matrix_to_euler_xyz,
    rotation_error,
    wrap_angle,
)
from robin_viewer.model import Robin, joint_batch, joint_vector
from robin_viewer.pose import PoseTarget, branch_of
from robin_viewer.shape import shape_coordinates_batch, shape_difference

Format = Literal["csv", "json"]

JOINT_COLUMNS = ("q1", "q2", "q3", "q4", "q5", "q6", "q7")
SHAPE_COLUMNS = ("x", "y", "z", "r3", "r5", "alpha")  # eq. (13)
CSV_COLUMNS = ("name", *JOINT_COLUMNS, *SHAPE_COLUMNS)
FORMAT_NAME = "robin-viewer-waypoints"
FORMAT_VERSION = 1
UNITS = {"length": "m", "angle": "rad"}
MODES = ("shape", "pose")
TARGET_TOLERANCE = 1e-6  # m and rad: stored targets must be reproduced by q this closely
MAX_FILE_BYTES = 16 * 2**20  # a 3600-point scan is ~0.6 MB of CSV; bigger than this is refused unread
MAX_NAME_LENGTH = 200
MAX_REPORTED = 20  # warnings listed one by one; the rest are counted
_SIGN_EPS = 1e-9  # |C3|, |S4| or |S6| below this: the branch sign is undefined (ERRATA 9)
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


class WaypointFileError(ValueError):
    """A malformed waypoint file; `line` (1-based, or None for the whole file) and `problem`."""

    def __init__(self, source: str, line: int | None, problem: str) -> None:
        where = f"{source}: line {line}" if line is not None else source
        super().__init__(f"{where}: {problem}")
        self.source, self.line, self.problem = source, line, problem


@dataclass(frozen=True)
class Waypoint:
    """A recorded configuration: name, q (7 joint angles, rad), mode, and both modes' targets."""

    name: str
    q: tuple[float, ...]
    mode: str
    shape_target: tuple[float, ...]  # x, y, z, r3, r5, alpha (eq. 13)
    pose_target: PoseTarget

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", check_name(self.name))
        object.__setattr__(self, "q", finite_tuple(self.q, 7, "q"))
        object.__setattr__(self, "shape_target", finite_tuple(self.shape_target, 6, "shape target"))
        if self.mode not in MODES:
            raise ValueError(f"mode is one of {', '.join(MODES)}, got {self.mode!r}")
        if not isinstance(self.pose_target, PoseTarget):
            raise TypeError(f"pose_target must be a PoseTarget, got {type(self.pose_target).__name__}")

    @classmethod
    def from_q(cls, name: str, q: ArrayLike, robin: Robin, mode: str = "shape") -> Waypoint:
        """The waypoint at q (7 entries, or 6 with q7 = 0), its targets computed from q (Algorithm 2, eq. 3)."""
        return waypoints_from_q([name], joint_vector(q)[None, :], robin, mode)[0]

    @property
    def q_array(self) -> FloatArray:
        return np.array(self.q)


def check_name(name: object) -> str:
    if not isinstance(name, str):
        # ValueError, not TypeError: file parsing turns it into a WaypointFileError
        raise ValueError(f"a waypoint name is a string, got {type(name).__name__}")  # noqa: TRY004
    if not name.strip():
        raise ValueError("a waypoint name must not be empty")
    if len(name) > MAX_NAME_LENGTH:
        raise ValueError(f"a waypoint name has at most {MAX_NAME_LENGTH} characters, got {len(name)}")
    if _CONTROL.search(name):
        raise ValueError(f"a waypoint name must not contain control characters (newlines, tabs): {name!r}")
    return name


# -- kinematics on batches ----------------------------------------------------------------
def waypoints_from_q(names: Sequence[str], q: ArrayLike, robin: Robin, mode: str = "shape") -> list[Waypoint]:
    """N waypoints at the joint vectors q (N, 7), targets computed from q in one batch."""
    qb = joint_batch(q)
    if len(names) != qb.shape[0]:
        raise ValueError(f"{len(names)} names for {qb.shape[0]} joint vectors")
    shape = shape_coordinates_batch(robin, qb)
    poses = _pose_targets(robin, qb)
    return [Waypoint(n, tuple(qi), mode, tuple(s), p) for n, qi, s, p in zip(names, qb.tolist(), shape.tolist(), poses)]


def _pose_targets(robin: Robin, q: FloatArray) -> list[PoseTarget]:
    if q.shape[0] == 0:
        return []
    t = robin.forward_batch(q)
    return [
        PoseTarget(tuple(ti[:3, 3].tolist()), tuple(matrix_to_euler_xyz(ti[:3, :3]).tolist()), qi[0], branch_of(qi))
        for ti, qi in zip(t, q.tolist())
    ]


def target_mismatches(robin: Robin, waypoints: Sequence[Waypoint]) -> list[tuple[int, str]]:
    """(index, why) for each waypoint whose q does not reproduce its targets within TARGET_TOLERANCE."""
    if not waypoints:
        return []
    q = np.array([w.q for w in waypoints])
    stored = np.array([w.shape_target for w in waypoints])
    computed = shape_coordinates_batch(robin, q)
    diff = shape_difference(computed, stored)
    t = robin.forward_batch(q)
    pos = np.array([w.pose_target.position for w in waypoints])
    rot = euler_xyz_to_matrix(np.array([w.pose_target.euler_xyz for w in waypoints]))
    pos_err = np.max(np.abs(t[:, :3, 3] - pos), axis=1)
    rot_err = rotation_error(t[:, :3, :3], rot)
    q1_err = np.abs(wrap_angle(q[:, 0] - np.array([w.pose_target.q1 for w in waypoints])))
    out = []
    for i, w in enumerate(waypoints):
        why = []
        for k, name in enumerate(SHAPE_COLUMNS):
            if not abs(diff[i, k]) <= TARGET_TOLERANCE:
                why.append(
                    f"{name} is {stored[i, k]:.9g}, the joints give {computed[i, k]:.9g} (off by {abs(diff[i, k]):.2g})"
                )
        if not pos_err[i] <= TARGET_TOLERANCE:
            why.append(f"pose position differs by {pos_err[i]:.3g} m")
        if not rot_err[i] <= TARGET_TOLERANCE:
            why.append(f"pose orientation differs by {rot_err[i]:.3g} rad")
        if not q1_err[i] <= TARGET_TOLERANCE:
            why.append(f"pose q1 differs from q1 by {q1_err[i]:.3g} rad")
        signs = (math.cos(w.q[2]), math.sin(w.q[3]), math.sin(w.q[5]))
        actual = branch_of(w.q)
        for label, s, b_stored, b_actual in zip(("C3", "S4", "S6"), signs, w.pose_target.branch, actual):
            if abs(s) > _SIGN_EPS and b_stored != b_actual:
                why.append(f"pose branch {w.pose_target.branch} but {label} of q gives {actual}")
                break
        if why:
            out.append((i, "; ".join(why)))
    return out


# -- motion between waypoints -------------------------------------------------------------
def interpolate(q_a: ArrayLike, q_b: ArrayLike, s: float) -> FloatArray:
    """The joint vector a fraction s in [0, 1] of the way from q_a to q_b, each joint along its
    shorter way round (q1 may cross +-pi: the carriage turns endlessly about the pipe); wrapped."""
    a, b = joint_batch(np.stack([np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float)]))
    if not 0.0 <= s <= 1.0:
        raise ValueError(f"interpolation fraction s must lie in [0, 1], got {s}")
    return wrap_angle(a + s * wrap_angle(b - a))


def ease(t: float) -> float:
    """Smoothstep 3t^2 - 2t^3 of t clipped to [0, 1]: zero joint velocity at both ends of a move."""
    t = min(1.0, max(0.0, float(t)))
    return t * t * (3.0 - 2.0 * t)


def travel_time(q_a: ArrayLike, q_b: ArrayLike, speed: float) -> float:
    """Seconds for a move q_a -> q_b whose furthest-moving joint averages `speed` rad/s."""
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a positive number of rad/s, got {speed}")
    a, b = joint_batch(np.stack([np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float)]))
    return float(np.max(np.abs(wrap_angle(b - a)))) / speed


# -- writing ------------------------------------------------------------------------------
@dataclass(frozen=True)
class WaypointFile:
    """What a file held: the waypoints, its metadata (None where the format has none), the
    warnings found on checking the joints against the stored targets (for the GUI to show), and
    the indices of the waypoints whose joints do not reproduce their targets."""

    waypoints: tuple[Waypoint, ...]
    format: Format
    lengths: tuple[float, float, float, float] | None = None
    pipe_radius: float | None = None
    weld_z: float | None = None
    warnings: tuple[str, ...] = ()
    mismatched: tuple[int, ...] = ()


def waypoint_format(path: str | os.PathLike[str]) -> Format:
    """'csv' or 'json' from the file's extension."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return "csv"
    if suffix == ".json":
        return "json"
    raise ValueError(f"{os.fspath(path)}: a waypoint file ends in .csv or .json, not {suffix or 'nothing'!r}")


def dump_waypoints(
    waypoints: Iterable[Waypoint],
    fmt: Format,
    *,
    robin: Robin | None = None,
    pipe_radius: float | None = None,
    weld_z: float | None = None,
) -> bytes:
    """The file's bytes (for a browser download). ValueError, before anything is made, for a
    waypoint whose q does not reproduce its targets, or bad metadata."""
    wps = list(waypoints)
    robin = robin or Robin()
    for i, w in enumerate(wps):
        if not isinstance(w, Waypoint):
            raise TypeError(f"waypoint {i} is a {type(w).__name__}, not a Waypoint")
    bad = target_mismatches(robin, wps)
    if bad:
        lines = [f"  {wps[i].name!r} (#{i}): {why}" for i, why in bad[:MAX_REPORTED]]
        more = f"\n  and {len(bad) - MAX_REPORTED} more" if len(bad) > MAX_REPORTED else ""
        raise ValueError(
            f"{len(bad)} waypoint(s) whose joints do not reproduce their targets:\n" + "\n".join(lines) + more
        )
    meta_radius = _optional_number(pipe_radius, "pipe_radius", positive=True)
    meta_weld = _optional_number(weld_z, "weld_z")
    if fmt == "csv":
        data = _dump_csv(wps)
    elif fmt == "json":
        data = _dump_json(wps, robin.lengths, meta_radius, meta_weld)
    else:
        raise ValueError(f"format is 'csv' or 'json', got {fmt!r}")
    if len(data) > MAX_FILE_BYTES:  # it could not be read back: refuse it rather than write it
        raise ValueError(
            f"{len(wps)} waypoints make {len(data)} bytes, more than the {MAX_FILE_BYTES} a waypoint file may have"
        )
    return data


def _optional_number(value: float | None, what: str, *, positive: bool = False) -> float | None:
    if value is None:
        return None
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"{what} must be a {'positive ' if positive else ''}finite number or None, got {value!r}")
    return v


def _row_values(w: Waypoint) -> list[float]:
    return [*w.q, *w.shape_target]


def _dump_csv(wps: list[Waypoint]) -> bytes:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for w in wps:
        writer.writerow([w.name, *(repr(v) for v in _row_values(w))])  # repr: round-trips exactly
    return buf.getvalue().encode("utf-8")


def _dump_json(
    wps: list[Waypoint], lengths: tuple[float, ...], pipe_radius: float | None, weld_z: float | None
) -> bytes:
    head = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "units": UNITS,
        "lengths": list(lengths),
        "pipe_radius": pipe_radius,
        "weld_z": weld_z,
    }
    rows = []
    for w in wps:
        row: dict[str, Any] = {"name": w.name, **dict(zip(CSV_COLUMNS[1:], _row_values(w)))}
        p = w.pose_target
        row["mode"] = w.mode
        row["pose"] = {
            "position": list(p.position),
            "euler_xyz": list(p.euler_xyz),
            "q1": p.q1,
            "branch": list(p.branch),
        }
        rows.append(json.dumps(row, allow_nan=False, ensure_ascii=False))
    text = json.dumps(head, indent=1, allow_nan=False, ensure_ascii=False)[:-2]  # reopen the object
    body = ",\n  ".join(rows)
    text += f',\n "waypoints": [\n  {body}\n ]\n}}\n' if rows else ',\n "waypoints": []\n}\n'
    return text.encode("utf-8")


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write data to path via a temporary file in the same folder and os.replace: readers see
    the old file or the new one, never a part."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def save_waypoints(
    path: str | os.PathLike[str],
    waypoints: Iterable[Waypoint],
    *,
    robin: Robin | None = None,
    pipe_radius: float | None = None,
    weld_z: float | None = None,
) -> None:
    """Write waypoints as CSV or JSON (by extension), atomically. `robin` (default: the report's
    lengths) checks the joints against the targets and gives the JSON its link lengths; pipe
    radius and weld z go into the JSON metadata (null when None)."""
    fmt = waypoint_format(path)
    write_atomic(path, dump_waypoints(waypoints, fmt, robin=robin, pipe_radius=pipe_radius, weld_z=weld_z))


# -- reading ------------------------------------------------------------------------------
def load_waypoints(path: str | os.PathLike[str], *, robin: Robin | None = None, strict: bool = False) -> WaypointFile:
    """Read a CSV or JSON waypoint file (by extension); see `parse_waypoints`."""
    fmt = waypoint_format(path)
    source = os.fspath(path)
    return parse_waypoints(_read_capped(path, "waypoint file"), fmt, source=source, robin=robin, strict=strict)


def _read_capped(path: str | os.PathLike[str], what: str) -> bytes:
    """The file's bytes; WaypointFileError, unread, for one over MAX_FILE_BYTES (FileNotFoundError passes)."""
    size = os.stat(path).st_size
    if size > MAX_FILE_BYTES:
        raise WaypointFileError(
            os.fspath(path), None, f"{size} bytes is more than the {MAX_FILE_BYTES} a {what} may have"
        )
    with open(path, "rb") as f:
        return f.read(MAX_FILE_BYTES + 1)  # one more: parse_waypoints refuses a file that grew meanwhile


def parse_waypoints(
    data: bytes, fmt: Format, *, source: str = "<upload>", robin: Robin | None = None, strict: bool = False
) -> WaypointFile:
    """Waypoints from a file's bytes (a browser upload). Raises WaypointFileError naming the line.

    Joints are checked against the stored targets with `robin` (default: the JSON's link lengths,
    or the report's for CSV); a mismatch beyond TARGET_TOLERANCE is a warning in the result, or
    with `strict` an error. A JSON file written for other link lengths than `robin`'s is a warning
    (an error with `strict`).
    """
    if len(data) > MAX_FILE_BYTES:
        raise WaypointFileError(source, None, f"more than the {MAX_FILE_BYTES} bytes a waypoint file may have")
    text = _decode(data, source)
    if fmt == "csv":
        rows, meta = _parse_csv(text, source), {}
    elif fmt == "json":
        rows, meta = _parse_json(text, source)
    else:
        raise ValueError(f"format is 'csv' or 'json', got {fmt!r}")
    warnings: list[str] = []
    lengths = meta.get("lengths")
    if robin is None:
        robin = Robin(lengths=lengths) if lengths is not None else Robin()
    elif lengths is not None and not np.allclose(lengths, robin.lengths, rtol=0, atol=1e-12):
        problem = f"written for link lengths {list(lengths)}, checked against {list(robin.lengths)}"
        if strict:
            raise WaypointFileError(source, None, problem)
        warnings.append(f"{source}: {problem}")
    waypoints = _build(rows, robin, source)
    bad = target_mismatches(robin, waypoints)
    for i, why in bad:
        problem = f"waypoint {waypoints[i].name!r}: joints do not reproduce the stored targets: {why}"
        if strict:
            raise WaypointFileError(source, rows[i].line, problem)
        if len(warnings) < MAX_REPORTED:
            warnings.append(f"{source}: line {rows[i].line}: {problem}")
    if len(bad) > MAX_REPORTED:
        warnings.append(f"{source}: and more: {len(bad)} waypoints in all do not reproduce their targets")
    return WaypointFile(
        tuple(waypoints),
        fmt,
        meta.get("lengths"),
        meta.get("pipe_radius"),
        meta.get("weld_z"),
        tuple(warnings),
        tuple(i for i, _ in bad),
    )


@dataclass(frozen=True)
class _Row:
    line: int
    name: str
    values: tuple[float, ...]  # q1..q7, x..alpha
    mode: str = "shape"
    pose: PoseTarget | None = None


def _build(rows: list[_Row], robin: Robin, source: str) -> list[Waypoint]:
    missing = [r for r in rows if r.pose is None]
    derived = iter(_pose_targets(robin, np.array([r.values[:7] for r in missing]).reshape(-1, 7)))
    out = []
    for r in rows:
        pose = r.pose if r.pose is not None else next(derived)
        try:
            out.append(Waypoint(r.name, r.values[:7], r.mode, r.values[7:], pose))
        except ValueError as exc:
            raise WaypointFileError(source, r.line, str(exc)) from None
    return out


def _decode(data: bytes, source: str) -> str:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise WaypointFileError(source, line, f"not UTF-8 text (byte 0x{data[exc.start]:02x}): binary junk?") from None
    nul = text.find("\x00")
    if nul >= 0:
        raise WaypointFileError(source, text.count("\n", 0, nul) + 1, "NUL byte: binary junk, not a waypoint file")
    return text


def _number(text: str, column: str, source: str, line: int) -> float:
    try:
        v = float(text)
    except ValueError:
        shown = text if len(text) <= 40 else text[:40] + "..."
        raise WaypointFileError(source, line, f"column {column}: {shown!r} is not a number") from None
    if not math.isfinite(v):
        raise WaypointFileError(source, line, f"column {column}: {text.strip()!r} is not a finite number")
    return v


def _parse_csv(text: str, source: str) -> list[_Row]:
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    rows: list[_Row] = []
    try:
        header = next(reader, None)
        if header is None:
            raise WaypointFileError(source, 1, f"empty file: expected the header {','.join(CSV_COLUMNS)}")
        header = [h.strip() for h in header]
        if header != list(CSV_COLUMNS):
            missing = [c for c in CSV_COLUMNS if c not in header]
            extra = [c for c in header if c not in CSV_COLUMNS]
            detail = (
                "; ".join(
                    part
                    for part in (
                        f"missing column(s) {', '.join(missing)}" if missing else "",
                        f"unknown column(s) {', '.join(repr(c[:40]) for c in extra[:5])}" if extra else "",
                    )
                    if part
                )
                or "columns out of order"
            )
            raise WaypointFileError(
                source, reader.line_num, f"header must be exactly {','.join(CSV_COLUMNS)}: {detail}"
            )
        for fields in reader:
            line = reader.line_num
            if not fields:
                continue  # a blank line
            if len(fields) != len(CSV_COLUMNS):
                raise WaypointFileError(
                    source, line, f"{len(fields)} fields, expected {len(CSV_COLUMNS)} ({','.join(CSV_COLUMNS)})"
                )
            try:
                name = check_name(fields[0])
            except ValueError as exc:
                raise WaypointFileError(source, line, f"column name: {exc}") from None
            values = tuple(_number(f, c, source, line) for f, c in zip(fields[1:], CSV_COLUMNS[1:]))
            rows.append(_Row(line, name, values))
    except csv.Error as exc:
        raise WaypointFileError(source, reader.line_num, f"not valid CSV: {exc}") from None
    return rows


# JSON: parsed entry by entry, so that each waypoint's line is known for the error messages
_WS = re.compile(r"[ \t\n\r]*")
_ROW_KEYS = frozenset(CSV_COLUMNS) | {"mode", "pose"}
_POSE_KEYS = frozenset({"position", "euler_xyz", "q1", "branch"})
_META_KEYS = ("format", "version", "units", "lengths", "pipe_radius", "weld_z", "waypoints")


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


_DECODER = json.JSONDecoder(parse_constant=_no_constant, object_pairs_hook=_unique_keys)


def _parse_json(text: str, source: str) -> tuple[list[_Row], dict[str, Any]]:
    newlines = [m.start() for m in re.finditer("\n", text)]

    def line_at(i: int) -> int:  # by bisection: counting from the start each time is quadratic in the file
        return bisect.bisect_left(newlines, i) + 1

    def fail(i: int, problem: str) -> WaypointFileError:
        return WaypointFileError(source, line_at(i), problem)

    def skip(i: int) -> int:
        return _WS.match(text, i).end()  # type: ignore[union-attr]

    def value(i: int) -> tuple[Any, int]:
        try:
            return _DECODER.raw_decode(text, i)
        except json.JSONDecodeError as exc:
            raise WaypointFileError(source, exc.lineno, f"not valid JSON: {exc.msg} (column {exc.colno})") from None
        except ValueError as exc:  # from the hooks
            raise fail(i, f"not valid JSON: {exc}") from None

    def expect(i: int, chars: str, what: str) -> str:
        c = text[i : i + 1]
        if not c or c not in chars:
            raise fail(i, f"not valid JSON: expected {what}, found {c or 'the end of the file'!r}")
        return c

    top: dict[str, Any] = {}
    key_line: dict[str, int] = {}
    entry_lines: list[int] = []
    i = skip(0)
    expect(i, "{", "a JSON object '{'")
    i = skip(i + 1)
    if text[i : i + 1] != "}":
        while True:
            expect(i, '"', "a key string")
            start = i
            key, i = value(i)
            if key in top:
                raise fail(start, f"duplicate key {key!r}")
            i = skip(i)
            expect(i, ":", "':'")
            i = skip(i + 1)
            key_line[key] = line_at(i)
            if key == "waypoints" and text[i : i + 1] == "[":
                entries = []
                i = skip(i + 1)
                if text[i : i + 1] == "]":
                    i += 1
                else:
                    while True:
                        entry_lines.append(line_at(i))
                        v, i = value(i)
                        entries.append(v)
                        i = skip(i)
                        if expect(i, ",]", "',' or ']'") == "]":
                            i += 1
                            break
                        i = skip(i + 1)
                top[key] = entries
            else:
                top[key], i = value(i)
            i = skip(i)
            if expect(i, ",}", "',' or '}'") == "}":
                break
            i = skip(i + 1)
    i = skip(i + 1)
    if i < len(text):
        raise fail(i, "not valid JSON: text after the end of the object")
    return _json_rows(top, key_line, entry_lines, source)


def _json_rows(
    top: dict[str, Any], key_line: dict[str, int], entry_lines: list[int], source: str
) -> tuple[list[_Row], dict[str, Any]]:
    def fail(key: str | None, problem: str) -> WaypointFileError:
        return WaypointFileError(source, key_line.get(key, 1) if key else 1, problem)

    if top.get("format") != FORMAT_NAME:
        raise fail("format", f"not a {FORMAT_NAME} file (format = {top.get('format')!r})")
    version = top.get("version")
    if type(version) is not int or version != FORMAT_VERSION:
        raise fail("version", f"unknown format version {version!r} (this reader knows {FORMAT_VERSION})")
    missing = [k for k in _META_KEYS if k not in top]
    if missing:
        raise fail(None, f"missing key(s) {', '.join(missing)}")
    unknown = sorted(set(top) - set(_META_KEYS))
    if unknown:
        raise fail(unknown[0], f"unknown key(s) {', '.join(repr(k) for k in unknown)}")
    if top["units"] != UNITS:
        raise fail("units", f"units must be {UNITS}, got {top['units']!r}")
    lengths = top["lengths"]
    if not (isinstance(lengths, list) and len(lengths) == 4 and all(_is_number(v) and v > 0 for v in lengths)):
        raise fail("lengths", f"lengths must be four positive numbers L1..L4, got {lengths!r}")
    meta: dict[str, Any] = {"lengths": tuple(float(v) for v in lengths)}
    for key, positive in (("pipe_radius", True), ("weld_z", False)):
        v = top[key]
        if v is not None and not (_is_number(v) and (v > 0 or not positive)):
            raise fail(key, f"{key} must be a {'positive ' if positive else ''}number or null, got {v!r}")
        meta[key] = None if v is None else float(v)
    entries = top["waypoints"]
    if not isinstance(entries, list):
        raise fail("waypoints", f"waypoints must be a list, got {type(entries).__name__}")
    rows = [_json_row(e, line, k, source) for k, (e, line) in enumerate(zip(entries, entry_lines))]
    return rows, meta


def _is_number(v: object) -> bool:
    """A finite JSON number (bool is not one)."""
    if type(v) is int:
        return abs(v) < 1e300  # huge ints would overflow float
    return type(v) is float and math.isfinite(v)


def _json_row(entry: object, line: int, k: int, source: str) -> _Row:
    def fail(problem: str) -> WaypointFileError:
        return WaypointFileError(source, line, f"waypoints[{k}]: {problem}")

    if not isinstance(entry, dict):
        raise fail(f"a waypoint is an object, got {type(entry).__name__}")
    missing = [c for c in CSV_COLUMNS if c not in entry]
    if missing:
        raise fail(f"missing field(s) {', '.join(missing)}")
    unknown = sorted(set(entry) - _ROW_KEYS)
    if unknown:
        raise fail(f"unknown field(s) {', '.join(repr(u) for u in unknown)}")
    try:
        name = check_name(entry["name"])
    except ValueError as exc:
        raise fail(f"name: {exc}") from None
    for c in CSV_COLUMNS[1:]:
        if not _is_number(entry[c]):
            raise fail(f"{c}: {entry[c]!r} is not a finite number")
    values = tuple(float(entry[c]) for c in CSV_COLUMNS[1:])
    mode = entry.get("mode", "shape")
    if mode not in MODES:
        raise fail(f"mode is one of {', '.join(MODES)}, got {mode!r}")
    pose = None
    if "pose" in entry:
        p = entry["pose"]
        if not isinstance(p, dict) or set(p) != _POSE_KEYS:
            raise fail(f"pose is an object with exactly {', '.join(sorted(_POSE_KEYS))}, got {p!r}"[:300])
        for key, n in (("position", 3), ("euler_xyz", 3)):
            if not (isinstance(p[key], list) and len(p[key]) == n and all(_is_number(v) for v in p[key])):
                raise fail(f"pose {key} must be {n} finite numbers, got {p[key]!r}")
        if not _is_number(p["q1"]):
            raise fail(f"pose q1: {p['q1']!r} is not a finite number")
        try:
            pose = PoseTarget(
                tuple(p["position"]),
                tuple(p["euler_xyz"]),
                p["q1"],
                tuple(p["branch"]) if isinstance(p["branch"], list) else p["branch"],
            )
        except (TypeError, ValueError) as exc:
            raise fail(f"pose: {exc}") from None
    return _Row(line, name, values, mode, pose)


# -- the app's session file ---------------------------------------------------------------
def save_session(
    path: str | os.PathLike[str],
    waypoints: Iterable[Waypoint],
    *,
    robin: Robin | None = None,
    pipe_radius: float | None = None,
    weld_z: float | None = None,
) -> None:
    """Autosave: the waypoints as JSON (whatever the extension), atomically; creates the folder."""
    data = dump_waypoints(waypoints, "json", robin=robin, pipe_radius=pipe_radius, weld_z=weld_z)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, data)


def load_session(path: str | os.PathLike[str], *, robin: Robin | None = None) -> WaypointFile:
    """The session saved at path; no file yet is an empty session. A malformed file raises
    WaypointFileError: call `set_aside(path)` before the next autosave would overwrite it."""
    try:
        data = _read_capped(path, "session file")
    except FileNotFoundError:
        return WaypointFile((), "json")
    return parse_waypoints(data, "json", source=os.fspath(path), robin=robin)


def set_aside(path: str | os.PathLike[str]) -> Path:
    """Rename an unreadable session file to `<name>.bad-<time>[-n]` (kept for the user); the new path."""
    src = Path(path)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for n in range(1000):
        dest = src.with_name(f"{src.name}.bad-{stamp}" + (f"-{n}" if n else ""))
        if not dest.exists():
            os.replace(src, dest)
            return dest
    raise OSError(f"cannot find a free name to set {src} aside")
