"""The ``parkrangers`` command line (also ``python -m execution``).

Every subcommand returns an exit code; bad input raises :class:`planner.core.errors.InputError`,
printed here as one line ``parkrangers: error: <file>: <field>: <what>`` with exit code 2.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from execution.cliutil import stderr_is_tty
from planner.core.errors import ExecutorError, InputError, SpecSyntaxError

PROG = "parkrangers"


EXIT_CODES = """exit codes:
  0  success (validate: valid; plan: plan found; check: plan valid; run: formula satisfied)
  1  no success (plan: infeasible or budget exhausted; check: plan invalid;
     run: violated, inconclusive, collision or no plan; labels lost on a Ray cluster)
  2  bad input: one line 'parkrangers: error: <file>: <where>: <what>' on stderr, before any
     work, and no output file; also a bare 'parkrangers' (prints this usage)
  130  interrupted (Ctrl-C)"""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse usage errors: one line, exit 2
        print(f"{PROG}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


class _Help(argparse.RawDescriptionHelpFormatter):
    """Every option's default after its help (unless the help states it); the epilog (exit
    codes) kept as written.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or not action.option_strings or action.default is argparse.SUPPRESS:
            return text
        d = action.default
        shown = "off" if d is False else "none" if d is None or d == [] else d
        return f"{text} (default: {shown})"


def _version() -> str:
    try:
        return importlib.metadata.version("parkrangers")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree, not installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The ``parkrangers`` argument parser with every subcommand (see ``docs/running.md``)."""
    p = _Parser(
        prog=PROG,
        description="Plan and fly drone teams under visibility requirements.",
        epilog=EXIT_CODES,
        formatter_class=_Help,
    )
    p.add_argument("--version", action="version", version=f"{PROG} {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def command(name: str, text: str) -> argparse.ArgumentParser:
        return sub.add_parser(
            name, help=text, description=text, epilog=EXIT_CODES, formatter_class=_Help
        )

    scene_help = "scene file (TOML, docs/formats.md); required"
    method: dict[str, Any] = {
        "choices": ["fast", "paper"],
        "help": "visibility tests (default: the scene's [planner] method)",
    }
    workers: dict[str, Any] = {
        "type": int,
        "help": "labelling processes, 0 = one per core (default: the scene's [planner] workers)",
    }

    def executor(s: argparse.ArgumentParser) -> None:
        s.add_argument(
            "--executor",
            choices=["local", "ray"],
            help="labelling engine: local process pool or Ray tasks, docs/scaling.md "
            "(default: the scene's [planner] executor)",
        )
        s.add_argument(
            "--ray-address",
            dest="ray_address",
            metavar="HOST:PORT",
            help="with --executor ray: join this Ray cluster (default: the scene's "
            "[planner] ray_address, else RAY_ADDRESS, else a local Ray started on demand)",
        )

    s = command("validate", "load and check a scene, print a summary")
    s.add_argument("scene", help=scene_help)
    s.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    s.add_argument("--plot", metavar="PNG", help="also write a preview picture of the scene")

    s = command("plan", "abstraction + planning; writes a plan JSON")
    s.add_argument("scene", help=scene_help)
    s.add_argument(
        "--out",
        metavar="PLAN.json",
        help="plan file; its path is printed (default: the plan on stdout)",
    )
    s.add_argument(
        "--plot", metavar="PNG", help="also write a picture of the scene and the plan's cells"
    )
    s.add_argument("--method", **method)
    s.add_argument(
        "--encoding",
        choices=["linear", "paper"],
        help="SMT encoding (default: the scene's [planner] encoding)",
    )
    s.add_argument("--workers", **workers)
    executor(s)
    s.add_argument(
        "--time-limit",
        type=float,
        dest="time_limit",
        metavar="S",
        help="planning budget in seconds (default: the scene's [planner] time_limit_s)",
    )

    s = command("label", "label given box pairs")
    s.add_argument("scene", help=scene_help)
    s.add_argument(
        "--pairs", required=True, metavar="PAIRS.json", help="box pairs to label (required)"
    )
    s.add_argument(
        "--out", metavar="LABELS.json", help="labels file (default: the labels on stdout)"
    )
    s.add_argument("--method", **method)
    s.add_argument("--workers", **workers)
    executor(s)

    s = command("check", "independent plan validation")
    s.add_argument("scene", help=scene_help)
    s.add_argument("plan", help="plan file (parkrangers-plan/1) for this scene; required")
    s.add_argument("--json", action="store_true", help="print the verdict and reasons as JSON")

    s = command("run", "plan (unless given) and fly in PyBullet with monitoring")
    s.add_argument("scene", help=scene_help)
    s.add_argument(
        "--plan",
        metavar="PLAN.json",
        help="fly this plan (default: plan first, keep it as recordings/<scene>.plan.json)",
    )
    s.add_argument(
        "--record", metavar="OUT.rrd", help="rerun recording (default: recordings/<scene>.rrd)"
    )
    s.add_argument(
        "--report",
        metavar="REPORT.json",
        help="run report (default: recordings/<scene>.report.json)",
    )
    s.add_argument(
        "--plot",
        metavar="OUT.png",
        help="top-down and side picture (default: recordings/<scene>.png)",
    )
    s.add_argument("--seed", type=int, default=0, help="seed of wind and sensor sampling")
    s.add_argument("--gui", action="store_true", help="show the PyBullet window (needs a display)")
    s.add_argument("--wind", type=float, default=0.0, help="gust strength in m/s^2 (seeded)")
    s.add_argument(
        "--push",
        action="append",
        default=[],
        metavar="STEP:DX,DY,DZ",
        help="displace the drones by (DX,DY,DZ) m at control tick STEP (repeatable)",
    )
    s.add_argument(
        "--add-obstacle",
        action="append",
        default=[],
        metavar="TICK:X0,Y0,Z0:X1,Y1,Z1",
        help="insert a solid box at control tick TICK, in the simulator and the planner (repeatable)",
    )
    s.add_argument(
        "--no-replan",
        action="store_true",
        help="fly the first plan to the end whatever happens (default: replan when the world disagrees)",
    )
    s.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    executor(s)

    s = command("survey", "write a survey scene from a DEM and a turbines CSV")
    s.add_argument("dem", help="GeoTIFF (.tif/.tiff) or .npy heights")
    s.add_argument("turbines", help="CSV: x, y, hub_height, rotor_radius, yaw_deg")
    s.add_argument("--out", required=True, help="scene file to write (.toml)")
    s.add_argument("--drones", type=int, default=2, help="drones in the scene")
    s.add_argument("--name", default="survey", help="the scene's name")
    s.add_argument(
        "--footprint", metavar="X0,Y0,X1,Y1", help="DEM footprint in scene metres (default: none)"
    )

    s = command("bench", "Table-1 style benchmark, fast vs paper side by side")
    s.add_argument(
        "--env",
        action="store_true",
        help="instead: control steps/s of the drone environment (execution/bench_env.py)",
    )
    s.add_argument(
        "--env-steps",
        type=int,
        default=240,
        dest="env_steps",
        metavar="N",
        help="control steps per --env measurement (default: 240)",
    )
    s.add_argument(
        "--json", dest="json_out", metavar="OUT", help="also write the rows as JSON (default: none)"
    )
    s.add_argument(
        "--scenes", nargs="*", metavar="SCENE", help="scene files (default: the paper scenes, easy and hard)"
    )
    s.add_argument(
        "--paper-time-limit",
        type=float,
        default=300.0,
        dest="paper_time_limit",
        metavar="S",
        help="budget of each paper-faithful run in seconds",
    )
    s.add_argument("--scale", action="store_true", help="generated wind farms instead of --scenes")
    executor(s)
    s.add_argument(
        "--scale-rows",
        nargs="*",
        dest="scale_rows",
        metavar="ROW",
        help="with --scale: only these rows, named as in the table (default: all rows)",
    )
    s.add_argument(
        "--row-time-limit",
        type=float,
        dest="row_time_limit",
        metavar="S",
        help="budget of each fast row in seconds (default: 1800 with --scale, else 600)",
    )
    s.add_argument("--plot", metavar="PNG", help="with --scale: log-log plot of time and memory")
    s.add_argument(
        "--ablation",
        action="store_true",
        help="also run the fast pipeline with one ingredient switched back per row",
    )
    s.add_argument(
        "--refine",
        action="store_true",
        help="the scenes that only refinement solves (scenes/refine/) instead of the paper's scenes",
    )
    return p


def _import_pybullet_quietly() -> None:
    """Import pybullet with stderr closed for the moment: its banner line ("pybullet build
    time: ...") would otherwise come before an error line, which must be the first line.
    """
    if "pybullet" in sys.modules:
        return
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            import pybullet  # noqa: F401
    except ImportError:
        pass  # reported where it is used
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _dispatch(ns: argparse.Namespace) -> int:
    """Run the chosen subcommand, importing its module only now (deliberately lazy).

    Importing every subcommand at the top would load z3, scipy, PyBullet, rerun and
    matplotlib for every call: measured 3.3 s against 0.14 s for ``parkrangers --help``
    (``execution.cmd_plan`` alone: 1.9 s). The imports stay plain ``from ... import``
    statements, so import-linter and mypy see them like any other.
    """
    if ns.command == "run":
        _import_pybullet_quietly()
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
    elif ns.env:
        from execution.bench_env import run
    else:
        from execution.bench import run
    return int(run(ns))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv`` (default: ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    ns = parser.parse_args(argv)
    if ns.command is None:  # bare ``parkrangers``: the usage, exit 2
        parser.print_help(sys.stderr)
        return 2
    try:
        return _dispatch(ns)
    except SpecSyntaxError as exc:
        print(f"{PROG}: error: {exc.one_line()}", file=sys.stderr)
        if exc.formula and stderr_is_tty():  # the caret display is for people, not for logs
            print(exc.caret(), file=sys.stderr)
        return 2
    except InputError as exc:
        print(f"{PROG}: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except ExecutorError as exc:  # labels lost on a Ray cluster: none was made up
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # an output that failed while being written (nothing was published)
        where = exc.filename or "output"
        print(f"{PROG}: error: {where}: write: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
