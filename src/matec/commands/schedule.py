"""``matec schedule check``: the validator on a schedule file."""

from __future__ import annotations

import argparse

from matec.instance import load_instance
from matec.schedule import load_schedule, validate_schedule


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec schedule``."""
    parser = sub.add_parser("schedule", help="check a schedule file against its instance",
                            description="Validate schedules (the judge of every solver).")
    actions = parser.add_subparsers(title="actions", metavar="ACTION", required=True)
    check = actions.add_parser(
        "check", help="validate a schedule: every violation with AGV, second and cell, and G1..G4 "
        "recomputed from the positions (exit 1 if invalid)")
    check.add_argument("schedule", help="schedule JSON file (format matec-schedule/1)")
    check.add_argument("instance", help="instance JSON file")
    check.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    """Print the validator's report."""
    report = validate_schedule(load_schedule(args.schedule), load_instance(args.instance))
    print(report.summary())
    return 0 if report.ok else 1
