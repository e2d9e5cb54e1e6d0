"""Per-call cost of the kinematics, beside the report's own method run in the same process.

    python bench/kinematics.py [--repeat 5]

Warm: a teleoperation session of slider steps (1 mm of x, y, z, r3, r5 or 0.1 deg of alpha),
each solved from the previous solution. Cold: the nine section-4 targets from Q_init.
The report's method is Algorithm 3 as printed: a finite-difference Jacobian ("one-step
estimation") and the stop e = r^T r < 1e-4; it is also run at the project's tolerance.
"""

from __future__ import annotations

import argparse
import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from common import REPO, Timed, fmt_sci, fmt_us, machine, markdown_table, replace_section, time_each, versions

from robin_viewer import BRANCHES, Robin
from robin_viewer.geometry import matrix_to_euler_xyz, wrap_angle
from robin_viewer.section4 import CASES, q_init
from robin_viewer.shape import q2_from_r3

REPORT = {"jacobian": "finite_difference", "stop": "squared", "tolerance": 1e-4}
REPORT_TIGHT = {"jacobian": "finite_difference"}


@dataclass(frozen=True)
class AsPrinted:
    q: np.ndarray
    iterations: int
    residual: float
    converged: bool


def algorithm3_as_printed(
    robin: Robin, target: np.ndarray, q_init: np.ndarray, e_max: float = 1e-4, h: float = 1e-6, max_iterations: int = 50
) -> AsPrinted:
    """Algorithm 3 as the report runs it: F from the D-H product (Algorithm 2), G by one-step
    finite differences, gain 1, stop e = r^T r < e_max. The baseline the project is measured against."""
    free, rows = [0, 2, 3, 4, 5], [0, 1, 2, 4, 5]
    q = np.append(np.asarray(q_init, dtype=float)[:6], 0.0)
    q[1] = q2_from_r3(robin, target[3], q[1])  # eq. (20), corrected

    def residual(q: np.ndarray) -> np.ndarray:
        r = (target - robin.shape_coordinates(q))[rows]
        r[4] = wrap_angle(r[4])
        return r

    r = residual(q)
    k = 0
    while r @ r >= e_max and k < max_iterations:
        g = np.empty((5, 5))
        for col, joint in enumerate(free):
            qh = q.copy()
            qh[joint] += h
            g[:, col] = (r - residual(qh)) / h
        q[free] += np.linalg.solve(g, r)  # eq. (23), k = 1
        r = residual(q)
        k += 1
    return AsPrinted(q, k, float(np.max(np.abs(r))), bool(r @ r < e_max))


def row(
    name: str, timed: Timed, iterations: list[int] | None = None, residuals: list[float] | None = None
) -> list[str]:
    its = f"{statistics.mean(iterations):.2f} (max {max(iterations)})" if iterations else ""
    res = fmt_sci(max(residuals)) if residuals else ""
    return [name, fmt_us(timed.median), fmt_us(timed.p95), its, res]


def warm_session(robin: Robin, steps: int, seed: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    """(target, q_previous) pairs of a random walk of slider steps from section 4's start."""
    rng = np.random.default_rng(seed)
    deltas = np.diag([0.001] * 5 + [math.radians(0.1)])
    q = robin.solve_shape(CASES[0].target, q_init()).q
    target = np.array(CASES[0].target)
    session = []
    while len(session) < steps:
        step = deltas[rng.integers(6)] * rng.choice([-1.0, 1.0])
        candidate = target + step
        try:
            solution = robin.solve_shape(candidate, q)
        except ValueError:
            continue
        if not solution.converged:
            continue
        session.append((candidate, q))
        target, q = candidate, solution.q
    return session


METHODS: dict[str, Callable[[Robin, np.ndarray, np.ndarray], object]] = {
    "project": lambda robin, t, q: robin.solve_shape(t, q),
    "report as printed, e < 1e-4": lambda robin, t, q: algorithm3_as_printed(robin, t, q),
    "report as printed, e < 1e-20": lambda robin, t, q: algorithm3_as_printed(robin, t, q, e_max=1e-20),
    "project, FD Jacobian, e < 1e-4": lambda robin, t, q: robin.solve_shape(t, q, **REPORT),
    "project, FD Jacobian, max abs r <= 1e-10": lambda robin, t, q: robin.solve_shape(t, q, **REPORT_TIGHT),
}


def shape_rows(
    robin: Robin, label: str, problems: list[tuple[np.ndarray, np.ndarray]], repeat: int
) -> tuple[list[list[str]], dict[str, float]]:
    rows, medians = [], {}
    for method, solve in METHODS.items():
        timed = time_each(lambda t, q, solve=solve: solve(robin, t, q), problems, repeat=repeat)
        assert all(r.converged for r in timed.results), f"{method} failed on a {label} target"
        name = f"solve_shape {label}: {method}"
        rows.append(row(name, timed, [r.iterations for r in timed.results], [r.residual for r in timed.results]))
        medians[method] = timed.median
    return rows, medians


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="runs of each call; the fastest is kept")
    parser.add_argument("--warm-steps", type=int, default=300)
    parser.add_argument("--poses", type=int, default=300)
    parser.add_argument("--write-readme", action="store_true", help="put the table into README.md")
    args = parser.parse_args()
    robin = Robin()
    rng = np.random.default_rng(0)

    qs = rng.uniform(-math.pi, math.pi, (args.poses, 7))
    poses = [(t[:3, 3], matrix_to_euler_xyz(t[:3, :3]), q[0]) for q, t in zip(qs, robin.forward_batch(qs))]
    one_branch = [(*p, None, (BRANCHES[n % 8],)) for n, p in enumerate(poses)]
    model, data = robin.rigid_body.model, robin.rigid_body.data
    rows = [
        # what one pinocchio call costs from Python on this machine (the targets assume ~0.6 and ~1 µs)
        row(
            "calibration: pin.forwardKinematics",
            time_each(lambda q: pin.forwardKinematics(model, data, q), [(q,) for q in qs], repeat=args.repeat),
        ),
        row(
            "calibration: pin.computeJointJacobians",
            time_each(lambda q: pin.computeJointJacobians(model, data, q), [(q,) for q in qs], repeat=args.repeat),
        ),
        row("forward (eq. 3)", time_each(robin.forward, [(q,) for q in qs], repeat=args.repeat)),
        row("solve_pose, all 8 branches", time_each(robin.solve_pose, poses, repeat=args.repeat)),
        row("solve_pose, one branch", time_each(robin.solve_pose, one_branch, repeat=args.repeat)),
    ]
    warm_rows, warm = shape_rows(robin, "warm", warm_session(robin, args.warm_steps), args.repeat)
    cold_rows, cold = shape_rows(robin, "cold", [(np.array(c.target), q_init()) for c in CASES], args.repeat)
    table = markdown_table(
        ["call", "median µs", "p95 µs", "iterations (mean, max)", "max residual"], rows + warm_rows + cold_rows
    )
    ratios = [
        f"- {label}, {method}: {medians[method] / medians['project']:.2f}x"
        for label, medians in (("warm", warm), ("cold", cold))
        for method in list(METHODS)[1:]
    ]
    text = "\n".join(
        [
            (
                "`python bench/kinematics.py` (per call; each call run "
                f"{args.repeat} times, the fastest kept). Warm: {args.warm_steps} slider steps (1 mm or 0.1 deg) of a "
                "teleoperation session, each from the previous solution. Cold: the nine section-4 targets from Q_init."
            ),
            "",
            table,
            "",
            "Time of each method over the project's `solve_shape` (medians, same process):",
            *ratios,
            "",
            f"Machine: {machine()}. {versions(['numpy', 'pin'])}.",
        ]
    )
    print(text)
    if args.write_readme:
        replace_section(REPO / "README.md", "kinematics", text)


if __name__ == "__main__":
    main()
