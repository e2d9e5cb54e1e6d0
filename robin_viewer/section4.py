"""The report's section 4: its start configuration and the nine targets of figures 5-7.

These are the report's inputs (tests/test_section4.py checks them against
shared/data/section4.json); what the solvers make of them is computed, never stored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robin_viewer.geometry import FloatArray

# Q_init as printed (7 entries); Algorithm 3 takes the first 6 and fixes q7 = 0 (ERRATA 6).
Q_INIT_PRINTED = (0.6732, -0.2162, 0.4760, 1.4627, 2.8493, 1.7390, 1.9692)
END_EFFECTOR = (0.36, 0.0, 0.5612)  # O7 held in every figure, m
PIPE_RADIUS = math.hypot(*END_EFFECTOR[:2])  # 0.36 m: the probe touches a pipe of this radius
WELD_Z = END_EFFECTOR[2]  # the weld ring the probe sits on
# the values each figure runs through, held by the other two figures at their first value
FIGURE_R3 = (0.4051, 0.4337, 0.4920)  # fig. 5, m
FIGURE_R5 = (0.4224, 0.4758, 0.5678)  # fig. 6, m
FIGURE_ALPHA = (math.pi / 2, math.pi / 4, 3 * math.pi / 4)  # fig. 7, rad
START_SHAPE = (FIGURE_R3[0], FIGURE_R5[0], FIGURE_ALPHA[0])  # r3, r5, alpha


def q_init() -> FloatArray:
    """Q_init with q7 = 0: the start pose of Algorithm 3 and of the app."""
    return np.array(Q_INIT_PRINTED[:6] + (0.0,))


@dataclass(frozen=True)
class Section4Case:
    figure: int
    varied: str  # "r3", "r5" or "alpha"
    target: tuple[float, float, float, float, float, float]  # x, y, z, r3, r5, alpha

    @property
    def label(self) -> str:
        value = self.target[{"r3": 3, "r5": 4, "alpha": 5}[self.varied]]
        if self.varied == "alpha":
            return f"Fig. {self.figure}: alpha = {math.degrees(value):g} deg"
        return f"Fig. {self.figure}: {self.varied} = {value:g} m"


def _cases() -> tuple[Section4Case, ...]:
    r3, r5, alpha = START_SHAPE
    cases = [Section4Case(5, "r3", (*END_EFFECTOR, v, r5, alpha)) for v in FIGURE_R3]
    cases += [Section4Case(6, "r5", (*END_EFFECTOR, r3, v, alpha)) for v in FIGURE_R5]
    cases += [Section4Case(7, "alpha", (*END_EFFECTOR, r3, r5, v)) for v in FIGURE_ALPHA]
    return tuple(cases)


CASES = _cases()
