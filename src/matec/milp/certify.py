"""Closing a stalled MILP by the joint-state search's proof, on scenarios small enough for it.

On a tiny scenario a MILP may hold the optimal schedule and still sit at its time limit with a
large gap: its LP bound is weak where conflicts decide everything (three AGVs in one corridor,
one workstation at a dead end). The joint-state search (:mod:`matec.search.joint`) proves the
optimum of exactly these scenarios in seconds, so the solve layer uses it as a *certificate*:

* **When.** A scenario is *certifiable* (:func:`certifiable`) when the objective is
  lexicographic or a single objective (the search offers no weighted sums) and the search is
  sure to end with a proof: the product of its per-AGV automaton sizes, an upper bound on the
  joint states it can store, is at most :data:`CERTIFY_MAX_STATES` (the automata are built only
  when their size bound :func:`~matec.search.joint.probe_size` is at most
  :data:`CERTIFY_MAX_LOCAL`, a few milliseconds). Then every MILP solver call gets at most
  ``SolverSettings.search_after`` seconds, the levels stop at the first one the MILP has not
  proven (a lexicographic result is proven only when every level is) and no new level starts
  once ``search_after`` seconds are spent in all, and :func:`close_by_search` runs the search.
* **Why it is a proof.** The search's optimum is the exact lexicographic optimum over all valid
  schedules at every horizon (A* with a consistent heuristic over the finite joint graph, whose
  start-terminal paths are the canonical schedules; the proof is the docstring of
  :mod:`matec.search.joint`), hence a lower bound of every level that no schedule beats.
* **What the result says.** If the MILP's own schedule (validated, objectives recomputed) has
  the search's values in every level, it *is* optimal: the result keeps the MILP's schedule and
  says the bound came from the search (``proof["closed_by"] = "search_bound"``). If the MILP's
  best schedule is worse, or it has none, the result carries the search's validated schedule
  (``"search_schedule"``; the MILP's values are kept in ``proof["milp_values"]``, never below the
  optimum). If the search proves that no schedule exists, the result is ``infeasible``. A search
  that stops at its state budget (possible only in the G4 labels) changes nothing: the MILP's
  ``time_limit`` result stands.

The MILP is never credited with a proof it did not make: ``proof["closed_by"]`` and the
certificate say which part came from where, and ``SolverSettings.search_after = None`` (CLI
``--milp-only``) switches the certificate off.
"""

from __future__ import annotations

import time
from dataclasses import replace
from enum import StrEnum
from typing import Any

from matec.instance import Instance
from matec.milp.checked import check_schedule
from matec.milp.formulation import MilpResult, SolverSettings
from matec.scenario import Scenario
from matec.vocabulary import Status

#: the automata are built (to count the joint states) only below this summed size bound
CERTIFY_MAX_LOCAL = 3_000
#: certifiable when the joint space has at most this many states (the search then ends with a
#: proof of the first three levels; about a minute in the worst case, usually milliseconds)
CERTIFY_MAX_STATES = 1_000_000


class ClosedBy(StrEnum):
    """Who proved a result's optimality or infeasibility (``proof["closed_by"]``)."""

    MILP = "milp"  # the MILP alone
    SEARCH_BOUND = "search_bound"  # the MILP's schedule, optimal by the search's lower bound
    SEARCH_SCHEDULE = "search_schedule"  # the search's schedule and proof (the MILP stalled)
    CBS = "cbs"  # the G1 and/or G3 level proven by conflict-based search, the others by the MILP


def level_order(objective: str) -> tuple[str, ...]:
    """The objectives compared, in order, for a lexicographic or single-objective solve."""
    from matec.milp.levels import LEX_ORDER

    return LEX_ORDER if objective == "lex" else (objective,)


def certifiable(
    instance: Instance, scenario: Scenario, objective: str, settings: SolverSettings
) -> bool:
    """True when a stalled MILP of this scenario may be closed by the search (module docstring)."""
    from matec.search.joint import build_joint, probe_size

    if settings.search_after is None or objective == "weighted":
        return False
    if probe_size(instance, scenario) > CERTIFY_MAX_LOCAL:
        return False
    return build_joint(instance, scenario).bound <= CERTIFY_MAX_STATES


def search_settings(settings: SolverSettings) -> SolverSettings:
    """The settings of a certifiable scenario's MILP: at most ``search_after`` s per call."""
    assert settings.search_after is not None
    limit = settings.search_after
    if settings.time_limit is not None:
        limit = min(limit, settings.time_limit)
    return replace(settings, time_limit=limit)


def close_by_search(
    instance: Instance, scenario: Scenario, objective: str, milp: MilpResult, started: float
) -> MilpResult:
    """The MILP's unproven result closed by the joint-state search (see the module docstring)."""
    from matec.search.joint import SearchStatus, search_scenario

    search = search_scenario(
        instance, scenario, objective=objective, max_states=CERTIFY_MAX_STATES, budgeted=True
    )
    stats = {
        **milp.stats,
        "search_states": search.states,
        "search_seconds": search.seconds,
        "total_seconds": time.perf_counter() - started,
    }
    proof: dict[str, Any] = {**milp.proof, "search_certificate": search.certificate}
    stalled = f"the MILP stopped at its time limit ({milp.certificate})"
    if search.status == SearchStatus.INFEASIBLE:
        if milp.schedule is not None:
            return replace(
                milp,
                status=Status.ERROR,
                certificate=f"the MILP's schedule contradicts the search: {search.certificate}",
                stats=stats,
                proof=proof,
            )
        return MilpResult(
            status=Status.INFEASIBLE,
            objectives=None,
            schedule=None,
            gap=None,
            horizon=0,
            certificate=f"{search.certificate}; {stalled}",
            stats=stats,
            proof={**proof, "closed_by": ClosedBy.SEARCH_SCHEDULE},
            scenario=milp.scenario,
            formulation=milp.formulation,
        )
    if search.status != SearchStatus.OPTIMAL or search.schedule is None:
        return replace(milp, stats=stats, proof=proof)
    names = level_order(objective)
    best = search.schedule.values().as_dict()
    optimum = tuple(best[n] for n in names)
    shown = ", ".join(f"{n} = {best[n]:g}" for n in names)
    if milp.schedule is not None:
        have = milp.schedule.values().as_dict()
        proof["milp_values"] = have
        if tuple(have[n] for n in names) == optimum:
            return replace(
                milp,
                status=Status.OPTIMAL,
                schedule=milp.schedule.with_values(milp.schedule.values(), status=Status.OPTIMAL),
                gap=0.0,
                certificate=(
                    f"optimal ({objective}: {shown}): the MILP's schedule attains the lower "
                    f"bound proven by the joint-state search ({search.certificate}); the MILP "
                    "alone stopped at its time limit"
                ),
                stats=stats,
                proof={**proof, "closed_by": ClosedBy.SEARCH_BOUND},
            )
    checked = check_schedule(search.schedule, instance, search.schedule.values())
    if checked.error is not None or checked.objectives is None:
        return replace(milp, status=Status.ERROR, certificate=str(checked.error), stats=stats)
    return MilpResult(
        status=Status.OPTIMAL,
        objectives=checked.objectives,
        schedule=checked.schedule.with_values(checked.objectives, status=Status.OPTIMAL),
        gap=0.0,
        horizon=int(checked.objectives.G2),
        certificate=(
            f"optimal ({objective}: {shown}): schedule and proof by the joint-state search "
            f"({search.certificate}); {stalled}"
        ),
        stats=stats,
        proof={**proof, "closed_by": ClosedBy.SEARCH_SCHEDULE},
        scenario=milp.scenario,
        formulation=milp.formulation,
    )
