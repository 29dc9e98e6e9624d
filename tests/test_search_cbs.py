"""Conflict-based search (:mod:`matec.search.cbs`) against the joint-state search.

On generated small hard scenarios (corridors, crossings, rooms; dead ends, pods behind depots,
one workstation for three AGVs) and the named congestion cases: the CBS optimum of G1 — and of
(G1, G3) lexicographically with ``with_g3`` — equals the joint-state search's; every schedule
it returns passes the validator with the objectives it reports; a search stopped by its node
budget reports a G1 bound no larger than the optimum; ``infeasible`` only where the joint-state
search proves it. Plus the MILP's G1 level closed by CBS on the reference case.
"""

from __future__ import annotations

import pytest

from matec.instance import load_instance
from matec.scenario import Scenario
from matec.search.cbs import CBSStatus, Constraints, cbs_scenario, plan_agent
from matec.search.generate import Profile, congestion_cases, generate_case, make_instance
from matec.search.joint import SearchStatus, build_joint, search_scenario
from matec.validator import validate_schedule

CASES = 40


def lex_optimum(instance, scenario, objective: str):
    """The joint-state search's optimum, or None when it proves infeasibility."""
    exact = search_scenario(instance, scenario, objective=objective)
    assert exact.status in (SearchStatus.OPTIMAL, SearchStatus.INFEASIBLE)
    return exact.objectives


#: node budget per search: CBS is weak in crowded corridors (the joint-state search's ground),
#: where a stopped search must still report a bound no larger than the optimum
NODES = 100


def check_case(instance, scenario, nodes: int = NODES) -> int:
    """Check CBS (G1, then G1 and G3) against the search; returns how many CBS runs ended
    optimal. CBS cannot prove infeasibility (its tree of time constraints is infinite): on an
    infeasible scenario it stops at its budget, never with a schedule."""
    best = lex_optimum(instance, scenario, "lex")
    solved = 0
    for with_g3 in (False, True):
        found = cbs_scenario(instance, scenario, max_nodes=nodes, with_g3=with_g3)
        if found.status == CBSStatus.INFEASIBLE:
            assert best is None, found.certificate
        if best is None:
            assert found.status != CBSStatus.OPTIMAL and found.schedule is None
            continue
        if found.status == CBSStatus.LIMIT:
            assert found.schedule is None
            assert found.bound_g1 is not None and found.bound_g1 <= best.G1
            continue
        assert found.status == CBSStatus.OPTIMAL, found.certificate
        solved += 1
        report = validate_schedule(found.schedule, instance)
        assert report.ok, report.summary()
        assert report.objectives == found.objectives
        assert found.objectives.G1 == best.G1 == found.bound_g1
        if with_g3:  # (G1, G3) is the first two levels of the lexicographic order
            assert found.objectives.G3 == best.G3
    return solved


def test_cbs_equals_search_hard():
    """The first :data:`CASES` generated hard scenarios (with a small joint space): most end
    optimal within the budget (a CBS that never proves anything fails here)."""
    solved = tried = 0
    for seed in range(CASES):
        case = generate_case(seed, profile=Profile.HARD)
        if build_joint(case.instance, case.scenario).bound > 300_000:
            continue
        tried += 2
        solved += check_case(case.instance, case.scenario)
    assert tried >= 40 and solved >= tried // 2, (solved, tried)


@pytest.mark.parametrize("name", sorted(congestion_cases()))
def test_cbs_equals_search_congestion(name):
    """Crowded corridors are where CBS is weak (passing needs many constraints): within a small
    budget it proves none of them, and every bound it reports is at most the optimum (on the
    infeasible workstation-crossing it stops at its budget, never claiming a schedule)."""
    instance, scenario = congestion_cases()[name]
    check_case(instance, scenario, nodes=20)


def test_cbs_hand_case_swap_and_parking():
    """A 5x3 floor: A1 (1, 0) serves the pod at the right, A2 (3, 0) the one at the left, one
    workstation between them below a pillar. Their shortest routes meet head-on and at the
    workstation, and the one finishing first is parked on its depot in the other's way: the
    search splits vertex, swap and parked conflicts. Optimum (the joint-state search): G1 = 41,
    G3 = 13600, above the 38 s the two need alone."""
    instance, scenario = hand_case()
    best = lex_optimum(instance, scenario, "lex")
    assert (best.G1, best.G3) == (41, 13600)
    assert cbs_scenario(instance, scenario, max_nodes=0).bound_g1 < 41
    assert check_case(instance, scenario) == 2


def test_budget_bound_never_above_optimum():
    """Stopped after a few nodes, the reported G1 bound is at most the true optimum, and at
    least the sum of the AGVs' times alone (the root)."""
    seen = 0
    for seed in range(60):
        case = generate_case(seed, profile=Profile.HARD)
        instance, scenario = case.instance, case.scenario
        if build_joint(instance, scenario).bound > 300_000:
            continue
        best = lex_optimum(instance, scenario, "G1")
        if best is None:
            continue
        root = cbs_scenario(instance, scenario, max_nodes=0)
        for nodes in (1, 3, 10):
            stopped = cbs_scenario(instance, scenario, max_nodes=nodes)
            assert stopped.bound_g1 is not None
            assert root.bound_g1 <= stopped.bound_g1 <= best.G1
            if stopped.status == CBSStatus.LIMIT:
                seen += 1
                assert stopped.schedule is None
    assert seen > 0  # some search really was stopped


def hand_case():
    """The 5x3 floor of :func:`test_cbs_hand_case_swap_and_parking`."""
    instance = make_instance(
        "pass-and-park-5x3",
        [".....", "P.#.P", "..W.."],
        {"W1": (2, 2)},
        {"A1": (1, 0), "A2": (3, 0)},
        {"K1": (0, 1), "K2": (4, 1)},
    )
    return instance, Scenario.from_key(instance, "A1:K2|A2:K1")


def test_stop_at_g1_proves_a_known_value():
    """Asked to stop at the optimum's G1, CBS stops with that bound and no schedule; asked to
    stop one above, it finds the optimal schedule first."""
    instance, scenario = hand_case()
    proven = cbs_scenario(instance, scenario, stop_at_g1=41)
    assert proven.status == CBSStatus.LIMIT and proven.bound_g1 == 41
    above = cbs_scenario(instance, scenario, stop_at_g1=42)
    assert above.status == CBSStatus.OPTIMAL and above.objectives.G1 == 41
    # lexicographically: stopped at (41, 13600) it proves G3 >= 13600 for G1 = 41 ...
    lex = cbs_scenario(instance, scenario, stop_at_g1=41, with_g3=True, stop_at_g3=13600)
    assert lex.status == CBSStatus.LIMIT and (lex.bound_g1, lex.bound_g3) == (41, 13600)
    # ... and asked for more it finds the (G1, G3) optimum first
    lex = cbs_scenario(instance, scenario, stop_at_g1=41, with_g3=True, stop_at_g3=13700)
    assert lex.status == CBSStatus.OPTIMAL and (lex.objectives.G1, lex.objectives.G3) == (
        41,
        13600,
    )


def test_pair_bounds_prove_a_g1_level_the_plain_search_does_not(monkeypatch):
    """The reference scenario whose G1 level no search proved before (the MILP's optimum: 232):
    with the conflicting pairs' bounds the G1 search proves it within 400 nodes, its schedule
    valid; without them it stops at that budget, its bound below the optimum (each search
    searches: the first's optimum does not answer the second)."""
    from matec.search import cbs

    monkeypatch.setattr(cbs, "REUSE_OPTIMA", False)
    instance = load_instance("instances/paper-10x10-5t-3a.json")
    scenario = Scenario.from_key(instance, "A1:K1,K3|A2:K5|A3:K2,K4")
    found = cbs_scenario(instance, scenario, max_nodes=400)
    assert found.status == CBSStatus.OPTIMAL and found.objectives.G1 == found.bound_g1 == 232
    report = validate_schedule(found.schedule, instance)
    assert report.ok and report.objectives == found.objectives
    monkeypatch.setattr(cbs, "PAIR_BOUNDS", False)
    plain = cbs_scenario(instance, scenario, max_nodes=400)
    assert plain.status == CBSStatus.LIMIT and plain.bound_g1 < 232


def test_low_level_meets_its_constraints():
    """The constrained low level returns paths meeting every kind of constraint, and its cost
    never drops when a constraint is added."""
    case = generate_case(5, profile=Profile.HARD)
    from matec.search.automaton import build_automaton
    from matec.search.cbs import _agent_tables

    instance, scenario = case.instance, case.scenario
    agv, tasks = next((a, t) for a, t in scenario.items() if t)
    agent = _agent_tables(
        build_automaton(instance, agv, tasks, frozenset()), instance.grid.width, True
    )
    free = plan_agent(agent, Constraints())
    assert free is not None
    cost, path = free
    cells = [agent.cells[s] for s in path]
    t = len(path) // 2
    for cons in (
        Constraints(vertex=frozenset({(cells[t], t)})),
        Constraints(edge=frozenset({(cells[1], cells[2], 1)})) if cells[1] != cells[2] else None,
        Constraints(off_from=frozenset({(cells[t], t)})),
        Constraints(finish_after=len(path) + 2),
        Constraints(finish_by=len(path) - 2),
    ):
        if cons is None:
            continue
        planned = plan_agent(agent, cons)
        if planned is None:
            continue
        assert planned[0] >= cost
        assert cons.allows(agent, planned[1])
        assert not cons.allows(agent, path) or planned[0] == cost


@pytest.mark.parametrize("seed", range(3))
def test_a_child_planned_from_its_parents_layers_is_planned_as_from_scratch(seed: int) -> None:
    """Chains of constraints as the tree adds them (vertex, move, off-from, finish bounds, an
    energy cap) on a path's own cells: the plan that starts from its parent's kept layers is
    the plan of an agent that keeps none, path for path, and most children do share layers."""
    import random
    from dataclasses import replace

    from matec.search.automaton import build_automaton
    from matec.search.cbs import ENERGY_MASK, _agent_tables, first_change

    instance = load_instance("instances/paper-10x10-5t-3a.json")
    auto = build_automaton(instance, "A1", ("K5", "K2"), frozenset())
    sharing, fresh = (_agent_tables(auto, instance.grid.width, True) for _ in range(2))
    rng = random.Random(seed)
    shared = 0
    for _ in range(12):
        parent = Constraints()
        found = plan_agent(sharing, parent)
        for _ in range(6):
            assert found is not None
            cells = [sharing.cells[s] for s in found[1]]
            t = rng.randrange(1, len(cells) - 1)
            kind = rng.choice(["vertex", "edge", "off", "after", "by", "energy"])
            if kind == "vertex":
                child = replace(parent, vertex=parent.vertex | {(cells[t], t)})
            elif kind == "edge":
                child = replace(parent, edge=parent.edge | {(cells[t], cells[t + 1], t)})
            elif kind == "off":
                child = replace(parent, off_from=parent.off_from | {(cells[t], t)})
            elif kind == "after":
                child = replace(parent, finish_after=max(parent.finish_after, len(cells) - 1))
            elif kind == "by":
                child = replace(parent, finish_by=len(cells) + 3)
            else:
                by = parent.finish_by or len(cells) + 3
                child = replace(parent, finish_by=by, energy_by=(found[0] & ENERGY_MASK) + 5)
            layers = sharing.shared_layers(child, parent)
            shared += layers is not None and len(layers) > 0
            again = plan_agent(sharing, child, parent)
            assert again == plan_agent(fresh, child), (kind, t)
            if again is None:
                break
            assert child.allows(sharing, again[1])
            parent, found = child, again
    assert shared >= 20, shared
    vertex = Constraints(vertex=frozenset({(3, 7)}))
    assert first_change(Constraints(), vertex) == 7
    assert first_change(vertex, replace(vertex, edge=frozenset({(3, 4, 7)}))) == 8
    assert first_change(vertex, replace(vertex, finish_after=20)) > 10**6


@pytest.mark.solver
def test_milp_small_g1_level_closed_by_cbs(monkeypatch):
    """With the size threshold off (and the joint-state certificate, which would take this tiny
    case instead), the hand case's G1 level is closed by CBS, the later levels by the MILP: the
    same optimum as the joint-state search in all four levels, and the proof says who did
    what; with CBS off, the MILP alone."""
    from matec.milp import certify, levels
    from matec.milp.formulation import SolverSettings
    from matec.milp.solve import solve_scenario

    instance, scenario = hand_case()
    best = lex_optimum(instance, scenario, "lex")
    monkeypatch.setattr(levels, "CBS_MIN_BINARIES", 0)
    monkeypatch.setattr(certify, "CERTIFY_MAX_STATES", 0)
    monkeypatch.setattr(levels, "CBS_BESIDE", False)  # before the MILP: who closes is certain
    for on in (True, False):
        monkeypatch.setattr(levels, "CBS_LEVELS", on)
        result = solve_scenario(instance, scenario, settings=SolverSettings(time_limit=60))
        assert result.status == "optimal", result.certificate
        assert result.objectives == best
        assert validate_schedule(result.schedule, instance).ok
        assert result.proof["closed_by"] == ("cbs" if on else "milp")
        assert ("cbs" in result.proof) == on


@pytest.mark.solver
def test_a_g1_search_by_g1_and_g3_closes_the_g3_level_with_the_same_optimum(monkeypatch):
    """With the G1 level's search ordered by (G1, G3) (``levels.CBS_G1_WITH_G3``, bench
    variant ``g1withg3``) that search closes the G3 level too on generated hard scenarios
    (no second search: the proof's two records are one), with the joint-state search's
    lexicographic optimum and a valid schedule."""
    from matec.milp import certify, levels
    from matec.milp.formulation import SolverSettings
    from matec.milp.solve import solve_scenario

    monkeypatch.setattr(levels, "CBS_MIN_BINARIES", 0)
    monkeypatch.setattr(certify, "CERTIFY_MAX_STATES", 0)
    monkeypatch.setattr(levels, "CBS_BESIDE", False)
    monkeypatch.setattr(levels, "CBS_G1_WITH_G3", True)
    for seed in (4, 35):
        case = generate_case(seed, profile=Profile.HARD)
        result = solve_scenario(
            case.instance, case.scenario, settings=SolverSettings(time_limit=60)
        )
        assert result.status == "optimal", result.certificate
        assert result.objectives == lex_optimum(case.instance, case.scenario, "lex")
        assert validate_schedule(result.schedule, case.instance).ok
        assert result.proof["cbs"]["G3_bound"] == result.objectives.G3
        assert result.proof["cbs_g3"] == result.proof["cbs"]
        assert any("closes the G3 level" in line for line in result.proof["search"])


#: generated hard scenarios whose G2 and G4 levels no floor closes
TAIL_SEEDS = (4, 18, 35, 37)


@pytest.mark.solver
def test_milp_g2_and_g4_levels_closed_by_cbs(monkeypatch):
    """With the size threshold and the joint-state certificate off, the G2 and G4 levels after
    proven G1 and G3 levels are closed by the capped searches
    (:func:`~matec.milp.levels.close_tail_by_cbs`) on the hand case and generated hard
    scenarios: all four levels equal the joint-state search's lexicographic optimum, every
    schedule is valid, the proof says the levels were closed so; with the closure off the MILP
    gives the same optimum."""
    from matec.milp import certify, levels
    from matec.milp.formulation import SolverSettings
    from matec.milp.solve import solve_scenario

    cases = [hand_case()]
    for seed in TAIL_SEEDS:  # levels not closed by their floors (most generated ones are)
        case = generate_case(seed, profile=Profile.HARD)
        cases.append((case.instance, case.scenario))
    monkeypatch.setattr(levels, "CBS_MIN_BINARIES", 0)
    monkeypatch.setattr(certify, "CERTIFY_MAX_STATES", 0)
    monkeypatch.setattr(levels, "CBS_BESIDE", False)  # before the MILP: who closes is certain
    closed = 0
    for instance, scenario in cases:
        best = lex_optimum(instance, scenario, "lex")
        for on in (True, False):
            monkeypatch.setattr(levels, "CBS_TAIL", on)
            result = solve_scenario(instance, scenario, settings=SolverSettings(time_limit=60))
            assert result.status == "optimal", result.certificate
            assert result.objectives == best, (scenario.key, on)
            assert validate_schedule(result.schedule, instance).ok
            tail = result.proof.get("cbs_tail", {}).get("closed", False)
            assert on or not tail
            closed += tail
    assert closed >= len(TAIL_SEEDS), closed


@pytest.mark.solver
def test_milp_levels_with_the_search_beside_the_milp(monkeypatch):
    """Where a core is spare, the G1, G3 and G2 levels' searches that stop at their budget
    (here at once: no nodes) run again beside their MILPs
    (:func:`~matec.milp.levels.search_level`): on the hand case and the generated hard
    scenarios all four levels still equal the joint-state search's lexicographic optimum
    whoever finishes first, every schedule is valid, and the proofs say which searches ran
    beside the MILP; with the machine shared by two solves none does."""
    from matec import machine
    from matec.milp import cbs_zones, certify, levels
    from matec.milp.formulation import SolverSettings
    from matec.milp.solve import solve_scenario

    cases = [hand_case()]
    for seed in TAIL_SEEDS:
        case = generate_case(seed, profile=Profile.HARD)
        cases.append((case.instance, case.scenario))
    monkeypatch.setattr(levels, "CBS_MIN_BINARIES", 0)
    monkeypatch.setattr(certify, "CERTIFY_MAX_STATES", 0)
    monkeypatch.setattr(machine, "cores", lambda: 2)
    monkeypatch.setattr(levels, "CBS_NODES", 0)
    monkeypatch.setattr(cbs_zones, "CBS_ZONE_NODES", 0)  # the G2 and G4 levels' searches
    for solves in (1, 2):
        beside = 0
        monkeypatch.setattr(machine, "_solves", solves)
        for instance, scenario in cases:
            result = solve_scenario(instance, scenario, settings=SolverSettings(time_limit=60))
            assert result.status == "optimal", result.certificate
            assert result.objectives == lex_optimum(instance, scenario, "lex")
            assert validate_schedule(result.schedule, instance).ok
            ran = [
                result.proof[k]["beside_milp"]
                for k in ("cbs", "cbs_g3", "cbs_tail")
                if k in result.proof
            ]
            assert ran, scenario.key
            beside += sum(ran)
        assert (beside > 0) == (solves == 1), beside


@pytest.mark.solver
@pytest.mark.parametrize(
    ("key", "optimum", "level"),
    [
        ("A1:K2,K3|A2:K1|A3:K5,K4", (210, 81300, 95, 35800), "cbs"),
        ("A1:K2,K3|A2:K5,K4|A3:K1", (224, 85900, 84, 33600), "cbs_g3"),
    ],
)
def test_milp_level_closed_by_cbs(monkeypatch, key, optimum, level):
    """Reference scenarios: the hardest lexicographic one has its G1 level closed by CBS (no G1
    MILP; its G4 level closed without a MILP too: by :func:`~matec.milp.levels.g4_floor` or by
    the capped searches of the G2 and G4 levels), the other its G3 level
    (its start attains the G1 bound); optimal with the known optimum (the MILP alone's) and
    saying who proved it."""
    from matec.milp import levels
    from matec.milp.formulation import SolverSettings
    from matec.milp.solve import solve_scenario

    instance = load_instance("instances/paper-10x10-5t-3a.json")
    scenario = Scenario.from_key(instance, key)
    monkeypatch.setattr(levels, "CBS_SECONDS", 120.0)
    result = solve_scenario(instance, scenario, settings=SolverSettings(time_limit=120))
    assert result.status == "optimal"
    o = result.objectives
    assert optimum == (o.G1, o.G3, o.G2, o.G4)
    assert result.proof["closed_by"] == "cbs"
    assert result.proof[level]["closed"]
    assert validate_schedule(result.schedule, instance).ok
    if key == "A1:K2,K3|A2:K1|A3:K5,K4":  # its G4 level without a MILP (floor or search)
        closed = (
            "G4 = 35800 attains its bound: level skipped",
            "G2 = 95, G4 = 35800 proven by conflict-based search",
        )
        assert any(line in closed for line in result.proof["search"])


def test_caps_meet_the_search_g2_and_g4_optima():
    """Per-AGV caps (``finish_by``, ``energy_by``) against the joint-state search's G2 and G4
    optima on the hand case and generated hard scenarios: at the optimum's cap the capped
    search finds a schedule within it (validated), one step below it finds none (``infeasible``,
    or stopped at its budget — never a schedule); a search repeated with the low-level cache
    of the earlier ones gives the same answer as a fresh one."""
    from functools import partial

    from matec.search import cbs
    from matec.search.automaton import energy_unit

    cases = [hand_case()]
    for seed in range(12):
        case = generate_case(seed, profile=Profile.HARD)
        if build_joint(case.instance, case.scenario).bound <= 100_000:
            cases.append((case.instance, case.scenario))
    checked = 0
    for instance, scenario in cases[:6]:
        g2 = lex_optimum(instance, scenario, "G2")
        g4 = lex_optimum(instance, scenario, "G4")
        if g2 is None:
            continue
        unit = float(energy_unit(instance))
        p = instance.parameters
        # per_second: an AGV of energy <= G4 runs at most G4 / (the smaller rate) seconds
        slow = int(g4.G4 // min(p.energy_loaded, p.energy_unloaded))
        capped = partial(cbs_scenario, instance, scenario, max_nodes=300, with_g3=True)
        for finish_by, energy_by, fits in (
            (g2.G2, None, True),
            (g2.G2 - 1, None, False),
            (slow, g4.G4, True),
            (slow, g4.G4 - unit, False),
        ):
            found = capped(finish_by=finish_by, energy_by=energy_by)
            if fits:
                if found.status != CBSStatus.OPTIMAL:
                    continue  # stopped at its budget: nothing claimed
                report = validate_schedule(found.schedule, instance)
                assert report.ok and report.objectives == found.objectives
                assert finish_by >= found.objectives.G2
                assert energy_by is None or energy_by >= found.objectives.G4
                checked += 1
            else:
                assert found.status != CBSStatus.OPTIMAL and found.schedule is None
            cbs._SEARCHES.clear()
            fresh = capped(finish_by=finish_by, energy_by=energy_by)
            assert (fresh.status, fresh.objectives, fresh.bound_g1) == (
                found.status,
                found.objectives,
                found.bound_g1,
            )
    assert checked >= 4


def test_the_scenario_without_an_agv_shares_the_full_scenarios_agents(reference):
    """An automaton depends on the grid, parameters, workstations, AGV, tasks and blocked
    cells only: the scenario without A1 reuses A2's and A3's agents of the full scenario (the
    others' bounds then cost no new automata), the energy-packed search gets its own tables, and
    other energy rates their own automaton."""
    from dataclasses import replace

    from matec.milp.subsets import without_agv
    from matec.search.cbs import _search_of, forget_searches

    forget_searches()
    scenario = Scenario.from_key(reference, "A1:K5,K2|A2:K4|A3:K3,K1")
    full = _search_of(reference, scenario, False)
    smaller, rest = without_agv(reference, scenario, "A1")
    part = _search_of(smaller, rest, False)
    assert part.agents[0] is full.agents[1] and part.agents[1] is full.agents[2]
    energy = _search_of(reference, scenario, True)
    assert energy.agents[0] is not full.agents[0]
    assert energy.agents[0].auto is full.agents[0].auto  # one automaton, two tables
    dearer = replace(
        reference,
        parameters=replace(
            reference.parameters, energy_loaded=reference.parameters.energy_loaded * 2
        ),
    )
    other = _search_of(dearer, Scenario.from_key(dearer, scenario.key), True)
    assert other.agents[0].auto is not full.agents[0].auto
    assert cbs_scenario(smaller, rest).objectives.G1 == 140  # A2 and A3 alone (subsets tests)


def test_an_optimum_proven_once_answers_the_later_searches_as_they_would(monkeypatch):
    """After an uncapped (G1, G3) search proves the optimum, later uncapped searches of the
    scenario (either order, stops below, at and above the optimum) are answered at once, with
    no nodes, and say what a fresh search says where it stops at the same place: the optimum
    below its stop, a limit whose bound is the optimum at or above it (a fresh search's bound
    there is the key it popped, at least its stop). A capped search still searches."""
    from matec.search import cbs

    instance, scenario = hand_case()
    cbs.forget_searches()
    optimum = cbs_scenario(instance, scenario, with_g3=True)
    assert optimum.status == CBSStatus.OPTIMAL and optimum.nodes > 0
    g1, g3 = round(optimum.objectives.G1), optimum.objectives.G3
    asks = [
        {"with_g3": True},
        {},
        {"stop_at_g1": g1 + 1},
        {"with_g3": True, "stop_at_g1": g1 + 1},
        {"with_g3": True, "stop_at_g1": g1, "stop_at_g3": g3 + 100},
        {"stop_at_g1": g1},
        {"with_g3": True, "stop_at_g1": g1, "stop_at_g3": g3},
        {"with_g3": True, "stop_at_g1": g1 - 1},
    ]
    for ask in asks:
        known = cbs_scenario(instance, scenario, **ask)
        assert known.nodes == 0 and "earlier search" in known.certificate, ask
        if known.status == CBSStatus.OPTIMAL:
            assert known.objectives == optimum.objectives
            assert validate_schedule(known.schedule, instance).ok
        else:
            assert known.status == CBSStatus.LIMIT and known.schedule is None
            assert known.bound_g1 == g1, ask
            assert known.bound_g3 == (g3 if ask.get("with_g3") else None), ask
        monkeypatch.setattr(cbs, "_OPTIMA", {})
        cbs.forget_searches()
        fresh = cbs_scenario(instance, scenario, **ask)
        assert fresh.status == known.status, ask
        if fresh.status == CBSStatus.OPTIMAL:
            assert g1 == fresh.objectives.G1
            if ask.get("with_g3"):
                assert fresh.objectives == optimum.objectives
        else:
            assert fresh.bound_g1 <= known.bound_g1, ask
        monkeypatch.undo()
        cbs._OPTIMA.clear()
        cbs_scenario(instance, scenario, with_g3=True)  # the optimum known again
    capped = cbs_scenario(instance, scenario, with_g3=True, finish_by=round(optimum.objectives.G2))
    assert capped.nodes > 0 or capped.low_level > 0
