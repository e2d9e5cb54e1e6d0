"""Timing and reporting helpers shared by the benchmarks (no robot model here).

Times are per call, taken with `time.perf_counter_ns` around the call alone; speeds are
reported as medians and 95th percentiles, and compared as ratios within one run, since
absolute numbers depend on the machine (and on whoever else is using it).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import re
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as `python bench/<name>.py` from a checkout
    sys.path.insert(0, str(REPO))


@dataclass(frozen=True)
class Timed:
    """Results of one solver on a list of inputs, with the microseconds each call took."""

    results: list[Any]
    micros: np.ndarray

    @property
    def median(self) -> float:
        return float(np.median(self.micros))

    @property
    def p95(self) -> float:
        return float(np.percentile(self.micros, 95))


def time_each(call: Callable[..., Any], inputs: Sequence[tuple[Any, ...]], warmup: int = 20, repeat: int = 1) -> Timed:
    """Run `call(*args)` for every args in `inputs`, timing each call on its own.

    The first `warmup` inputs are run once untimed first (caches, lazy imports, allocators).
    With `repeat` > 1 each call under a millisecond is run that many times in a row and the
    fastest time kept: on a shared machine the fastest run is the one least disturbed (slower
    calls are disturbed proportionally less). The results are the first run's.
    """
    for args in inputs[:warmup]:
        call(*args)
    clock = time.perf_counter_ns
    results, micros = [], np.empty(len(inputs))
    for n, args in enumerate(inputs):
        best = None
        for _ in range(repeat):
            start = clock()
            out = call(*args)
            took = clock() - start
            if best is None:
                results.append(out)
                best = took
            best = min(best, took)
            if best > 1_000_000:
                break
        micros[n] = best * 1e-3
    return Timed(results, micros)


def percentiles(values: Sequence[float], scale: float = 1.0) -> dict[str, float]:
    """n, p50, p95, p99 and max of `values` times `scale` (1e3: seconds to milliseconds)."""
    a = scale * np.asarray(values, dtype=float)
    return {
        "n": len(a),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


def markdown_table(headers: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join(" --- " for _ in headers) + "|"]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def fmt_us(value: float) -> str:
    return f"{value:,.0f}" if value >= 100 else f"{value:.1f}"


def fmt_sci(value: float) -> str:
    return "n/a" if not np.isfinite(value) else f"{value:.0e}" if value > 0 else "0"


def fmt_ratio(value: float) -> str:
    return f"{value:.2f}x" if value < 10 else f"{value:.0f}x"


def _lscpu() -> dict[str, str]:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return {}
    pairs = (line.split(":", 1) for line in out.splitlines() if ":" in line)
    return {k.strip(): v.strip() for k, v in pairs}


def machine() -> str:
    """One line: CPU model, cores, OS and Python."""
    info = _lscpu()
    model = info.get("Model name") or platform.processor() or "unknown CPU"
    cores = info.get("CPU(s)", str(os.cpu_count()))
    per_core = info.get("Thread(s) per core")
    mhz = info.get("CPU max MHz") or info.get("CPU MHz")
    parts = [model, f"{cores} logical CPUs" + (f" ({per_core} thread(s) per core)" if per_core else "")]
    if mhz:
        parts.append(f"{float(mhz):.0f} MHz")
    parts += [f"{platform.system()} {platform.release()}", f"Python {platform.python_version()}"]
    return ", ".join(parts)


def versions(distributions: Sequence[str]) -> str:
    out = []
    for name in distributions:
        try:
            out.append(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            out.append(f"{name} (not installed)")
    return ", ".join(out)


def replace_section(path: Path, name: str, body: str) -> None:
    """Put `body` between `<!-- name:begin -->` and `<!-- name:end -->` in `path`, adding them if absent."""
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    text = path.read_text() if path.exists() else ""
    block = f"{begin}\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.DOTALL)
    if pattern.search(text):
        text = pattern.sub(lambda _: block, text)
    else:
        text = (text.rstrip() + "\n\n" if text.strip() else "") + block + "\n"
    path.write_text(text)
