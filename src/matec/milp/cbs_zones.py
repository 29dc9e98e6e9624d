"""A front's zone answered by conflict-based search with per-AGV caps, at every horizon.

A zone of the epsilon-constraint front (:func:`matec.milp.zones.front_in_model`) bounds some of
G2..G4. Its bounds of the maxima are per-AGV caps: ``G2 <= u`` is "every AGV finishes by
``u``", ``G4 <= u`` is "every AGV's energy is at most ``u``" (with ``per_second`` energy each
running second costs at least the smaller rate, so such an AGV also finishes by ``u / rate``).
:func:`matec.search.cbs.cbs_scenario` searches exactly the schedules within such caps — at every
horizon, not inside a model's deadlines — for the lexicographic ``(G1, G3)`` optimum.

:func:`zone_by_cbs` returns the zone's lexicographic ``(G1, G3, G2, G4)`` minimiser, or that
the zone is empty, or None (a search stopped at its budget: the zone is left to the MILP):

1. ``(G1, G3)``: the caps' optimum ``S``. None left: the zone is empty (no schedule at any
   horizon meets its caps). A zone bounding ``G3 <= u`` too bounds G1: under ``per_second``
   energy ``G3 >= E_UL G1 + X`` with ``X`` the least loaded excess
   (:func:`matec.milp.levels.least_excess_energy`), so ``G1 <= (u - X) / E_UL``; the search
   stops as empty once its bound passes that. The zone is answered by ``S`` when ``S`` meets
   ``G3 <= u``: every schedule of the zone is within the caps, so none precedes ``S`` in
   ``(G1, G3)``. Otherwise (or when that search stopped) the search under the energy budget
   ``u`` (:func:`matec.search.cbs_budget.cbs_budget`, per-AGV caps from :func:`budget_caps`)
   gives the least ``(G1, G3)`` of the zone's schedules, or proves it empty; the steps below
   then search under that budget too (a tighter-capped schedule outside it would not be of
   the zone). By default (:data:`CBS_BUDGET_FIRST`) the search under the budget runs first,
   and the caps alone only where it stopped: on the fronts measured, the caps' optimum of a
   ``G3`` zone was above its bound while the budget's search answered in under a second.
2. ``G2``, descending: with the finish cap ``v - 1`` (``v`` the incumbent's G2) the search either
   finds a schedule of the same ``(G1, G3)`` (the new incumbent) or proves every schedule so
   capped worse in ``(G1, G3)`` — its bound passes ``(G1*, G3* + one energy unit)``, or nothing
   is left — so the level is ``v``.
3. ``G4`` the same way, with the finish cap ``G2*`` and energy caps ``w - unit``.

The point is non-dominated at every horizon (the zone is a down-set: a schedule weakly better
in all four lies in the zone and would precede it lexicographically) and has the least ``G1``
of the zone, which is all the zone search and its certificate ask of a zone
(:func:`matec.milp.solve.lex_first_zone`); the record is proven at every horizon. Every
schedule returned is validated by the search itself (its objectives recomputed).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from math import floor
from typing import TYPE_CHECKING

from matec.milp import horizon as hz
from matec.milp.deadlines import DeadlineSearch
from matec.milp.levels import later_level_floor, least_excess_energies, least_excess_energy
from matec.milp.zone_pruning import others_part
from matec.milp.zones import ZoneRecord
from matec.schedule import Schedule
from matec.search.cbs import Budget

if TYPE_CHECKING:
    from matec.search.cbs import CBSResult

#: Answer a front's zones by conflict-based search before the MILP (benchmark variant ``nocbszone``)
CBS_ZONES = True
#: ... a ``G3 <= u`` zone above the caps' optimum by the search under that energy budget
#: (:mod:`matec.search.cbs_budget`; benchmark variant ``nobudgetzone``)
CBS_BUDGET_ZONES = True
#: ... and searches such a zone under its energy budget first, before the caps alone (their
#: optimum is mostly above the bound; benchmark variant ``capsfirst``)
CBS_BUDGET_FIRST = True
#: expanded nodes and CPU seconds of each conflict-based search of a zone (beyond: the MILP)
CBS_ZONE_NODES = 2_000
CBS_ZONE_SECONDS = 4.0
#: CPU seconds of a search under a zone's energy budget (its nodes cost more: whole frontiers)
CBS_BUDGET_SECONDS = 10.0
#: ... only where the automata are small (the joint-state probe's size bound)
CBS_ZONE_MAX_LOCAL = 40_000
#: what a capped search returns when no schedule within its caps (and stop) exists
EMPTY = "empty"


@dataclass(frozen=True)
class Caps:
    """Per-AGV caps of a search: finish by ``finish_by`` s, energy at most ``energy_by`` J;
    ``agv_finish_by``: tighter finish caps of some AGVs that the energy cap implies;
    ``total_energy_by``: the AGVs' energies sum to at most that (J; a budget, no per-AGV cap)."""

    finish_by: int | None
    energy_by: float | None
    agv_finish_by: dict[str, int] = field(default_factory=dict)
    total_energy_by: float | None = None


def zone_caps(search: DeadlineSearch, limits: dict[str, float]) -> Caps | None:
    """The per-AGV caps that ``limits``' G2 / G4 bounds are (None: a G4 bound without a
    finish cap, which the search needs with an energy cap: ``per_metre`` energy).

    With ``per_second`` energy an AGV using at most ``u`` J runs at most ``u / rate`` s at the
    smaller rate, and at most ``(u - X_a) / E_UL`` s where the excess bound ``X_a`` exists
    (:func:`matec.milp.levels.least_excess_energies`: ``E_a >= E_UL T_a + X_a``)."""
    p = search.instance.parameters
    finish = floor(limits["G2"] + 1e-9) if "G2" in limits else None
    energy = limits.get("G4")
    if energy is None:
        return Caps(finish, None)
    if p.energy_model != "per_second":
        return None if finish is None else Caps(finish, energy)
    slowest = floor(energy / min(p.energy_loaded, p.energy_unloaded) + 1e-9)
    finish = slowest if finish is None else min(finish, slowest)
    excess = least_excess_energies(search) or {}
    each = {a: floor((energy - x) / p.energy_unloaded + 1e-9) for a, x in excess.items()}
    return Caps(finish, energy, {a: v for a, v in each.items() if v < finish})


def zone_by_cbs(
    search: DeadlineSearch,
    zone: tuple[float, ...],
    limits: dict[str, float],
    budget: Budget | None = None,
) -> ZoneRecord | None:
    """The zone's conclusion by conflict-based search, proven at every horizon, or None (module
    docstring; the MILP then solves the zone). ``budget``: that of each search (default:
    :data:`CBS_ZONE_NODES` with :data:`CBS_ZONE_SECONDS`, or :data:`CBS_BUDGET_SECONDS` under
    an energy budget)."""
    from matec.search.joint import probe_size

    if not CBS_ZONES or set(limits) - {"G2", "G3", "G4"}:
        return None
    if probe_size(search.instance, search.scenario) > CBS_ZONE_MAX_LOCAL:
        return None
    caps = zone_caps(search, limits)
    if caps is None:
        return None
    above = None
    if "G3" in limits and (g1 := g1_cap(search, limits["G3"])) is not None:
        above = (g1 + 1, None)
    budgeted = (
        replace(caps, total_energy_by=limits["G3"]) if "G3" in limits and CBS_BUDGET_ZONES else None
    )
    found = None
    if budgeted is not None and CBS_BUDGET_FIRST:  # tried once: not again after the caps
        found = _search(search, budgeted, above, budget)
        caps, budgeted = (caps if found is None else budgeted), None
    if found is None:
        found = _search(search, caps, above, budget)
    if found is None and budgeted is not None:
        caps, found = budgeted, _search(search, budgeted, above, budget)
        budgeted = None
    if found is None:
        return None
    if not isinstance(found, Schedule):  # EMPTY
        search.log.append(f"zone {limits} empty by conflict-based search (every horizon)")
        return ZoneRecord(zone, limits, proven=True)
    schedule = found
    values = schedule.values()
    if "G3" in limits and limits["G3"] + hz.tolerance(limits["G3"]) < values.G3:
        search.log.append(f"zone {limits}: the caps' (G1, G3) optimum is above its G3 bound")
        if budgeted is None:
            return None
        caps, found = budgeted, _search(search, budgeted, above, budget)
        if found is None:
            search.log.append(f"zone {limits}: the search under its energy budget stopped")
            return None
        if not isinstance(found, Schedule):
            search.log.append(f"zone {limits} empty by the search under its energy budget")
            return ZoneRecord(zone, limits, proven=True)
        schedule = found
    best = tie_break(search, caps, schedule, budget)
    if best is None:
        return None
    search.log.append(
        f"zone {limits} by conflict-based search: {best.values().as_dict()} (every horizon)"
    )
    return ZoneRecord(zone, limits, best.values(), best, proven=True)


def g1_cap(search: DeadlineSearch, g3: float) -> int | None:
    """The largest G1 of any schedule with ``G3 <= g3``: ``G3 >= E_UL G1 + excess``
    (:func:`matec.milp.levels.least_excess_energy`; None: no such argument)."""
    excess = least_excess_energy(search)
    if excess is None:
        return None
    return floor((g3 - excess) / search.instance.parameters.energy_unloaded + 1e-9)


def _search(
    search: DeadlineSearch,
    caps: Caps,
    above: tuple[int, float | None] | None = None,
    budget: Budget | None = None,
) -> Schedule | str | None:
    """One capped search: its ``(G1, G3)`` optimum, :data:`EMPTY` (none within the caps, or with
    ``above`` none below that ``(G1, G3)``; ``G3`` None: below that G1), or None (stopped at
    its ``budget``, default :data:`CBS_ZONE_NODES` and :data:`CBS_ZONE_SECONDS`)."""
    from matec.search.cbs import cbs_scenario

    if caps.total_energy_by is not None:
        return _budget_search(search, caps, above, budget)
    budget = budget or Budget(CBS_ZONE_NODES, CBS_ZONE_SECONDS)
    found = cbs_scenario(
        search.instance,
        search.scenario,
        budget=budget,
        with_g3=True,
        stop_at_g1=None if above is None else above[0],
        stop_at_g3=None if above is None else above[1],
        finish_by=caps.finish_by,
        energy_by=caps.energy_by,
        agv_finish_by=caps.agv_finish_by,
    )
    return _conclusion(found, above)


def _conclusion(found: CBSResult, above: tuple[int, float | None] | None) -> Schedule | str | None:
    """What a capped search's result says: its schedule, :data:`EMPTY` or None (stopped)."""
    from matec.search.cbs import CBSStatus

    if found.status == CBSStatus.INFEASIBLE:
        return EMPTY
    if found.status == CBSStatus.OPTIMAL and found.schedule is not None:
        return found.schedule
    if above is not None and found.bound_g1 is not None:
        g1, g3 = above
        if found.bound_g1 > g1 or (
            found.bound_g1 == g1
            and (
                g3 is None
                or (found.bound_g3 is not None and found.bound_g3 >= g3 - hz.tolerance(g3))
            )
        ):
            return EMPTY  # every capped schedule is at least ``above`` in (G1, G3)
    return None


def tie_break(
    search: DeadlineSearch, caps: Caps, schedule: Schedule, budget: Budget | None = None
) -> Schedule | None:
    """The least G2, then G4, among the capped schedules of ``schedule``'s ``(G1, G3)``
    (descending by capped searches, each within ``budget``, default that of :func:`_search`;
    None: one stopped at its budget). A level whose value
    attains the lexicographic solve's floor given the levels before
    (:func:`matec.milp.levels.later_level_floor`: a lower bound of every schedule with those
    values, G4 by the per-AGV argument) needs no search."""
    from matec.search.automaton import energy_unit

    unit = float(energy_unit(search.instance))
    best = schedule
    key = (round(best.values().G1), best.values().G3)
    for name in ("G2", "G4"):
        while True:
            v = best.values()
            fixed = {"G1": v.G1, "G3": v.G3, **({"G2": v.G2} if name == "G4" else {})}
            floor = later_level_floor(search, name, fixed, proven=True)
            if v.as_dict()[name] <= floor + hz.tolerance(floor):
                break  # attains a lower bound of every schedule with these values: proven
            tighter = (
                replace(caps, finish_by=round(v.G2) - 1)
                if name == "G2"
                else replace(caps, finish_by=round(v.G2), energy_by=v.G4 - unit)
            )
            found = _search(search, tighter, (round(v.G1), v.G3 + unit), budget)
            if not isinstance(found, Schedule):  # stopped: None, or EMPTY: the level is proven
                if found is None:
                    return None
                break
            w = found.values()
            if (round(w.G1), w.G3) != key:  # its (G1, G3) is worse: the level is proven
                break
            best = found
    return best


def budget_caps(
    search: DeadlineSearch, caps: Caps
) -> tuple[dict[str, int], dict[str, float]] | str | None:
    """Per busy AGV a finish cap and an energy cap (J) that every schedule within ``caps`` (a
    budget ``G3 <= u``) meets, or :data:`EMPTY` (some AGV alone cannot meet them), or None (no
    finite finish cap: ``per_metre`` energy without a ``G2`` bound).

    An AGV's energy is at most the zone's G4 bound and at most ``u`` less the other AGVs' least
    energies within the caps (or the bound of their part as a whole where it is larger,
    :meth:`~matec.milp.deadlines.DeadlineSearch.others_least`); under ``per_second`` its
    running time is at most ``(cap - X_a) / E_UL`` (``X_a`` its least loaded excess,
    :func:`matec.milp.levels.least_excess_energies`; without it the smaller rate bounds every
    second) and at most the G1 cap
    (:func:`g1_cap`) less the others' least times (or their part's bound)."""
    from matec.search.cbs_budget import least_alone

    assert caps.total_energy_by is not None
    p = search.instance.parameters
    u = caps.total_energy_by
    busy = [a for a, tasks in search.scenario.items() if tasks]
    excess = least_excess_energies(search) or {}
    slowest = min(p.energy_loaded, p.energy_unloaded)

    def finish_caps(energy: dict[str, float]) -> dict[str, int] | None:
        out = {}
        for a in busy:
            each = [caps.finish_by, caps.agv_finish_by.get(a)]
            if p.energy_model == "per_second":
                each.append(
                    floor((energy[a] - excess[a]) / p.energy_unloaded + 1e-9)
                    if a in excess
                    else floor(energy[a] / slowest + 1e-9)
                )
            known = [f for f in each if f is not None]
            if not known:
                return None
            out[a] = min(known)
        return out

    energy = {a: u if caps.energy_by is None else min(u, caps.energy_by) for a in busy}
    finish = finish_caps(energy)
    if finish is None:
        return None
    alone = least_alone(search.instance, search.scenario, finish, energy)
    if alone is None:
        return EMPTY
    whole = search.others_least()  # the others' part as a whole, where it is bounded
    least = {a: others_part(alone, a, whole) for a in busy}
    energy = {a: min(energy[a], u - least[a][1]) for a in busy}
    tighter = finish_caps(energy)
    assert tighter is not None
    g1 = g1_cap(search, u)
    for a in busy:
        finish[a] = min(finish[a], tighter[a])
        if g1 is not None:
            finish[a] = min(finish[a], floor(g1 - least[a][0]))
    return finish, energy


def _budget_search(
    search: DeadlineSearch,
    caps: Caps,
    above: tuple[int, float | None] | None,
    budget: Budget | None = None,
) -> Schedule | str | None:
    """:func:`_search` for caps with an energy budget (:mod:`matec.search.cbs_budget`; default
    budget :data:`CBS_ZONE_NODES` and :data:`CBS_BUDGET_SECONDS`)."""
    from matec.search.cbs_budget import cbs_budget

    each = budget_caps(search, caps)
    if each is None or isinstance(each, str):
        return each
    finish, energy = each
    assert caps.total_energy_by is not None
    budget = budget or Budget(CBS_ZONE_NODES, CBS_BUDGET_SECONDS)
    found = cbs_budget(
        search.instance,
        search.scenario,
        caps.total_energy_by,
        finish,
        energy,
        within=budget,
        stop_at_g1=None if above is None else above[0],
        stop_at_g3=None if above is None else above[1],
    )
    return _conclusion(found, above)
