"""Weld-scan speed: line scans of 360 and 3600 points around the whole pipe (issue 4 targets:
<= 0.2 s and <= 1 s), against a baseline run in this process: the same scan solved the report's
way, each point from the previous solution as it is, with the finite-difference Jacobian.

    python bench/scan.py [--repeat 3]

Times are the best of `--repeat` runs of `solve_scan` (solve, batch verification, continuity
check); writing and reading the 3600-point CSV are timed once more at the end.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from robin_viewer import Robin
from robin_viewer.scan import ScanSpec, solve_scan
from robin_viewer.waypoints import load_waypoints, save_waypoints

TARGETS = {360: 0.2, 3600: 1.0}  # s
METHODS = (
    ("baseline: previous q, finite-difference G", {"turn_warm_start": False, "jacobian": "finite_difference"}),
    ("previous q, analytic G", {"turn_warm_start": False, "jacobian": "analytic"}),
    ("turned warm start, analytic G (default)", {"turn_warm_start": True, "jacobian": "analytic"}),
)


def best_time(robin: Robin, spec: ScanSpec, repeat: int, options: dict) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = solve_scan(robin, spec, **options)
        best = min(best, time.perf_counter() - t0)
    return best, result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    robin = Robin()
    specs = {360: ScanSpec(0.0, 359.0, 1.0), 3600: ScanSpec(0.0, 359.9, 0.1)}
    print(f"{'points':>6}  {'method':<44} {'time [s]':>9} {'ratio':>7} {'it/point':>8}  ok")
    failed = False
    for n, spec in specs.items():
        baseline = None
        for label, options in METHODS:
            t, result = best_time(robin, spec, args.repeat, options)
            assert len(result.path) == n
            baseline = baseline or t
            its = result.iterations.mean()
            print(f"{n:>6}  {label:<44} {t:>9.4f} {baseline / t:>6.2f}x {its:>8.2f}  {result.all_ok}")
            failed |= not result.all_ok
        verdict = "meets" if t <= TARGETS[n] else "MISSES"
        print(f"{'':>6}  default {verdict} the target of {TARGETS[n]} s ({t / TARGETS[n]:.2f} of it)")
    with tempfile.TemporaryDirectory() as tmp:
        result = solve_scan(robin, specs[3600])
        out = Path(tmp) / "scan.csv"
        t0 = time.perf_counter()
        save_waypoints(out, result.waypoints(robin), robin=robin)
        t1 = time.perf_counter()
        loaded = load_waypoints(out, robin=robin, strict=True)
        t2 = time.perf_counter()
        print(
            f"3600-point CSV: make waypoints + write {t1 - t0:.3f} s, read + check {t2 - t1:.3f} s "
            f"({out.stat().st_size / 1e6:.2f} MB, {len(loaded.waypoints)} rows)"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
