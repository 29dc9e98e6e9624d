"""``matec render SCHEDULE INSTANCE [--png out.png] [--html out.html]``: pictures of a schedule."""

from __future__ import annotations

import argparse

from matec.commands.arguments import input_path, output_path
from matec.errors import ExitCode, MatecInputError, MatecUsageError


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec render``."""
    parser = sub.add_parser(
        "render",
        help="draw a schedule's routes (PNG) or write an HTML replay",
        description="Draw the routes of a schedule over the warehouse (PNG) and/or write a "
        "self-contained HTML page that replays it second by second (open it in a browser; "
        "append #t=12 to the address to start at second 12). The schedule is validated first; "
        "an invalid schedule is still drawn, the replay lists its violations, and the exit code "
        "is 1 (invalid) after the pictures are written.",
    )
    parser.add_argument("schedule", type=input_path, help="schedule JSON file (matec-schedule/1)")
    parser.add_argument("instance", type=input_path, help="instance JSON file")
    parser.add_argument("--png", type=output_path, metavar="PATH", help="write a PNG of the routes")
    parser.add_argument("--html", type=output_path, metavar="PATH", help="write an HTML/SVG replay")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate, then write the requested pictures; INVALID (after drawing) when the schedule
    breaks a rule."""
    from matec.instance import load_instance
    from matec.outputs import PICTURE_SUFFIXES, check_file
    from matec.render import draw_schedule
    from matec.replay import write_schedule_html
    from matec.schedule import load_schedule
    from matec.validator import validate_schedule

    if not args.png and not args.html:
        raise MatecUsageError("give --png PATH, --html PATH or both")
    if args.png:
        check_file(args.png, "--png", suffixes=PICTURE_SUFFIXES)
    if args.html:
        check_file(args.html, "--html")
    instance = load_instance(args.instance)
    schedule = load_schedule(args.schedule)
    unknown = sorted({r.id for r in schedule.agvs} - set(instance.agv_index))
    if unknown:
        raise MatecInputError("agvs", f"AGV ids {unknown} are not in instance {instance.name!r}")
    report = validate_schedule(schedule, instance)
    print(report.summary().splitlines()[0])
    if not report.ok:
        print("  (drawing it anyway; the HTML replay lists each violation at its second)")
    if args.png:
        draw_schedule(schedule, instance, args.png)
        print(f"wrote {args.png}")
    if args.html:
        write_schedule_html(schedule, instance, args.html)
        print(f"wrote {args.html}")
    return ExitCode.OK if report.ok else ExitCode.INVALID
