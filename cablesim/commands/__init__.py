"""The ``cablesim`` command line: one module per command, each with ``add_parser(sub)`` and
``execute(args)`` (parse, call one function of the Python API, print), and the robots' own
commands (:mod:`cablesim.commands.analysis`).

Exit statuses (docs/reliability.md, "Exit statuses"): 0 done; 1 the run failed midway (its trace is kept);
2 bad input or an output that cannot be written (nothing ran); 3 health ``failed``, or
``degraded`` with ``--strict``; 128 + N stopped by signal N (130 SIGINT, 143 SIGTERM).
"""

from __future__ import annotations

import os
import sys

from cablesim.blas_threads import prefer_one_blas_thread
from cablesim.commands import analysis, listing, plot, robustness, run, settings, sweep
from cablesim.commands.common import EXIT_BAD_INPUT, Parser
from cablesim.errors import CablesimError, RenderError, RunInterrupted, SweepInterrupted

COMMANDS = {m.NAME: m for m in (listing, run, plot, settings, sweep, robustness)}


def build_parser(with_analyses: bool = True) -> Parser:
    """The parser; ``with_analyses`` adds the robots' own commands (which loads the robots, and
    MuJoCo and numpy with them: a run's process sets its GL backend and BLAS threads first)."""
    parser = Parser(
        prog="cablesim",
        description="Simulate tendon-actuated and constraint-switched robots in MuJoCo under MPC "
        "(`cablesim list` names the installed scenarios and controllers).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMANDS.values():
        module.add_parser(sub)
    if with_analyses:
        analysis.add_parsers(sub)
    return parser


def _prepare_process(args) -> None:
    """BLAS threads before numpy loads, the GL backend before MuJoCo does, MuJoCo's warnings
    left to the loop (which turns bad states into errors)."""
    if args.command == "run":
        prefer_one_blas_thread()  # (cablesim/blas_threads.py)
    if getattr(args, "video", None):  # MuJoCo reads MUJOCO_GL on its first import
        from cablesim.rendering import choose_gl_backend

        os.environ.setdefault("MUJOCO_GL", "egl")
        try:
            choose_gl_backend(announce=lambda m: print(m, file=sys.stderr))
        except RenderError:
            pass  # reported after the run, whose results are still written
    import mujoco

    mujoco.set_mju_user_warning(lambda msg: None)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = build_parser(with_analyses=not argv or argv[0] not in COMMANDS).parse_args(argv)
        _prepare_process(args)
        module = COMMANDS.get(args.command, analysis)
        return module.execute(args)
    except SweepInterrupted as exc:
        print(f"cablesim: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except RunInterrupted as exc:
        print(f"cablesim: {exc} (trace and metrics written)", file=sys.stderr)
        return 128 + exc.signum
    except CablesimError as exc:  # found before the run: unknown names, bad models
        print(f"cablesim: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `cablesim list | head`
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:  # a second Ctrl+C, or one outside a run
        print("cablesim: interrupted", file=sys.stderr)
        return 130
