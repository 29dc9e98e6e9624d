"""``matec schedule check``: the validator on a schedule file."""

from __future__ import annotations

import argparse

from matec.display import safe
from matec.errors import ExitCode, MatecInputError
from matec.instance import load_instance
from matec.schedule import load_schedule
from matec.validator import validate_schedule


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec schedule``."""
    parser = sub.add_parser(
        "schedule",
        help="check a schedule file against its instance",
        description="Validate schedules (the judge of every solver).",
    )
    actions = parser.add_subparsers(title="actions", metavar="ACTION", required=True)
    check = actions.add_parser(
        "check",
        help="validate a schedule: every violation with AGV, second and cell, and G1..G4 "
        "recomputed from the positions (exit 1 if invalid)",
    )
    check.add_argument("schedule", help="schedule JSON file (format matec-schedule/1)")
    check.add_argument("instance", help="instance JSON file")
    check.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    """Print the validator's report (refuse a schedule of another instance)."""
    schedule = load_schedule(args.schedule)
    instance = load_instance(args.instance)
    if schedule.instance and schedule.instance != instance.name:
        raise MatecInputError(
            "instance",
            f"{args.schedule} is a schedule of instance {schedule.instance!r}, not of "
            f"{instance.name!r} ({args.instance}); check it against its own instance file",
        )
    report = validate_schedule(schedule, instance)
    for line in report.summary().splitlines():
        print(safe(line))
    return ExitCode.OK if report.ok else ExitCode.INVALID
