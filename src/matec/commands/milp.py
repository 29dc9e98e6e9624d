"""``matec milp``: solve one scenario exactly with the MATEC MILP (staged or paper formulation)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TextIO

from matec.commands.arguments import (
    fraction,
    input_path,
    local_count,
    member_of,
    nonempty_text,
    objective_list,
    output_path,
    positive_int,
    positive_seconds,
    weights,
)
from matec.commands.progress import heartbeat
from matec.display import number
from matec.errors import ExitCode, MatecInputError
from matec.milp.formulation import SOLVERS, MilpResult
from matec.objectives import OBJECTIVE_NAMES
from matec.search.joint import DEFAULT_MAX_STATES
from matec.vocabulary import Relaxation

OBJECTIVE_CHOICES = ("lex", "weighted", "front", "G1", "G2", "G3", "G4")
#: seconds per solver call by default (``--time-limit``)
MILP_TIME_LIMIT = 60.0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec milp``."""
    parser = sub.add_parser(
        "milp",
        help="solve one scenario exactly (MILP, HiGHS)",
        description="Solve one fixed scenario with the MATEC MILP: prints the status, the "
        "certificate, G1..G4 and solve statistics, and writes the schedule.",
    )
    parser.add_argument("instance", type=input_path, help="instance JSON file")
    parser.add_argument(
        "--scenario",
        required=True,
        type=nonempty_text,
        metavar="KEY",
        help='task lists per AGV, e.g. "A1:K2,K5|A2:K1|A3:K3,K4"',
    )
    parser.add_argument(
        "--formulation",
        choices=("staged", "paper"),
        default="staged",
        help="MILP formulation (default staged)",
    )
    parser.add_argument(
        "--objective",
        choices=OBJECTIVE_CHOICES,
        default="lex",
        help="lex (G1, G3, G2, G4; default), weighted (needs --weights), front "
        "(exact non-dominated set, see --front-objectives) or one objective",
    )
    parser.add_argument(
        "--weights", type=weights, metavar="G1=W,...", help="weights for --objective weighted"
    )
    parser.add_argument(
        "--front-objectives",
        type=objective_list,
        metavar="G1,G3",
        help="objectives of --objective front (default all four)",
    )
    parser.add_argument(
        "--solver",
        choices=SOLVERS,
        default="highs",
        help="MILP solver (default highs), or search: no MILP, the exact joint-state search "
        "(small scenarios; lex or one objective; see --max-states)",
    )
    parser.add_argument(
        "--max-states",
        type=positive_int,
        default=DEFAULT_MAX_STATES,
        metavar="N",
        help=f"--solver search refuses scenarios whose joint space may exceed N states "
        f"(default {DEFAULT_MAX_STATES:,})",
    )
    parser.add_argument(
        "--time-limit",
        type=positive_seconds,
        default=MILP_TIME_LIMIT,
        metavar="S",
        help=f"seconds per solver call (default {MILP_TIME_LIMIT:g})",
    )
    parser.add_argument(
        "--mip-gap", type=fraction, default=0.0, help="relative MIP gap (default 0)"
    )
    parser.add_argument(
        "--threads", type=local_count(1), default=1, help="solver threads (default 1)"
    )
    parser.add_argument(
        "--presolve",
        choices=("off", "on", "choose"),
        default="off",
        help="HiGHS presolve (default off: measured faster on these models)",
    )
    parser.add_argument(
        "--backend",
        choices=("direct", "pyomo"),
        default="direct",
        help="direct highspy arrays (default) or Pyomo's persistent HiGHS interface",
    )
    parser.add_argument(
        "--relaxation",
        choices=list(Relaxation),
        type=member_of(Relaxation),
        default="auto",
        help="lower bounds behind the horizon argument: capacity (MDTSP plus workstation "
        "capacity: shorter deadlines), mdtsp, or auto (capacity where affordable; default)",
    )
    parser.add_argument(
        "--milp-only",
        action="store_true",
        help="the MILP alone: never close a stalled MILP by the joint-state search's proof (by "
        "default, on scenarios small enough for the search, a level not proven within 10 s is), "
        "nor a large G1 level by conflict-based search first",
    )
    parser.add_argument(
        "--log", type=output_path, metavar="PATH", help="write the solver log to this file"
    )
    parser.add_argument(
        "--out",
        type=output_path,
        metavar="SCHEDULE.json",
        help="write the schedule here (front: one file per point, suffixed -1, -2, ...; files "
        "of an earlier front with more points are named in a note, never removed)",
    )
    parser.add_argument(
        "--lp", type=output_path, metavar="PATH", help="export the model (.lp or .mps) and continue"
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.set_defaults(func=run)


def _check_outputs(args: argparse.Namespace) -> None:
    """Every file this run would write can be written (checked before the solve starts)."""
    from matec.outputs import check_file

    if args.out and args.objective == "front":  # the points go to OUT-1.json, OUT-2.json, ...
        check_file(front_point_path(args.out, 1), "--out")
        if is_front_point_file(args.instance, args.out):
            raise MatecInputError(
                "--out",
                f"the front's files {front_point_path(args.out, 1).name}, ... would overwrite "
                f"the input instance {args.instance!r}; choose another file name",
            )
    elif args.out:
        check_file(args.out, "--out")
    if args.lp:
        check_file(args.lp, "--lp", suffixes=(".lp", ".mps"))
    if args.log:
        check_file(args.log, "--log")


def _check_objective_options(args: argparse.Namespace) -> None:
    """Options of one objective given with another are a usage error (they used to be
    ignored: ``--weights`` with the default lex objective solved lex)."""
    from matec.errors import MatecUsageError

    if args.weights is not None and args.objective != "weighted":
        raise MatecUsageError(f"--weights needs --objective weighted, not {args.objective}")
    if args.front_objectives is not None and args.objective != "front":
        raise MatecUsageError(f"--front-objectives needs --objective front, not {args.objective}")
    _check_solver_options(args)


def _check_solver_options(args: argparse.Namespace) -> None:
    """An option of other solvers is a usage error (it was ignored): the joint-state search
    takes none of the MILP's options, the MILP solvers not ``--max-states``, and CP-SAT and
    SCIP (which read the model's MPS export) none of HiGHS' own."""
    from matec.errors import MatecUsageError

    highs_only = ("highs",)
    milps = ("highs", "cpsat", "scip")
    given = (
        ("--max-states", args.max_states != DEFAULT_MAX_STATES, ("search",)),
        ("--presolve", args.presolve != "off", highs_only),
        ("--backend", args.backend != "direct", highs_only),
        ("--log", args.log is not None, highs_only),
        ("--formulation", args.formulation != "staged", milps),
        ("--time-limit", args.time_limit != MILP_TIME_LIMIT, milps),
        ("--mip-gap", args.mip_gap != 0.0, milps),
        ("--threads", args.threads != 1, milps),
        ("--relaxation", args.relaxation != Relaxation.AUTO, milps),
        ("--milp-only", args.milp_only, milps),
    )
    for option, set_by_user, solvers in given:
        if set_by_user and args.solver not in solvers:
            raise MatecUsageError(
                f"{option} applies to --solver {' or '.join(solvers)}, not {args.solver}"
            )
    if args.solver == "search" and args.objective in ("weighted", "front"):
        raise MatecUsageError(  # front was refused only after the --lp export
            f"--objective {args.objective} needs a MILP solver; --solver search minimises lex "
            "or one objective"
        )


def front_point_path(out: str, point: int) -> Path:
    """The schedule file of front point ``point`` for ``--out out``: ``sched.json`` ->
    ``sched-1.json`` in the same folder (the number never goes into a folder name)."""
    path = Path(out)
    return path.with_name(f"{path.stem}-{point}{path.suffix}")


def stale_point_files(out: str, points: int, written: set[int]) -> list[Path]:
    """Files of :func:`front_point_path` that exist but this run did not write: a point
    without a schedule, or the points beyond this front's ``points`` left by an earlier run
    with more (they are named, never removed)."""
    stale = [front_point_path(out, i) for i in range(1, points + 1) if i not in written]
    stale = [p for p in stale if p.exists()]
    beyond = points + 1
    while front_point_path(out, beyond).exists():
        stale.append(front_point_path(out, beyond))
        beyond += 1
    return stale


def is_front_point_file(path: str, out: str) -> bool:
    """True when ``path`` is one of the files :func:`front_point_path` makes of ``out``."""
    from matec.commands.arguments import same_file

    name, stem, suffix = Path(path).name, Path(out).stem, Path(out).suffix
    number = name.removeprefix(f"{stem}-").removesuffix(suffix)
    numbered = name == f"{stem}-{number}{suffix}" and number.isdigit()
    return numbered and same_file(str(Path(path).parent), str(Path(out).parent))


def _lower_bound(result: MilpResult) -> dict[str, float] | None:
    """The lower bounds of an unproven result (None when proven or absent): the relaxation's,
    raised to the first level's dual bound where its model holds every better schedule."""
    if result.status != "time_limit":
        return None
    bound = dict(result.proof.get("bound") or {})
    for name, value in result.proof.get("first_level_bound", {}).items():
        bound[name] = max(bound.get(name, value), value)
    return bound or None


def _print_result(result: MilpResult, as_json: bool) -> None:
    if as_json:
        print(
            json.dumps(
                {
                    "status": result.status,
                    "certificate": result.certificate,
                    "closed_by": result.proof.get("closed_by"),
                    "objectives": result.objectives.as_dict() if result.objectives else None,
                    "gap": result.gap,
                    "lower_bound": _lower_bound(result),
                    "horizon": result.horizon,
                    "stats": result.stats,
                },
                default=str,
            )
        )
        return
    print(f"status       {result.status}")
    print(f"certificate  {result.certificate}")
    if result.objectives:
        o = result.objectives
        print(
            f"objectives   G1={number(o.G1)} s  G2={number(o.G2)} s  G3={number(o.G3)} J  "
            f"G4={number(o.G4)} J"
        )
    bound = _lower_bound(result)
    if bound:
        print(
            "lower bound  "
            + "  ".join(f"{k}>={number(v)}" for k, v in bound.items())
            + "  (relaxation or first-level dual bound: holds for every schedule of the scenario)"
        )
    s = result.stats
    keys = (
        "variables",
        "binaries",
        "constraints",
        "builds",
        "build_seconds",
        "solve_seconds",
        "total_seconds",
        "backend",
        "states",
        "state_bound",
    )
    print(
        "statistics   "
        + "  ".join(
            f"{k}={s[k]:.3f}" if isinstance(s.get(k), float) else f"{k}={s.get(k)}"
            for k in keys
            if k in s
        )
    )
    gap = "-" if result.gap is None else f"{result.gap:.3g}"
    print(f"horizon      {result.horizon}  gap {gap}")


def _notes(args: argparse.Namespace) -> TextIO:
    """Where the lines besides the results go: stderr with ``--json`` (stdout holds only the
    JSON), else stdout."""
    return sys.stderr if args.json else sys.stdout


def _report_front(results: list[MilpResult], args: argparse.Namespace) -> None:
    """Print a front's points and write their schedules to ``--out``'s point files (naming
    the files of an earlier front this run did not write)."""
    from matec.schedule import save_schedule

    note = _notes(args)
    written = set()
    for i, r in enumerate(results, 1):
        print(f"--- point {i} of {len(results)}", file=note)
        _print_result(r, args.json)
        if args.out and r.schedule is not None:
            path = front_point_path(args.out, i)
            save_schedule(r.schedule, path)
            written.add(i)
            print(f"schedule     {path}", file=note)
    if args.out:
        stale = stale_point_files(args.out, len(results), written)
        if stale:
            names = ", ".join(p.name for p in stale)
            print(f"note: {names} not written by this run (left as they were)", file=sys.stderr)


def exit_code(statuses: list[str]) -> ExitCode:
    """OK when every solve is proven optimal, UNPROVEN when one hit a limit, else INVALID."""
    if statuses and all(s == "optimal" for s in statuses):
        return ExitCode.OK
    if any(s == "time_limit" for s in statuses):
        return ExitCode.UNPROVEN
    return ExitCode.INVALID


def run(args: argparse.Namespace) -> int:
    """Solve and report; the exit code says whether the result is proven (:func:`exit_code`)."""
    from matec.instance import load_instance
    from matec.milp.formulation import SolverSettings
    from matec.milp.solve import MilpInterrupted, solve_scenario, solve_scenario_front
    from matec.scenario import Scenario

    _check_objective_options(args)
    instance = load_instance(args.instance)
    scenario = Scenario.from_key(instance, args.scenario)
    _check_outputs(args)
    settings = SolverSettings(
        solver=args.solver,
        time_limit=args.time_limit,
        mip_gap=args.mip_gap,
        threads=args.threads,
        presolve=args.presolve,
        backend=args.backend,
        log_file=args.log,
        relaxation=args.relaxation,
        search_after=None if args.milp_only else SolverSettings.search_after,
    )
    if args.lp:
        from matec.milp.export import export_start_model

        deadlines = export_start_model(
            instance, scenario, args.formulation, args.lp, settings.relaxation
        )
        print(
            f"model written to {args.lp} (objective G1, deadlines {deadlines})",
            file=_notes(args),
        )
    what = f"MILP of {scenario.key} (time limit {args.time_limit:g} s per solver call)"
    if args.objective == "front":
        try:
            with heartbeat(what):
                results = solve_scenario_front(
                    instance,
                    scenario,
                    objectives=args.front_objectives or OBJECTIVE_NAMES,
                    settings=settings,
                    formulation=args.formulation,
                )
        except MilpInterrupted as stop:  # the points found so far are reported and written
            _report_front(stop.results, args)
            what = f"{len(stop.results)} point(s) of the front found so far"
            print(_INTERRUPTED_NOTE.format(what=what), file=sys.stderr)
            return ExitCode.INTERRUPTED
        _report_front(results, args)
        return exit_code([r.status for r in results])
    if args.solver == "search":
        from matec.search.joint import solve_by_search

        with heartbeat(f"joint-state search of {scenario.key}"):
            result = solve_by_search(
                instance, scenario, objective=args.objective, max_states=args.max_states
            )
    else:
        try:
            with heartbeat(what):
                result = solve_scenario(
                    instance,
                    scenario,
                    formulation=args.formulation,
                    objective=args.objective,
                    settings=settings,
                    weights=args.weights,
                )
        except MilpInterrupted as stop:  # the best schedule so far is reported, written
            _report_one(stop.results[0], args)
            print(_INTERRUPTED_NOTE.format(what="the best schedule found so far"), file=sys.stderr)
            return ExitCode.INTERRUPTED
    _report_one(result, args)
    return exit_code([result.status])


#: what ``matec milp`` says on stderr when Ctrl-C or SIGTERM stopped it
_INTERRUPTED_NOTE = "matec milp: interrupted: {what} reported (valid, not proven optimal)"


def _report_one(result: MilpResult, args: argparse.Namespace) -> None:
    """Print one result and write its schedule to ``--out``."""
    from matec.schedule import save_schedule

    _print_result(result, args.json)
    if args.out and result.schedule is not None:
        save_schedule(result.schedule, args.out)
        print(f"schedule     {args.out}", file=_notes(args))
