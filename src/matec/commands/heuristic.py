"""``matec heuristic``: NSGA-II or ALNS task assignment (hybrid, improved or benchmark)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from matec.assign.evaluator_kinds import (
    DEFAULT_EVALUATOR,
    MILP_EVALUATOR_MAX_TASKS,
    EvaluatorKind,
)
from matec.assign.variants import DEFAULT_VARIANT, Variant
from matec.commands.arguments import (
    budget,
    input_path,
    member_of,
    nonnegative_int,
    output_folder,
    positive_seconds,
)
from matec.display import number
from matec.errors import ExitCode

if TYPE_CHECKING:
    from matec.assign import Budget
    from matec.assign.front import HeuristicResult

ALGORITHMS = ("nsga2", "alns")
#: Per MILP solver call of ``--evaluator milp`` (the planner's schedule is kept when it runs out).
MILP_EVALUATOR_TIME_LIMIT = 10.0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec heuristic``."""
    parser = sub.add_parser(
        "heuristic",
        help="task assignment by NSGA-II or ALNS: an approximate Pareto front",
        description="Search task assignments with the paper's NSGA-II or ALNS and print the "
        "non-dominated points found (G1..G4). Runs are reproducible for a seed and an "
        "evaluation budget (e.g. 500evals); a time budget (60s) is not.",
    )
    parser.add_argument("instance", type=input_path, help="instance JSON file")
    search = parser.add_argument_group("search")
    search.add_argument(
        "--algorithm",
        choices=ALGORITHMS,
        default="nsga2",
        help="NSGA-II (Algorithm 5) or ALNS (Algorithm 6) (default nsga2)",
    )
    search.add_argument(
        "--variant",
        choices=list(Variant),
        type=member_of(Variant),
        default=DEFAULT_VARIANT,
        help="hybrid (ours) = relaxation seeds + guided operators + relaxation "
        "repairs; improved / benchmark (the paper's) = guided / random operators "
        f"from random starts (default {DEFAULT_VARIANT})",
    )
    search.add_argument(
        "--evaluator",
        choices=list(EvaluatorKind),
        type=member_of(EvaluatorKind),
        default=DEFAULT_EVALUATOR,
        help="how a scenario is scored: planner (A* + energy rule: a validated "
        "schedule per scenario; default), relaxation (lower bounds only, no "
        "schedules, shown as LB_G1..) or milp (the fixed-scenario MILP, up to "
        f"{MILP_EVALUATOR_MAX_TASKS} tasks; the planner's schedule is kept when "
        "a time limit is hit)",
    )
    search.add_argument(
        "--milp-time-limit",
        type=positive_seconds,
        default=MILP_EVALUATOR_TIME_LIMIT,
        metavar="S",
        help="seconds per solver call of --evaluator milp and of the hybrid's exact polish "
        f"(default {MILP_EVALUATOR_TIME_LIMIT:g})",
    )
    search.add_argument(
        "--no-polish",
        action="store_true",
        help="hybrid: skip the exact polish (on instances of at most "
        f"{MILP_EVALUATOR_MAX_TASKS} tasks the last 10 %% of the budget goes to MILP solves of "
        "the scenarios found, each one evaluation)",
    )
    search.add_argument(
        "--budget",
        type=budget,
        default="500evals",
        help="500evals (reproducible) or 60s / 2m (wall time) (default 500evals)",
    )
    search.add_argument("--seed", type=nonnegative_int, required=True, help="random seed")
    output = parser.add_argument_group("output")
    output.add_argument(
        "--out",
        type=output_folder("front.csv", "run.json", "front-*.json", ".matec-outputs.json"),
        metavar="DIR",
        help="write front.csv, run.json and one schedule JSON per front point "
        "(front-1.json, ...; none with --evaluator relaxation: bounds only)",
    )
    output.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def check_milp_work(
    instance,
    path: str,
    evaluations: int | None,  # noqa: ANN001
    time_limit: float,
) -> str:
    """Refuse ``--evaluator milp`` beyond :data:`MILP_EVALUATOR_MAX_TASKS` tasks; else the
    worst-case time of the run as a sentence."""
    from matec.errors import MatecInputError
    from matec.relaxation.enumerate import count_for

    n = len(instance.tasks)
    if n > MILP_EVALUATOR_MAX_TASKS:
        raise MatecInputError(
            "--evaluator",
            f"milp solves one MILP per evaluation, minutes each with {n} tasks "
            f"(at most {MILP_EVALUATOR_MAX_TASKS} supported); use --evaluator planner (the "
            f"default: validated schedules), then `matec milp {path} --scenario KEY` "
            "on the scenarios of interest",
        )
    if evaluations is None:
        return f"each MILP evaluation takes up to 4 x {number(time_limit)} s"
    evaluations = min(evaluations, count_for(instance))  # one solve per distinct scenario
    worst = evaluations * 4 * time_limit
    shown = (
        f"{worst:.0f} s"
        if worst < 120
        else f"{worst / 60:.0f} min"
        if worst < 7200
        else f"{worst / 3600:.1f} h"
    )
    return f"worst case {evaluations} evaluations x 4 levels x {number(time_limit)} s = {shown}"


def check_milp_options(args: argparse.Namespace) -> None:
    """``--no-polish`` and ``--milp-time-limit`` given to a run without an exact polish and
    without ``--evaluator milp`` are a usage error naming the option (they were ignored)."""
    from matec.errors import MatecUsageError

    polish_possible = args.variant == Variant.HYBRID and args.evaluator == EvaluatorKind.PLANNER
    if args.no_polish and not polish_possible:
        raise MatecUsageError(
            "--no-polish: only --variant hybrid with --evaluator planner polishes, not "
            f"--variant {args.variant} with --evaluator {args.evaluator}"
        )
    solves_milps = args.evaluator == EvaluatorKind.MILP or (polish_possible and not args.no_polish)
    if args.milp_time_limit != MILP_EVALUATOR_TIME_LIMIT and not solves_milps:
        raise MatecUsageError(
            "--milp-time-limit: this run solves no MILP (it applies to --evaluator milp and to "
            "the exact polish of --variant hybrid with --evaluator planner)"
        )


def empty_front_reason(result: HeuristicResult, budget: Budget) -> str:
    """Why a run ended without a single front point, naming the option to change."""
    if result.evaluations == 0:
        return f"--budget: no evaluation within the budget {budget}; raise it"
    return "--evaluator: no scenario could be planned (every evaluation failed)"


def run(args: argparse.Namespace) -> int:
    """Run the search, print the front table and write the files."""
    import sys

    from matec.assign import Budget, make_evaluator, run_alns, run_nsga2
    from matec.assign.front import HeuristicResult, SearchInterrupted
    from matec.assign.polish import PolishSettings
    from matec.instance import load_instance
    from matec.outputs import make_folder

    check_milp_options(args)
    instance = load_instance(args.instance)
    if args.out:  # created now: an unusable folder is reported before the search
        make_folder(args.out, "--out")
    budget = Budget.parse(args.budget)
    options = {}
    if args.evaluator == EvaluatorKind.MILP:
        from matec.milp.formulation import SolverSettings

        evaluations = int(budget.amount) if budget.kind == "evals" else None
        work = check_milp_work(instance, args.instance, evaluations, args.milp_time_limit)
        print(f"matec: --evaluator milp: {work}", file=sys.stderr)
        options["settings"] = SolverSettings(time_limit=args.milp_time_limit)
    evaluator = make_evaluator(args.evaluator, instance, **options)
    polish = PolishSettings(enabled=not args.no_polish, time_limit=args.milp_time_limit)
    if polish.applies(instance, evaluator, args.variant):
        from matec.relaxation.enumerate import count_for

        work = polish.work(budget, count_for(instance))
        print(f"matec: exact polish: {work} (--no-polish to skip)", file=sys.stderr)
    algorithm = run_nsga2 if args.algorithm == "nsga2" else run_alns
    try:
        result = algorithm(
            instance,
            evaluator,
            budget,
            seed=args.seed,
            variant=args.variant,
            polish=polish,
            quiet=args.quiet,
        )
    except SearchInterrupted as stop:  # the front found so far is reported and written
        result = HeuristicResult(
            instance.name,
            args.algorithm,
            str(args.variant),
            evaluator.name,
            args.seed,
            str(budget),
            stop.front,
            stop.evaluations,
            evaluator.distinct,
            stop.seconds,
            {"interrupted": True},
        )
    print(result.summary())
    table = result.table()
    empty = empty_front_reason(result, budget) if not len(table) else None
    print(table.to_string(index=False, float_format=number) if empty is None else empty)
    if args.out:
        written = result.write(args.out)
        print(f"wrote {len(written)} file(s) to {args.out}")
    if result.stats.get("interrupted"):
        print(
            f"matec: interrupted after {result.evaluations} evaluations of the budget "
            f"{budget}: the front above is the one found so far"
            + (f", written to {args.out}" if args.out else ""),
            file=sys.stderr,
        )
        return ExitCode.INTERRUPTED
    if empty is not None:  # no point is no answer: said on stderr, and not exit 0
        print(f"matec: {empty}", file=sys.stderr)
        return ExitCode.INVALID
    return 0
