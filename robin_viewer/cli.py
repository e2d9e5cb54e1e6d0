"""`robin-viewer`: the browser app by default; `urdf`, `scan` and `info` as subcommands."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from robin_viewer.model import REPORT_LENGTHS, Robin
from robin_viewer.section4 import PIPE_RADIUS, WELD_Z


def default_session_path() -> Path:
    state = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state) / "robin-viewer" / "session.json"


# The options below sit on the main parser and again on the subcommands, so that they go either
# before or after the subcommand. A subparser's own default would overwrite a value given before
# it: on the subcommands they default to SUPPRESS, and the main parser's value stands.
def _lengths(parser: argparse.ArgumentParser, subcommand: bool = False) -> None:
    parser.add_argument(
        "--lengths",
        nargs=4,
        type=float,
        metavar=("L1", "L2", "L3", "L4"),
        default=argparse.SUPPRESS if subcommand else list(REPORT_LENGTHS),
        help="link lengths in metres (default: the report's 0.4 0.3 0.3 0.3)",
    )


def _pipe(parser: argparse.ArgumentParser, subcommand: bool = False) -> None:
    parser.add_argument(
        "--pipe-radius",
        type=float,
        default=argparse.SUPPRESS if subcommand else PIPE_RADIUS,
        help=f"pipe radius, m (default {PIPE_RADIUS:g}, section 4)",
    )
    parser.add_argument(
        "--weld-z",
        type=float,
        default=argparse.SUPPRESS if subcommand else WELD_Z,
        help=f"weld ring height on the pipe axis, m (default {WELD_Z:g})",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robin-viewer",
        description="Teleoperate the ROBIN pipe-inspection arm in a browser. With no subcommand, starts the web app.",
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to serve on (default 127.0.0.1; viser has no authentication: "
        "use 0.0.0.0 only on a network you trust)",
    )
    parser.add_argument("--port", type=int, default=8080, help="port to serve on (default 8080)")
    _lengths(parser)
    _pipe(parser)
    parser.add_argument(
        "--session",
        type=Path,
        default=None,
        help=f"waypoint session file, autosaved (default {default_session_path()})",
    )
    sub = parser.add_subparsers(dest="command")

    urdf = sub.add_parser("urdf", help="write urdf/robin.urdf and meshes/ for the given link lengths")
    _lengths(urdf, subcommand=True)
    urdf.add_argument("--out", type=Path, required=True, help="output folder (gets urdf/ and meshes/)")

    info = sub.add_parser("info", help="print the D-H table and the reachable range of r3")
    _lengths(info, subcommand=True)

    scan = sub.add_parser("scan", help="solve a weld-scan path headless and write it as a waypoint file")
    _lengths(scan, subcommand=True)
    _pipe(scan, subcommand=True)
    scan.add_argument("--from", dest="angle_from", type=float, required=True, help="first angle around the pipe, deg")
    scan.add_argument(
        "--to", dest="angle_to", type=float, required=True, help="last angle around the pipe, deg (included)"
    )
    scan.add_argument("--step", type=float, required=True, help="angle step, deg")
    scan.add_argument("--offset", type=float, default=0.0, help="index offset from the weld centre along z, m")
    scan.add_argument(
        "--raster-width", type=float, default=0.0, help="raster across the weld: total width, m (0: line scan)"
    )
    scan.add_argument("--index-step", type=float, default=None, help="raster index step across the weld, m")
    scan.add_argument("--r3", type=float, default=None, help="elbow distance r3, m (default: section 4's)")
    scan.add_argument("--r5", type=float, default=None, help="elbow distance r5, m (default: section 4's)")
    scan.add_argument("--alpha", type=float, default=None, help="last-link angle alpha, deg (default: section 4's)")
    scan.add_argument(
        "--max-joint-step",
        type=float,
        default=None,
        help="largest joint move between neighbouring points, deg (default: the larger of 5.7 deg and twice --step)",
    )
    scan.add_argument("--out", type=Path, required=True, help="output .csv or .json")
    return parser


def _cmd_info(args: argparse.Namespace) -> int:
    robin = Robin(lengths=tuple(args.lengths))
    print("ROBIN, standard D-H (Table 1): T = Rz(theta) Tz(d) Tx(a) Rx(alpha)")
    print(f"{'i':>2} {'d [m]':>8} {'a [m]':>8} {'alpha [deg]':>12}")
    for i, row in enumerate(robin.dh, start=1):
        print(f"{i:>2} {row.d:>8.4f} {row.a:>8.4f} {math.degrees(row.alpha):>12.1f}")
    lo, hi = robin.r3_range
    print(f"r3 reachable in [{lo:.4f}, {hi:.4f}] m")
    return 0


def _cmd_urdf(args: argparse.Namespace) -> int:
    from robin_viewer.urdf import write_robot_files

    path = write_robot_files(Robin(lengths=tuple(args.lengths)), args.out)
    print(f"wrote {path}")
    return 0


def _cmd_scan(args: argparse.Namespace) -> int:
    from robin_viewer.scan import run_scan_command

    return run_scan_command(args)


def _cmd_app(args: argparse.Namespace) -> int:
    from robin_viewer.app import AppOptions, run

    run(
        AppOptions(
            host=args.host,
            port=args.port,
            lengths=tuple(args.lengths),
            pipe_radius=args.pipe_radius,
            weld_z=args.weld_z,
            session=args.session or default_session_path(),
        )
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    command = {"urdf": _cmd_urdf, "info": _cmd_info, "scan": _cmd_scan}.get(args.command, _cmd_app)
    try:
        return command(args)
    except (ValueError, OSError) as exc:
        print(f"robin-viewer: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
