"""Longer searches for better validated schedules, kept in the store of best-known schedules.

Per target (``--targets``, ``set:objective``; default the three rows of docs/experiments.md's
certified-gap table that miss their target), ``--restarts`` runs of the task-move search
(:mod:`matec.heuristics.reassign`: re-planning passes and task moves between AGVs, each changed
AGV re-planned against the others' routes; ``--seconds`` each, the restart's number as seed).
Even restarts start from the store's best of that objective (when it has one), odd ones and a
store without one from a fresh start (``--fresh-first``: the other way round). The fresh start
of G1 is the routing relaxation's proven optimum (the scenario behind the G1 bound,
:func:`~matec.bounds.routing.routing_bound`; ``matec relax --routing`` for G1 when it is not
proven in ``--routing-seconds``) planned by the planner and with the makespan-critical AGV
promoted (:func:`~matec.heuristics.promotion.plan_promoted`), the better of the two; that of G2
the best of the makespan chain (:func:`matec.assign.candidates.makespan_chain`: the G1 + 30 G2
routing start, wait-balancing rounds and capped min-max solves, each planned with the critical
AGV promoted; bench_bounds' and the hybrid's G2 candidates).

Every improvement is validated (:func:`~matec.validator.validate_schedule`, objectives
recomputed) and offered to the store for all four objectives as it is found
(:func:`matec.best_known.offer_best`: written only when strictly better), so an interrupted run
loses nothing and a rerun resumes from what the store holds. It writes only into ``--store``
(default ``docs/data/best/``). One line per restart and per stored improvement on stderr, with
the load average.

    nice .venv/bin/python scripts/search_best.py [--targets 36t-10a:G1,72t-10a:G2] \\
        [--seconds 300] [--restarts 4] [--fresh-first] [--store docs/data/best]
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from dataclasses import replace
from pathlib import Path

from matec.best_known import checked_schedule, load_one, offer_best
from matec.bounds.arcs import ArcCosts
from matec.bounds.routing import routing_bound
from matec.cli import run_reporting_errors
from matec.commands.arguments import parse_checked, positive_int, positive_seconds
from matec.errors import MatecInputError
from matec.heuristics.planner import plan
from matec.heuristics.promotion import plan_promoted
from matec.heuristics.reassign import MoveSettings, move_search
from matec.heuristics.replan import objective_key
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.outputs import make_folder
from matec.paper_sets import PAPER_SETS, load_paper_set
from matec.relaxation.routing import solve_relaxation
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.validator import validate_schedule

ROOT = Path(__file__).resolve().parents[1]
STORE = ROOT / "docs" / "data" / "best"
TARGETS = "36t-10a:G1,72t-10a:G2,100t-10a:G2"
SEARCHED = ("G1", "G2")


def parse_targets(text: str) -> list[tuple[str, str]]:
    """``set:objective`` pairs (a bad one is a :class:`MatecInputError` on ``--targets``)."""
    out = []
    for part in (p.strip() for p in text.split(",")):
        name, _, objective = part.partition(":")
        if name not in PAPER_SETS or objective not in SEARCHED:
            raise MatecInputError(
                "--targets",
                f"{part!r} is not set:objective with a set of {PAPER_SETS} and an objective of "
                f"{SEARCHED}",
            )
        out.append((name, objective))
    return out


def g1_start(instance: Instance, seconds: float) -> tuple[Scenario, str]:
    """The routing relaxation's proven optimum (:func:`~matec.bounds.routing.routing_bound`,
    the scenario behind the G1 bound) when it is proven within ``seconds``, else ``matec relax
    --routing``'s scenario for G1."""
    found = routing_bound(ArcCosts.from_instance(instance), time_limit=seconds)
    if found.proven_optimal and found.routes is not None:
        agvs = tuple(a.id for a in instance.agvs)
        tasks = tuple(tuple(instance.tasks[k].id for k in r) for r in found.routes)
        return Scenario(agvs, tasks), "the routing relaxation's optimum"
    scenario = solve_relaxation(instance, weights={"G1": 1.0}, time_limit=seconds).scenario
    return scenario, "relax --routing G1"


def g2_start(instance: Instance, seconds: float) -> tuple[Schedule, str]:
    """The best (G2, G1) of the makespan chain (:func:`matec.assign.candidates.makespan_chain`,
    bench_bounds' and the hybrid's G2 candidates) with the promoting planner, and its label."""
    from matec.assign import make_evaluator
    from matec.assign.candidates import ChainSettings, makespan_chain
    from matec.heuristics.promotion import PromotionSettings
    from matec.relaxation.vectorised import RelaxationCosts

    costs = RelaxationCosts.from_instance(instance)
    evaluator = make_evaluator("planner", instance, promote=PromotionSettings())
    chain = makespan_chain(
        costs,
        lambda s: evaluator(Scenario(costs.agv_ids, s)),
        allow_idle=instance.parameters.allow_idle_agvs,
        settings=ChainSettings(start_seconds=seconds),
    )
    made = [c for c in chain if c.evaluation.ok and c.evaluation.schedule is not None]
    if not made:
        raise SystemExit(f"{instance.name}: the makespan chain planned no schedule")
    best = min(made, key=lambda c: (c.evaluation.vector()[1], c.evaluation.vector()[0]))
    assert best.evaluation.schedule is not None
    return best.evaluation.schedule, f"the makespan chain's {best.label} + promoted plan"


def fresh_start(instance: Instance, objective: str, seconds: float) -> tuple[Schedule, str]:
    """The start of a restart without the store (module docstring), validated; and its name."""
    if objective == "G2":
        schedule, origin = g2_start(instance, seconds)
        candidates = [(origin, schedule)]
    else:
        scenario, origin = g1_start(instance, seconds)
        candidates = [
            (f"{origin} + {how}", result.schedule)
            for how, result in (
                ("plan", plan(instance, scenario)),
                ("promoted plan", plan_promoted(instance, scenario)),
            )
            if result.ok and result.schedule is not None
        ]
    best: tuple[tuple[float, float], Schedule, str] | None = None
    for how, schedule in candidates:
        report = validate_schedule(replace(schedule, objectives=None), instance)
        if not report.ok:
            raise SystemExit(f"{instance.name}: the schedule of {how} fails validation")
        key = objective_key(report.objectives, objective)
        if best is None or key < best[0]:
            best = (key, schedule.with_values(report.objectives), how)
    if best is None:
        raise SystemExit(f"{instance.name}: the planner found no schedule of {origin}")
    return best[1], best[2]


def load() -> str:
    """The 1-minute load average, for the progress lines."""
    return f"load {os.getloadavg()[0]:.1f}"


def search_target(
    name: str, objective: str, args: argparse.Namespace, command: str, fresh: dict
) -> None:
    """The restarts of one target (module docstring)."""
    instance = load_paper_set(ROOT, name)
    for restart in range(args.restarts):
        stored = load_one(args.store, name, objective, instance)
        if stored is not None and (restart + args.fresh_first) % 2 == 0:
            start, origin = stored.schedule, f"the store's {stored.path.name}"
        else:
            if (name, objective) not in fresh:
                fresh[name, objective] = fresh_start(instance, objective, args.routing_seconds)
            start, origin = fresh[name, objective]
        found_by = (
            f"search_best.py task-move search (target {objective}, seed {restart}, "
            f"{args.seconds:g} s) from {origin}"
        )

        def keep(schedule: Schedule, found_by: str = found_by) -> None:
            checked = checked_schedule(schedule, instance, "a found schedule", stated=False)
            written = [
                g
                for g in OBJECTIVE_NAMES
                if offer_best(args.store, name, g, instance, checked, found_by, command)
            ]
            if written:
                values = checked.values()
                print(
                    f"  {name}: stored as best {','.join(written)}: G1 {values.G1:g}, "
                    f"G2 {values.G2:g} ({load()})",
                    file=sys.stderr,
                    flush=True,
                )

        keep(start)
        settings = MoveSettings(objective=objective, seconds=args.seconds, seed=restart)
        done = move_search(instance, start, settings, on_improve=keep)
        keep(done.schedule)
        print(
            f"{name} {objective} restart {restart} from {origin}: G1 {done.before.G1:g} -> "
            f"{done.after.G1:g}, G2 {done.before.G2:g} -> {done.after.G2:g} ({done.moves} moves, "
            f"{done.kept} kept, {done.kicks} sideways, {done.replans_kept} re-plans kept, "
            f"{done.seconds:.0f} s, {load()})",
            file=sys.stderr,
            flush=True,
        )


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--targets", default=TARGETS, help=f"comma-separated set:objective (default {TARGETS})"
    )
    parser.add_argument(
        "--seconds", type=positive_seconds, default=300.0, help="budget per restart (default 300)"
    )
    parser.add_argument(
        "--restarts", type=positive_int, default=4, help="restarts per target (default 4)"
    )
    parser.add_argument(
        "--routing-seconds",
        type=positive_seconds,
        default=10.0,
        help="time of the fresh start's routing relaxation (default 10)",
    )
    parser.add_argument(
        "--fresh-first",
        action="store_true",
        help="odd restarts from the store, even ones (the first) from a fresh start",
    )
    parser.add_argument(
        "--store", type=Path, default=STORE, help="the folder of best-known schedules"
    )
    args = parse_checked(parser, folders=("--store",))
    targets = parse_targets(args.targets)
    make_folder(args.store, "--store")
    command = shlex.join(["scripts/search_best.py", *sys.argv[1:]])
    fresh: dict[tuple[str, str], tuple[Schedule, str]] = {}
    for name, objective in targets:
        search_target(name, objective, args, command, fresh)


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="search_best.py"))
