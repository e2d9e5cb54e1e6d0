"""robin-viewer: kinematics of the ROBIN pipe-inspection arm, and a browser teleoperation app.

The kinematics (this package, except `robin_viewer.app`) do not import viser.
"""

from robin_viewer.model import REPORT_LENGTHS, Robin, Unreachable
from robin_viewer.pose import BRANCHES, PoseSolutions
from robin_viewer.shape import SHAPE_NAMES, ShapeSolution

__all__ = [
    "BRANCHES",
    "REPORT_LENGTHS",
    "SHAPE_NAMES",
    "PoseSolutions",
    "Robin",
    "ShapeSolution",
    "Unreachable",
]
