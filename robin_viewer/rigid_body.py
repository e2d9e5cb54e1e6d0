"""The D-H table as a pinocchio model: the rigid-body engine behind the Jacobians.

Joint k of the pinocchio model turns about z_{k-1}; its frame is T_{k-1}^0 Rz(q_k), so its
origin is O_{k-1}. The constant part of each D-H row, Tz(d) Tx(a) Rx(alpha), is the
placement of the next joint; the last one places the `tcp` frame, which is F7.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import pinocchio as pin

from robin_viewer.model import DHRow

T = TypeVar("T")


def _row_placement(row: DHRow) -> pin.SE3:
    c, s = np.cos(row.alpha), np.sin(row.alpha)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return pin.SE3(rot, np.array([row.a, 0.0, row.d]))


@dataclass(frozen=True)
class RigidBodyModel:
    """A pinocchio model of the arm plus one `pin.Data` per thread (Data is not thread-safe)."""

    model: pin.Model
    tcp: int  # frame id of F7
    _local: threading.local

    @property
    def data(self) -> pin.Data:
        return self.per_thread("data", self.model.createData)

    def per_thread(self, name: str, make: Callable[[], T]) -> T:
        """This thread's object `name`, made once by `make` (e.g. a solver's views into `data`)."""
        value = getattr(self._local, name, None)
        if value is None:
            value = make()
            setattr(self._local, name, value)
        return value


def build_rigid_body_model(table: tuple[DHRow, ...]) -> RigidBodyModel:
    model = pin.Model()
    model.name = "robin"
    parent, placement = 0, pin.SE3.Identity()
    for k, row in enumerate(table, start=1):
        joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"q{k}")
        # unit point masses keep pinocchio's algorithms well defined; kinematics ignore them
        model.appendBodyToJoint(joint, pin.Inertia.FromSphere(1.0, 0.01), pin.SE3.Identity())
        parent, placement = joint, _row_placement(row)
    tcp = model.addFrame(pin.Frame("tcp", parent, 0, placement, pin.FrameType.OP_FRAME))
    return RigidBodyModel(model, tcp, threading.local())
