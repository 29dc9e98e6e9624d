"""The assignment-free front of the tiny instance (matec.milp.free), before and after, in one run.

The slow test ``tests/test_milp_paper.py::test_free_assignment_front_equals_the_refinement_front``
in parts: the refinement's front with per-scenario fronts (``solve_front``, method prune, mode
front) once, then the free model's epsilon-constraint front at the latest deadlines at which the
refinement proved its scenario fronts complete, in each variant:

* ``before``: the paper's status network pruned by depot distances, every zone on the one model
  at those deadlines, the refinement's first point as the only start (the code before session 5);
* ``sequences``: the network pruned by the sequences of every scenario (models/paper.md);
* ``zones``: each zone on the free model at the zone's own deadlines and scenarios;
* ``planned``: planning schedules of the scenarios that could hold a new vector as extra starts
  (the default of :func:`matec.milp.free.solve_free_front`);
* ``all-starts``: the default with every point of the refinement's front as a start.

Every variant's front must equal the refinement's (every schedule validated), else the script
exits non-zero. Prints seconds (build, solve, total), model sizes and the ratio to ``before``, with
the load average. ``--assignment``: also :func:`matec.milp.free.solve_free_assignment` (least G1
over every assignment) from the front's worse-G1 point, on the depot-pruned network and on the
sequence-pruned one over the scenarios its G1 leaves (the non-slow test of the same name).
Usage: ``python scripts/bench_free_front.py [--variants before,planned] [--assignment]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

from matec.cli import run_reporting_errors
from matec.commands.arguments import parse_checked, positive_seconds
from matec.errors import MatecInputError
from matec.instance import Instance, load_instance
from matec.milp import free
from matec.milp.formulation import SolverSettings
from matec.refine.algorithm import solve_front
from matec.schedule import Schedule, schedule_from_dict
from matec.validator import validate_schedule

ROOT = Path(__file__).resolve().parents[1]
#: variant -> (network pruning, zone models, planned starts, every refinement point as a start)
VARIANTS: dict[str, tuple[str, bool, bool, bool]] = {
    "before": ("depot", False, False, False),
    "sequences": ("sequences", False, False, False),
    "zones": ("sequences", True, False, False),
    "planned": ("sequences", True, True, False),
    "all-starts": ("sequences", True, True, True),
}


def refinement(instance: Instance, limit: float) -> tuple[dict[str, int], list[Schedule], set]:
    """The refinement's deadlines (latest per AGV), front schedules and distinct vectors."""
    refined = solve_front(
        instance, method="prune", mode="front", settings=SolverSettings(time_limit=limit), workers=0
    )
    if not refined.exact:
        sys.exit("the refinement's front is not proven")
    deadlines: dict[str, int] = {}
    for evaluation in refined.evaluations.values():
        for agv, deadline in evaluation.stats["deadlines"].items():
            deadlines[agv] = max(deadlines.get(agv, 0), deadline)
    schedules = [schedule_from_dict(p.schedule) for p in refined.front]
    return deadlines, schedules, set(refined.distinct_vectors)


def run_variant(
    instance: Instance,
    name: str,
    deadlines: dict[str, int],
    front: list[Schedule],
    limit: float,
) -> dict[str, Any]:
    """One variant's free front, checked against the refinement's schedules."""
    prune, zones, planned, every = VARIANTS[name]
    free.FREE_PRUNE, free.ZONE_MODELS, free.PLANNED_STARTS = prune, zones, planned
    starts = front if every else front[:1]
    started = time.perf_counter()
    result = free.solve_free_front(
        instance, deadlines, starts=starts, settings=SolverSettings(time_limit=limit)
    )
    seconds = time.perf_counter() - started
    valid = all(validate_schedule(p.schedule, instance).ok for p in result.points)
    zone_rows = result.stats.get("zones", [])
    return {
        "variant": name,
        "seconds": seconds,
        "build": result.stats.get("build_seconds", 0.0),
        "solve": result.stats.get("solve_seconds", 0.0),
        "solves": len(zone_rows),
        "largest": max((z["variables"] for z in zone_rows), default=0),
        "complete": result.complete,
        "vectors": {p.objectives.as_tuple() for p in result.points},
        "valid": valid,
    }


def run_assignment(instance: Instance, start: Schedule, prune: str, limit: float) -> None:
    """One least-G1 solve of the free model from ``start``; prints its figures."""
    free.FREE_PRUNE = prune
    started = time.perf_counter()
    result = free.solve_free_assignment(instance, start, settings=SolverSettings(time_limit=limit))
    seconds = time.perf_counter() - started
    if (
        result.objectives is None
        or result.schedule is None
        or not validate_schedule(result.schedule, instance).ok
    ):
        sys.exit(f"solve_free_assignment ({prune}): {result.certificate}")
    print(
        f"assignment {prune:<9} {seconds:8.1f} s (build {result.stats['build_seconds']:.1f}, "
        f"solve {result.stats['solve_seconds']:.1f}), {result.stats['variables']} variables, "
        f"deadlines {result.deadlines}: {result.status} G1 = {result.objectives.G1}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instance", default=str(ROOT / "instances" / "tiny-6x6-3t-2a.json"))
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument(
        "--time-limit", type=positive_seconds, default=1200.0, help="seconds per solve"
    )
    parser.add_argument("--assignment", action="store_true", help="also the least-G1 solve")
    args = parse_checked(parser)
    names = [v for v in args.variants.split(",") if v]
    unknown = [v for v in names if v not in VARIANTS]
    if unknown or not names:
        raise MatecInputError("--variants", f"unknown {unknown}; choose from {list(VARIANTS)}")
    instance = load_instance(args.instance)
    print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores)")
    started = time.perf_counter()
    deadlines, front, vectors = refinement(instance, args.time_limit)
    print(
        f"refinement front: {time.perf_counter() - started:.1f} s, {len(vectors)} vectors, "
        f"deadlines {deadlines}"
    )
    rows = [run_variant(instance, v, deadlines, front, args.time_limit) for v in names]
    base = next((r["seconds"] for r in rows if r["variant"] == "before"), None)
    print(
        f"{'variant':<11} {'total s':>8} {'build s':>8} {'solve s':>8} {'solves':>6} "
        f"{'largest':>8} {'ratio':>6}  front = refinement's"
    )
    ok = True
    for r in rows:
        same = r["complete"] and r["valid"] and r["vectors"] == vectors
        ok &= same
        ratio = f"{base / r['seconds']:.1f}x" if base else "-"
        print(
            f"{r['variant']:<11} {r['seconds']:8.1f} {r['build']:8.1f} {r['solve']:8.1f} "
            f"{r['solves']:6d} {r['largest']:8d} {ratio:>6}  {same}"
        )
    if args.assignment:
        worse = max(front, key=lambda s: validate_schedule(s, instance).objectives.G1)
        for prune in ("depot", "sequences"):
            run_assignment(instance, worse, prune, args.time_limit)
    print(f"load average at end: {os.getloadavg()[0]:.1f}")
    if not ok:
        sys.exit("some variant's front differs from the refinement's")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_free_front.py"))
