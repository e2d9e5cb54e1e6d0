"""Peer benchmark (issue 5, item 1): the project's solvers beside what users would use instead.

Full pose (Algorithm 1): `Robin.solve_pose` against roboticstoolbox's C++ `ETS.ik_LM`, ikpy and
pinocchio's CLIK loop, on the same 500 poses (FK of random joint vectors, fixed seed), from a warm
start (true joints + N(0, 0.3 rad)) and a cold one (uniform random joints). Success means the
pose error, checked with `Robin.forward`, is below 1e-6 m and 1e-6 rad.

Shape coordinates (Algorithm 3): `Robin.solve_shape` with the report's finite-difference Jacobian
at its stop condition e = r^T r < 1e-4 and at the project's 1e-10, beside the analytic solver;
warm (one slider step from the previous solution) and cold (section 4 from Q_init, random
reachable targets from random starts).

    python bench/peers.py                 # print the tables (about two minutes)
    python bench/peers.py --write-readme  # and put them into bench/README.md

Needs the `bench` extra: pip install -e '.[bench]' (roboticstoolbox-python, ikpy).
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import common  # noqa: F401  (puts the checkout on sys.path)
import numpy as np
import pinocchio as pin
from common import Timed, fmt_ratio, fmt_sci, fmt_us, machine, markdown_table, replace_section, time_each, versions
from kinematics import REPORT, REPORT_TIGHT, algorithm3_as_printed

from robin_viewer import Robin, Unreachable
from robin_viewer.geometry import matrix_to_euler_xyz, rotation_error, wrap_angle
from robin_viewer.pose import Branch, branch_of
from robin_viewer.section4 import CASES, q_init

SEED = 20240605
N_POSES = 500
WARM_SIGMA = 0.3  # rad: the warm start's noise on each joint
SUCCESS = 1e-6  # m and rad: a solve counts as a success below this pose error
ACCURACY = 1e-10  # what every iterative peer is tightened to
SLIDER_STEP = {"x": 0.005, "y": 0.005, "z": 0.005, "r3": 0.005, "r5": 0.005, "alpha": math.radians(1.0)}
SECTION4_REPEATS = 20
REPEAT = 3  # each timed call under 1 ms is run this many times and the fastest kept (the machine is shared)
PACKAGES = ("numpy", "scipy", "pin", "roboticstoolbox-python", "spatialmath-python", "ikpy", "robin-viewer")


# -- targets ------------------------------------------------------------------------
@dataclass(frozen=True)
class PoseTargets:
    q_true: np.ndarray  # (N, 7)
    transforms: np.ndarray  # (N, 4, 4): robin.forward of q_true
    euler: np.ndarray  # (N, 3): XYZ Euler angles of the transforms
    warm: np.ndarray  # (N, 7) start joints
    cold: np.ndarray  # (N, 7)


def pose_targets(robin: Robin, n: int, rng: np.random.Generator) -> PoseTargets:
    q_true = rng.uniform(-math.pi, math.pi, (n, 7))
    transforms = np.array([robin.forward(q) for q in q_true])
    euler = np.array([matrix_to_euler_xyz(t[:3, :3]) for t in transforms])
    warm = q_true + rng.normal(0.0, WARM_SIGMA, (n, 7))
    cold = rng.uniform(-math.pi, math.pi, (n, 7))
    return PoseTargets(q_true, transforms, euler, warm, cold)


def pose_error(robin: Robin, q: np.ndarray, target: np.ndarray) -> float:
    """max(|position error| m, rotation error rad) of q against a 4x4 target."""
    t = robin.forward(q)
    return max(float(np.linalg.norm(t[:3, 3] - target[:3, 3])), rotation_error(t[:3, :3], target[:3, :3]))


# -- one table row ------------------------------------------------------------------
@dataclass(frozen=True)
class Row:
    solver: str
    start: str
    timed: Timed
    success: np.ndarray  # (N,) bool
    errors: np.ndarray  # (N,) reached error of each solve (inf where there is none)
    iterations: np.ndarray | None  # (N,) or None where the solver does not say
    note: str = ""
    at_accuracy: bool = False  # a peer run to ACCURACY: a candidate for the reference "fastest peer"

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success))

    def cells(self, reference: float | None) -> list[str]:
        ok = self.errors[self.success]
        iters = (
            "n/a" if self.iterations is None else f"{np.median(self.iterations):.0f} / {np.max(self.iterations):.0f}"
        )
        return [
            self.solver,
            self.start,
            f"{100 * self.success_rate:.1f} %",
            fmt_us(self.timed.median),
            fmt_us(self.timed.p95),
            iters,
            fmt_sci(float(np.median(ok))) if ok.size else "n/a",
            fmt_sci(float(np.max(ok))) if ok.size else "n/a",
            fmt_ratio(self.timed.median / reference) if reference else "",
        ]


POSE_HEADERS = (
    "solver",
    "start",
    "success",
    "median µs",
    "p95 µs",
    "iterations (median / max)",
    "error median",
    "error max",
    "median vs fastest peer",
)


def pose_row(
    robin: Robin,
    name: str,
    start: str,
    solve: Callable[..., tuple[list[np.ndarray], int | None]],
    inputs: Sequence[tuple[Any, ...]],
    targets: np.ndarray,
    note: str = "",
    at_accuracy: bool = False,
    repeat: int = REPEAT,
) -> Row:
    """Time `solve(*inputs[n])` -> (joint vectors, iterations); check every vector against targets[n]."""
    timed = time_each(solve, inputs, repeat=repeat)
    success, errors, iterations = [], [], []
    for (qs, iters), target in zip(timed.results, targets):
        errs = [pose_error(robin, q, target) for q in qs]
        worst = max(errs) if errs else math.inf
        success.append(bool(errs) and worst < SUCCESS)
        errors.append(worst)
        iterations.append(iters)
    its = None if any(i is None for i in iterations) else np.array(iterations)
    return Row(name, start, timed, np.array(success), np.array(errors), its, note, at_accuracy)


# -- the solvers ----------------------------------------------------------------------
def dh_ets(robin: Robin) -> Any:
    """Table 1 as a roboticstoolbox ETS: Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i) per row."""
    from roboticstoolbox import ET

    ets = None
    for row in robin.dh:
        parts = [ET.Rz()]
        parts += [ET.tz(row.d)] if row.d else []
        parts += [ET.tx(row.a)] if row.a else []
        parts += [ET.Rx(row.alpha)] if row.alpha else []
        for part in parts:
            ets = part if ets is None else ets * part
    return ets


def dh_ikpy_chain(robin: Robin) -> Any:
    """Table 1 as an ikpy chain: joint k turns about z at the constant part of row k-1."""
    import ikpy.chain
    import ikpy.link

    links: list[Any] = [ikpy.link.OriginLink()]
    translation, orientation = np.zeros(3), np.zeros(3)
    for k, row in enumerate(robin.dh, start=1):
        links.append(
            ikpy.link.URDFLink(
                f"q{k}",
                origin_translation=translation,
                origin_orientation=orientation,
                rotation=np.array([0.0, 0.0, 1.0]),
            )
        )
        translation, orientation = np.array([row.a, 0.0, row.d]), np.array([row.alpha, 0.0, 0.0])
    links.append(
        ikpy.link.URDFLink("tcp", origin_translation=translation, origin_orientation=orientation, joint_type="fixed")
    )
    return ikpy.chain.Chain(links, active_links_mask=[False] + [True] * 7 + [False])


def rtb_solver(ets: Any, tol: float) -> Callable[[np.ndarray, np.ndarray], tuple[list[np.ndarray], int]]:
    def solve(target: np.ndarray, q0: np.ndarray) -> tuple[list[np.ndarray], int]:
        sol = ets.ik_LM(target, q0=q0, tol=tol)
        return ([np.asarray(sol.q)] if sol.success else []), int(sol.iterations)

    return solve


def choose_rtb_tolerances(robin: Robin, ets: Any, targets: PoseTargets, n: int = 50) -> tuple[float, float, list[str]]:
    """The loosest ik_LM `tol` at which the median, and at which every one, of n warm solves is within ACCURACY.

    ik_LM's `tol` bounds E = 1/2 e^T e (so the default 1e-6 stops at |e| ~ 1.4e-3).
    """
    log, typical = [], None
    for tol in 10.0 ** -np.arange(6, 31, 2):
        timed = time_each(rtb_solver(ets, tol), list(zip(targets.transforms[:n], targets.warm[:n])), warmup=0)
        errs = np.array(
            [pose_error(robin, qs[0], t) if qs else math.inf for (qs, _), t in zip(timed.results, targets.transforms)]
        )
        log.append(f"tol {tol:.0e}: error median {np.median(errs):.1e}, worst {errs.max():.1e}, {timed.median:.0f} µs")
        if typical is None and np.median(errs) <= ACCURACY:
            typical = tol
        if errs.max() <= ACCURACY:
            return typical, tol, log
    raise RuntimeError("ik_LM did not reach the accuracy at any tolerance tried:\n" + "\n".join(log))


def ikpy_solver(chain: Any) -> Callable[[np.ndarray, np.ndarray], tuple[list[np.ndarray], None]]:
    def solve(target: np.ndarray, q0: np.ndarray) -> tuple[list[np.ndarray], None]:
        full = chain.inverse_kinematics_frame(
            target, initial_position=np.concatenate(([0.0], q0, [0.0])), orientation_mode="all"
        )
        return [np.asarray(full[1:8])], None

    return solve


def clik_solver(
    robin: Robin, dt: float, it_max: int = 1000, damp: float = 1e-12
) -> Callable[[pin.SE3, np.ndarray], tuple[list[np.ndarray], int]]:
    """pinocchio's classic inverse-kinematics loop (damped least squares on log6) on frame `tcp`."""
    rb = robin.rigid_body
    model, data, frame = rb.model, rb.data, rb.tcp
    eye6 = np.eye(6)

    def solve(target: pin.SE3, q0: np.ndarray) -> tuple[list[np.ndarray], int]:
        q = q0.copy()
        for i in range(it_max):
            pin.framesForwardKinematics(model, data, q)
            i_m_d = data.oMf[frame].actInv(target)
            err = pin.log(i_m_d).vector
            if np.linalg.norm(err) < ACCURACY:
                return [q], i
            jac = -pin.Jlog6(i_m_d.inverse()) @ pin.computeFrameJacobian(model, data, q, frame)
            v = -jac.T @ np.linalg.solve(jac @ jac.T + damp * eye6, err)
            q = pin.integrate(model, q, v * dt)
        return [], it_max

    return solve


def project_all_branches(robin: Robin) -> Callable[..., tuple[list[np.ndarray], None]]:
    def solve(position: np.ndarray, euler: np.ndarray, q1: float) -> tuple[list[np.ndarray], None]:
        return [q for q in robin.solve_pose(position, euler, q1).values() if q is not None], None

    return solve


def project_one_branch(robin: Robin) -> Callable[..., tuple[list[np.ndarray], None]]:
    """solve_pose for one given branch only (`branches=`): what teleoperation on a chosen branch needs."""

    def solve(position: np.ndarray, euler: np.ndarray, q1: float, branch: Branch) -> tuple[list[np.ndarray], None]:
        q = robin.solve_pose(position, euler, q1, branches=(branch,))[branch]
        return ([] if q is None else [q]), None

    return solve


def project_nearest_branch(robin: Robin) -> Callable[..., tuple[list[np.ndarray], None]]:
    """When the branch is not known: all 8 branches of solve_pose, keep the one nearest the start joints."""
    two_pi = 2.0 * math.pi

    def solve(
        position: np.ndarray, euler: np.ndarray, q1: float, q_start: list[float]
    ) -> tuple[list[np.ndarray], None]:
        best, best_d = None, math.inf
        for q in robin.solve_pose(position, euler, q1).values():
            if q is not None:  # on 7 floats, plain Python beats numpy's per-call overhead
                d = sum(abs(math.pi - (math.pi - (a - b)) % two_pi) for a, b in zip(q.tolist(), q_start))
                if d < best_d:
                    best, best_d = q, d
        return ([] if best is None else [best]), None

    return solve


def batch_row(robin: Robin, targets: PoseTargets, repeats: int = 20) -> Row:
    """solve_pose_batch on all N poses at once; per-pose time = call time / N (no p95 per pose)."""
    args = (targets.transforms[:, :3, 3], targets.euler, targets.q_true[:, 0])
    robin.solve_pose_batch(*args)
    calls = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        q, valid = robin.solve_pose_batch(*args)
        calls.append((time.perf_counter_ns() - start) * 1e-3 / len(targets.q_true))
    timed = Timed([], np.array(calls))
    errors = np.array(
        [
            max(pose_error(robin, qb, t) for qb in qn[v]) if v.any() else math.inf
            for qn, v, t in zip(q, valid, targets.transforms)
        ]
    )
    success = valid.any(axis=1) & (errors < SUCCESS)
    n = len(targets.q_true)
    rate = 8e6 / np.median(calls)
    note = f"{n} poses per call, time per pose (p95 over {repeats} calls); {rate:,.0f} branch solutions/s"
    return Row("robin solve_pose_batch, 8 branches", "none", timed, success, errors, None, note)


def pose_table(robin: Robin, targets: PoseTargets) -> tuple[str, list[str], dict[str, float]]:
    from roboticstoolbox import __version__ as _  # noqa: F401  (fail early without the extra)

    n = len(targets.q_true)
    positions = targets.transforms[:, :3, 3]
    se3 = [pin.SE3(t[:3, :3].copy(), t[:3, 3].copy()) for t in targets.transforms]
    notes: list[str] = []
    rows: list[Row] = []

    args = [(positions[i], targets.euler[i], targets.q_true[i, 0]) for i in range(n)]
    rows.append(
        pose_row(robin, "robin solve_pose, 8 branches", "none", project_all_branches(robin), args, targets.transforms)
    )
    branches = [branch_of(q) for q in targets.q_true]  # given, as the app's Branch dropdown gives it
    args = [(positions[i], targets.euler[i], targets.q_true[i, 0], branches[i]) for i in range(n)]
    one = pose_row(
        robin,
        "robin solve_pose, one branch (that of the true joints)",
        "none",
        project_one_branch(robin),
        args,
        targets.transforms,
    )
    back = np.array(
        [
            np.max(np.abs(wrap_angle(qs[0] - q))) if qs else math.inf
            for (qs, _iterations), q in zip(one.timed.results, targets.q_true)
        ]
    )
    note = (
        f"`branches=(branch_of(q_true),)`; it gives back the true joints (max joint difference <= 1e-9 rad) for "
        f"{int(np.sum(back <= 1e-9))} of {n} targets (worst {back.max():.0e} rad)"
    )
    rows.append(replace(one, note=note))
    for start, q_start in (("warm", targets.warm), ("cold", targets.cold)):
        args = [(positions[i], targets.euler[i], targets.q_true[i, 0], q_start[i].tolist()) for i in range(n)]
        rows.append(
            pose_row(
                robin,
                "robin solve_pose, nearest branch",
                start,
                project_nearest_branch(robin),
                args,
                targets.transforms,
            )
        )
    rows.append(batch_row(robin, targets))

    ets = dh_ets(robin)  # built once, outside the timing
    typical, every, log = choose_rtb_tolerances(robin, ets, targets)
    notes.append(
        f"roboticstoolbox `ik_LM` (method 'chan', the default): its `tol` bounds E = 1/2 e^T e, so the default 1e-6 "
        f"stops at |e| ~ 1.4e-3. Tightened on 50 warm solves until the median, then every one, was within "
        f"{ACCURACY:.0e}: " + "; ".join(log) + ". The `tol 1e-10` row is the literal reading of 1e-10."
    )
    warm_inputs = list(zip(targets.transforms, targets.warm))
    for tol, what in ((typical, "median"), (every, "every")) if typical != every else ((every, "every"),):
        for start, q_start in (("warm", targets.warm), ("cold", targets.cold)):
            inputs = list(zip(targets.transforms, q_start))
            label = f"roboticstoolbox ik_LM, tol {tol:.0e} ({what} error <= 1e-10)"
            rows.append(
                pose_row(robin, label, start, rtb_solver(ets, tol), inputs, targets.transforms, at_accuracy=True)
            )
    for loose in (1e-10, 1e-6):
        label = f"roboticstoolbox ik_LM, tol {loose:.0e}" + (" (default)" if loose == 1e-6 else "")
        rows.append(pose_row(robin, label, "warm", rtb_solver(ets, loose), warm_inputs, targets.transforms))

    chain = dh_ikpy_chain(robin)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ikpy warns about starts outside its (infinite) bounds
        for start, q_start in (("warm", targets.warm), ("cold", targets.cold)):
            inputs = list(zip(targets.transforms, q_start))
            rows.append(
                pose_row(
                    robin,
                    "ikpy (scipy least_squares, defaults)",
                    start,
                    ikpy_solver(chain),
                    inputs,
                    targets.transforms,
                    at_accuracy=True,
                )
            )

    for dt, label in ((1.0, "pinocchio CLIK, DT = 1"), (0.1, "pinocchio CLIK, DT = 0.1 (docs)")):
        for start, q_start in (("warm", targets.warm), ("cold", targets.cold)):
            inputs = list(zip(se3, q_start))
            rows.append(
                pose_row(robin, label, start, clik_solver(robin, dt), inputs, targets.transforms, at_accuracy=True)
            )

    peers = [r for r in rows if r.at_accuracy and r.start == "warm" and r.success_rate >= 0.99]
    fastest = min(peers, key=lambda r: r.timed.median)
    notes.append(
        f"Fastest peer (warm start, run to {ACCURACY:.0e}, >= 99 % success): {fastest.solver}, median "
        f"{fastest.timed.median:.1f} µs; the last column is each median over it."
    )
    notes.append(
        "pinocchio CLIK: the loop of pinocchio's inverse-kinematics example (log6 error, Jlog6, damping 1e-12, "
        f"at most 1000 iterations) on frame `tcp` of `robin.rigid_body.model`, stopping at |log6| < {ACCURACY:.0e}; "
        "DT = 0.1 is the example's step, DT = 1 the full Gauss-Newton step."
    )
    notes.append("ikpy: chain built from Table 1 (no URDF needed); it exposes no iteration count.")
    notes += [f"{r.solver}: {r.note}" for r in rows if r.note]
    table = markdown_table(POSE_HEADERS, [r.cells(fastest.timed.median) for r in rows])
    by_name = {f"{r.solver}|{r.start}": r for r in rows}
    all8 = by_name["robin solve_pose, 8 branches|none"]
    nearest = by_name["robin solve_pose, nearest branch|warm"]
    single = by_name["robin solve_pose, one branch (that of the true joints)|none"]
    batch = by_name["robin solve_pose_batch, 8 branches|none"]
    facts = {
        "fastest_peer": fastest.timed.median,
        "all8_median": all8.timed.median,
        "all8_success": all8.success_rate,
        "nearest_median": nearest.timed.median,
        "one_median": single.timed.median,
        "one_success": single.success_rate,
        "batch_branch_per_s": 8.0 / (batch.timed.median * 1e-6),
        "batch_n": float(n),
        "rtb_literal": by_name["roboticstoolbox ik_LM, tol 1e-10|warm"].timed.median,
        "rtb_literal_success": by_name["roboticstoolbox ik_LM, tol 1e-10|warm"].success_rate,
    }
    return table, notes, facts


# -- shape coordinates (Algorithm 3) ---------------------------------------------------
AS_PRINTED_LOOSE, AS_PRINTED_TIGHT = "report as printed, e < 1e-4", "report as printed, e < 1e-20"
FD_LOOSE, FD_TIGHT = "solve_shape, FD G, e < 1e-4", "solve_shape, FD G, max-abs <= 1e-10"
ANALYTIC = "solve_shape, analytic G, max-abs <= 1e-10 (project)"


def shape_methods(robin: Robin) -> dict[str, Callable[[np.ndarray, np.ndarray], Any]]:
    """name -> solve(target, q0) returning an object with q, iterations, converged.

    "as printed" is bench/kinematics.py's `algorithm3_as_printed` (F from the D-H product,
    one-step finite differences, gain 1, no line search), the baseline the lead's bench uses;
    e < 1e-20 is |r| < 1e-10. The FD rows are the project's solver with the report's Jacobian.
    """
    return {
        AS_PRINTED_LOOSE: lambda t, q0: algorithm3_as_printed(robin, t, q0),
        AS_PRINTED_TIGHT: lambda t, q0: algorithm3_as_printed(robin, t, q0, e_max=1e-20),
        FD_LOOSE: lambda t, q0: robin.solve_shape(t, q0, **REPORT),
        FD_TIGHT: lambda t, q0: robin.solve_shape(t, q0, **REPORT_TIGHT),  # the default tolerance, 1e-10
        ANALYTIC: lambda t, q0: robin.solve_shape(t, q0),
    }


SHAPE_HEADERS = (
    "method",
    "start",
    "converged (own stop)",
    "error <= 1e-6",
    "median µs",
    "p95 µs",
    "iterations (mean / max)",
    "error median",
    "median vs first row",
)


def shape_error(robin: Robin, q: np.ndarray, target: np.ndarray) -> float:
    """max-abs error of x, y, z, r3, r5, alpha (alpha wrapped), checked with Algorithm 2."""
    d = robin.shape_coordinates(q) - target
    d[5] = wrap_angle(d[5])
    return float(np.max(np.abs(d)))


def reachable_from_somewhere(robin: Robin, target: np.ndarray, starts: np.ndarray) -> bool:
    return any(robin.solve_shape(target, q0).converged for q0 in starts)


def reachable_by_continuation(robin: Robin, target: np.ndarray, q_prev: np.ndarray, steps: int = 10) -> bool:
    """Whether the path from q_prev's shape to target, cut into `steps` pieces, can be followed by warm solves."""
    start = robin.shape_coordinates(q_prev)
    delta = target - start
    delta[5] = wrap_angle(delta[5])
    q = q_prev
    for a in np.linspace(0.0, 1.0, steps + 1)[1:]:
        solution = robin.solve_shape(start + a * delta, q)
        if not solution.converged:
            return False
        q = solution.q
    return True


def slider_step_targets(
    robin: Robin, n: int, rng: np.random.Generator
) -> tuple[list[tuple[np.ndarray, np.ndarray]], int]:
    """(target, previous solution) pairs: a reached pose, then one slider moved by one step.

    Kept only where the stepped target is shown reachable (a solve from the previous pose or
    from one of 10 random starts converges); returns the pairs and how many were dropped.
    """
    names = list(SLIDER_STEP)
    pairs, dropped = [], 0
    while len(pairs) < n:
        q_prev = rng.uniform(-math.pi, math.pi, 7)
        q_prev[6] = 0.0
        coordinate = int(rng.integers(6))
        target = robin.shape_coordinates(q_prev)
        target[coordinate] += rng.choice((-1.0, 1.0)) * SLIDER_STEP[names[coordinate]]
        target[5] = wrap_angle(target[5])
        try:
            ok = robin.solve_shape(target, q_prev).converged or reachable_from_somewhere(
                robin, target, np.c_[rng.uniform(-math.pi, math.pi, (10, 6)), np.zeros(10)]
            )
        except Unreachable:
            ok = False
        if ok:
            pairs.append((target, q_prev))
        else:
            dropped += 1
    return pairs, dropped


WARM, SECTION4, RANDOM = "warm: one slider step", "cold: section 4 from Q_init", "cold: random target, random start"


def shape_table(robin: Robin, n: int, rng: np.random.Generator) -> tuple[str, list[str], dict[str, float]]:
    warm, dropped = slider_step_targets(robin, n, rng)
    section4 = [(np.array(case.target), q_init()) for case in CASES] * SECTION4_REPEATS
    q_random = rng.uniform(-math.pi, math.pi, (n, 7))
    q_random[:, 6] = 0.0
    starts = rng.uniform(-math.pi, math.pi, (n, 7))
    cold = [(robin.shape_coordinates(q), q0) for q, q0 in zip(q_random, starts)]
    continuous = np.array([reachable_by_continuation(robin, t, q0) for t, q0 in warm])
    methods = shape_methods(robin)
    rows, facts, warm_notes = [], {}, []
    for set_name, inputs in ((WARM, warm), (SECTION4, section4), (RANDOM, cold)):
        reference = None
        for method, solve in methods.items():
            timed = time_each(solve, inputs, repeat=REPEAT)
            errors = np.array([shape_error(robin, s.q, t) for s, (t, _) in zip(timed.results, inputs)])
            converged = np.array([bool(s.converged) for s in timed.results])
            iterations = np.array([s.iterations for s in timed.results])
            reference = reference or timed.median
            rows.append(
                [
                    method,
                    set_name,
                    f"{100 * converged.mean():.1f} %",
                    f"{100 * np.mean(errors <= SUCCESS):.1f} %",
                    fmt_us(timed.median),
                    fmt_us(timed.p95),
                    f"{iterations.mean():.1f} / {iterations.max()}",
                    fmt_sci(float(np.median(errors))),
                    fmt_ratio(timed.median / reference),
                ]
            )
            ok = converged & (errors <= SUCCESS)
            facts[f"{method}|{set_name}"] = timed.median
            facts[f"success|{method}|{set_name}"] = float(np.mean(ok))
            if inputs is warm:
                warm_notes.append(
                    f"{method}: {100 * np.mean(ok[continuous]):.1f} % of those {continuous.sum()} within 1e-6 "
                    f"(failures: {int(np.sum(~ok[continuous]))}); of the other {int(np.sum(~continuous))}: "
                    f"{int(np.sum(ok[~continuous]))}."
                )
    notes = [
        (
            f"Warm: {len(warm)} targets, each one slider step (5 mm on x, y, z, r3, r5; 1 deg on alpha) from a "
            f"reached pose, solved from that pose; {dropped} stepped targets that the analytic solver reached neither "
            "from there nor from 10 random starts (taken as beyond the workspace) were drawn again."
        ),
        (
            f"Of the warm targets, {continuous.sum()} can be followed from the previous pose in 10 sub-steps of warm "
            f"solves; the other {int(np.sum(~continuous))} lie past a fold of the workspace as seen from there (G "
            "nearly singular on the way), reachable only by a jump to another configuration. Success on each part:"
        ),
        *[f"  {line}" for line in warm_notes],
        f"Section 4: the nine targets of figures 5-7 from Q_init (q7 = 0), {SECTION4_REPEATS} times each.",
        f"Random: {len(cold)} targets = Algorithm 2 of random joints, each from an unrelated random start.",
        (
            "`solve_shape` rows share q2 from r3 (eq. 20), Newton-Raphson (eq. 23) with backtracking and a damped "
            "step near singular G; they differ in G (one-step finite differences, the report's, or analytic) and "
            "the stop."
        ),
    ]
    return markdown_table(SHAPE_HEADERS, rows), notes, facts


# -- targets of issue 5 ----------------------------------------------------------------
def verdicts(pose: dict[str, float], shape: dict[str, float]) -> list[str]:
    def line(ok: bool, text: str) -> str:
        return f"{'met' if ok else 'NOT met'}: {text}"

    a = shape[f"{ANALYTIC}|{WARM}"]
    out = [
        line(
            pose["all8_median"] <= pose["fastest_peer"] and pose["all8_success"] == 1.0,
            f"solve_pose, all 8 branches: median {pose['all8_median']:.1f} µs vs the fastest peer's warm median "
            f"{pose['fastest_peer']:.1f} µs at 1e-10 (<= required), "
            f"success {100 * pose['all8_success']:.1f} % (100 % required).",
        ),
        line(
            pose["all8_median"] <= pose["rtb_literal"],
            f"the same against ik_LM at the literal tol = 1e-10 (the issue's ~25 µs figure, which stops at "
            f"|e| ~ 1.4e-5; {100 * pose['rtb_literal_success']:.0f} % of its solves within 1e-6): "
            f"{pose['all8_median']:.1f} vs {pose['rtb_literal']:.1f} µs.",
        ),
        line(
            pose["one_median"] <= pose["fastest_peer"] / 4 and pose["one_success"] == 1.0,
            f"solve_pose, one branch: median {pose['one_median']:.1f} µs vs a quarter of the fastest peer "
            f"({pose['fastest_peer'] / 4:.1f} µs), success {100 * pose['one_success']:.1f} %; without the branch "
            f"(all 8, keep the nearest) {pose['nearest_median']:.1f} µs; solve_pose_batch costs "
            f"{1e6 / pose['batch_branch_per_s']:.2f} µs per branch solution.",
        ),
        line(
            pose["batch_branch_per_s"] >= 1e6,
            f"solve_pose_batch: {pose['batch_branch_per_s']:,.0f} branch solutions/s (>= 1,000,000 required; "
            f"{pose['batch_n']:.0f} poses per call).",
        ),
    ]
    for loose, tight in ((AS_PRINTED_LOOSE, AS_PRINTED_TIGHT), (FD_LOOSE, FD_TIGHT)):
        t, lo = shape[f"{tight}|{WARM}"], shape[f"{loose}|{WARM}"]
        out.append(line(t / a >= 10, f"solve_shape warm vs {tight}: {t / a:.1f}x faster (>= 10x required)."))
        out.append(
            line(
                lo / a > 1,
                f"solve_shape warm vs {loose}: {lo / a:.2f}x (> 1x required); that stop accepts a 5 mm step without "
                "iterating, so it mostly times the set-up.",
            )
        )
    success = shape[f"success|{ANALYTIC}|{WARM}"]
    out.append(
        line(
            success >= 0.999,
            f"solve_shape warm success (converged, error <= 1e-6): {100 * success:.1f} % (>= 99.9 % required).",
        )
    )
    return out


def report(n: int, seed: int) -> str:
    robin = Robin()
    rng = np.random.default_rng(seed)
    started = time.perf_counter()
    pose, pose_notes, pose_facts = pose_table(robin, pose_targets(robin, n, rng))
    shape, shape_notes, shape_facts = shape_table(robin, n, rng)
    elapsed = time.perf_counter() - started

    def bullet(lines: list[str]) -> str:  # a line indented by two spaces is a sub-item
        return "\n".join(f"  - {v.strip()}" if v.startswith("  ") else f"- {v}" for v in lines)

    return f"""### Peer benchmark (`python bench/peers.py`, seed {seed}, {n} targets, {elapsed:.0f} s)

Machine: {machine()}.
Packages: {versions(PACKAGES)}.

#### Full pose (Algorithm 1) against the peers

Targets: FK of {n} uniform random joint vectors; warm start = true joints + N(0, {WARM_SIGMA} rad), cold = uniform
random joints. Success: pose error (checked with `Robin.forward`) < {SUCCESS:.0e} m and {SUCCESS:.0e} rad; for the
8-branch rows every returned branch must pass. "error" is max(position error m, rotation error rad) of the
successful solves. The project solves with `q1` given (taken from the true joints; it is the free parameter of
Algorithm 1, so no start is needed); the peers solve the 7-joint redundant problem from the start joints.

{pose}

{bullet(pose_notes)}

#### Shape coordinates (Algorithm 3): the report's method beside the project's

{shape}

{bullet(shape_notes)}

#### Issue 5 targets

{bullet(verdicts(pose_facts, shape_facts))}
"""


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--poses", type=int, default=N_POSES, help=f"targets per set (default {N_POSES})")
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--write-readme", action="store_true", help="replace the peers section of bench/README.md")
    args = parser.parse_args(argv)
    if args.poses < 20:
        parser.error("--poses must be at least 20 (the tolerance search uses 50 warm solves at most)")
    text = report(args.poses, args.seed)
    print(text)
    if args.write_readme:
        replace_section(Path(__file__).with_name("README.md"), "peers", text)


if __name__ == "__main__":
    main()
