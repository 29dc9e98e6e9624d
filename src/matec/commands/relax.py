"""``matec relax``: all scenarios, their MDTSP lower bounds and the relaxation's Pareto front."""

from __future__ import annotations

import argparse

from matec.commands.arguments import (
    count_limit,
    input_path,
    nonnegative_int,
    output_path,
    positive_seconds,
    weights,
)
from matec.commands.progress import heartbeat
from matec.display import number
from matec.errors import MatecInputError
from matec.objectives import OBJECTIVE_NAMES

#: front rows printed by default
TOP = 20
#: the routing search's default time in seconds
ROUTING_SECONDS = 5.0
#: the CP-SAT enumeration's default formulation
CPSAT_MODEL = "position"


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec relax``."""
    parser = sub.add_parser(
        "relax",
        help="enumerate scenarios with their relaxation lower bounds",
        description="Enumerate every scenario (ordered task list per AGV) of an instance, compute "
        "its collision-free MDTSP lower bound G1..G4 and print the non-dominated relaxation "
        "points. For instances too large to enumerate use --routing (OR-Tools).",
    )
    parser.add_argument("file", type=input_path, help="instance JSON file")
    parser.add_argument(
        "--method",
        choices=("cpsat", "direct"),
        default="cpsat",
        help="enumerator: OR-Tools CP-SAT (default) or the direct generator",
    )
    parser.add_argument(
        "--cpsat-model",
        choices=("position", "circuit"),
        default=CPSAT_MODEL,
        help="CP-SAT formulation (--method cpsat only): task positions + counts (default) or the "
        "MDTSP giant-tour circuit",
    )
    parser.add_argument(
        "--idle",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="allow AGVs without a task (default: the instance's allow_idle_agvs)",
    )
    parser.add_argument(
        "--csv", type=output_path, metavar="PATH", help="write all scenarios with G1..G4 as CSV"
    )
    parser.add_argument(
        "--parquet",
        type=output_path,
        metavar="PATH",
        help="write all scenarios as Parquet (needs pyarrow)",
    )
    parser.add_argument(
        "--top",
        type=nonnegative_int,
        default=TOP,
        metavar="N",
        help=f"front rows to print (default {TOP})",
    )
    parser.add_argument(
        "--limit",
        type=count_limit,
        default=None,
        metavar="COUNT",
        help="largest scenario count to enumerate (default 5e6)",
    )
    parser.add_argument(
        "--capacity",
        action="store_true",
        help="tighter bounds: add the workstations' capacity (one AGV at a time; "
        "see docs/relaxation.md)",
    )
    routing = parser.add_argument_group("routing mode (instances too large to enumerate)")
    routing.add_argument(
        "--routing",
        action="store_true",
        help="solve one scalarisation with OR-Tools routing instead of enumerating",
    )
    routing.add_argument(
        "--objective",
        choices=OBJECTIVE_NAMES,
        default=None,
        help="minimise one objective (default G1)",
    )
    routing.add_argument(
        "--weights",
        type=weights,
        metavar="G1=W,...",
        default=None,
        help="minimise a weighted sum, e.g. G1=1,G2=2",
    )
    routing.add_argument(
        "--time-limit",
        type=positive_seconds,
        default=ROUTING_SECONDS,
        metavar="S",
        help=f"routing search time in seconds (default {ROUTING_SECONDS:g})",
    )
    parser.set_defaults(func=run)


def _check_outputs(args: argparse.Namespace) -> None:
    if args.parquet:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise MatecInputError(
                "--parquet",
                "writing Parquet needs pyarrow (pip install pyarrow); use --csv instead",
            ) from None
    from matec.outputs import check_file

    for option, path in (("--csv", args.csv), ("--parquet", args.parquet)):
        if path:
            check_file(path, option)
    if args.top < 0:
        raise MatecInputError("--top", "must be >= 0")


def _check_mode_options(args: argparse.Namespace) -> None:
    """An option of one mode given with the other is a usage error (they used to be ignored:
    ``--routing --csv x.csv`` wrote no file and exited 0, ``--objective G2`` without
    ``--routing`` enumerated, ``--routing --objective G3 --weights G1=1`` minimised G1)."""
    from matec.errors import MatecUsageError

    if not args.routing:
        for option, given in (
            ("--objective", args.objective is not None),
            ("--weights", args.weights is not None),
            ("--time-limit", args.time_limit != ROUTING_SECONDS),
        ):
            if given:
                raise MatecUsageError(f"{option} needs --routing (the enumeration has none)")
        if args.method != "cpsat" and args.cpsat_model != CPSAT_MODEL:  # it was ignored
            raise MatecUsageError(f"--cpsat-model needs --method cpsat, not {args.method}")
        return
    for option, given in (
        ("--capacity", args.capacity),
        ("--csv", args.csv is not None),
        ("--parquet", args.parquet is not None),
        ("--limit", args.limit is not None),
        ("--top", args.top != TOP),
        ("--method", args.method != "cpsat"),
        ("--cpsat-model", args.cpsat_model != CPSAT_MODEL),
    ):
        if given:
            raise MatecUsageError(
                f"{option} applies to the enumeration, not to --routing (one scalarisation)"
            )
    if args.objective is not None and args.weights is not None:
        raise MatecUsageError("--objective and --weights contradict each other; give one of them")


def run_routing(args: argparse.Namespace, instance) -> int:
    """Routing mode: one scalarisation, its scenario and recomputed bound."""
    from matec.relaxation.routing import solve_relaxation

    weights = args.weights
    result = solve_relaxation(
        instance,
        weights=weights,
        objective=args.objective,
        time_limit=args.time_limit,
        allow_idle=args.idle,
    )
    shown = " + ".join(f"{w:g}*{k}" for k, w in result.weights.items() if w)
    print(
        f"routing relaxation of {instance.name}: minimise {shown} "
        f"(guided local search, {result.seconds:.1f} s; a heuristic optimum)"
    )
    print(f"scenario  {result.scenario.key}")
    print(
        "its relaxation  "
        + "  ".join(f"{k}={number(v)}" for k, v in result.objectives.as_dict().items())
    )
    print(
        "(a lower bound for this scenario only; the search is a heuristic, so this is no bound "
        f"on the instance: `matec bound {args.file}` gives certified ones)"
    )
    return 0


def _table_with_progress(instance, args: argparse.Namespace, idle: bool, count: int):
    """All rows, with a progress bar on a terminal when the enumeration is long."""
    import sys

    import pandas as pd
    from tqdm import tqdm

    from matec.relaxation.enumerate import iter_scenario_tables

    pieces = []
    quiet = count < 100_000 or not sys.stderr.isatty()
    with tqdm(total=count, unit="scenario", desc="relaxation", disable=quiet) as bar:
        for piece in iter_scenario_tables(
            instance, method=args.method, allow_idle=idle, cpsat_model=args.cpsat_model
        ):
            pieces.append(piece)
            bar.update(len(piece))
    return pd.concat(pieces, ignore_index=True)


def run(args: argparse.Namespace) -> int:
    """Enumerate, evaluate, print the front and write the table on request."""
    from matec.instance import load_instance
    from matec.pareto import distinct_count, front_table
    from matec.relaxation.workload import ENUMERATION_LIMIT, check_enumerable

    _check_mode_options(args)
    instance = load_instance(args.file)
    _check_outputs(args)
    if args.routing:
        return run_routing(args, instance)
    idle = instance.parameters.allow_idle_agvs if args.idle is None else args.idle
    if not idle and len(instance.tasks) < len(instance.agvs):
        raise MatecInputError("--idle", "fewer tasks than AGVs: use --idle")
    work = check_enumerable(
        instance,
        command="relax",
        capacity=args.capacity,
        allow_idle=idle,
        limit=ENUMERATION_LIMIT if args.limit is None else args.limit,
        instead=f"use `matec relax {args.file} --routing [--objective G1|--weights G1=1,G2=1]` "
        "to solve the relaxation with OR-Tools instead",
    )
    count = work.scenarios
    table = _table_with_progress(instance, args, idle, count)
    if args.capacity:
        from matec.relaxation.capacity import tighten_table

        with heartbeat(f"capacity bounds ({work.capacity_combinations:,} combinations)"):
            table = tighten_table(instance, table, "capacity")
    front = front_table(table)
    points = distinct_count(front[list(OBJECTIVE_NAMES)].to_numpy())
    idle_text = "allowed" if idle else "not allowed"
    bounds = "MDTSP + workstation capacity" if args.capacity else "MDTSP"
    print(
        f"{instance.name}: {len(table):,} scenarios ({args.method}, idle AGVs {idle_text}, "
        f"energy model {instance.parameters.energy_model}, {bounds} bounds)"
    )
    print(f"non-dominated relaxation points: {points} ({len(front)} scenarios)")
    if args.top:
        shown = front.head(args.top)
        print(shown.to_string(index=False, float_format=number))
        if len(front) > len(shown):
            print(f"... {len(front) - len(shown)} more (--top N)")
    if args.csv:
        table.to_csv(args.csv, index=False)
        print(f"wrote {args.csv} ({len(table):,} rows)")
    if args.parquet:
        table.to_parquet(args.parquet, index=False)
        print(f"wrote {args.parquet} ({len(table):,} rows)")
    return 0
