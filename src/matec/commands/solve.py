"""``matec solve``: the exact Pareto front of an instance by two-stage refinement."""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import TYPE_CHECKING

from matec.commands.arguments import (
    input_path,
    local_count,
    member_of,
    output_folder,
    output_path,
    positive_seconds,
    scenario_objective,
)
from matec.commands.progress import heartbeat
from matec.errors import ExitCode
from matec.vocabulary import AUTO_ENUMERATION_LIMIT, Method, Relaxation, ScenarioObjective

if TYPE_CHECKING:
    from matec.milp.formulation import SolverSettings
    from matec.refine.evaluation import Evaluation

# Per MILP solver call in `matec solve` / `matec validate`: generous on purpose. The reference
# case's hardest scenario takes 38 s (73 s with MDTSP deadlines) on a 2-core machine, more under
# load, so a 60 s limit could leave an exact front unproven.
EXACT_TIME_LIMIT = 300.0
#: the files ``matec solve`` writes into its output folder
SOLVE_WRITES = (
    "all_scenarios.csv",
    "front-*.json",
    "front.csv",
    "front.png",
    "points.csv",
    "summary.json",
    "results.sqlite*",
    ".matec-outputs.json",
)
#: bound-and-prune's default order of the candidates
DEFAULT_ORDER = "sum"


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec solve``."""
    parser = sub.add_parser(
        "solve",
        help="exact Pareto front: relaxation bounds + MILP per scenario",
        description="Enumerate every scenario with its relaxation lower bound, solve the full "
        "problem (MILP, fixed scenario) for the candidates the bounds cannot rule out, and report "
        "the non-dominated points (the paper's Algorithm 1, or bound-and-prune); or search "
        "partial assignments by branch-and-bound, without the table (bnb). Every finished "
        "solve is stored at once; running the same command again resumes.",
    )
    parser.add_argument("instance", type=input_path, help="instance JSON file")
    parser.add_argument(
        "--out",
        type=output_folder(*SOLVE_WRITES),
        metavar="DIR",
        help="output folder (default out/<instance name as a safe folder name>)",
    )
    run = parser.add_argument_group("method")
    run.add_argument(
        "--method",
        choices=list(Method),
        type=member_of(Method),
        default=Method.AUTO,
        help="algorithm1: the paper's two stages; prune: bound order with pruning by "
        "every true point found (same front, fewer solves); bnb: branch-and-bound "
        "over partial assignments, no table of all scenarios (same front, memory "
        "bounded by the open nodes); auto (default): algorithm1 up to "
        f"{AUTO_ENUMERATION_LIMIT:,} scenarios, bnb beyond",
    )
    run.add_argument(
        "--time-budget",
        type=positive_seconds,
        metavar="S",
        help="bnb only: stop after S seconds with the front found so far and the "
        "open nodes' certified lower bounds (summary.json: exact false, gap); running solves "
        "are stopped, except with --workers 0, where the one running finishes first",
    )
    run.add_argument(
        "--order",
        choices=("sum", "lex"),
        default=DEFAULT_ORDER,
        help="prune only: bound order, sum of normalised bounds (default) or lexicographic",
    )
    run.add_argument(
        "--relaxation",
        choices=list(Relaxation),
        type=member_of(Relaxation),
        default="auto",
        help="lower bounds: mdtsp (the paper's collision-free relaxation), capacity "
        "(plus one AGV at a time per workstation: tighter, never lower) or auto "
        "(capacity where affordable; default)",
    )
    run.add_argument(
        "--objective",
        choices=list(ScenarioObjective),
        type=member_of(ScenarioObjective),
        default=ScenarioObjective.FRONT,
        help="front (default): each scenario's own non-dominated set (epsilon-constraint), "
        "so the result is the exact front of the whole problem; lex: each scenario's "
        "lexicographic optimum (G1, G3, G2, G4), the non-dominated set of those",
    )
    run.add_argument(
        "--per-scenario-front",
        action="store_true",
        help="the same as --objective front (the default)",
    )
    run.add_argument(
        "--time-limit",
        type=positive_seconds,
        metavar="S",
        default=EXACT_TIME_LIMIT,
        help="time limit per MILP solver call in seconds (default "
        f"{EXACT_TIME_LIMIT:g}: enough to prove the reference case's hardest "
        "scenario on a 2-core machine); a solve that hits it is reported unproven",
    )
    where = parser.add_argument_group("execution")
    where.add_argument(
        "--workers",
        type=local_count(0),
        default=os.cpu_count() or 1,
        metavar="N",
        help="local worker processes (default: number of CPUs; 0 = in this process)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="Dask distributed scheduler address, e.g. tcp://host:8786 (needs the "
        "'distributed' extra); overrides --workers",
    )
    where.add_argument(
        "--store",
        type=output_path,
        metavar="PATH",
        help="results store (default DIR/results.sqlite)",
    )
    where.add_argument(
        "--fresh",
        action="store_true",
        help="ignore stored results and solve everything again (new results are still stored)",
    )
    where.add_argument("--no-picture", action="store_true", help="skip front.png")
    parser.set_defaults(func=run_solve)


def instead_of_exact(path: str) -> str:
    """What to run when an instance is too big for the exact front."""
    return (
        f"for valid schedules run `matec plan {path}`, for an approximate front "
        f"`matec heuristic {path} --seed 1`"
    )


def _settings(time_limit: float | None) -> SolverSettings:
    """The MILP's default settings, with the time limit per solver call if given."""
    from matec.milp.formulation import SolverSettings

    return SolverSettings() if time_limit is None else SolverSettings(time_limit=time_limit)


def check_method_options(args: argparse.Namespace, method: Method) -> None:
    """An option of another method is refused, naming it, before any work or folder: a
    ``--time-budget`` outside bnb used to be refused only after the output folder was made, and
    ``--order`` outside prune was silently ignored (Algorithm 1 and bnb have no bound order)."""
    from matec.errors import MatecInputError

    if args.time_budget is not None and method != Method.BNB:
        raise MatecInputError(
            "--time-budget", f"needs --method bnb, got {args.time_budget:g} s with method {method}"
        )
    if args.order != DEFAULT_ORDER and method != Method.PRUNE:
        raise MatecInputError(
            "--order", f"is the bound order of --method prune; method {method} has none"
        )


def run_solve(args: argparse.Namespace) -> int:
    """Run the refinement, print the front and the counts, write the files."""
    from matec.outputs import check_file, check_folder, default_folder, make_folder

    if args.out:
        check_folder(args.out, "--out")  # refused before the imports, the instance and the sizes
    from tqdm import tqdm

    from matec.display import big_count, file_names
    from matec.instance import load_instance
    from matec.refine.algorithm import bound_table, resolve_method, solve_front
    from matec.refine.execute import ExecutorSpec
    from matec.refine.report import format_report, write_outputs
    from matec.refine.store import open_store
    from matec.relaxation.enumerate import count_for
    from matec.relaxation.workload import check_enumerable

    scenario_objective(args)  # a contradiction is refused before any work
    instance = load_instance(args.instance)
    method = resolve_method(instance, args.method)
    check_method_options(args, method)  # before the size check and any folder
    if method != Method.BNB or args.time_budget is None:  # only a time budget bounds bnb's work
        check_enumerable(
            instance,
            command="solve",
            capacity=method != Method.BNB and args.relaxation == "capacity",
            instead=f"run `matec solve {args.instance} --method bnb --time-budget "
            f"600` for the front found in 10 minutes with a certified gap; "
            + instead_of_exact(args.instance),
        )
    store_given = check_file(args.store, "--store") if args.store else None  # before any folder
    out = make_folder(args.out or default_folder(instance.name), "--out", SOLVE_WRITES)
    store_path = store_given or out / "results.sqlite"
    settings = _settings(args.time_limit)
    mode = scenario_objective(args)
    spec = ExecutorSpec(workers=args.workers, scheduler=args.scheduler)
    started = time.perf_counter()
    store = open_store(store_path, fresh=args.fresh)  # a bad store is reported before any work
    bounds = None
    if method == Method.BNB:
        print(
            f"{instance.name}: {big_count(count_for(instance))} scenarios, branch-and-bound over "
            f"assignments ({args.relaxation} bounds at the leaves); per-scenario {mode}, "
            f"{spec.describe()}",
            flush=True,
        )
    else:
        with heartbeat(f"lower bounds of {count_for(instance):,} scenarios"):
            bounds = bound_table(instance, args.relaxation)
        print(
            f"{instance.name}: {len(bounds)} scenarios with {bounds.attrs['relaxation']} lower "
            f"bounds; method {method}, "
            f"per-scenario {mode}, {spec.describe()}",
            flush=True,
        )
    bars: list[tqdm] = []  # created when the solves start (not before a setup error)

    def bar() -> tqdm:
        if not bars:
            bars.append(
                tqdm(total=0, unit="solve", desc="MILP solves", file=sys.stderr, dynamic_ncols=True)
            )
        return bars[0]

    def on_total(total: int) -> None:
        bar().total = total
        bar().refresh()

    def on_result(evaluation: Evaluation) -> None:
        bar().update(1)
        bar().set_postfix_str(f"{evaluation.status}{' (stored)' if evaluation.from_store else ''}")

    def close_bar() -> None:
        for b in bars:
            b.close()

    with store:
        try:
            result = solve_front(
                instance,
                method=method,
                order=args.order,
                mode=mode,
                settings=settings,
                workers=args.workers,
                scheduler=args.scheduler,
                store=store,
                fresh=args.fresh,
                bounds=bounds,
                on_result=on_result,
                on_total=on_total,
                relaxation=args.relaxation,
                time_budget=args.time_budget,
                on_progress=lambda stats: tqdm.write(stats.line(), file=sys.stderr),
            )
        except KeyboardInterrupt:
            close_bar()
            stored = store.count(instance.content_hash)
            print(
                f"\ninterrupted: {stored} solve(s) of {instance.name} are stored in "
                f"{store_path}; run the same command again to resume",
                file=sys.stderr,
            )
            return ExitCode.INTERRUPTED
        finally:
            close_bar()
    result.wall = time.perf_counter() - started
    try:
        files = write_outputs(
            result,
            out,
            picture=not args.no_picture,
            extra={
                "instance": instance.name,
                "instance_hash": instance.content_hash,
                "executor": spec.describe(),
                "settings": settings.as_dict(),
                "store": str(store_path),
            },
        )
    except KeyboardInterrupt:  # every solve is done: the store holds them all
        print(
            f"\ninterrupted while writing the outputs: every solve of {instance.name} is stored "
            f"in {store_path}; run the same command again to write them",
            file=sys.stderr,
        )
        return ExitCode.INTERRUPTED
    paper_like = (len(instance.tasks), len(instance.agvs)) == (5, 3)
    print(format_report(result, paper_reference=paper_like))
    print(f"wrote {len(files)} files to {out}/: {file_names(files)}")
    if not result.exact:
        why = (
            "the time budget stopped the search"
            if not result.complete
            else f"{len(result.unresolved)} solve(s) ended without proof (raise --time-limit)"
        )
        print(f"front not proven exact: {why}; exit code {int(ExitCode.UNPROVEN)}")
        return ExitCode.UNPROVEN
    return ExitCode.OK
