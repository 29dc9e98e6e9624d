"""The lower-bound set on the nine 21 m x 47 m sets against the best validated values we know.

Per set: the whole bound set (``matec.bounds.lower_bound_set``) and its wall time; the best
validated value of each objective among the planner's schedules (both priority rules) of

* the routing relaxation's proven optimum (the scenario behind the G1 bound),
* ``matec relax --routing`` (OR-Tools, guided local search) for G1, for G2, and for
  G1 + 30 G2 (a balanced, makespan-oriented scenario),
* six wait-balancing rounds (:mod:`matec.assign.balancing`: the planner's waits as start
  offsets, all routes re-solved for G2) from the G1 + 30 G2 scenario, and six more on the waits
  of the plans with the critical AGV promoted,
* the capped min-max solves (:mod:`matec.assign.minmax`: every AGV's time capped, total time
  minimised, the cap bisected down toward the G2 bound) from the G1 + 30 G2 scenario, six
  wait-balancing rounds on the promoted waits from the capped solve of least promoted G2 (these
  and the G1 + 30 G2 scenario with its promoted rounds are the makespan chain,
  :func:`matec.assign.candidates.makespan_chain`, which the hybrid variant starts from too), and
  the restricted master (one route per AGV from the routes of all these scenarios, least
  relaxation makespan),
* the front of NSGA-II's hybrid variant (relaxation seeds, 60 planner evaluations, seed 1),

each planned with both priority rules and both workstation choices, and also re-planned with
the makespan-critical AGV promoted (:mod:`matec.heuristics.promotion`, energy rule, "promoted
plan" in ``best_source``); then the re-planning pass (:mod:`matec.heuristics.replan`,
``--replan-seconds`` each, "re-plan (G1)" / "re-plan (G2)" in ``best_source``) on the three best
points of G1 with target G1 and of G2 with target G2; the schedules of the store of best-known
schedules (``--store``, default ``docs/data/best/``, :mod:`matec.best_known`: found by
``scripts/search_best.py``; each file validated and its objectives recomputed here, never
trusted; "store <file> (how it was found)" in ``best_source``); every schedule validated
and its objectives recomputed by the validator; and the certified gap ``(best - bound) / bound``
per objective, split in two: from the bound to the least collision-free relaxation value of
the scenarios behind those points (``least_relaxation``; the bound's weakness plus what a
better assignment could gain) and from there to the best validated value (the waits that
collisions and the workstations add). Rows go to a CSV (default
``docs/data/bounds_bench.csv``, rows of the sets run replace their old rows; written after every
set, so Ctrl-C keeps the sets done), and the table in docs/experiments.md between the
``bench_bounds`` markers is regenerated from that CSV when it is the repository's (another
``--csv`` leaves the doc as it is).

    nice .venv/bin/python scripts/bench_bounds.py [--instances 36t-5a,72t-8a] [--time-limit 40] \
        [--replan-seconds 20] [--store docs/data/best]
    .venv/bin/python scripts/bench_bounds.py --from-csv      # only regenerate the doc table
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from pathlib import Path

import pandas as pd

from matec.assign.candidates import START_LABEL
from matec.best_known import load_best
from matec.bounds import lower_bound_set
from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    nonnegative_int,
    parse_checked,
    positive_seconds,
    read_result_table,
    refuse_given,
    same_file,
)
from matec.errors import MatecInputError
from matec.heuristics.planner import PlannerOptions, PlanResult, plan
from matec.heuristics.promotion import plan_promoted
from matec.heuristics.replan import ReplanSettings, replan
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.paper_sets import PAPER_SETS, load_paper_set, parse_paper_sets
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.routing import solve_relaxation
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.validator import validate_schedule
from matec.vocabulary import WORKSTATION_CHOICES

ROOT = Path(__file__).resolve().parents[1]
CSV = ROOT / "docs" / "data" / "bounds_bench.csv"
STORE = ROOT / "docs" / "data" / "best"
DOC = ROOT / "docs" / "experiments.md"
#: the columns of the CSV, in its order
COLUMNS = (
    "set",
    "tasks",
    "agvs",
    "objective",
    "bound",
    "method",
    "status",
    "best_known",
    "best_source",
    "certified_gap",
    "bound_set_seconds",
    "bound_set_proven",
    "least_relaxation",
    "relaxation_part",
)
BEGIN, END = "<!-- bench_bounds:begin -->", "<!-- bench_bounds:end -->"
ROUTING_RUNS = {"routing G1": {"G1": 1.0}, "routing G2": {"G2": 1.0}}  # G1 + 30 G2: the chain's
TARGETS = {"G1": 0.03, "G2": 0.10}
BALANCE_ROUNDS = 6
WAIT_BALANCED = "wait-balanced G1+30G2"
HEURISTIC_BUDGET = "60evals"
CAPPED_STEPS = 6
REPLAN_BEST = 3


def candidate_scenarios(
    instance: Instance, witness: str, seconds: float, g2_bound: float
) -> dict[str, Scenario]:
    """The scenarios whose plans give the best known values (module docstring)."""
    out = {}
    if witness:
        out["relaxation optimum"] = Scenario.from_key(instance, witness)
    for label, weights in ROUTING_RUNS.items():
        out[label] = solve_relaxation(instance, weights=weights, time_limit=seconds).scenario
    out.update(chain_of(instance, seconds, g2_bound))
    out.update(wait_balanced(instance, out[START_LABEL]))
    out.update(master_of(instance, list(out.values()), seconds))
    return out


def chain_of(instance: Instance, seconds: float, g2_bound: float) -> dict[str, Scenario]:
    """The makespan chain (:func:`matec.assign.candidates.makespan_chain`, the hybrid's starts
    too) with the promoting planner: the G1 + 30 G2 routing solve, wait-balancing rounds on its
    promoted waits, the capped solves (cap bisected toward ``g2_bound``) and rounds from the one
    of least promoted G2."""
    from matec.assign import make_evaluator
    from matec.assign.balancing import BalanceSettings
    from matec.assign.candidates import ChainSettings, makespan_chain
    from matec.assign.minmax import CapSettings
    from matec.heuristics.promotion import PromotionSettings
    from matec.relaxation.vectorised import RelaxationCosts

    costs = RelaxationCosts.from_instance(instance)
    evaluator = make_evaluator("planner", instance, promote=PromotionSettings())
    settings = ChainSettings(
        start_seconds=seconds,
        balance=BalanceSettings(rounds=BALANCE_ROUNDS),
        caps=CapSettings(steps=CAPPED_STEPS, solutions_per_task=40, time_limit=seconds),
    )
    chain = makespan_chain(
        costs,
        lambda s: evaluator(Scenario(costs.agv_ids, s)),
        allow_idle=instance.parameters.allow_idle_agvs,
        settings=settings,
        lower=math.ceil(g2_bound),
    )
    return {c.label: Scenario(costs.agv_ids, c.evaluation.sequences) for c in chain}


def master_of(instance: Instance, scenarios: list[Scenario], seconds: float) -> dict[str, Scenario]:
    """The restricted master over the routes of ``scenarios`` (none if it finds no cover)."""
    from matec.assign.minmax import restricted_master
    from matec.relaxation.vectorised import RelaxationCosts

    costs = RelaxationCosts.from_instance(instance)
    index = {t: k for k, t in enumerate(costs.task_ids)}
    pool = [tuple(index[t] for t in s) for scenario in scenarios for s in scenario.sequences]
    found = restricted_master(
        costs, pool, idle=instance.parameters.allow_idle_agvs, time_limit=seconds
    )
    if found is None:
        return {}
    sequences = tuple(tuple(costs.task_ids[k] for k in r) for r in found.routes)
    return {"restricted master": Scenario(costs.agv_ids, sequences)}


def wait_balanced(instance: Instance, scenario: Scenario) -> dict[str, Scenario]:
    """Wait-balancing rounds (:mod:`matec.assign.balancing`) from ``scenario`` on the plain
    planner's waits (the chain's rounds are on the promoted plans' waits)."""
    from matec.assign import make_evaluator
    from matec.assign.balancing import BalanceSettings, balance_by_waits
    from matec.relaxation.vectorised import RelaxationCosts

    costs = RelaxationCosts.from_instance(instance)
    evaluator = make_evaluator("planner", instance)
    made = balance_by_waits(
        costs,
        evaluator(scenario),
        lambda s: evaluator(Scenario(costs.agv_ids, s)),
        allow_idle=instance.parameters.allow_idle_agvs,
        settings=BalanceSettings(rounds=BALANCE_ROUNDS),
    )
    return {
        f"{WAIT_BALANCED} round {r}": Scenario(costs.agv_ids, e.sequences)
        for r, e in enumerate(made, start=1)
    }


Point = tuple[str, tuple[float, ...], Scenario, Schedule]


def validated(
    instance: Instance, scenario: Scenario, rule: str, workstation: str
) -> tuple[tuple[float, ...], Schedule] | None:
    """G1..G4 recomputed by the validator from the planner's schedule, and the schedule (None
    if it fails)."""
    result = plan(instance, scenario, rule=rule, options=PlannerOptions(workstation=workstation))
    return validated_result(instance, result)


def validated_result(
    instance: Instance, result: PlanResult
) -> tuple[tuple[float, ...], Schedule] | None:
    """G1..G4 of a planner result, recomputed by the validator, and its schedule (None if it
    has none)."""
    if not result.ok or result.schedule is None:
        return None
    report = validate_schedule(result.schedule, instance)
    return (report.objectives.as_tuple(), result.schedule) if report.ok else None


def replanned_points(
    instance: Instance, points: list[Point], seconds: float, per_objective: int = REPLAN_BEST
) -> list[Point]:
    """The re-planning pass (:mod:`matec.heuristics.replan`, ``seconds`` each) on the
    ``per_objective`` best points of G1 (target G1) and of G2 (target G2), distinct scenarios;
    every result validated again."""
    out: list[Point] = []
    for i, target in ((0, "G1"), (1, "G2")):
        chosen: dict[str, Point] = {}
        for point in sorted(points, key=lambda p: (p[1][i], p[1][1 - i])):
            chosen.setdefault(point[2].key, point)
            if len(chosen) == per_objective:
                break
        for label, _, scenario, schedule in chosen.values():
            done = replan(instance, schedule, ReplanSettings(objective=target, seconds=seconds))
            report = validate_schedule(done.schedule, instance)
            if not report.ok:
                raise SystemExit(f"a re-planned schedule of {label} fails validation: {report}")
            values = report.objectives.as_tuple()
            out.append((f"{label} + re-plan ({target})", values, scenario, done.schedule))
    return out


def heuristic_points(instance: Instance) -> list[Point]:
    """The front of the hybrid NSGA-II (planner evaluator), every schedule validated again."""
    from matec.assign import make_evaluator, run_nsga2

    run = run_nsga2(
        instance, make_evaluator("planner", instance), HEURISTIC_BUDGET, seed=1, variant="hybrid"
    )
    agvs = tuple(a.id for a in instance.agvs)
    out = []
    for e in run.front:
        if e.schedule is None:
            continue
        report = validate_schedule(e.schedule, instance)
        if not report.ok:
            raise SystemExit(f"a hybrid schedule of {e.key} fails validation: {report}")
        label = f"nsga2-hybrid ({HEURISTIC_BUDGET})"
        out.append((label, report.objectives.as_tuple(), Scenario(agvs, e.sequences), e.schedule))
    return out


def stored_points(instance: Instance, name: str, store: Path) -> list[Point]:
    """The store's schedules of set ``name`` (:mod:`matec.best_known`: validated, objectives
    recomputed; a bad file stops the run with one line naming it)."""
    agvs = tuple(a.id for a in instance.agvs)
    out: list[Point] = []
    for best in load_best(store, name, instance).values():
        scenario = Scenario(agvs, tuple(best.schedule.route(a).tasks for a in agvs))
        out.append((best.label, best.objectives.as_tuple(), scenario, best.schedule))
    return out


def bench_set(
    name: str,
    time_limit: float,
    routing_seconds: float,
    replan_seconds: float = 0.0,
    store: Path = STORE,
) -> list[dict]:
    """Rows (one per objective) of one set."""
    instance = load_paper_set(ROOT, name)
    stored = stored_points(instance, name, store)  # a bad store file fails before the work
    started = time.perf_counter()
    bounds = lower_bound_set(instance, time_limit=time_limit)
    bound_seconds = time.perf_counter() - started
    witness = bounds.ideal["G1"].scenario
    points: list[Point] = []
    candidates = candidate_scenarios(instance, witness, routing_seconds, bounds.ideal["G2"].value)
    for label, scenario in candidates.items():
        for rule, workstation in itertools.product(("energy", "arrival"), WORKSTATION_CHOICES):
            found = validated(instance, scenario, rule, workstation)
            if found is not None:
                points.append(
                    (f"{label} + plan ({rule}, {workstation})", *found[:1], scenario, found[1])
                )
        found = validated_result(instance, plan_promoted(instance, scenario))
        if found is not None:
            points.append(
                (f"{label} + promoted plan (energy, nearest)", found[0], scenario, found[1])
            )
    points += heuristic_points(instance)
    if replan_seconds > 0:
        points += replanned_points(instance, points, replan_seconds)
    points += stored
    relaxed = {
        p[2].key: scenario_bound(instance, p[2]).objectives.as_tuple() for p in points
    }  # the collision-free relaxation of every scenario behind a point (no waits)
    rows = []
    for i, g in enumerate(OBJECTIVE_NAMES):
        bound = bounds.ideal[g]
        source, values, _, _ = min(points, key=lambda p: p[1][i])
        best = values[i]
        least_relaxed = min(v[i] for v in relaxed.values())
        rows.append(
            {
                "set": name,
                "tasks": len(instance.tasks),
                "agvs": len(instance.agvs),
                "objective": g,
                "bound": bound.value,
                "method": str(bound.method),
                "status": str(bound.status),
                "best_known": best,
                "best_source": source,
                "certified_gap": (best - bound.value) / bound.value,
                "least_relaxation": least_relaxed,
                "relaxation_part": (least_relaxed - bound.value) / bound.value,
                "bound_set_seconds": round(bound_seconds, 1),
                "bound_set_proven": bounds.proven,
            }
        )
        if best < bound.value - 1e-6 or least_relaxed < bound.value - 1e-6:
            raise SystemExit(f"{name}: a {g} value below the bound {bound.value}")
    return rows


def markdown(frame: pd.DataFrame) -> str:
    """The doc table: per set and objective, bound, best known, certified gap and its split."""
    lines = [
        "| set | objective | bound | how | best validated | from | certified gap "
        "| least relaxation | gap: relaxation + waits | bound set (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in frame.itertuples():
        target = TARGETS.get(row.objective)
        mark = "" if target is None else (" ✓" if row.certified_gap <= target else " ✗")
        how = row.method + ("" if row.status == "proven_optimum" else ", time limit")
        waits = row.certified_gap - row.relaxation_part
        lines.append(
            f"| {row.set} | {row.objective} | {row.bound:.6g} | {how} | "
            f"{row.best_known:.6g} | {row.best_source} | "
            f"{100 * row.certified_gap:.1f} %{mark} | {row.least_relaxation:.6g} | "
            f"{100 * row.relaxation_part:.1f} + {100 * waits:.1f} | {row.bound_set_seconds:g} |"
        )
    lines += ["", summary(frame)]
    return "\n".join(lines) + "\n"


def summary(frame: pd.DataFrame) -> str:
    """One sentence per target, the largest bound-set time and how many sets are proven."""
    sets = frame.drop_duplicates("set")
    parts = []
    for g, target in TARGETS.items():
        rows = frame[frame["objective"] == g]
        met = int((rows["certified_gap"] <= target).sum())
        parts.append(
            f"{g} within {100 * target:.0f} % on {met} of {len(rows)} sets (largest gap "
            f"{100 * rows['certified_gap'].max():.1f} %)"
        )
    proven = int(sets["bound_set_proven"].sum())
    return (
        f"Summary: {'; '.join(parts)}; the whole bound set in at most "
        f"{sets['bound_set_seconds'].max():g} s per set, every relaxation proven optimal on "
        f"{proven} of {len(sets)} sets."
    )


def write_doc(frame: pd.DataFrame, doc: Path = DOC) -> None:
    """Replace the table between the markers of docs/experiments.md."""
    text = doc.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{doc} has no {BEGIN} ... {END} section")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    doc.write_text(f"{head}{BEGIN}\n{markdown(frame)}{END}{tail}", encoding="utf-8")


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--instances",
        default=",".join(PAPER_SETS),
        help="comma-separated sets, e.g. 36t-5a,100t-10a (default all nine)",
    )
    parser.add_argument(
        "--time-limit",
        type=positive_seconds,
        default=40.0,
        help="seconds for the bound set's routing relaxation (default 40)",
    )
    parser.add_argument(
        "--routing-seconds",
        type=positive_seconds,
        default=10.0,
        help="OR-Tools time per routing run (default 10)",
    )
    parser.add_argument(
        "--replan-seconds",
        type=nonnegative_int,
        default=20.0,
        help=f"budget of each re-planning pass on the {REPLAN_BEST} best points of G1 and of G2 "
        "(default 20; 0: no pass)",
    )
    parser.add_argument("--csv", type=Path, default=CSV, help="the CSV to update")
    parser.add_argument(
        "--store",
        type=Path,
        default=STORE,
        help="the folder of best-known schedules read as candidates (default docs/data/best)",
    )
    parser.add_argument(
        "--from-csv", action="store_true", help="only regenerate the doc table from the CSV"
    )
    args = parse_checked(parser, files=("--csv",))
    # the CSV this run updates, read before any work: a file that is no table of this script
    # is one line now, not a traceback after every set was computed
    old = read_result_table(args.csv, "--csv", COLUMNS) if args.csv.exists() else None
    if args.from_csv:  # the options of a run would be ignored
        run_options = (
            "--instances",
            "--time-limit",
            "--routing-seconds",
            "--replan-seconds",
            "--store",
        )
        refuse_given(parser, args, run_options, "is an option of a run, not of --from-csv")
    else:
        if not args.store.is_dir():
            raise MatecInputError("--store", f"{args.store} is not a folder")
        names = parse_paper_sets(args.instances)
        for name in names:  # every set's store files, before the first set's work
            load_best(args.store, name, load_paper_set(ROOT, name))
        rows: list[dict] = []
        for name in names:
            print(f"{name} ...", file=sys.stderr, flush=True)
            rows += bench_set(
                name, args.time_limit, args.routing_seconds, args.replan_seconds, args.store
            )
            write_rows(args.csv, old, rows)  # after every set: Ctrl-C keeps the sets done
    frame = read_result_table(args.csv, "--csv", COLUMNS)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(frame.drop(columns=["best_source"]).to_string(index=False))
    done = "read" if args.from_csv else "wrote"
    if not same_file(str(args.csv), str(CSV)):  # the doc shows the repository's CSV only
        print(f"{done} {args.csv}; the table in {DOC} is made from {CSV} only, left as it is")
        return
    write_doc(frame)
    print(f"{done} {args.csv} and wrote the table in {DOC}")


def write_rows(csv: Path, old: pd.DataFrame | None, rows: list[dict]) -> None:
    """``csv``: the rows of ``old`` whose sets are not in ``rows``, then ``rows``, in the
    order of :data:`PAPER_SETS` and the objectives."""
    new = pd.DataFrame(rows, columns=list(COLUMNS))
    if old is not None:
        new = pd.concat([old[~old["set"].isin(new["set"])], new], ignore_index=True)
    new["order"] = new["set"].map(PAPER_SETS.index)
    new = new.sort_values(["order", "objective"]).drop(columns="order")
    csv.parent.mkdir(parents=True, exist_ok=True)
    new.to_csv(csv, index=False)


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_bounds.py"))
