"""The browser teleoperation app (viser). `run(AppOptions(...))` serves until Ctrl-C;
`RobinApp(options, server)` builds it on a given server (tests, benchmarks)."""

from robin_viewer.app.app import AppOptions, RobinApp, run
from robin_viewer.app.controller import Controller, Mode, PoseTarget, RobotState, Status

__all__ = ["AppOptions", "Controller", "Mode", "PoseTarget", "RobinApp", "RobotState", "Status", "run"]
