"""HiGHS option tuning for the staged lexicographic MILP, side by side in one run.

Every variant solves the same fixed sample of reference-case scenarios (a seeded random draw plus
known slow ones) lexicographically on the direct highspy backend; per variant it prints the
median / mean / max wall time, the ratio to the baseline per scenario and whether the optimum
(G1, G3, G2, G4) is identical to the baseline's. Raw rows go to a CSV.

With ``--front`` every variant computes the exact front of each scenario
(``solve_scenario_front``, G1..G4) instead, the value is the set of points and ``proven`` counts
the fronts proven complete; the variants ``pointcert`` / ``noreuse`` are the front's certificate
per point (the former one) and the widened model without the smaller model's proven zones,
``nosubset`` the front without the bounds from the scenario without a late AGV, ``nowitness``
without witness schedules, ``nozonemodel`` with every zone on the scenario's model, ``before``
with none of these nor the improved start; ``nocbszone`` solves every zone by the MILP
(none answered first by the capped conflict-based search, :mod:`matec.milp.cbs_zones`);
``nobudgetzone`` leaves a ``G3 <= u`` zone above the caps' optimum to the MILP (no search under
its energy budget, :mod:`matec.search.cbs_budget`), ``capsfirst`` searches such a zone
within the caps alone first and under its budget only where that optimum is above the bound
(the order before session 13); ``before13`` is ``capsfirst``, ``nopairs`` and ``head1`` at
once; ``noothers`` (both modes) starts without the other AGVs' G1 bounds by conflict-based
search (:func:`matec.milp.subsets.search_others`); ``nolayers`` (both modes) plans every child
of the searches from the unconstrained layers, not from its parent's (``cbs.REUSE_LAYERS``);
``thread`` (both modes) runs a solve that has a search beside it in HiGHS's own thread, cancelled
when HiGHS next looks, not in a child process ended at once (:mod:`matec.milp.child_solve`),
and with the head start by model size (the search's 0.25 s alone is for a solve in a child);
``headbymodel`` solves in the child after that head start by model size; ``g1withg3``
(both modes) orders the G1 level's search by (G1, G3) and stops it at the start's (G1, G3),
so that where it gets there it closes the G3 level too (``levels.CBS_G1_WITH_G3``);
``budget3`` (front) gives a search under a zone's energy budget 3 CPU s alone before the
models, not ``cbs_zones.CBS_BUDGET_SECONDS`` (the zone's MILP has it beside it later);
``noknown`` (both modes) searches every uncapped search again instead of answering it from
the optimum an earlier search of the scenario proved (``cbs.REUSE_OPTIMA``).
``noimprove`` (both modes) starts from the planning schedule without its local improvement;
``noabsgap`` solves each level to HiGHS' own absolute gap instead of one value step,
``noloaded`` runs the levels after G3 without the loaded-slack model, ``lexbefore`` without both;
``nocbs`` proves the G1 and G3 levels by the MILP alone, without the conflict-based search first;
``nocbstail`` the G2 and G4 levels by the MILP alone (:func:`matec.milp.levels.close_tail_by_cbs`),
``tail4`` with 4 CPU s per capped search there instead of 1.5; ``cbs20`` gives the searches of
the G1 and G3 levels up to 20 CPU s and 5,000 nodes (instead of 8 s and 500); ``nobeside``
runs those searches (and a front's zone searches) only before the MILP, also where a core is
spare (:func:`matec.milp.levels.search_level`: by default a search that stops after a head
start of 1 CPU s per 10,000 columns of the level's model, at least 1, runs again beside the
MILP there), ``head8`` with a head start of 8 CPU s (a level's whole budget), ``head1`` of
1 CPU s on every model (session 12's);
``nopairs`` runs the searches without the bounds of the conflicting pairs' own searches
(:func:`matec.search.cbs._pairs_bound`), ``g1pairs`` with them in the G1 searches only;
``nog4floor`` closes the G4 level only by its MILP or the plain floor (G3 / busy AGVs), without
the per-AGV floor from G1 and G2 (:func:`matec.milp.levels.g4_floor`).

With ``--cases congestion`` the lexicographic solves run on the named congestion cases of
:func:`matec.search.generate.congestion_cases` (a corridor of three, a dead-end workstation for
three AGVs, a pod behind a depot, the infeasible 6x3 crossing) plus generated hard corridors,
for each ``--formulations`` entry, and print per case: status, G1, the G1 lower bound, the gap
of G1 against it, the solver's gap,
seconds, who closed it (``proof["closed_by"]``) and the start schedule's G1 (planning, else the
joint-state probe); a case is flagged lost when a start exists but a time-limit result carries
no schedule, bound or gap.
``--milp-only`` measures the MILP without the joint-state search's certificate. With
``--objective front`` (or ``--front``) each case's G1..G4 front is computed instead and the row
adds the number of points and of schedules; a time-limit front is flagged lost when it carries
no schedule, bound or gap. Each solve and each front starts without the conflict-based
searches kept from the run before (:func:`matec.search.cbs.forget_searches`), so no variant
reuses another's.

``--repeat N`` runs the whole sample N times (variants alternating; the summary takes each
scenario's median); ``--level-seconds`` prints every run with the HiGHS seconds of each solve
(the lexicographic levels, from a temporary solver log) and the load.

Usage: ``python scripts/bench_milp_tuning.py [--n 9] [--variants a,b] [--time-limit 60] [--front]``
or ``python scripts/bench_milp_tuning.py --cases congestion --variants base,before
--time-limit 20 [--milp-only] [--formulations staged,paper] [--objective front]``
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from enum import StrEnum
from pathlib import Path
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from tqdm import tqdm

from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    nonnegative_int,
    parse_checked,
    positive_int,
    positive_seconds,
    read_result_table,
    refuse_given,
    sample_indices,
)
from matec.errors import MatecInputError
from matec.instance import load_instance
from matec.milp import cbs_zones, child_solve, solvers, staged, subsets, witnesses, zone_pruning
from matec.milp import deadlines as deadlines_module
from matec.milp import levels as levels_module
from matec.milp import solve as solve_module
from matec.milp.formulation import SolverSettings
from matec.milp.solve import solve_scenario, solve_scenario_front
from matec.milp.upper import prioritized_schedule
from matec.relaxation.enumerate import enumerate_scenarios
from matec.scenario import Scenario
from matec.search import cbs as cbs_module
from matec.search import cbs_budget as cbs_budget_module
from matec.search.cbs import forget_searches
from matec.search.generate import Family, Profile, congestion_cases, generate_case
from matec.search.joint import probe_scenario
from matec.vocabulary import Status

ROOT = Path(__file__).resolve().parents[1]
#: the reference scenarios whose fronts were known to be slow (issue #16)
SLOW_FRONTS = [
    "A1:K2,K3|A2:K1|A3:K5,K4",
    "A1:K3|A2:K1,K4|A3:K5,K2",
    "A1:K3,K4,K2|A2:K1|A3:K5",
    "A1:K2,K3|A2:K5,K4|A3:K1",
    "A1:K1|A2:K2,K5|A3:K3,K4",
]
#: the front sweep's target: every scenario's front proven within this many seconds
SWEEP_TARGET = 20.0
SWEEP_CSV = ROOT / "docs" / "data" / "front_sweep.csv"
SWEEP_DOC = ROOT / "models" / "staged.md"
SWEEP_BEGIN, SWEEP_END = "<!-- front_sweep:begin -->", "<!-- front_sweep:end -->"
#: seeds of the generated hard corridors in the congestion case set
GENERATED_SEEDS = (3, 16)
#: the witness pool's holds of today's default (variants ``holds04`` / ``before7`` change them)
POOL_HOLDS = witnesses.POOL_HOLDS
#: today's CPU seconds of each capped search of the G2 and G4 levels (variant ``tail4``: 4 s)
TAIL_SECONDS = levels_module.CBS_TAIL_SECONDS
#: today's budget of the G1 and G3 levels' searches (variant ``cbs20``: 20 CPU s, 5,000 nodes)
CBS_SECONDS, CBS_NODES = levels_module.CBS_SECONDS, levels_module.CBS_NODES
BESIDE_HEAD = levels_module.CBS_BESIDE_HEAD_SECONDS
CHILD_HEAD = levels_module.CBS_CHILD_HEAD_SECONDS
HEAD_COLUMNS = levels_module.CBS_HEAD_COLUMNS_PER_SECOND
BUDGET_SECONDS = cbs_zones.CBS_BUDGET_SECONDS
#: the variants without any zone answered by the conflict-based search
CBS_ZONES_OFF = ("nocbszone", "before", "frontbefore", "before7")
SLOW = ["A1:K2,K3|A2:K1|A3:K5,K4", "A1:K2,K3|A2:K5,K4|A3:K1", "A1:K3,K2|A2:K1|A3:K5,K4"]


class Switch(NamedTuple):
    """A module-level setting of the solver that a variant turns: ``value(variant)``."""

    module: ModuleType
    name: str
    value: Callable[[str], object]


def on_except(*variants: str) -> Callable[[str], bool]:
    """A switch that is on (today's default) except in ``variants``."""
    return lambda name: name not in variants


#: the settings the variants of both kinds of run turn
MODEL_SWITCHES = (
    Switch(staged, "MERGED_SWAPS", lambda name: name == "merged"),
    Switch(deadlines_module, "IMPROVE_START", on_except("noimprove", "before")),
    # the conflict-based searches' pair bounds and head start (a front's first zone is a
    # lexicographic solve)
    Switch(cbs_module, "PAIR_BOUNDS", on_except("nopairs", "before13")),
    Switch(cbs_module, "PAIR_BOUNDS_G3", on_except("g1pairs")),
    Switch(
        levels_module,
        "CBS_HEAD_COLUMNS_PER_SECOND",
        lambda name: float("inf") if name in ("head1", "before13") else HEAD_COLUMNS,
    ),
    Switch(subsets, "OTHERS_BY_SEARCH", on_except("noothers")),
    Switch(cbs_module, "REUSE_LAYERS", on_except("nolayers")),
    Switch(cbs_module, "REUSE_OPTIMA", on_except("noknown")),
    Switch(child_solve, "SOLVE_IN_CHILD", on_except("thread")),
    Switch(levels_module, "CBS_G1_WITH_G3", lambda name: name == "g1withg3"),
    Switch(
        levels_module,
        "CBS_CHILD_HEAD_SECONDS",
        lambda name: None if name in ("headbymodel", "head1", "head8", "before13") else CHILD_HEAD,
    ),
)
#: the settings the variants of a front turn (each variant's name says which it turns off)
FRONT_SWITCHES = (
    *MODEL_SWITCHES,
    Switch(zone_pruning, "PRUNE_ZONES", on_except("noprune", "frontbefore")),
    Switch(solve_module, "ZONE_CERTIFICATE", on_except("pointcert")),
    Switch(solve_module, "REUSE_ZONES", on_except("pointcert", "noreuse")),
    Switch(solve_module, "SUBSET_BOUNDS", on_except("nosubset", "before")),
    Switch(solve_module, "WITNESSES", on_except("nowitness", "before")),
    Switch(solve_module, "ZONE_MODELS", on_except("nozonemodel", "before")),
    Switch(solve_module, "POINT_WITNESSES", on_except("nopointwit", "frontbefore")),
    Switch(subsets, "SUBSET_FEASIBILITY", on_except("nosubsetcheck", "frontbefore")),
    Switch(levels_module, "BOUND_ENDS_LEVEL", on_except("levelbefore", "before7")),
    Switch(subsets, "SUBSET_WITNESS", on_except("nosubsetwitness", "before7")),
    Switch(subsets, "SUBSET_BISECTION", on_except("nobisect", "before7")),
    Switch(
        witnesses,
        "POOL_HOLDS",
        lambda name: (0, 4) if name in ("holds04", "before7") else POOL_HOLDS,
    ),
    Switch(solve_module, "LEX_FIRST_ZONE", on_except("nolexfirst", "before7")),
    Switch(cbs_zones, "CBS_ZONES", on_except(*CBS_ZONES_OFF)),
    Switch(cbs_zones, "CBS_BUDGET_ZONES", on_except(*CBS_ZONES_OFF, "nobudgetzone")),
    Switch(cbs_zones, "CBS_BUDGET_FIRST", on_except(*CBS_ZONES_OFF, "capsfirst", "before13")),
    Switch(
        cbs_zones,
        "CBS_BUDGET_SECONDS",
        lambda name: 3.0 if name == "budget3" else BUDGET_SECONDS,
    ),
    Switch(solvers, "INTEGRAL_GAP", on_except("noabsgap")),
)
#: the settings the variants of a lexicographic solve turn
LEX_SWITCHES = (
    *MODEL_SWITCHES,
    Switch(levels_module, "SHRINK_LATER_LEVELS", on_except("noshrink")),
    Switch(solvers, "INTEGRAL_GAP", on_except("noabsgap", "lexbefore")),
    Switch(levels_module, "LOADED_SLACK", on_except("noloaded", "lexbefore")),
    Switch(levels_module, "CBS_LEVELS", on_except("nocbs")),
    Switch(levels_module, "CBS_TAIL", on_except("nocbstail")),
    Switch(levels_module, "CBS_BESIDE", on_except("nobeside")),
    Switch(
        levels_module,
        "CBS_BESIDE_HEAD_SECONDS",
        lambda name: CBS_SECONDS if name == "head8" else BESIDE_HEAD,
    ),
    Switch(levels_module, "CBS_SECONDS", lambda name: 20.0 if name == "cbs20" else CBS_SECONDS),
    Switch(levels_module, "CBS_NODES", lambda name: 5_000 if name == "cbs20" else CBS_NODES),
    Switch(
        levels_module, "CBS_TAIL_SECONDS", lambda name: 4.0 if name == "tail4" else TAIL_SECONDS
    ),
    Switch(levels_module, "G4_FLOOR", on_except("nog4floor")),
)


@contextlib.contextmanager
def variant_switched(
    name: str, switches: Sequence[Switch], highs: dict[str, Any]
) -> Iterator[None]:
    """Variant ``name``'s settings and HiGHS options for one run, without the conflict-based
    searches kept from the run before; every setting restored afterwards, also on an error."""
    saved = [(switch, getattr(switch.module, switch.name)) for switch in switches]
    forget_searches()
    solvers.HIGHS_OPTIONS.clear()
    solvers.HIGHS_OPTIONS.update(highs)
    try:
        for switch in switches:
            setattr(switch.module, switch.name, switch.value(name))
        yield
    finally:
        for switch, value in saved:
            setattr(switch.module, switch.name, value)
        solvers.HIGHS_OPTIONS.clear()


#: variant name -> (HiGHS options, SolverSettings overrides)
VARIANTS: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "base": ({}, {}),
    "ipm": ({"solver": "ipm"}, {}),
    "ipm_nox": ({"solver": "ipm", "run_crossover": "off"}, {}),
    "mlp_ipm": ({"mip_lp_solver": "ipm"}, {}),
    "norestart": ({"mip_allow_restart": False}, {}),
    "primal": ({"simplex_strategy": 4}, {}),
    "heur0": ({"mip_heuristic_effort": 0.0}, {}),
    "heur2": ({"mip_heuristic_effort": 0.2}, {}),
    "nosym": ({"mip_detect_symmetry": False}, {}),
    "age5": ({"mip_lp_age_limit": 5}, {}),
    "thr2": ({"threads": 2, "parallel": "on"}, {"threads": 2}),
    "nostart": ({}, {"mip_start": False}),
    "presolve": ({}, {"presolve": "on"}),
    "noshrink": ({}, {}),  # later levels on the first level's model (the former default)
    "mdtsp": ({}, {"relaxation": "mdtsp"}),  # deadlines from MDTSP bounds (the former default)
    "pointcert": ({}, {}),  # front: certificate per point, no reuse (the former default)
    "noreuse": ({}, {}),  # front: certificate per zone, widened models solve every zone again
    "merged": ({}, {}),  # swap rows merged with the arcs staying on an end cell
    "noimprove": ({}, {}),  # the planning schedule as start, without the local improvement
    "nosubset": ({}, {}),  # front: no bounds from the scenario without a late AGV
    "nowitness": ({}, {}),  # front: no witness schedules (nor the zone models they allow)
    "nozonemodel": ({}, {}),  # front: every zone on the scenario's model
    "before": ({}, {}),  # front: none of improve / subset bounds / witnesses / zone models
    "noabsgap": ({}, {}),  # no absolute gap of one value step (HiGHS' 1e-6)
    "noloaded": ({}, {}),  # the levels after G3 without the loaded-slack model
    "lexbefore": ({}, {}),  # neither the value-step gap nor the loaded-slack model
    "nocbs": ({}, {}),  # the G1 level by the MILP alone, without the conflict-based search first
    "nocbstail": ({}, {}),  # the G2 and G4 levels by the MILP alone, not first by the CBS
    "tail4": ({}, {}),  # ... first by capped searches of 4 CPU s each (not 1.5 s)
    "cbs20": ({}, {}),  # the G1 and G3 levels' searches up to 20 CPU s and 5,000 nodes
    "nobeside": ({}, {}),  # the levels' and zones' searches before their MILP, not beside it
    "head8": ({}, {}),  # ... beside it after a head start of 8 s alone (not 1 s)
    "head1": ({}, {}),  # ... after 1 s alone on every model (not 1 s per 10k columns)
    "nog4floor": ({}, {}),  # the G4 level without the per-AGV floor from G1 and G2
    "noprune": ({}, {}),  # front: no arcs fixed by the zones' route caps
    "nopointwit": ({}, {}),  # front: a model's points are no witnesses of the widened one
    "nosubsetcheck": ({}, {}),  # front: the others' optimum solved, not first a reachability
    "frontbefore": ({}, {}),  # front: none of the three (the front before session 6)
    "nosubsetwitness": ({}, {}),  # front: no planning schedule before the others' check
    "nobisect": ({}, {}),  # front: the others' optimum of G2/G4, not a bisection on checks
    "nolexfirst": ({}, {}),  # front: the first zone solved, not the lexicographic optimum
    "holds04": ({}, {}),  # front: witness pool with holds of 0 and 4 s only (before session 7)
    "before7": ({}, {}),  # front: none of session 7's changes (the four variants above)
    "levelbefore": ({}, {}),  # the first level's former stops (no bound stop, widening test)
    "nocbszone": ({}, {}),  # front: every zone by the MILP, none by the capped CBS first
    "nobudgetzone": ({}, {}),  # front: G3 zones above the caps' optimum by the MILP
    "nopairs": ({}, {}),  # the searches without the pairs' bounds (before session 13)
    "g1pairs": ({}, {}),  # ... with them in the G1 searches only
    "before13": ({}, {}),  # none of session 13's: capsfirst, nopairs and head1 at once
    "capsfirst": ({}, {}),  # front: a G3 zone by the caps' search first, then under its budget
    "noothers": ({}, {}),  # no others' G1 by conflict-based search before the model (session 14)
    "nolayers": ({}, {}),  # the searches' low level without the parent's layers (session 15)
    "thread": ({}, {}),  # a solve with a search beside it in HiGHS's thread, not a child process
    "headbymodel": ({}, {}),  # ... in a child, after the head start by model size (not 0.25 s)
    "g1withg3": ({}, {}),  # the G1 level's search by (G1, G3), closing the G3 level too
    "budget3": ({}, {}),  # front: 3 CPU s (not 10) alone per search under a zone's energy budget
    "noknown": ({}, {}),  # every uncapped search searched again, not answered from a known optimum
}


class CaseSet(StrEnum):
    """What the benchmark solves."""

    REFERENCE = "reference"  # scenarios of --instance (a seeded draw plus the slow ones)
    CONGESTION = "congestion"  # the hand-made and generated congestion cases


def run_front(
    instance: Any, scenario: Scenario, name: str, limit: float, formulation: str = "staged"
) -> dict:
    """The exact G1..G4 front of one scenario under variant ``name`` (without the conflict-based
    searches kept from the run before: each variant pays for its own)."""
    with variant_switched(name, FRONT_SWITCHES, VARIANTS[name][0]):
        start = time.perf_counter()
        with timed_solves() as solves, timed_searches() as searches:
            results = solve_scenario_front(
                instance,
                scenario,
                settings=SolverSettings(time_limit=limit),
                formulation=formulation,
            )
        wall = time.perf_counter() - start
    points = sorted(
        (o.G1, o.G2, round(o.G3, 6), round(o.G4, 6))
        for r in results
        if (o := r.objectives) is not None
    )
    first = results[0]
    g1s = [r.objectives.G1 for r in results if r.objectives is not None]
    return {
        "wall": wall,
        "status": first.status,
        "value": tuple(points),
        "points": len(points),
        "G1": min(g1s) if g1s else None,
        "G1_bound": g1_bound(first),
        "gap": first.gap,
        "G1_gap": g1_gap(first) if first.objectives is not None else None,
        "closed_by": closer(first),
        "schedules": sum(r.schedule is not None for r in results),
        "solve": first.stats.get("solve_seconds"),
        "variables": first.stats.get("variables"),
        **where_the_time_went(first.proof.get("search", []), solves),
        **search_time(searches),
    }


@contextlib.contextmanager
def timed_solves() -> Iterator[list[tuple[float, int, str]]]:
    """Every MILP solve inside the block (the front's zones and the smaller scenarios' levels):
    (seconds, columns, the instance name), in order."""
    solves: list[tuple[float, int, str]] = []
    plain = deadlines_module.DeadlineSearch.solve

    def solve(self: Any, handle: Any, weights: dict[str, float]) -> Any:
        outcome = plain(self, handle, weights)
        solves.append((outcome.seconds, int(handle.size()["variables"]), self.instance.name))
        return outcome

    deadlines_module.DeadlineSearch.solve = solve  # type: ignore[method-assign]
    try:
        yield solves
    finally:
        deadlines_module.DeadlineSearch.solve = plain  # type: ignore[method-assign]


@contextlib.contextmanager
def timed_searches() -> Iterator[list[tuple[float, bool]]]:
    """Every conflict-based search inside the block (:func:`matec.search.cbs.cbs_scenario` and
    :func:`matec.search.cbs_budget.cbs_budget`, all called in the solving thread): (wall
    seconds, whether it ran beside a solve, i.e. was given a ``stop()``), in order."""
    searches: list[tuple[float, bool]] = []
    patched = [(cbs_module, "cbs_scenario"), (cbs_budget_module, "cbs_budget")]
    plain = [getattr(module, name) for module, name in patched]

    def timed(search: Callable[..., Any]) -> Callable[..., Any]:
        def run(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return search(*args, **kwargs)
            finally:
                budget = kwargs.get("budget") or kwargs.get("within")
                beside = budget is not None and budget.stop is not None
                searches.append((time.perf_counter() - start, beside))

        return run

    for (module, name), search in zip(patched, plain, strict=True):
        setattr(module, name, timed(search))
    try:
        yield searches
    finally:
        for (module, name), search in zip(patched, plain, strict=True):
            setattr(module, name, search)


def search_time(searches: list[tuple[float, bool]]) -> dict[str, Any]:
    """Per front: its conflict-based searches, the seconds of those alone (no solve beside them:
    the wall they add) and of those beside a solve."""
    return {
        "searches": len(searches),
        "search_alone_s": round(sum(s for s, beside in searches if not beside), 2),
        "search_beside_s": round(sum(s for s, beside in searches if beside), 2),
    }


def where_the_time_went(log: list[str], solves: list[tuple[float, int, str]]) -> dict[str, Any]:
    """Per front: its zone solves and their seconds (the first zone apart), the seconds of the
    smaller scenarios' solves (bounds of the others), the widenings and the largest model."""
    own = [(sec, cols) for sec, cols, key in solves if "-without-" not in key]
    others = [sec for sec, _, key in solves if "-without-" in key]
    return {
        "zone_solves": len(own),
        "first_zone_s": round(own[0][0], 2) if own else None,
        "zones_s": round(sum(sec for sec, _ in own), 2),
        "max_zone_s": round(max((sec for sec, _ in own), default=0.0), 2),
        "others_s": round(sum(others), 2),
        "widenings": sum("widening deadlines" in line for line in log),
        "largest_model": max((cols for _, cols in own), default=0),
    }


def run(
    instance: Any,
    scenario: Scenario,
    name: str,
    options: dict,
    overrides: dict,
    limit: float,
    formulation: str = "staged",
    level_seconds: bool = False,
) -> dict:
    """One lexicographic solve of variant ``name`` under its HiGHS options and overrides
    (``level_seconds``: also the HiGHS seconds of each solve, from a temporary solver log),
    without the conflict-based searches kept from the run before."""
    with variant_switched(name, LEX_SWITCHES, options), tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "highs.log" if level_seconds else None
        settings = SolverSettings(
            **{"time_limit": limit, "log_file": None if log is None else str(log), **overrides}
        )
        start = time.perf_counter()
        result = solve_scenario(instance, scenario, formulation=formulation, settings=settings)
        wall = time.perf_counter() - start
        levels = solve_seconds_of(log) if log is not None else None
    o = result.objectives
    closed = closer(result)
    return {
        "wall": wall,
        "status": result.status,
        "value": None if o is None else (o.G1, round(o.G3, 6), o.G2, round(o.G4, 6)),
        "G1": None if o is None else o.G1,
        "G1_bound": g1_bound(result),
        "gap": result.gap,
        "G1_gap": g1_gap(result),
        "closed_by": closed,
        "solve": result.stats.get("solve_seconds"),
        "variables": result.stats.get("variables"),
        "levels": levels,
    }


def solve_seconds_of(log: Path) -> tuple[float, ...]:
    """The seconds of each HiGHS solve in a solver log (its ``Timing`` lines), in order."""
    if not log.exists():
        return ()
    lines = log.read_text(encoding="utf-8", errors="replace").splitlines()
    return tuple(round(float(x.split()[-1]), 2) for x in lines if x.strip().startswith("Timing"))


def closer(result: Any) -> str | None:
    """Who proved the result: ``proof["closed_by"]``, or for an infeasible result before any
    MILP the structural check or the joint-state probe of the start search."""
    if "closed_by" in result.proof:
        return str(result.proof["closed_by"])
    if result.status != Status.INFEASIBLE:
        return None
    for key, shown in (("structural", "structural"), ("search", "search_probe")):
        if key in result.proof:
            return shown
    return None


def g1_bound(result: Any) -> float | None:
    """The proven lower bound of G1 a result carries: its value when proven optimal, else the
    first level's bound (``proof["first_level_bound"]``: the MILP's dual bound on a model that
    contains the optimum, or the relaxation) or the relaxation bound behind its deadlines
    (``proof["bound"]``); None when infeasible."""
    if result.status == Status.OPTIMAL and result.objectives is not None:
        return float(result.objectives.G1)
    bound = result.proof.get("first_level_bound", {}).get("G1")
    if bound is None:
        bound = result.proof.get("bound", {}).get("G1")
    return None if bound is None else float(bound)


def g1_gap(result: Any) -> float | None:
    """(G1 - its proven lower bound) / G1: the gap of the schedule against :func:`g1_bound`
    (the result's own ``gap`` is the solver's, on a model that may not contain the optimum)."""
    bound = g1_bound(result)
    if result.objectives is None or bound is None:
        return None
    return (result.objectives.G1 - bound) / max(1.0, result.objectives.G1)


def congestion_sample() -> list[tuple[str, Any, Scenario]]:
    """The congestion case set: the named cases, then the generated hard corridors."""
    sample = [(name, inst, sc) for name, (inst, sc) in congestion_cases().items()]
    for seed in GENERATED_SEEDS:
        case = generate_case(seed, family=Family.CORRIDOR, profile=Profile.HARD)
        sample.append((f"generated-corridor-{seed}", case.instance, case.scenario))
    return sample


def start_schedule(instance: Any, scenario: Scenario) -> tuple[str | None, Any]:
    """The incumbent every solve starts from: the planning schedule, else (planning routes
    nobody through) the joint-state probe's; (None, None) when neither has one."""
    planned = prioritized_schedule(instance, scenario, 14)
    if planned is not None:
        return "planner", planned
    probe = probe_scenario(instance, scenario)
    if probe is not None and probe.schedule is not None:
        return "probe", probe.schedule
    return None, None


def lost_incumbent(row: dict) -> bool:
    """True when a start schedule exists but the time-limit result lost a schedule, bound or
    gap (an incumbent must never be lost)."""
    if row["status"] != Status.TIME_LIMIT or row["start_G1"] is None:
        return False
    return row["G1"] is None or row["G1_bound"] is None or row["gap"] is None


def run_congestion(args: argparse.Namespace, names: list[str]) -> None:
    """Lexicographic solves of the congestion case set, per formulation and variant."""
    formulations = [f for f in args.formulations.split(",") if f]
    search_after = None if args.milp_only else SolverSettings.search_after
    rows = []
    sample = congestion_sample()
    for case, instance, scenario in tqdm(sample, desc="cases"):
        source, start = start_schedule(instance, scenario)
        start_g1 = None if start is None else start.values().G1
        for formulation in formulations:
            for name in names:
                options, overrides = VARIANTS[name]
                overrides = {**overrides, "search_after": search_after}
                if args.front:
                    outcome = run_front(instance, scenario, name, args.time_limit, formulation)
                else:
                    outcome = run(
                        instance, scenario, name, options, overrides, args.time_limit, formulation
                    )
                row = {"case": case, "formulation": formulation, "variant": name, **outcome}
                row.update(start=source, start_G1=start_g1)
                row["lost"] = lost_incumbent(row)
                rows.append(row)
                pd.DataFrame(rows).to_csv(args.out, index=False)
    solvers.HIGHS_OPTIONS.clear()
    table = pd.DataFrame(rows)
    shown = ["case", "formulation", "variant", "status", "G1", "G1_bound", "G1_gap", "gap"]
    shown += ["points", "schedules", "wall"] if args.front else ["wall"]
    shown += ["closed_by", "start", "start_G1", "lost"]
    print(table[shown].round({"wall": 1, "gap": 3, "G1_gap": 3}).to_string(index=False))
    mode = "MILP only" if args.milp_only else f"search certificate after {search_after:g} s"
    mode = "front (G1..G4)" if args.front else f"lexicographic, {mode}"
    print(f"\n{mode}; time limit {args.time_limit:g} s per solver call")
    print(f"lost incumbents: {int(table.lost.sum())} of {len(table)}; raw rows: {args.out}")


def readme_keys(instance: Any) -> list[str]:
    """P_init of ``matec solve`` on the instance: the scenarios with non-dominated lower-bound
    vectors (:func:`matec.refine.algorithm.init_mask`), solved first by the README command."""
    from matec.refine.algorithm import bound_table, init_mask

    bounds = bound_table(instance)
    return list(bounds["key"].to_numpy()[init_mask(bounds)])


def readme_additions(instance: Any, points: list[tuple[float, ...]]) -> list[str]:
    """C_add of ``matec solve``: the scenarios outside P_init whose lower-bound vector no point
    of P_init's fronts weakly dominates (:func:`matec.refine.algorithm.algorithm1`)."""
    from matec.pareto import weakly_dominated_mask
    from matec.refine.algorithm import G, bound_table, init_mask

    bounds = bound_table(instance)
    values = bounds[G].to_numpy(float)
    achieved = np.array(points, dtype=float).reshape(-1, len(G))
    covered = weakly_dominated_mask(values, achieved)
    return list(bounds["key"].to_numpy()[~init_mask(bounds) & ~covered])


def sweep_sample(
    instance: Any, n: int, seed: int, hardest: list[str] | None = None
) -> list[tuple[str, str]]:
    """(group, key) of the front sweep without C_add: P_init of the README command, the known
    slow fronts, the ``hardest`` keys (the predictor's ranking, ``scripts/rank_fronts.py``),
    then ``n`` seeded random scenarios (each key once, first group wins)."""
    scenarios = list(enumerate_scenarios(instance, method="direct"))
    picks = sample_indices(len(scenarios), n, seed)
    groups = [("readme", k) for k in readme_keys(instance)]
    groups += [("slow", k) for k in SLOW_FRONTS]
    groups += [("ranked", k) for k in hardest or []]
    groups += [("random", scenarios[i].key) for i in picks]
    seen: set[str] = set()
    out = []
    for group, key in groups:
        if key not in seen:
            seen.add(key)
            out.append((group, key))
    return out


def ranked_keys(rank_csv: Path) -> list[str]:
    """The scenario keys of ``scripts/rank_fronts.py``'s table, hardest first (its order)."""
    return list(read_result_table(rank_csv, "--rank", ("scenario",)).scenario)


def sweep_row(instance: Any, group: str, key: str, name: str, limit: float, rep: int) -> dict:
    """One front of the sweep, with its group, the points as G1..G4 tuples and the load."""
    outcome = run_front(instance, Scenario.from_key(instance, key), name, limit)
    outcome["load"] = round(os.getloadavg()[0], 1)
    return {"group": group, "scenario": key, "rep": rep, "variant": name, **outcome}


def run_sweep(args: argparse.Namespace, names: list[str]) -> None:
    """The front sweep: every variant on P_init, C_add, the slow fronts and a seeded draw
    (``--table-only``: the table of the rows already in ``--out``)."""
    if args.table_only:
        table = read_result_table(args.out, "--out", ("scenario", "variant"))
        for extra in filter(None, args.also.split(",")):  # another run's fronts not in --out
            more = read_result_table(extra, "--also", ("scenario", "variant"))
            table = pd.concat([table, more[~more.scenario.isin(table.scenario)]])
            table.to_csv(args.out, index=False)
        names = [n for n in names if n in set(table.variant)]
        print(sweep_markdown(table, names))
        if args.doc:
            write_sweep_doc(table, names, args)
        return
    instance = load_instance(args.instance)
    rows: list[dict] = []
    readme_points: list[tuple[float, ...]] = []
    done: set[str] = set()
    if args.resume and Path(args.out).exists():  # the fronts already measured by every variant
        rows = read_result_table(args.out, "--out", ("scenario", "value")).to_dict("records")
        for row in rows:
            row["value"] = ast.literal_eval(row["value"])
        runs = pd.DataFrame(rows).groupby("scenario").size()
        done = {k for k, n in runs.items() if n >= len(names) * args.repeat}
        rows = [r for r in rows if r["scenario"] in done]
        readme_points = [
            p
            for r in rows
            if r["group"] == "readme" and r["variant"] == "base" and r["rep"] == 0
            for p in r["value"]
        ]
    hardest = ranked_keys(Path(args.rank))[: args.hardest] if args.hardest else None
    if args.easiest:  # the ranking's bottom, easiest first (checks its predicted-fast classes)
        hardest = [*(hardest or []), *ranked_keys(Path(args.rank))[::-1][: args.easiest]]
    todo = [(g, k) for g, k in sweep_sample(instance, args.n, args.seed, hardest) if k not in done]
    while todo:
        for group, key in tqdm(todo, desc="fronts"):
            for rep in range(args.repeat):
                for name in names:
                    rows.append(sweep_row(instance, group, key, name, args.time_limit, rep))
                    pd.DataFrame(rows).to_csv(args.out, index=False)
                    if group == "readme" and name == "base" and rep == 0:
                        readme_points += [p for p in rows[-1]["value"]]
            done.add(key)
        todo = [
            ("readme-add", k)
            for k in readme_additions(instance, readme_points)
            if k not in done and ("readme-add", k) not in todo
        ]
    table = pd.DataFrame(rows)
    print(sweep_markdown(table, names))
    if args.doc:
        write_sweep_doc(table, names, args)
    print(f"raw rows: {args.out}")


def sweep_summary(table: pd.DataFrame, names: list[str]) -> pd.DataFrame:
    """Per variant: fronts, proven, over the target (or unproven), median / max wall, and the
    fronts equal to the base's."""
    per = table.groupby(["scenario", "variant"], as_index=False).agg(
        wall=("wall", "median"), status=("status", "first"), value=("value", "first")
    )
    base = per[per.variant == "base"].set_index("scenario")
    out = []
    for name in names:
        sub = per[per.variant == name].set_index("scenario")
        slow = (sub.wall > SWEEP_TARGET) | (sub.status != "optimal")
        same = sum(str(sub.value[k]) == str(base.value[k]) for k in sub.index if k in base.index)
        out.append(
            {
                "variant": name,
                "fronts": len(sub),
                "proven": int((sub.status == "optimal").sum()),
                f"over {SWEEP_TARGET:g} s or unproven": int(slow.sum()),
                "median s": round(float(sub.wall.median()), 1),
                "max s": round(float(sub.wall.max()), 1),
                "same front as base": f"{same}/{len(sub)}",
            }
        )
    return pd.DataFrame(out)


def markdown_table(frame: pd.DataFrame) -> str:
    """A data frame as a Markdown table (header, separator, one line per row)."""
    head = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "|" + "---|" * len(frame.columns)
    body = ["| " + " | ".join(str(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def sweep_markdown(table: pd.DataFrame, names: list[str]) -> str:
    """The sweep's summary and the fronts over the target in any variant, as Markdown."""
    summary = sweep_summary(table, names)
    per = table.groupby(["group", "scenario", "variant"], as_index=False).agg(
        wall=("wall", "median"), status=("status", "first"), points=("points", "first")
    )
    slow_keys = per[(per.wall > SWEEP_TARGET) | (per.status != "optimal")].scenario.unique()
    lines = [markdown_table(summary), ""]
    if len(slow_keys):
        wide = per[per.scenario.isin(slow_keys)].copy()
        wide["cell"] = [
            f"{w:.1f}" + ("" if st == "optimal" else " (not proven)")
            for w, st in zip(wide.wall, wide.status, strict=True)
        ]
        pivot = wide.pivot(index=["group", "scenario"], columns="variant", values="cell")[names]
        points = wide[wide.variant == "base"].set_index(["group", "scenario"]).points
        pivot.insert(0, "points (base)", points)
        pivot = pivot.reset_index()
        pivot["scenario"] = "`" + pivot.scenario.str.replace("|", "\\|", regex=False) + "`"
        lines += [
            f"Fronts over {SWEEP_TARGET:g} s or not proven in some variant (wall s):",
            "",
            markdown_table(pivot),
            "",
        ]
    groups = table[table.variant == "base"].groupby("group").scenario.nunique()
    lines.append(
        "Scenarios per group: "
        + ", ".join(f"{g} {n}" for g, n in groups.items())
        + f"; load {table.load.min():g}-{table.load.max():g} on 2 cores."
    )
    return "\n".join(lines) + "\n"


def check_sweep_doc(doc: Path) -> None:
    """Refuse a ``--doc`` that cannot take the sweep's table, before any work."""
    try:
        text = doc.read_text(encoding="utf-8")
    except OSError as error:
        raise MatecInputError("--doc", f"cannot read {doc}: {error.strerror}") from None
    if SWEEP_BEGIN not in text or SWEEP_END not in text:
        raise MatecInputError("--doc", f"{doc} has no {SWEEP_BEGIN} ... {SWEEP_END} section")


def write_sweep_doc(table: pd.DataFrame, names: list[str], args: argparse.Namespace) -> None:
    """Replace the section between the sweep's markers in ``args.doc`` (the command above it)."""
    doc = Path(args.doc)
    check_sweep_doc(doc)
    text = doc.read_text(encoding="utf-8")
    head, rest = text.split(SWEEP_BEGIN, 1)
    _, tail = rest.split(SWEEP_END, 1)
    ranked = f"--hardest {args.hardest} " if args.hardest else ""
    ranked += f"--easiest {args.easiest} " if args.easiest else ""
    ranked += f"--rank {args.rank} " if ranked else ""
    command = (
        f"python scripts/bench_milp_tuning.py --sweep --n {args.n} --seed {args.seed} {ranked}"
        f"--variants {','.join(names)} --time-limit {args.time_limit:g} --out {args.out} "
        f"--doc {args.doc}"
    )
    block = f"`{command}`\n\n{sweep_markdown(table, names)}"
    doc.write_text(f"{head}{SWEEP_BEGIN}\n{block}{SWEEP_END}{tail}", encoding="utf-8")


#: the wall time issue 16 asks of a solve, by objective: a lexicographic optimum, a front
TARGET_SECONDS = {"lex": 5.0, "front": 20.0}


def print_summary(table: pd.DataFrame, names: list[str], target: float) -> None:
    """Print the wall time per scenario and variant (the median over repetitions), then per
    variant the median, mean and max, the median ratio to ``base``, how many runs ended under
    ``target`` seconds, how many were proven and how many found ``base``'s value."""
    if table.rep.nunique() > 1:  # per scenario and variant the median over the repetitions
        table = table.groupby(["scenario", "variant"], as_index=False).agg(
            wall=("wall", "median"), status=("status", "first"), value=("value", "first")
        )
    wide = table.pivot(index="scenario", columns="variant", values="wall")[names]
    print(wide.round(2).to_string())
    base = table[table.variant == "base"].set_index("scenario")
    under = f"< {target:g} s"
    print(
        f"\n{'variant':>10} {'median':>7} {'mean':>7} {'max':>7} {'ratio med':>9} "
        f"{under:>7} {'proven':>6} {'same opt':>8}"
    )
    for name in names:
        sub = table[table.variant == name].set_index("scenario")
        ratio = (sub.wall / base.wall).dropna()
        same = sum(sub.value[k] == base.value[k] for k in sub.index)
        print(
            f"{name:>10} {sub.wall.median():7.2f} {sub.wall.mean():7.2f} {sub.wall.max():7.2f} "
            f"{statistics.median(ratio):9.2f} {(sub.wall < target).sum():7d} "
            f"{(sub.status == 'optimal').sum():6d} {same:4d}/{len(sub)}"
        )


def print_summary_of(args: argparse.Namespace) -> None:
    """``--table-only`` without ``--sweep``: :func:`print_summary` of the rows in ``--out``
    (a run of this script), its variants in their order there."""
    path = Path(args.out)
    if not path.is_file():
        raise MatecInputError("--out", f"{path} is not a file of rows of this script")
    try:
        table = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise MatecInputError("--out", f"{path} is not a CSV: {error}") from None
    missing = {"scenario", "rep", "variant", "wall", "status", "value"} - set(table.columns)
    if missing or "base" not in set(table.variant):
        raise MatecInputError("--out", f"{path} lacks columns {sorted(missing)} or variant base")
    names = ["base"] + [v for v in dict.fromkeys(table.variant) if v != "base"]
    print_summary(table, names, TARGET_SECONDS["front" if args.front else "lex"])


#: the options that only ``--sweep`` reads (their help starts with "sweep")
SWEEP_OPTIONS = ("--doc", "--table-only", "--hardest", "--also", "--easiest", "--rank", "--resume")


def check_sweep_options(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse an option that would be ignored (:func:`~matec.commands.arguments.refuse_given`):
    a sweep option without ``--sweep``, ``--rank`` without ``--hardest`` or ``--easiest``,
    ``--also`` without ``--table-only``."""
    if not args.sweep:
        ignored = [o for o in SWEEP_OPTIONS if o != "--table-only"]
        refuse_given(parser, args, ignored, "is read only with --sweep")
    if not (args.hardest or args.easiest):
        refuse_given(parser, args, ["--rank"], "is read only with --hardest or --easiest")
    if not args.table_only:  # a run's sweep ignored it
        refuse_given(parser, args, ["--also"], "is read only with --table-only")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instance", default=str(ROOT / "instances" / "paper-10x10-5t-3a.json"))
    parser.add_argument(
        "--n", type=nonnegative_int, default=9, help="random scenarios besides the slow ones"
    )
    parser.add_argument("--seed", type=nonnegative_int, default=1)
    parser.add_argument("--time-limit", type=positive_seconds, default=60.0)
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--no-slow", action="store_true", help="leave out the known slow ones")
    parser.add_argument("--keys", default="", help="'/'-separated scenario keys instead")
    parser.add_argument("--front", action="store_true", help="exact fronts, not lex optima")
    parser.add_argument(
        "--objective", choices=("lex", "front"), default="lex", help="front: as --front"
    )
    parser.add_argument("--repeat", type=positive_int, default=1, help="runs of the whole sample")
    parser.add_argument(
        "--level-seconds", action="store_true", help="lex: print HiGHS seconds per solve"
    )
    parser.add_argument("--out", default="milp_tuning_bench.csv")
    parser.add_argument("--cases", choices=[c.value for c in CaseSet], default=CaseSet.REFERENCE)
    parser.add_argument("--formulations", default="staged", help="congestion: e.g. staged,paper")
    parser.add_argument("--milp-only", action="store_true", help="congestion: no search closing")
    parser.add_argument(
        "--sweep",
        action="store_true",
        help="fronts of P_init and C_add of matec solve, the slow fronts and --n random ones",
    )
    parser.add_argument("--doc", default="", help="sweep: write the table into this Markdown")
    parser.add_argument(
        "--table-only",
        action="store_true",
        help="the summary (with --sweep: the sweep's table) of the rows in --out, no runs",
    )
    parser.add_argument(
        "--hardest",
        type=nonnegative_int,
        default=0,
        help="sweep: also the N scenarios ranked hardest in --rank, before the random ones",
    )
    parser.add_argument(
        "--also",
        default="",
        help="sweep --table-only: add these CSVs' fronts that --out lacks (written to --out)",
    )
    easiest = "sweep: also the N scenarios ranked easiest in --rank, after the hardest"
    parser.add_argument("--easiest", type=nonnegative_int, default=0, help=easiest)
    parser.add_argument(
        "--rank",
        default=str(ROOT / "docs" / "data" / "front_rank.csv"),
        help="sweep: scripts/rank_fronts.py rows (default docs/data/front_rank.csv)",
    )
    parser.add_argument(
        "--resume", action="store_true", help="sweep: keep the fronts --out has for every variant"
    )
    args = parse_checked(parser, files=("--out",))
    check_sweep_options(parser, args)
    args.front = args.front or args.objective == "front"
    names = ["base"] + [v for v in args.variants.split(",") if v and v != "base"]
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        raise MatecInputError("--variants", f"unknown {unknown}; choose from {list(VARIANTS)}")
    if args.doc:
        check_sweep_doc(Path(args.doc))
    if args.sweep:
        run_sweep(args, names)
        return
    if args.table_only:
        print_summary_of(args)
        return
    if args.cases == CaseSet.CONGESTION:
        run_congestion(args, names)
        return
    instance = load_instance(args.instance)
    if args.keys:
        sample = [Scenario.from_key(instance, k) for k in args.keys.split("/")]
    else:
        scenarios = list(enumerate_scenarios(instance, method="direct"))
        picks = sample_indices(len(scenarios), args.n, args.seed)
        slow = [] if args.no_slow else SLOW
        sample = [Scenario.from_key(instance, k) for k in slow] + [scenarios[i] for i in picks]
    rows = []
    runs = [(rep, scenario) for rep in range(args.repeat) for scenario in sample]
    for rep, scenario in tqdm(runs, desc="scenarios"):
        for name in names:
            options, overrides = VARIANTS[name]
            if args.front:
                outcome = run_front(instance, scenario, name, args.time_limit)
            else:
                outcome = run(
                    instance,
                    scenario,
                    name,
                    options,
                    overrides,
                    args.time_limit,
                    level_seconds=args.level_seconds,
                )
            outcome["load"] = round(os.getloadavg()[0], 1)
            rows.append({"scenario": scenario.key, "rep": rep, "variant": name, **outcome})
            pd.DataFrame(rows).to_csv(args.out, index=False)
    solvers.HIGHS_OPTIONS.clear()
    table = pd.DataFrame(rows)
    if args.level_seconds:
        shown = ["scenario", "rep", "variant", "wall", "solve", "levels", "load"]
        print(table[shown].round({"wall": 1, "solve": 1}).to_string(index=False) + "\n")
    print_summary(table, names, TARGET_SECONDS["front" if args.front else "lex"])
    print(f"raw rows: {args.out}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_milp_tuning.py"))
