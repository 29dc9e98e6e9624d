"""The levels of a lexicographic (or weighted, or single-objective) solve of one scenario.

The first level is solved with deadlines grown until they provably contain the optimum
(:func:`first_level`); each later level is re-solved with the previous ones fixed at their optimum,
skipped when its incumbent attains its floor (:func:`level_floor`), and G2 is found by descending
feasibility checks where the handle can cap finishing times (:func:`descend_g2`).
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING, Any, TypeVar

from matec.errors import MatecInputError
from matec.milp import horizon as hz
from matec.milp.deadlines import DeadlineSearch, give_start, initial_deadlines
from matec.milp.handles import Ability, SolveHandle
from matec.milp.solvers import SolveOutcome
from matec.objectives import OBJECTIVE_NAMES
from matec.schedule import Schedule
from matec.search.cbs import Budget
from matec.validator import validate_schedule
from matec.vocabulary import SolverStatus

if TYPE_CHECKING:
    from matec.search.cbs import CBSResult

R = TypeVar("R")
T = TypeVar("T")

LEX_ORDER = ("G1", "G3", "G2", "G4")
#: rebuild the model with the first level's containment deadlines before the later levels
#: (exact; measured by scripts/bench_milp_tuning.py, variant ``noshrink``)
SHRINK_LATER_LEVELS = True
OBJECTIVE_MODES = ("lex", "weighted", *OBJECTIVE_NAMES)
#: The first level ends when widening to the containment deadlines changes nothing (some AGV at
#: max_slack; the former test compared the unwidened deadlines and could rebuild the same model
#: until a solve stopped), and — a single-objective solve — when its value attains the
#: relaxation bound (optimal at every horizon, whatever the deadlines; a later lexicographic
#: level needs the model to hold every optimum of this one, so it still widens). Benchmark
#: variant ``levelbefore`` switches both off.
BOUND_ENDS_LEVEL = True


def start_at_bound(
    search: DeadlineSearch, handle: SolveHandle, weights: dict[str, float]
) -> SolveOutcome | None:
    """A solved outcome without a solve when the planning schedule attains the lower bound of
    the weighted objective (then nothing is better), and the model can take it as its solution."""
    if search.start is None or Ability.ADOPT not in handle.abilities:
        return None
    value = hz.weighted(search.start.values(), weights)
    bound = hz.weighted(search.hb.objectives, weights)
    if value > bound + hz.tolerance(bound):
        return None
    try:
        handle.adopt(search.start)
    except (ValueError, KeyError):
        return None
    search.log.append(f"the planning schedule's value {value:g} attains the bound: no solve")
    return SolveOutcome(SolverStatus.OPTIMAL, value, bound, 0.0, "start attains the lower bound")


def keep_start(
    search: DeadlineSearch, handle: SolveHandle, weights: dict[str, float], outcome: SolveOutcome
) -> SolveOutcome:
    """Never lose the start schedule: when a solve stopped by a limit holds nothing better than
    the start (the solver may reject a MIP start), the start becomes the current solution."""
    if outcome.status not in (SolverStatus.FEASIBLE, SolverStatus.LIMIT) or search.start is None:
        return outcome
    if Ability.ADOPT not in handle.abilities:
        return outcome
    value = hz.weighted(search.start.values(), weights)
    if outcome.has_solution and hz.weighted(handle.values(), weights) <= value + hz.tolerance(
        value
    ):
        return outcome
    try:
        handle.adopt(search.start)
    except (ValueError, KeyError):
        return outcome
    search.log.append(f"the solver stopped above the start schedule's {value:g}: start kept")
    return SolveOutcome(
        SolverStatus.FEASIBLE, value, outcome.bound, outcome.seconds, outcome.message
    )


#: Prove the G1 level, and after it the G3 level, by conflict-based search before their MILPs
#: (:func:`close_by_cbs`, :func:`close_g3_by_cbs`; benchmark variant ``nocbs``)
CBS_LEVELS = True
#: ... the G1 level's search ordered by (G1, G3) and stopped at the start's (G1, G3): where it
#: gets there the G3 level is closed by the same search (:func:`close_g3_by_cbs`; benchmark
#: variant ``g1withg3``)
CBS_G1_WITH_G3 = False
#: ... and the G2 and G4 levels after proven G1 and G3 levels (:func:`close_tail_by_cbs`), each
#: capped search at most CBS_TAIL_SECONDS CPU s (the MILP of a small model is often quicker)
CBS_TAIL = True
CBS_TAIL_SECONDS = 1.5
#: ... only where the model has at least this many binaries (smaller ones the MILP proves
#: faster than the search starts) and the automata are small
CBS_MIN_BINARIES = 2_000
CBS_MAX_LOCAL = 40_000
#: the conflict-based search's budget before the MILP takes over: expanded nodes, and CPU
#: seconds (not wall-clock: load does not stop it earlier) growing with the model (one per
#: CBS_BINARIES_PER_SECOND binaries, at most CBS_SECONDS)
CBS_NODES = 500
CBS_SECONDS = 8.0
CBS_BINARIES_PER_SECOND = 1_000


#: Where a core is spare beside the solver's (:func:`matec.machine.spare_core`), the G1, G3 and
#: G2 levels' searches that stop at their budget run again beside the level's MILP, without a
#: time budget, and so do a front's zone searches beside a zone's MILP: whichever proves the
#: level or the zone first ends it (:func:`search_level`; benchmark variant ``nobeside``)
CBS_BESIDE = True
#: ... at most this many expanded nodes (the search's memory)
CBS_BESIDE_NODES = 100_000
#: ... after a head start alone of at least this many CPU seconds, one more per
#: CBS_HEAD_COLUMNS_PER_SECOND columns of the level's model (within its budget alone): HiGHS
#: notices a cancel only between its stages, not inside presolve or the root LP, whose time
#: grows with the model (24 s on a G1 model of 51k columns), so a search that proves in its
#: head start never waits for a MILP (benchmark variants ``head1``: 1 s on every model,
#: ``head8``: the whole budget alone first)
CBS_BESIDE_HEAD_SECONDS = 1.0
CBS_HEAD_COLUMNS_PER_SECOND = 10_000
#: ... but where the solve runs in a child process that ends at once (the direct backend:
#: :mod:`matec.milp.child_solve`) a moot solve costs nothing: a head start of this many CPU
#: seconds on every model, for the searches that prove at once (None: the rule above;
#: benchmark variant ``headbymodel``)
CBS_CHILD_HEAD_SECONDS: float | None = 0.25


def cbs_seconds(handle: SolveHandle) -> float:
    """The conflict-based search's time budget on this model: a MILP on a larger model takes
    longer, so the search may too."""
    return min(CBS_SECONDS, int(handle.size().get("binaries", 0)) / CBS_BINARIES_PER_SECOND)


def head_seconds(handle: SolveHandle) -> float:
    """The search's head start alone before the MILP on this model joins it (at most its
    budget alone: :func:`search_level`)."""
    from matec.milp import child_solve
    from matec.milp.handles import DirectHandle

    if (
        CBS_CHILD_HEAD_SECONDS is not None
        and isinstance(handle, DirectHandle)
        and child_solve.available()
    ):
        return CBS_CHILD_HEAD_SECONDS
    columns = int(handle.size().get("variables", 0))
    return max(CBS_BESIDE_HEAD_SECONDS, columns / CBS_HEAD_COLUMNS_PER_SECOND)


def beside_applies(search: DeadlineSearch) -> bool:
    """May a search run beside the MILP (:data:`CBS_BESIDE`, HiGHS, a spare core)?"""
    from matec.machine import spare_core

    return CBS_BESIDE and search.settings.solver == "highs" and spare_core()


def search_level(
    search: DeadlineSearch,
    run: Callable[..., R],
    alone: Budget,
    proves: Callable[[R], bool],
    milp: Callable[[], T] | None,
    head: float,
) -> tuple[R, T | None]:
    """A level's conflict-based search ``run`` (called with its ``budget``) and, where it ran
    beside the level's MILP ``milp``, that MILP's result.

    The search runs first alone, with the budget ``alone``; where it may run beside the MILP
    (:func:`beside_applies`, a ``milp`` given) that budget is cut to a head start of ``head``
    CPU seconds (:func:`head_seconds` of the MILP's model). If it does not ``prove`` the level
    there, it runs again beside the MILP (its low-level results cached) with
    :data:`CBS_BESIDE_NODES` nodes and no time budget, until the MILP's solve has stopped;
    proving the level first, it cancels that solve (a stopped one then; the MILP's result is
    still returned). Otherwise the MILP's result is None."""
    from dataclasses import replace

    together = milp is not None and beside_applies(search)
    if together and alone.seconds is not None:
        alone = replace(alone, seconds=min(alone.seconds, head))
    first = run(budget=alone)
    if proves(first) or milp is None or not together:
        return first, None
    answers, result = run_beside(run, proves, milp)
    if not answers:  # the MILP never reached the solver
        return first, result
    search.log.append("conflict-based search beside the MILP")
    return answers[0], result


def run_beside(
    run: Callable[..., R], proves: Callable[[R], bool], milp: Callable[[], T]
) -> tuple[list[R], T]:
    """``milp()`` with the search ``run`` beside its first solve
    (:func:`~matec.milp.solvers.beside`; called with the ``budget`` of :data:`CBS_BESIDE_NODES`
    nodes and no time limit, stopped once the solve has): the search's answer (none: the MILP
    never reached the solver) and the MILP's result. An answer that ``proves`` cancels the
    solve."""
    from matec.milp.solvers import beside

    answers: list[R] = []

    def task(solver_done: Callable[[], bool]) -> bool:
        answers.append(run(budget=Budget(CBS_BESIDE_NODES, None, solver_done)))
        return proves(answers[0])

    with beside(task):
        result = milp()
    return answers, result


def close_by_cbs(
    search: DeadlineSearch, handle: SolveHandle, weights: dict[str, float], proof: dict[str, Any]
) -> SolveOutcome | None:
    """The G1 level closed by conflict-based search (:mod:`matec.search.cbs`), or the outcome
    of the MILP it ran beside (:func:`search_level`), or None.

    Runs when the solve allows it (``search.try_cbs``: a lexicographic solve, not with
    ``--milp-only``, nor where the joint-state search certifies a stalled MILP anyway), the
    level is G1 alone, the model holds
    the start schedule's containment deadlines (built from it: every schedule with ``G1 <=``
    the start's is inside), can adopt a schedule and is large (:data:`CBS_MIN_BINARIES`). The
    search stops once the least G1 over its open nodes — a proven lower bound of every
    schedule's G1 — reaches the start's G1: the start is then optimal and becomes the model's
    solution without a solve. A validated CBS schedule with a smaller G1 (the search found the
    optimum below the start) becomes the start and the solution instead. Either way the
    outcome is optimal, and ``proof["cbs"]`` says so; a search stopped by its budget leaves the
    level to the MILP, its bound in ``proof["cbs"]`` (a floor of the level's gap).
    """
    from matec.search.cbs import CBSStatus, cbs_scenario

    if weights != {"G1": 1.0} or search.start is None or "cbs" in proof:
        return None
    if not cbs_applies(search, handle):
        return None
    start = search.start.values()
    incumbent = start.G1
    if incumbent <= search.hb.objectives.G1 + hz.tolerance(incumbent):
        return None  # the start attains the bound: start_at_bound closes the level
    by_g3 = CBS_G1_WITH_G3

    def proves(found: CBSResult) -> bool:
        if found.status == CBSStatus.OPTIMAL:
            return found.schedule is not None
        return found.status == CBSStatus.LIMIT and (found.bound_g1 or 0) >= incumbent

    found, milp = search_level(
        search,
        partial(
            cbs_scenario,
            search.instance,
            search.scenario,
            stop_at_g1=round(incumbent),
            with_g3=by_g3,
            stop_at_g3=start.G3 if by_g3 else None,
        ),
        Budget(CBS_NODES, cbs_seconds(handle)),
        proves,
        partial(search.solve, handle, weights),
        head_seconds(handle),
    )
    if by_g3:
        search.g1_search = found
    proof["cbs"] = search_record(found, milp is not None, with_g3=by_g3)
    search.log.append(f"conflict-based search: {found.certificate} ({found.nodes} nodes)")
    if not proves(found):
        return milp
    schedule = search.start
    if found.schedule is not None and incumbent > found.schedule.values().G1:
        schedule = found.schedule  # the optimum, below the start
    if not adopted(search, handle, schedule):
        return None
    search.start = schedule
    proof["cbs"]["closed"] = True
    return proven_level("G1", schedule.values().G1, found)


def search_record(found: CBSResult, beside_milp: bool, with_g3: bool = False) -> dict[str, Any]:
    """What ``proof`` keeps of a level's conflict-based search (``with_g3``: its G3 bound too)."""
    record: dict[str, Any] = {"status": found.status.value, "G1_bound": found.bound_g1}
    if with_g3:
        record["G3_bound"] = found.bound_g3
    return {
        **record,
        "nodes": found.nodes,
        "low_level": found.low_level,
        "seconds": round(found.seconds, 3),
        "beside_milp": beside_milp,
    }


def adopted(search: DeadlineSearch, handle: SolveHandle, schedule: Schedule) -> bool:
    """Make the search's ``schedule`` the model's solution; False (logged) where it lies
    outside the model."""
    try:
        handle.adopt(schedule)
    except (ValueError, KeyError):
        search.log.append("the conflict-based search's schedule lies outside the model")
        return False
    return True


def proven_level(name: str, value: float, found: CBSResult) -> SolveOutcome:
    """The optimal outcome of a level ``name = value`` proven by the search ``found``."""
    return SolveOutcome(
        SolverStatus.OPTIMAL,
        value,
        value,
        found.seconds,
        f"{name} = {value:g} proven by conflict-based search ({found.nodes} nodes)",
    )


def cbs_applies(search: DeadlineSearch, handle: SolveHandle) -> bool:
    """The conditions of :func:`close_by_cbs` and :func:`close_g3_by_cbs` that do not depend on
    the level: allowed, a model that can adopt a schedule, large, small automata."""
    from matec.search.joint import probe_size

    if not (CBS_LEVELS and search.try_cbs) or Ability.ADOPT not in handle.abilities:
        return False
    if int(handle.size().get("binaries", 0)) < CBS_MIN_BINARIES:
        return False
    return probe_size(search.instance, search.scenario) <= CBS_MAX_LOCAL


def close_g3_by_cbs(
    search: DeadlineSearch,
    handle: SolveHandle,
    fixed: dict[str, float],
    current: float,
    proof: dict[str, Any],
) -> SolveOutcome | None:
    """The G3 level (after a proven G1 level) closed by conflict-based search, or the outcome
    of the MILP it ran beside (:func:`search_level`), or None.

    With ``with_g3`` the search orders its nodes by ``(G1, G3)`` lexicographically (both sums
    of per-AGV terms), so once the least key of its open nodes reaches ``(v1, current)`` every
    schedule with ``G1 = v1`` (the proven optimum) has ``G3 >= current``: the model's current
    solution (``G3 = current``) is optimal without a solve. A validated CBS optimum with a
    smaller G3 becomes the solution instead. Same conditions as :func:`close_by_cbs`. Where
    the G1 level's search was ordered by (G1, G3) (:data:`CBS_G1_WITH_G3`) and got that far,
    it closes the level without another search."""
    from matec.search.cbs import CBSStatus

    if "G1" not in fixed or not cbs_applies(search, handle):
        return None
    v1 = round(fixed["G1"])
    # the current solution (a MILP stopped beside the search may leave another)
    held = handle.extract().with_values(handle.values())

    def closes(found: CBSResult) -> Schedule | None:
        """The schedule of the proven level, or None."""
        if found.status == CBSStatus.OPTIMAL and found.schedule is not None:
            if round(found.schedule.values().G1) != v1:
                return None
            g3 = found.schedule.values().G3
            return found.schedule if g3 < current - hz.tolerance(current) else held
        if found.status != CBSStatus.LIMIT or found.bound_g1 != v1 or found.bound_g3 is None:
            return None
        return held if found.bound_g3 >= current - hz.tolerance(current) else None

    if search.g1_search is not None and closes(search.g1_search) is not None:
        found, milp = search.g1_search, None  # the G1 level's (G1, G3) search got there
        search.log.append("the G1 level's conflict-based search (G1, G3) closes the G3 level")
    else:
        found, milp = search_g3(search, handle, v1, current, closes)
    proof["cbs_g3"] = search_record(found, milp is not None, with_g3=True)
    search.log.append(f"conflict-based search (G1, G3): {found.certificate} ({found.nodes} nodes)")
    schedule = closes(found)
    if schedule is None:
        return milp
    # a stopped MILP may hold another solution
    if (schedule is not held or milp is not None) and not adopted(search, handle, schedule):
        return None
    value = current if schedule is held else schedule.values().G3
    proof["cbs_g3"]["closed"] = True
    search.log.append(f"G3 = {value:g} proven by conflict-based search: level closed")
    return proven_level("G3", value, found)


def search_g3(
    search: DeadlineSearch,
    handle: SolveHandle,
    v1: int,
    current: float,
    closes: Callable[[CBSResult], Schedule | None],
) -> tuple[CBSResult, SolveOutcome | None]:
    """The G3 level's (G1, G3) search, stopped at ``(v1, current)``, and the result of the
    level's MILP where it ran beside it (:func:`search_level`)."""
    from matec.search.cbs import cbs_scenario

    return search_level(
        search,
        partial(
            cbs_scenario,
            search.instance,
            search.scenario,
            stop_at_g1=v1,
            with_g3=True,
            stop_at_g3=current,
        ),
        Budget(CBS_NODES, cbs_seconds(handle)),
        lambda found: closes(found) is not None,
        partial(search.solve, handle, {"G3": 1.0}),
        head_seconds(handle),
    )


def close_tail_by_cbs(
    search: DeadlineSearch,
    handle: SolveHandle,
    fixed: dict[str, float],
    proof: dict[str, Any],
    g2_milp: Callable[[], T] | None = None,
) -> tuple[Schedule | None, T | None]:
    """The G2 and G4 levels (after proven G1 and G3 levels) closed by conflict-based search:
    the schedule of least G2, then least G4, among those of the proven ``(G1, G3)``, adopted
    as the model's solution; or None (a search stopped at its budget, or its schedule lies
    outside the model: the MILP solves the levels). Second, the result of the G2 level's MILP
    ``g2_milp`` where the search ran beside it (:func:`search_level`; else None).

    The capped searches of :func:`matec.milp.cbs_zones.tie_break` without caps: with the
    finish cap ``v - 1`` (``v`` the incumbent's G2) a search finds a schedule of the same
    ``(G1, G3)`` — the new incumbent — or proves every schedule so capped worse in ``(G1,
    G3)``, so the level is ``v``; then G4 with energy caps below the incumbent's. Each answer
    holds at every horizon, so inside the model too. Same conditions as :func:`close_by_cbs`,
    each search alone at most :data:`CBS_TAIL_SECONDS` (benchmark variant ``nocbstail``)."""
    from matec.milp.cbs_zones import CBS_ZONE_NODES, Caps, tie_break

    if not CBS_TAIL or {"G1", "G3"} - set(fixed) or not cbs_applies(search, handle):
        return None, None
    current = handle.extract()
    report = validate_schedule(current, search.instance)
    if not report.ok:
        return None, None
    cpu = time.thread_time()
    found, milp = search_level(
        search,
        partial(tie_break, search, Caps(None, None), current.with_values(report.objectives)),
        Budget(CBS_ZONE_NODES, CBS_TAIL_SECONDS),
        lambda found: found is not None,
        g2_milp,
        head_seconds(handle),
    )
    proof["cbs_tail"] = {
        "closed": found is not None,
        "seconds": time.thread_time() - cpu,
        "beside_milp": milp is not None,
    }
    if found is None:
        search.log.append("conflict-based search of the G2 and G4 levels stopped: the MILP")
        return None, milp
    if not adopted(search, handle, found):
        proof["cbs_tail"]["closed"] = False
        return None, None
    v = found.values()
    search.log.append(f"G2 = {v.G2:g}, G4 = {v.G4:g} proven by conflict-based search")
    return found, milp


def first_level(
    search: DeadlineSearch, weights: dict[str, float], *, alone: bool = False
) -> tuple[SolveHandle, SolveOutcome, dict[str, Any]]:
    """Solve the first objective with deadlines grown until they provably contain the optimum
    (the G1 level first tried by conflict-based search, :func:`close_by_cbs`). ``alone`` (no
    later level optimises inside this level's optima): a value attaining the relaxation bound
    is proven whatever the deadlines (:data:`BOUND_ENDS_LEVEL`)."""
    s = search.settings
    deadlines, origin = initial_deadlines(search, weights)
    search.log.append(f"deadlines from {origin}")
    proof: dict[str, Any] = {"contained": False}
    while True:
        attempt = search.build(deadlines)
        deadlines = attempt.deadlines
        give_start(search, attempt)
        outcome = (
            start_at_bound(search, attempt, weights)
            or close_by_cbs(search, attempt, weights, proof)
            or search.solve(attempt, weights)
        )
        outcome = keep_start(search, attempt, weights, outcome)
        slack = max((deadlines[a] - search.hb.times[a] for a in search.hb.busy()), default=0)
        search.log.append(
            f"max slack {slack}: {outcome.status}"
            + (f" value {outcome.objective:g}" if outcome.has_solution else "")
        )
        if outcome.status == SolverStatus.INFEASIBLE:
            if slack >= s.max_slack:
                proof["reason"] = (
                    f"no schedule with every AGV within {s.max_slack} s of its "
                    "bound (horizon limit; not a proof of infeasibility)"
                )
                return attempt, outcome, proof
            grow = max(s.slack_step, slack)  # geometric: infeasibility proofs are the slow solves
            deadlines = {a: d + grow for a, d in deadlines.items()}
            continue
        if not outcome.has_solution:
            proof["reason"] = f"solver stopped without a schedule ({outcome.message})"
            return attempt, outcome, proof
        value = attempt.values()
        achieved = hz.weighted(value, weights)
        lb = hz.weighted(search.hb.objectives, weights)
        if BOUND_ENDS_LEVEL and alone and achieved <= lb + hz.tolerance(lb):
            proof["contained"] = True
            proof["reason"] = "value equals the relaxation bound"
            return attempt, outcome, proof
        needed = hz.containment_deadlines(search.hb, weights, achieved)
        if needed is None:
            proof["contained"] = achieved <= lb + hz.tolerance(lb)
            proof["reason"] = (
                "value equals the relaxation bound"
                if proof["contained"]
                else "objective does not grow with lateness (per_metre energy: waiting "
                "is free), so no horizon argument exists"
            )
            return attempt, outcome, proof
        proof["needed_deadlines"] = needed
        if hz.covers(deadlines, needed):
            proof["contained"] = True
            proof["reason"] = (
                f"every schedule with objective <= {achieved:g} has each AGV finish by "
                f"its deadline, and the model holds all such schedules"
            )
            return attempt, outcome, proof
        grown = {a: max(deadlines[a], needed[a]) for a in needed}
        capped = search.full(grown if BOUND_ENDS_LEVEL else needed)
        if capped == search.full(deadlines):
            proof["reason"] = f"needed deadlines {needed} exceed max_slack {s.max_slack}"
            return attempt, outcome, proof
        search.log.append(f"widening deadlines to contain value {achieved:g}")
        deadlines = grown


def level_weights(objective: str, weights: dict[str, float] | None) -> list[dict[str, float]]:
    """The levels to solve: lex order, one weighted sum, or one objective."""
    if objective == "lex":
        return [hz.unit_weights(n) for n in LEX_ORDER]
    if objective == "weighted":
        if not weights:
            raise MatecInputError(
                "weights", "objective 'weighted' needs weights, e.g. G1=1,G3=0.01"
            )
        for name, w in weights.items():
            if name not in OBJECTIVE_NAMES or w < 0:
                raise MatecInputError("weights", f"{name}={w}: names G1..G4, weights >= 0")
        return [dict(weights)]
    if objective in OBJECTIVE_NAMES:
        return [hz.unit_weights(objective)]
    raise MatecInputError("objective", f"must be one of {list(OBJECTIVE_MODES)}, got {objective!r}")


def descend_g2(
    search: DeadlineSearch, handle: SolveHandle, current: float
) -> tuple[float, SolverStatus]:
    """Minimise G2 by feasibility checks ``G2 <= v - 1`` (finish arcs after ``v - 1`` switched
    off), descending from the incumbent until infeasible: exact, and on these models faster
    than minimising the auxiliary maximum."""
    from matec.milp.solvers import moot

    value = current
    while True:
        handle.cap_finish(value - 1)
        outcome = search.solve(handle, {})
        if outcome.status == SolverStatus.INFEASIBLE:
            handle.cap_finish(value)
            handle.restore()
            search.log.append(f"G2 <= {value - 1:g} infeasible: G2 = {value:g}")
            return value, SolverStatus.OPTIMAL
        if not outcome.has_solution or moot():  # stopped, or a search beside it has answered
            handle.cap_finish(value)
            handle.restore()
            return value, SolverStatus.FEASIBLE
        value = handle.values().G2


def shrink_to_level(
    search: DeadlineSearch, handle: SolveHandle, weights: dict[str, float], value: float
) -> SolveHandle:
    """A smaller model for the later levels, once the first level's optimum is known.

    Every schedule with ``w.G <= value`` has each AGV finish by
    :func:`~matec.milp.horizon.containment_deadlines` (the same argument as the horizon proof),
    so the model rebuilt with those deadlines still holds every candidate of the later levels.
    It is rebuilt only when some deadline shrinks (direct backend); the first level's solution
    becomes its current solution and start (returns the handle to use).
    """
    needed = hz.containment_deadlines(search.hb, weights, value)
    busy = search.hb.busy()
    if needed is None or all(needed[a] >= handle.deadlines[a] for a in busy):
        return handle
    if Ability.ADOPT not in handle.abilities:
        return handle
    schedule = handle.extract().with_values(handle.values())
    smaller = search.build({a: min(needed[a], handle.deadlines[a]) for a in busy})
    try:
        smaller.adopt(schedule)
    except ValueError:
        return handle
    search.log.append(f"later levels on deadlines {smaller.deadlines} (first level {value:g})")
    return smaller


#: Rebuild the model for the levels after G3 with loaded layers cut to the loaded seconds that
#: G1 and G3 leave (exact, :func:`loaded_slack`; benchmark variant ``noloaded``)
LOADED_SLACK = True


def least_excess_energies(search: DeadlineSearch) -> dict[str, float] | None:
    """Per busy AGV a proven lower bound of ``E_a - E_UL T_a`` (its energy less the unloaded
    rate times its running time) over every schedule, at every horizon; None without an
    argument (per_metre energy, or a loaded second no dearer than an unloaded one).

    Under ``per_second`` every second of a route is an arc of one second or a dwell, so
    ``E_a - E_UL T_a = (E_L - E_UL) L_a + n_a (E_L - E_UL)(tau_w + tau_r)`` with ``L_a`` the
    AGV's loaded moving and waiting seconds and ``n_a`` its number of tasks (the lift dwell is
    unloaded; station and release dwells are loaded); ``L_a`` is at least the AGV's least loaded
    seconds (:func:`~matec.milp.network.least_loaded_seconds`).
    """
    from matec.milp.network import idle_blocks, least_loaded_seconds

    p = search.instance.parameters
    if p.energy_model != "per_second" or p.energy_loaded <= p.energy_unloaded:
        return None
    diff = p.energy_loaded - p.energy_unloaded
    tasks = {a: t for a, t in search.scenario.items() if t}
    blocked = idle_blocks(search.instance, dict(search.scenario.items()))
    return {
        a: float(
            diff
            * (
                least_loaded_seconds(search.instance, a, t, blocked)
                + len(t) * (p.station_time + p.release_time)
            )
        )
        for a, t in tasks.items()
    }


def least_excess_energy(search: DeadlineSearch) -> float | None:
    """A proven lower bound of ``G3 - E_UL G1`` over every schedule, at every horizon: the sum
    of :func:`least_excess_energies` (None without an argument)."""
    each = least_excess_energies(search)
    return None if each is None else sum(each.values())


def loaded_slack(search: DeadlineSearch, fixed: dict[str, float]) -> int | None:
    """Loaded seconds, beyond the least, that all AGVs together may spend in a schedule with
    ``G1 >= fixed["G1"]`` (the proven optimum) and ``G3 <= fixed["G3"]``; None without an
    argument (:func:`least_excess_energy`: ``G3 - E_UL G1`` is ``(E_L - E_UL)`` per loaded
    second, and at least the bound).
    """
    from math import floor

    excess = least_excess_energy(search)
    if excess is None or "G1" not in fixed or "G3" not in fixed:
        return None
    p = search.instance.parameters
    spare = fixed["G3"] - p.energy_unloaded * fixed["G1"] - excess
    slack = floor(spare / (p.energy_loaded - p.energy_unloaded) + 1e-9)
    return slack if slack >= 0 else None


def shrink_loaded(
    search: DeadlineSearch, handle: SolveHandle, fixed: dict[str, float]
) -> SolveHandle:
    """The model of the levels after G3, rebuilt with :func:`loaded_slack` (same deadlines),
    the fixed levels' rows and the current solution (which lies inside: it meets both values);
    the same handle when there is no argument or the model cannot take the solution."""
    slack = loaded_slack(search, fixed) if LOADED_SLACK else None
    if slack is None or search.formulation != "staged" or Ability.ADOPT not in handle.abilities:
        return handle
    schedule = handle.extract().with_values(handle.values())
    smaller = search.build(dict(handle.deadlines), loaded_slack=slack)
    try:
        smaller.adopt(schedule)
    except ValueError:
        search.log.append("the current schedule lies outside the loaded-slack model: kept")
        return handle
    for name, value in fixed.items():
        smaller.bound_above(name, value)
    search.log.append(
        f"levels after G3 with loaded slack {slack} s ({smaller.size().get('arcs')} arcs instead "
        f"of {handle.size().get('arcs')})"
    )
    return smaller


def level_floor(hb: hz.HorizonBounds, name: str, fixed: dict[str, float]) -> float:
    """A lower bound of objective ``name`` given the values of the levels already fixed.

    G2 >= max(bound, G1 / busy AGVs); G3 >= :func:`~matec.milp.horizon.g3_floor` (each
    second beyond a replay costs at least r); G4 >= max(bound, G3 / busy AGVs). A level whose
    incumbent attains it is optimal without a solve.
    """
    lb = hb.objectives.as_dict()
    busy = max(1, len(hb.busy()))
    floor = lb[name]
    if name == "G2" and "G1" in fixed:
        floor = max(floor, -(-round(fixed["G1"]) // busy))
    if name == "G3" and "G1" in fixed:
        floor = max(floor, hz.g3_floor(hb, fixed["G1"]))
    if name == "G4" and "G3" in fixed:
        floor = max(floor, fixed["G3"] / busy)
    return floor


#: Raise the G4 level's floor by the per-AGV argument of :func:`g4_floor` (benchmark variant
#: ``nog4floor``)
G4_FLOOR = True


def later_level_floor(
    search: DeadlineSearch, name: str, fixed: dict[str, float], proven: bool
) -> float:
    """:func:`level_floor`, raised for G4 by :func:`g4_floor` when every level before was
    proven (``proven``: its candidates then have exactly the ``fixed`` values)."""
    floor = level_floor(search.hb, name, fixed)
    if name == "G4" and proven and G4_FLOOR and "G1" in fixed and "G2" in fixed:
        by_times = g4_floor(search, round(fixed["G1"]), round(fixed["G2"]))
        if by_times is not None:
            floor = max(floor, by_times)
    return floor


def g4_floor(search: DeadlineSearch, g1: int, g2: int) -> float | None:
    """A lower bound of G4 over the schedules with ``G1 = g1`` and ``G2 = g2`` (both proven
    optima of their levels, so every candidate of the G4 level has exactly these values); None
    without an argument (``per_metre`` energy, or a loaded second cheaper than an unloaded one).

    Under ``per_second`` an AGV's energy is ``E_UL T + (E_L - E_UL)(L + n (tau_w + tau_r))``
    (:func:`loaded_slack`: ``T`` its running time, ``L`` its loaded moving and waiting
    seconds, ``n`` its tasks), so with ``L`` at least its least loaded seconds it is at least
    ``c + E_UL T``; it is also at least the energy of a capacity replay it is at least in every
    AGV's time and energy (:class:`~matec.milp.horizon.HorizonBounds`). Some AGV runs exactly
    ``g2`` seconds; the others run at least their replay times, at most ``g2``, and ``g1 - g2``
    together. The bound is the least, over the replays and the AGV that runs ``g2``, of the
    least largest energy such times allow (:func:`_least_largest_energy`)."""
    p = search.instance.parameters
    if p.energy_model != "per_second" or p.energy_loaded < p.energy_unloaded:
        return None
    hb = search.hb
    names = list(hb.times)
    busy = hb.busy()
    # c = the AGV's least excess (0 when a loaded second costs what an unloaded one does)
    base = least_excess_energies(search) or dict.fromkeys(busy, 0.0)
    times, energies = hb.rows()
    floors = []
    for row_times, row_energies in zip(times, energies, strict=True):
        low = {a: int(row_times[names.index(a)]) for a in busy}
        least = {a: float(row_energies[names.index(a)]) for a in busy}

        def energy(a: str, t: int) -> float:
            return max(least[a], base[a] + p.energy_unloaded * t)  # noqa: B023 - used at once

        for top in busy:
            others = [a for a in busy if a != top]
            rest = _least_largest_energy(others, low, g2, g1 - g2, energy)
            if low[top] <= g2 and rest is not None:
                floors.append(max(energy(top, g2), rest))
    return min(floors) if floors else None


def _least_largest_energy(
    agvs: list[str], low: dict[str, int], cap: int, total: int, energy: Callable[[str, int], float]
) -> float | None:
    """The least ``max_a energy(a, T_a)`` over whole ``low[a] <= T_a <= cap`` summing to
    ``total`` (``energy`` non-decreasing in ``T``); None when no such times exist.

    Greedy from ``T = low``: each further second goes to the AGV whose energy with it is least.
    Exact: when the greedy's largest value ``e`` was taken, every AGV's next second cost at least
    ``e``, so times whose largest energy is below ``e`` are at most the greedy's at that step in
    every AGV, whose sum is below ``total``."""
    if any(low[a] > cap for a in agvs) or not sum(low[a] for a in agvs) <= total <= cap * len(agvs):
        return None
    times = {a: low[a] for a in agvs}
    largest = max((energy(a, low[a]) for a in agvs), default=0.0)
    heap = [(energy(a, low[a] + 1), a) for a in agvs if low[a] < cap]
    heapq.heapify(heap)
    for _ in range(total - sum(times.values())):
        value, a = heapq.heappop(heap)
        largest = max(largest, value)
        times[a] += 1
        if times[a] < cap:
            heapq.heappush(heap, (energy(a, times[a] + 1), a))
    return largest
