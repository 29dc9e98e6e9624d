"""The command line of the experiments: ``run`` a protocol, ``report`` on its files.

    scripts/experiments.py run --protocol reduced [--workers 2 | --scheduler tcp://host:8786]
        [--out results/reduced]
    scripts/experiments.py report [--results results/reduced] [--doc docs/experiments.md]
        [--figures docs/figures] [--check]

``report`` computes every table and figure of docs/experiments.md's generated part from the CSV
files and writes it between the markers; ``--check`` writes nothing and fails (exit 1) when the
doc differs from what the files give.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from matec.commands.arguments import local_count
from matec.errors import ExitCode, MatecError, MatecInputError
from matec.experiments.estimate import TaskRates, worker_seconds
from matec.experiments.protocol import PROTOCOLS, ProtocolName
from matec.experiments.runner import TASKS_FILE, pending_tasks, read_table
from matec.experiments.tasks import Task

ROOT = Path(__file__).resolve().parents[3]
#: the finished run whose rates estimate a run's time (docs/experiments.md)
REFERENCE = ROOT / "results" / "reduced"
#: a local run estimated longer than this is refused (``--max-hours``)
DEFAULT_MAX_HOURS = 48.0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="experiments.py", description="The paper's Section 5: run a protocol, report on it."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a protocol's tasks into CSV files (resumable)")
    run.add_argument(
        "--protocol",
        choices=[p.value for p in ProtocolName],
        default=ProtocolName.REDUCED.value,
        help="which protocol (matec.experiments.protocol); default reduced",
    )
    run.add_argument("--out", type=Path, help="output folder (default results/<protocol>)")
    run.add_argument(
        "--workers",
        type=local_count(1),
        default=2,
        help="local worker processes (default 2; 1 = in this process)",
    )
    run.add_argument(
        "--scheduler", help="a Dask scheduler address, e.g. tcp://10.0.0.1:8786 (no local pool)"
    )
    run.add_argument(
        "--max-hours",
        type=positive_hours,
        default=DEFAULT_MAX_HOURS,
        help="refuse a local run whose estimated wall time (results/reduced's rates, the tasks "
        f"left, the workers) is longer (default {DEFAULT_MAX_HOURS:g} h; Dask runs are not "
        "refused)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    report = sub.add_parser("report", help="tables and figures of docs/experiments.md")
    report.add_argument(
        "--results", type=Path, default=ROOT / "results" / "reduced", help="a run's folder"
    )
    report.add_argument("--doc", type=Path, default=ROOT / "docs" / "experiments.md")
    report.add_argument(
        "--figures", type=Path, default=ROOT / "docs" / "figures", help="where the PNGs go"
    )
    report.add_argument(
        "--check", action="store_true", help="compare the doc with the files; write nothing"
    )
    return parser


def _run(args: argparse.Namespace) -> int:
    from matec.experiments.runner import execute

    protocol = PROTOCOLS[ProtocolName(args.protocol)]
    out = args.out or ROOT / "results" / protocol.name
    print(protocol.summary(), file=sys.stderr)
    check_estimate(pending_tasks(protocol, out), args)
    where = f"Dask at {args.scheduler}" if args.scheduler else f"{args.workers} local worker(s)"
    print(f"running on {where}, writing to {out}", file=sys.stderr)
    ran = execute(
        protocol, out, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet
    )
    print(f"{ran} task(s) ran; all files in {out}/", file=sys.stderr)
    return ExitCode.OK


def positive_hours(text: str) -> float:
    """``--max-hours``: a finite number of hours above zero."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of hours: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of hours > 0, got {text!r}")
    return value


def check_estimate(todo: list[Task], args: argparse.Namespace) -> None:
    """Print the estimated worker time of the tasks left; refuse a local run over
    ``--max-hours`` of wall time before anything is written."""
    if not (REFERENCE / TASKS_FILE).exists():
        print(f"no time estimate: the reference run {REFERENCE} is not there", file=sys.stderr)
        return
    rates = TaskRates.fit(
        read_table(REFERENCE, "runs"),
        read_table(REFERENCE, "plans"),
        pd.read_csv(REFERENCE / TASKS_FILE),
    )
    if rates.unfitted():
        print(
            f"no time estimate: the reference run {REFERENCE} has no finished "
            + ", ".join(rates.unfitted())
            + " tasks to fit",
            file=sys.stderr,
        )
        return
    seconds = worker_seconds(todo, rates)
    hours = seconds / 3600
    wall = hours if args.scheduler else hours / args.workers
    print(
        f"estimate: {len(todo)} task(s) left, about {hours:,.1f} worker hours"
        + ("" if args.scheduler else f", {wall:,.1f} h on {args.workers} local worker(s)")
        + f" (rates of {REFERENCE.name})",
        file=sys.stderr,
    )
    if not args.scheduler and wall > args.max_hours:
        raise MatecInputError(
            "--max-hours",
            f"the run is estimated at {wall:,.1f} h on {args.workers} local worker(s), more "
            f"than {args.max_hours:g} h; use a Dask cluster (--scheduler), more workers, or a "
            "larger --max-hours",
        )


def _report(args: argparse.Namespace) -> int:
    """Check the inputs, then write or check the report (malformed files: one clear line)."""
    if not (args.results / "tasks.csv").exists():
        raise MatecInputError("--results", f"{args.results} holds no finished run (tasks.csv)")
    if not args.doc.is_file():
        raise MatecInputError("--doc", f"no file {args.doc}")
    if not args.check:  # both are written: checked before the work
        from matec.outputs import check_file, check_folder

        check_file(args.doc, "--doc")
        check_folder(args.figures, "--figures")
    try:
        return _report_checked(args)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, KeyError, json.JSONDecodeError) as exc:
        raise MatecInputError(
            "--results", f"{args.results}: a file is malformed ({type(exc).__name__}: {exc})"
        ) from None


def _report_checked(args: argparse.Namespace) -> int:
    from matec.experiments.report import check_doc, write_report

    if args.check:
        differences = check_doc(args.results, args.doc, args.figures)
        if differences:
            print(differences, file=sys.stderr)
            return ExitCode.INVALID
        print(f"{args.doc}: its generated part matches {args.results}", file=sys.stderr)
        return ExitCode.OK
    written = write_report(args.results, args.doc, args.figures)
    print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr)
    return ExitCode.OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; one line and a non-zero exit on bad input, 130 on Ctrl-C or SIGTERM
    (under :func:`matec.cli.run_reporting_errors`, as every command: SIGTERM ended the run
    without a word, exit -15)."""
    from matec.cli import run_reporting_errors

    args = _parser().parse_args(argv)
    return run_reporting_errors(lambda: _main(args), prog="experiments.py")


def _main(args: argparse.Namespace) -> int:
    """``run`` or ``report``, with this script's own lines for bad input and interrupts."""
    try:
        return _run(args) if args.command == "run" else _report(args)
    except MatecError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return ExitCode.INVALID
    except KeyboardInterrupt:
        print("interrupted: the finished tasks are kept; the same command resumes", file=sys.stderr)
        return ExitCode.INTERRUPTED
