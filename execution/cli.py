"""The ``parkrangers`` command line (also ``python -m execution``).

Every subcommand returns an exit code; bad input raises :class:`planner.core.errors.InputError`,
printed here as one line ``parkrangers: error: <file>: <field>: <what>`` with exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import NoReturn

from planner.core.errors import InputError, SpecSyntaxError

PROG = "parkrangers"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse usage errors: one line, exit 2
        print(f"{PROG}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The ``parkrangers`` argument parser with every subcommand (see ``docs/running.md``)."""
    p = _Parser(prog=PROG, description="Plan and fly drone teams under visibility requirements.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("validate", help="load and check a scene, print a summary")
    s.add_argument("scene")

    s = sub.add_parser("plan", help="abstraction + planning; writes a plan JSON")
    s.add_argument("scene")
    s.add_argument("--out", help="plan file (default: print to stdout)")
    s.add_argument("--method", choices=["fast", "paper"])
    s.add_argument("--encoding", choices=["linear", "paper"])
    s.add_argument("--workers", type=int)
    s.add_argument("--time-limit", type=float, dest="time_limit")

    s = sub.add_parser("label", help="label given box pairs")
    s.add_argument("scene")
    s.add_argument("--pairs", required=True)
    s.add_argument("--out")
    s.add_argument("--method", choices=["fast", "paper"])
    s.add_argument("--workers", type=int)

    s = sub.add_parser("check", help="independent plan validation")
    s.add_argument("scene")
    s.add_argument("plan")

    s = sub.add_parser("run", help="plan (unless given) and fly in PyBullet with monitoring")
    s.add_argument("scene")
    s.add_argument("--plan")
    s.add_argument("--record", help="rerun recording (.rrd)")
    s.add_argument("--report", help="run report (.json)")
    s.add_argument("--plot", help="top-down and side picture (.png)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--gui", action="store_true")
    s.add_argument("--wind", type=float, default=0.0, help="gust strength in m/s^2 (seeded)")
    s.add_argument("--push", action="append", default=[], metavar="STEP:DX,DY,DZ",
                   help="displace the drones by (DX,DY,DZ) m at control tick STEP")

    s = sub.add_parser("survey", help="write a survey scene from a DEM and a turbines CSV")
    s.add_argument("dem", help="GeoTIFF (.tif/.tiff) or .npy heights")
    s.add_argument("turbines", help="CSV: x, y, hub_height, rotor_radius, yaw_deg")
    s.add_argument("--out", required=True, help="scene file to write (.toml)")
    s.add_argument("--drones", type=int, default=2)
    s.add_argument("--name", default="survey")
    s.add_argument("--footprint", metavar="X0,Y0,X1,Y1", help="DEM footprint in scene metres")

    s = sub.add_parser("bench", help="Table-1 style benchmark, fast vs paper side by side")
    s.add_argument("--json", dest="json_out")
    s.add_argument("--scenes", nargs="*")
    s.add_argument("--paper-time-limit", type=float, default=300.0, dest="paper_time_limit")
    s.add_argument("--scale", action="store_true")
    s.add_argument("--ablation", action="store_true",
                   help="also run the fast pipeline with one ingredient switched back per row")
    s.add_argument("--refine", action="store_true",
                   help="the scenes that only refinement solves (scenes/refine/) instead of "
                   "the paper's scenes, easy and hard")
    return p


def _dispatch(ns: argparse.Namespace) -> int:
    """Run the chosen subcommand, importing its module only now (deliberately lazy).

    Importing every subcommand at the top would load z3, scipy, PyBullet, rerun and
    matplotlib for every call: measured 3.3 s against 0.14 s for ``parkrangers --help``
    (``execution.cmd_plan`` alone: 1.9 s). The imports stay plain ``from ... import``
    statements, so import-linter and mypy see them like any other.
    """
    if ns.command == "validate":
        from execution.cmd_validate import run
    elif ns.command == "label":
        from execution.cmd_label import run
    elif ns.command == "plan":
        from execution.cmd_plan import run_plan as run
    elif ns.command == "check":
        from execution.cmd_plan import run_check as run
    elif ns.command == "run":
        from execution.cmd_run import run
    elif ns.command == "survey":
        from execution.cmd_survey import run
    else:
        from execution.bench import run
    return int(run(ns))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv`` (default: ``sys.argv[1:]``); returns the exit code."""
    ns = build_parser().parse_args(argv)
    try:
        return _dispatch(ns)
    except SpecSyntaxError as exc:
        print(f"{PROG}: error: {exc.one_line()}", file=sys.stderr)
        if exc.formula:
            print(exc.caret(), file=sys.stderr)
        return 2
    except InputError as exc:
        print(f"{PROG}: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
