"""The horizon search's state: per-AGV deadlines, where they come from, and the MIP start.

The model of a scenario gets per-AGV deadlines (see :mod:`matec.milp.horizon` for the maths). They
come from a quick prioritized-planning schedule when one is found (its value bounds how late an AGV
of an at-least-as-good schedule can finish), else — on small scenarios — from a schedule of the
joint-state search (which proves infeasibility when none exists), else — on larger scenarios —
from the heuristic planner's schedule, else from the relaxation bound plus a slack.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from matec.instance import Instance
from matec.milp import horizon as hz
from matec.milp.formulation import SolverSettings
from matec.milp.handles import SolveHandle, build_handle
from matec.milp.solvers import SolveOutcome
from matec.objectives import Objectives
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.vocabulary import WORKSTATION_CHOICES

if TYPE_CHECKING:  # the search imports the MILP's modules
    from matec.search.cbs import CBSResult


@dataclass
class DeadlineSearch:
    """State of the horizon search for one scenario: its bounds, the MIP start, the log, the
    builds and the seconds spent."""

    instance: Instance
    scenario: Scenario
    formulation: str
    settings: SolverSettings
    hb: hz.HorizonBounds
    log: list[str] = field(default_factory=list)
    start: Schedule | None = None
    #: the heuristic planner's schedule where planning on the staged networks found none: the
    #: answer when the MILP finds nothing better, never a source of deadlines (its value may need
    #: far longer ones than the model the bound plus a slack gives)
    planned: Schedule | None = None
    #: may the G1 level be closed by conflict-based search (:func:`matec.milp.levels.close_by_cbs`)
    try_cbs: bool = False
    #: AGV -> (least G1 of the other AGVs alone, proven optimal?) by conflict-based search
    #: (:func:`matec.milp.subsets.search_others`)
    others_g1: dict[str, tuple[int, bool]] = field(default_factory=dict)
    #: AGVs whose others' bounds the smaller scenario's solves gave
    #: (:func:`matec.milp.subsets.add_others_bounds`)
    others_solved: set[str] = field(default_factory=set)
    #: the G1 level's conflict-based search where it was ordered by (G1, G3)
    #: (:data:`matec.milp.levels.CBS_G1_WITH_G3`): it may close the G3 level too
    g1_search: CBSResult | None = None
    builds: int = 0
    build_seconds: float = 0.0
    solve_seconds: float = 0.0

    def others_least(self) -> dict[str, tuple[float, float]]:
        """AGV -> least G1 and least G3 of the other AGVs' part of every schedule (the others'
        bounds known so far, :mod:`matec.milp.subsets`)."""
        return {a: (float(row[0]), float(row[2])) for a, row in (self.hb.others or {}).items()}

    def deadlines_for_slack(self, slack: int) -> dict[str, int]:
        """Every busy AGV's bound plus ``slack``."""
        return {a: self.hb.times[a] + slack for a in self.hb.busy()}

    def full(self, deadlines: dict[str, int]) -> dict[str, int]:
        """Deadlines for every AGV (idle ones: 0), capped at bound + max_slack."""
        cap = self.settings.max_slack
        return {
            a: min(deadlines.get(a, 0), self.hb.times[a] + cap) if a in deadlines else 0
            for a in self.hb.times
        }

    def build(self, deadlines: dict[str, int], **options: Any) -> SolveHandle:
        """A handle at these deadlines (counted and timed); ``options``: the formulation's."""
        handle, seconds = build_handle(
            self.instance,
            self.scenario,
            self.formulation,
            self.full(deadlines),
            self.settings,
            **options,
        )
        self.builds += 1
        self.build_seconds += seconds
        return handle

    def solve(self, handle: SolveHandle, weights: dict[str, float]) -> SolveOutcome:
        """Solve ``handle`` for ``weights`` (timed)."""
        handle.set_objective(weights)
        outcome = handle.solve()
        self.solve_seconds += outcome.seconds
        return outcome


def initial_deadlines(
    search: DeadlineSearch, weights: dict[str, float]
) -> tuple[dict[str, int], str]:
    """Deadlines from the start schedule (:func:`quick_start`) if there is one, else bound +
    slack."""
    s = search.settings
    if search.start is not None:
        value = hz.weighted(search.start.values(), weights)
        needed = hz.containment_deadlines(search.hb, weights, value)
        if needed is not None:
            return needed, f"start schedule with value {value:g}"
    return search.deadlines_for_slack(s.slack), f"bound + slack {s.slack}"


#: Improve the start schedule by rerouting AGVs against the others (:mod:`matec.milp.improve`);
#: measured by scripts/bench_milp_tuning.py (variant ``noimprove``, models/staged.md).
IMPROVE_START = True


def quick_start(search: DeadlineSearch, levels: list[dict[str, float]] | None = None) -> str | None:
    """Find the start schedule: prioritized planning, else — on small scenarios — the joint-state
    search (:func:`matec.search.joint.probe_scenario`), which either finds a schedule or proves
    that none exists; returns that proof, or None. A planning schedule is then improved
    (:func:`improve_start`) in the lexicographic order of ``levels`` (default G1, G3, G2, G4)."""
    from matec.milp.upper import prioritized_schedule
    from matec.search.joint import SearchStatus, probe_scenario

    s = search.settings
    # a narrow planning network first (cheap), a wider one only when nobody gets through
    for slack in sorted({min(8, s.max_slack), min(14, s.max_slack)}):
        search.start = prioritized_schedule(search.instance, search.scenario, slack)
        if search.start is not None:
            if IMPROVE_START:
                improve_start(search, levels or [hz.unit_weights(n) for n in LEX])
            return None
    probe = probe_scenario(search.instance, search.scenario)
    if probe is None:
        search.planned = planner_start(search.instance, search.scenario)
        if search.planned is not None:
            search.log.append(
                "no start on the staged networks; the heuristic planner's schedule "
                f"(G1 = {search.planned.values().G1:g}) is kept as the incumbent"
            )
        return None
    search.log.append(f"joint-state probe: {probe.certificate}")
    if probe.status == SearchStatus.INFEASIBLE:
        return probe.certificate.removeprefix("infeasible at every horizon: ")
    search.start = probe.schedule
    return None


LEX = ("G1", "G3", "G2", "G4")


def planner_start(instance: Instance, scenario: Scenario) -> Schedule | None:
    """The heuristic planner's validated schedule of least G1 over both workstation choices
    (:mod:`matec.heuristics.planner`), or None: the incumbent of a scenario too large for the
    joint-state search when planning on the staged networks fails, so a solve stopped by its time
    limit still answers with a schedule."""
    from matec.heuristics.planner import PlannerOptions, plan
    from matec.validator import validate_schedule

    best: Schedule | None = None
    for choice in WORKSTATION_CHOICES:
        result = plan(instance, scenario, options=PlannerOptions(workstation=choice))
        if not result.ok or result.schedule is None:
            continue
        report = validate_schedule(result.schedule, instance)
        if report.ok and (best is None or report.objectives.G1 < best.values().G1):
            best = result.schedule.with_values(report.objectives)
    return best


def improve_start(search: DeadlineSearch, levels: list[dict[str, float]]) -> None:
    """Replace the start schedule by a locally improved one (lexicographic in ``levels``), routed
    in networks with the deadlines its first-level value needs (never worse; a heuristic)."""
    from matec.milp.improve import improve_schedule
    from matec.milp.network import build_network, idle_blocks

    start = search.start
    if start is None:
        return
    needed = hz.containment_deadlines(search.hb, levels[0], hz.weighted(start.values(), levels[0]))
    deadlines = search.full(needed or search.deadlines_for_slack(search.settings.slack))
    blocked = idle_blocks(search.instance, dict(search.scenario.items()))
    nets = {
        a: build_network(search.instance, a, tasks, deadlines[a], blocked)
        for a, tasks in search.scenario.items()
        if tasks
    }
    if any(net.source < 0 for net in nets.values()):
        return

    def key(o: Objectives) -> tuple[float, ...]:
        return tuple(round(hz.weighted(o, w), 6) for w in levels)

    better = improve_schedule(search.instance, search.scenario, start, nets, blocked, key)
    if key(better.values()) < key(start.values()):
        search.log.append(f"start improved from {key(start.values())} to {key(better.values())}")
        search.start = better


def give_start(search: DeadlineSearch, handle: SolveHandle) -> None:
    """Pass the start schedule as a MIP start when the model can encode it."""
    if search.start is None or not search.settings.mip_start:
        return
    try:
        handle.give_start(search.start)
    except ValueError:
        search.log.append("the start schedule lies outside the model; no MIP start")
