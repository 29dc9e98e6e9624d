"""``matec instance check|show|import``: validate an instance file, draw its grid, import a map."""

from __future__ import annotations

import argparse
from pathlib import Path

from matec.commands.arguments import input_path, nonnegative_int, output_path, positive_int
from matec.describe import ascii_picture, summary
from matec.instance import dumps_instance, load_instance
from matec.outputs import PICTURE_SUFFIXES, check_file


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec instance``."""
    parser = sub.add_parser(
        "instance",
        help="check or show an instance file",
        description="Check an instance file or draw its warehouse.",
    )
    actions = parser.add_subparsers(title="actions", metavar="ACTION", required=True)
    check = actions.add_parser("check", help="validate an instance file (exit 1 with the reason)")
    check.add_argument("file", type=input_path, help="instance JSON file")
    check.set_defaults(func=run_check)
    show = actions.add_parser("show", help="draw the grid with depots, tasks and aisles")
    show.add_argument("file", type=input_path, help="instance JSON file")
    show.add_argument("--png", type=output_path, metavar="PATH", help="also write a PNG picture")
    show.set_defaults(func=run_show)
    imp = actions.add_parser(
        "import",
        help="turn a MovingAI .map or an RHCR Kiva map into an instance file",
        description="Shelves next to free cells become pods; workstations and depots are placed "
        "by a seeded rule (Kiva: on 'r' cells), tasks drawn among the reachable pods.",
    )
    imp.add_argument("map", type=input_path, help="MovingAI .map file or RHCR Kiva map")
    imp.add_argument(
        "--tasks", type=positive_int, required=True, help="number of tasks (pods to fetch)"
    )
    imp.add_argument(
        "--agvs", type=positive_int, default=3, help="number of AGVs (default %(default)s)"
    )
    imp.add_argument(
        "--stations",
        type=positive_int,
        default=2,
        help="number of workstations (default %(default)s)",
    )
    imp.add_argument(
        "--seed", type=nonnegative_int, default=0, help="placement seed (default %(default)s)"
    )
    imp.add_argument("--name", help="instance name (default: the map's file name)")
    imp.add_argument(
        "--out", type=output_path, metavar="FILE", help="write here (default: print the JSON)"
    )
    imp.set_defaults(func=run_import)


def run_check(args: argparse.Namespace) -> int:
    """Validate and print a one-line summary."""
    inst = load_instance(args.file)
    print(f"ok  {summary(inst)}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    """Print the ASCII picture (and write a PNG on request)."""
    inst = load_instance(args.file)
    if args.png:
        check_file(args.png, "--png", suffixes=PICTURE_SUFFIXES)
    print(summary(inst))
    print(ascii_picture(inst))
    if args.png:
        from matec.render import draw_instance

        draw_instance(inst, args.png)
        print(f"wrote {args.png}")
    return 0


def run_import(args: argparse.Namespace) -> int:
    """Import a map and write (or print) the instance."""
    from matec.maps import map_instance, read_map

    if args.out:
        check_file(args.out, "--out")
    inst = map_instance(
        read_map(args.map),
        n_tasks=args.tasks,
        n_agvs=args.agvs,
        n_workstations=args.stations,
        seed=args.seed,
        name=args.name,
    )
    if args.out:
        Path(args.out).write_text(dumps_instance(inst), encoding="utf-8")
        print(f"wrote {args.out}: {summary(inst)}")
    else:
        print(dumps_instance(inst), end="")
    return 0
