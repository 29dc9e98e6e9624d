"""The ``matec`` command line: thin wrappers, everything real lives in the library.

Exit codes: :class:`matec.errors.ExitCode` (0 ok, 1 invalid input, work too large or a failed
validation, 2 usage error, 3 finished but not proven optimal, 130 interrupted: Ctrl-C or SIGTERM).
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence

from matec import __version__
from matec.commands import COMMAND_MODULES
from matec.commands.arguments import check_outputs_spare_inputs
from matec.display import safe
from matec.errors import ExitCode, MatecError, MatecUsageError

EPILOG = """\
typical session:
  matec instance show instances/paper-10x10-5t-3a.json      look at the warehouse
  matec relax instances/paper-10x10-5t-3a.json              720 scenarios and their lower bounds
  matec solve instances/paper-10x10-5t-3a.json --out out/   the exact Pareto front
  matec schedule check out/front-1.json instances/paper-10x10-5t-3a.json

Every command takes --help. Instances are JSON files (README section 'Instances',
docs/instance-format.md). Exit codes: 0 ok, 1 invalid input or work too large, 2 usage error,
3 finished but not proven optimal, 130 interrupted (README section 'Limits')."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="matec",
        description="Exact and heuristic routing of AGVs in a robotic mobile fulfillment system: "
        "collision-free schedules that are best in running time and energy.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"matec {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"matec.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"matec.commands.{name}":
                continue  # command not part of this build
            raise
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return ExitCode.USAGE
    return run_reporting_errors(lambda: _run(args), prog="matec")


def _run(args: argparse.Namespace) -> int:
    check_outputs_spare_inputs(args)
    return int(args.func(args) or 0)


def run_reporting_errors(run: Callable[[], object], prog: str) -> int:
    """``run()`` under the command line's rules (used by ``matec`` and by the scripts): bad
    input is one line on stderr and exit 1, never a traceback; Ctrl-C and SIGTERM exit 130
    (everything already written is kept); a reader that left the pipe ends quietly."""
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate_like_ctrl_c) if in_main_thread else None
    try:
        return int(run() or 0)  # type: ignore[call-overload]
    except MatecUsageError as exc:
        print(f"{prog}: usage error: {safe(exc)} (see --help)", file=sys.stderr)
        return ExitCode.USAGE
    except MatecError as exc:
        print(f"{prog}: error: {safe(exc)}", file=sys.stderr)
        return ExitCode.INVALID
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        # a path that went away or changed between the checks before the work and the write
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{prog}: error: {safe(where)}{exc.strerror or exc}", file=sys.stderr)
        return ExitCode.INVALID
    except KeyboardInterrupt:
        print(f"{prog}: interrupted (results written so far are kept)", file=sys.stderr)
        return ExitCode.INTERRUPTED
    except BrokenPipeError:  # e.g. `matec relax ... | head`: the reader left, nothing to report
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the final flush at exit cannot fail again
        return 0
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


def _terminate_like_ctrl_c(signum: int, frame: object) -> None:
    """SIGTERM (e.g. `kill PID`) stops a run as Ctrl-C does: workers stopped, results kept."""
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
