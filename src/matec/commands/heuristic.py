"""``matec heuristic``: NSGA-II or ALNS task assignment (hybrid, improved or benchmark)."""

from __future__ import annotations

import argparse

from matec.assign.variants import DEFAULT_VARIANT, Variant
from matec.commands.arguments import nonnegative_int

ALGORITHMS = ("nsga2", "alns")
EVALUATORS = ("relaxation", "planner", "milp")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec heuristic``."""
    parser = sub.add_parser(
        "heuristic", help="task assignment by NSGA-II or ALNS: an approximate Pareto front",
        description="Search task assignments with the paper's NSGA-II or ALNS and print the "
        "non-dominated points found (G1..G4). Runs are reproducible for a seed and an "
        "evaluation budget (e.g. 500evals); a time budget (60s) is not.")
    parser.add_argument("instance", help="instance JSON file")
    search = parser.add_argument_group("search")
    search.add_argument("--algorithm", choices=ALGORITHMS, default="nsga2",
                        help="NSGA-II (Algorithm 5) or ALNS (Algorithm 6) (default nsga2)")
    search.add_argument("--variant", choices=list(Variant), type=Variant,
                        default=DEFAULT_VARIANT,
                        help="hybrid (ours) = relaxation seeds + guided operators + relaxation "
                        "repairs; improved / benchmark (the paper's) = guided / random operators "
                        f"from random starts (default {DEFAULT_VARIANT})")
    search.add_argument("--evaluator", choices=EVALUATORS, default="relaxation",
                        help="how a scenario is scored: relaxation lower bound (fast), planner "
                        "(A* + energy rule, schedules) or milp (exact, tiny instances) "
                        "(default relaxation)")
    search.add_argument("--budget", default="500evals",
                        help="500evals (reproducible) or 60s / 2m (wall time) (default 500evals)")
    search.add_argument("--seed", type=nonnegative_int, required=True, help="random seed")
    output = parser.add_argument_group("output")
    output.add_argument("--out", metavar="DIR",
                        help="write front.csv, run.json and one schedule JSON per front point")
    output.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the search, print the front table and write the files."""
    from matec.assign import Budget, make_evaluator, run_alns, run_nsga2
    from matec.instance import load_instance
    from matec.outputs import make_folder

    instance = load_instance(args.instance)
    if args.out:
        make_folder(args.out, "--out")
    budget = Budget.parse(args.budget)
    evaluator = make_evaluator(args.evaluator, instance)
    algorithm = run_nsga2 if args.algorithm == "nsga2" else run_alns
    result = algorithm(instance, evaluator, budget, seed=args.seed, variant=args.variant,
                       quiet=args.quiet)
    print(result.summary())
    table = result.table()
    print(table.to_string(index=False) if len(table) else "no feasible scenario found")
    if args.out:
        written = result.write(args.out)
        print(f"wrote {len(written)} file(s) to {args.out}")
    return 0
