"""``matec validate INSTANCE``: heuristic fronts (NSGA-II, ALNS) against the exact front."""

from __future__ import annotations

import argparse
from pathlib import Path

from matec.assign import ALGORITHMS
from matec.assign.variants import VALIDATED_VARIANTS, Variant
from matec.commands.arguments import (
    budget,
    choice_list,
    input_path,
    local_count,
    member_of,
    nonnegative_int,
    output_folder,
    output_path,
    positive_seconds,
    scenario_objective,
)
from matec.commands.solve import EXACT_TIME_LIMIT, instead_of_exact
from matec.errors import ExitCode, MatecInputError
from matec.vocabulary import EXACT_SCENARIO_LIMIT, Reference, ScenarioObjective

#: seconds for the bound set's routing relaxation by default (``--bound-time-limit``)
BOUND_TIME_LIMIT = 40.0
#: the files ``matec validate`` may write into its output folder
VALIDATE_WRITES = (
    "validation.csv",
    "route_gaps.csv",
    "fronts.csv",
    "fronts.png",
    "certified_gaps.csv",
    "bounds.json",
    "bounds.csv",
    "results.sqlite*",
    ".matec-outputs.json",
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec validate``."""
    parser = sub.add_parser(
        "validate",
        help="compare heuristic fronts with the exact front (HV, CSS, route gaps)",
        description="Compute (or load from the results store of `matec solve`) the exact front "
        "of a small instance, run the chosen task-assignment heuristics, and report for each: "
        "hypervolume and its ratio to the exact front's, the coverages C(H,E) and C(E,H), how many "
        "exact points it found, and how far the planner's routes are from the MILP optimum on the "
        "heuristic's own scenarios. Writes validation.csv, route_gaps.csv, fronts.csv and "
        "fronts.png.",
    )
    parser.add_argument(
        "instance",
        type=input_path,
        help="instance JSON file (any size: beyond the exact front, "
        "the fronts are compared with the certified lower bounds of matec bound)",
    )
    parser.add_argument(
        "--against",
        choices=list(Reference),
        type=member_of(Reference),
        default=Reference.AUTO,
        help="exact: the exact front; bounds: the lower-bound set (certified "
        "gaps, docs/bounds.md); auto (default): the exact front up to "
        f"{EXACT_SCENARIO_LIMIT:,} scenarios, else the bounds",
    )
    parser.add_argument(
        "--bound-time-limit",
        type=positive_seconds,
        default=BOUND_TIME_LIMIT,
        metavar="S",
        help="against the bound set only: seconds for its routing relaxation (default "
        f"{BOUND_TIME_LIMIT:g})",
    )
    heur = parser.add_argument_group("heuristics")
    heur.add_argument(
        "--algorithm",
        type=choice_list(ALGORITHMS),
        default="nsga2,alns",
        metavar="LIST",
        help="comma-separated: nsga2, alns (default both)",
    )
    heur.add_argument(
        "--variant",
        type=choice_list(tuple(Variant)),
        default=",".join(VALIDATED_VARIANTS),
        metavar="LIST",
        help="comma-separated: hybrid (ours, the default of matec heuristic), improved, "
        f"benchmark (the paper's); default {','.join(VALIDATED_VARIANTS)}",
    )
    heur.add_argument(
        "--budget",
        type=budget,
        default="300evals",
        help="per run: 500evals (reproducible) or 30s (wall time); default 300evals",
    )
    heur.add_argument(
        "--seed", type=nonnegative_int, default=1, help="random seed of every run (default 1)"
    )
    heur.add_argument(
        "--rule",
        choices=("energy", "arrival"),
        default="energy",
        help="planner priority rule (default energy)",
    )
    exact = parser.add_argument_group("exact front")
    exact.add_argument(
        "--objective",
        choices=list(ScenarioObjective),
        type=member_of(ScenarioObjective),
        default=ScenarioObjective.FRONT,
        help="front (default): the exact front of the whole problem (each scenario's own "
        "non-dominated set); lex: the non-dominated set of the scenarios' lexicographic optima",
    )
    exact.add_argument(
        "--per-scenario-front",
        action="store_true",
        help="the same as --objective front (the default)",
    )
    exact.add_argument(
        "--time-limit",
        type=positive_seconds,
        metavar="S",
        default=EXACT_TIME_LIMIT,
        help=f"time limit per MILP solver call (default {EXACT_TIME_LIMIT:g}, as for matec solve)",
    )
    exact.add_argument(
        "--workers",
        type=local_count(0),
        default=0,
        metavar="N",
        help="worker processes for the MILP solves (default 0: in this process)",
    )
    exact.add_argument(
        "--store",
        type=output_path,
        metavar="PATH",
        help="results store (default: DIR/results.sqlite with --out DIR, else "
        "out/<instance name>/results.sqlite, the one `matec solve` writes)",
    )
    exact.add_argument(
        "--fresh",
        action="store_true",
        help="ignore stored solves and solve again (e.g. after a time limit was "
        "hit); new results are still stored",
    )
    parser.add_argument(
        "--out",
        type=output_folder(*VALIDATE_WRITES),
        metavar="DIR",
        help="output folder (default out/<instance name>/validate)",
    )
    parser.add_argument("--no-picture", action="store_true", help="skip fronts.png")
    parser.set_defaults(func=run)


def default_store(args: argparse.Namespace, home: Path, out: Path) -> Path:
    """The results store when ``--store`` is not given: inside the folder the user chose with
    ``--out`` (nothing is written outside it), else the one ``matec solve`` writes by default."""
    from matec.outputs import make_folder

    if args.out:
        return out / "results.sqlite"
    return make_folder(home, "--store", ("results.sqlite*",)) / "results.sqlite"


def run(args: argparse.Namespace) -> int:
    """Run the validation, print the table, write the files."""
    from matec.display import big_count
    from matec.instance import load_instance
    from matec.milp.formulation import SolverSettings
    from matec.outputs import check_file, default_folder, make_folder
    from matec.refine.store import open_store
    from matec.relaxation.enumerate import count_for
    from matec.relaxation.workload import check_enumerable
    from matec.validate import exact_front_affordable, validate_heuristics

    scenario_objective(args)  # a contradiction is refused before any work
    instance = load_instance(args.instance)
    against = Reference(args.against)
    reason = "--against bounds"
    if against == Reference.AUTO:
        against = Reference.EXACT if exact_front_affordable(instance) else Reference.BOUNDS
        reason = (
            f"{big_count(count_for(instance))} scenarios, too many for the exact front "
            f"(at most {EXACT_SCENARIO_LIMIT:,} with --against auto)"
        )
    if against == Reference.BOUNDS:
        return run_against_bounds(args, instance, reason)
    if args.bound_time_limit != BOUND_TIME_LIMIT:  # no bound set is computed: it was ignored
        raise MatecInputError(
            "--bound-time-limit",
            "applies to the bound set, and this run validates against the exact front "
            "(--against exact, or auto within the enumeration limit); its time limit is "
            "--time-limit",
        )
    check_enumerable(
        instance,
        command="validate",
        instead=f"run `matec validate "
        f"{args.instance} --against bounds` (certified gaps), or "
        + instead_of_exact(args.instance),
    )
    settings = (
        SolverSettings() if args.time_limit is None else SolverSettings(time_limit=args.time_limit)
    )
    home = default_folder(instance.name)
    store_given = check_file(args.store, "--store") if args.store else None  # before any folder
    out = make_folder(args.out or home / "validate", "--out", VALIDATE_WRITES)
    store_path = store_given or default_store(args, home, out)
    with open_store(store_path, fresh=args.fresh) as store:
        result = validate_heuristics(
            instance,
            algorithms=args.algorithm,
            variants=args.variant,
            budget=args.budget,
            seed=args.seed,
            rule=args.rule,
            mode=scenario_objective(args),
            settings=settings,
            store=store,
            workers=args.workers,
            quiet=False,
            fresh=args.fresh,
        )
    print(result.summary())
    files = result.write(out, picture=not args.no_picture)
    print(f"wrote {', '.join(p.name for p in files)} to {out}/ (store: {store_path})")
    if not result.exact.proven:  # the comparison stands, its reference is not proven
        print(
            f"exit code {int(ExitCode.UNPROVEN)}: the exact front is not proven (raise "
            "--time-limit and run with --fresh)"
        )
        return ExitCode.UNPROVEN
    return ExitCode.OK


def refuse_exact_front_options(args: argparse.Namespace) -> None:
    """Against the bound set no exact front is solved: an option of the "exact front" group
    given with a value of its own would be ignored, so it is refused, naming the option."""
    given = {
        "--objective": args.objective != ScenarioObjective.FRONT,
        "--per-scenario-front": args.per_scenario_front,
        "--time-limit": args.time_limit != EXACT_TIME_LIMIT,
        "--workers": args.workers != 0,
        "--store": args.store is not None,
        "--fresh": args.fresh,
    }
    for option, set_by_user in given.items():
        if set_by_user:
            raise MatecInputError(
                option,
                "applies to the exact front, and this run validates against the bound set "
                "(--against bounds, or auto beyond the enumeration limit); its time limit is "
                "--bound-time-limit",
            )


def run_against_bounds(args: argparse.Namespace, instance, reason: str) -> int:  # noqa: ANN001
    """Heuristic fronts against the lower-bound set: certified gaps and the plot; ``reason``:
    why the bound set is the reference."""
    from matec.outputs import default_folder, make_folder
    from matec.validate import validate_against_bounds

    refuse_exact_front_options(args)
    folder = args.out or default_folder(instance.name, "validate")
    out = make_folder(folder, "--out", VALIDATE_WRITES)
    result = validate_against_bounds(
        instance,
        algorithms=args.algorithm,
        variants=args.variant,
        budget=args.budget,
        seed=args.seed,
        rule=args.rule,
        bound_time_limit=args.bound_time_limit,
        quiet=False,
        reason=reason,
    )
    print(result.summary())
    files = result.write(out, picture=not args.no_picture)
    print(f"wrote {', '.join(p.name for p in files)} to {out}/")
    return 0
