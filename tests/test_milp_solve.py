"""The solve layer: lexicographic reproducibility, certificates, settings, backends, CLI, export."""

from __future__ import annotations

import json

import pytest

from matec.cli import main
from matec.milp import horizon as hz
from matec.milp.formulation import SolverSettings
from matec.milp.solve import solve_scenario
from matec.scenario import Scenario
from matec.schedule import load_schedule
from matec.validator import validate_schedule
from milp_support import square

pytestmark = pytest.mark.solver
KEY = "A1:K3|A2:K1,K2"


def test_settings_are_hashable_and_serialisable():
    """Equal settings hash equal (store keys); as_dict round-trips; bad values are refused."""
    a, b = SolverSettings(time_limit=5), SolverSettings(time_limit=5)
    assert hash(a) == hash(b) and a == b and a != SolverSettings(time_limit=6)
    assert SolverSettings(**a.as_dict()) == a
    json.dumps(a.as_dict())
    with pytest.raises(ValueError, match="presolve"):
        SolverSettings(presolve="maybe")


def test_containment_deadlines_follow_the_horizon_argument(tiny):
    """MDTSP argument: G1 <= v lets every AGV be late by v - LB_G1; under per_metre energies
    give no bound."""
    scenario = Scenario.from_key(tiny, KEY)
    hb = hz.HorizonBounds.of(tiny, scenario, "mdtsp")
    lb = hb.objectives.G1
    assert hz.containment_deadlines(hb, {"G1": 1}, lb + 5) == {
        a: t + 5 for a, t in hb.times.items()
    }
    assert hz.containment_deadlines(hb, {"G2": 1}, 70) == dict.fromkeys(hb.times, 70)
    metre = hz.HorizonBounds.of(tiny.with_parameters(energy_model="per_metre"), scenario, "mdtsp")
    assert metre.second_cost == 0
    assert hz.containment_deadlines(metre, {"G3": 1}, metre.objectives.G3 + 1000) is None


def test_capacity_replays_shrink_the_deadlines_of_agvs_outside_the_queue(reference):
    """A1 serves K1, K2 alone at W1; A2 and A3 queue at W2 (one waits 8 s: optimum G1 = 200 =
    the capacity bound). If A1 finished late, the queue would still cost its 8 s, so A1 gets no
    slack at all; A3 none either (if A3 went second it would wait, if first A2 waits);
    A2 keeps the 8 s the MDTSP argument gives everybody."""
    scenario = Scenario.from_key(reference, "A1:K1,K2|A2:K3|A3:K4,K5")
    mdtsp = hz.HorizonBounds.of(reference, scenario, "mdtsp")
    capacity = hz.HorizonBounds.of(reference, scenario, "capacity")
    assert (mdtsp.objectives.G1, capacity.objectives.G1) == (192, 200)
    assert capacity.times == mdtsp.times == {"A1": 78, "A2": 42, "A3": 72}
    assert hz.containment_deadlines(mdtsp, {"G1": 1}, 200) == {"A1": 86, "A2": 50, "A3": 80}
    assert hz.containment_deadlines(capacity, {"G1": 1}, 200) == {"A1": 78, "A2": 50, "A3": 72}
    assert hz.g3_floor(capacity, 200) == capacity.objectives.G3 == 79300
    assert hz.g3_floor(capacity, 199) == float("inf")  # no schedule has G1 < 200


def test_a_zone_is_empty_when_every_bound_row_exceeds_one_of_its_bounds():
    """Rows are lower-bound vectors (G1..G4), each schedule above one of them."""
    import numpy as np

    rows = np.array([[10, 5, 100, 60], [12, 4, 110, 55]], dtype=float)
    assert not hz.zone_is_empty(rows, {"G2": 4})  # the second row may still have G2 = 4
    assert hz.zone_is_empty(rows, {"G2": 4, "G3": 105})
    assert hz.zone_is_empty(rows, {"G1": 9})
    assert not hz.zone_is_empty(rows, {"G4": 55})


def test_lexicographic_solve_is_reproducible_and_validated(tiny):
    """Two runs give the same schedule; G1 is the G1-only optimum; the certificate says why no
    longer horizon helps; objectives are the validator's."""
    scenario = Scenario.from_key(tiny, KEY)
    first = solve_scenario(tiny, scenario)
    second = solve_scenario(tiny, scenario)
    assert first.status == "optimal", first.certificate
    assert [r.positions for r in first.schedule.agvs] == [r.positions for r in second.schedule.agvs]
    report = validate_schedule(first.schedule, tiny)
    assert report.ok and report.objectives == first.objectives
    only_g1 = solve_scenario(tiny, scenario, objective="G1")
    assert only_g1.objectives.G1 == first.objectives.G1
    assert first.objectives.G3 <= only_g1.objectives.G3
    assert "horizon-independent" in first.certificate
    assert first.proof["contained"] and first.gap == 0.0
    assert first.horizon == max(first.proof["deadlines"].values())
    assert first.stats["variables"] > 0 and first.stats["build_seconds"] > 0


def test_weighted_and_pyomo_backend_agree(tiny):
    """A weighted sum through Pyomo's persistent HiGHS equals the direct highspy result."""
    scenario = Scenario.from_key(tiny, KEY)
    weights = {"G1": 1.0, "G3": 0.001}
    direct = solve_scenario(tiny, scenario, objective="weighted", weights=weights)
    pyomo = solve_scenario(
        tiny,
        scenario,
        objective="weighted",
        weights=weights,
        settings=SolverSettings(backend="pyomo"),
    )
    assert direct.status == pyomo.status == "optimal"
    value = [hz.weighted(r.objectives, weights) for r in (direct, pyomo)]
    assert value[0] == pytest.approx(value[1])
    assert pyomo.stats["backend"] == "pyomo" and direct.stats["backend"] == "direct"
    assert validate_schedule(pyomo.schedule, tiny).ok


@pytest.mark.parametrize("solver", ["cpsat", "scip"])
def test_other_solvers_solve_the_exported_model(solver):
    """CP-SAT / SCIP read the MPS export and reach HiGHS' lexicographic optimum, valid schedule."""
    if solver == "scip":
        pytest.importorskip("pyscipopt", reason="SCIP needs the optional extra matec[scip]")
    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    highs = solve_scenario(instance, scenario)
    other = solve_scenario(
        instance, scenario, settings=SolverSettings(solver=solver, time_limit=20, threads=1)
    )
    assert other.status == "optimal", other.certificate
    assert other.objectives == highs.objectives
    assert validate_schedule(other.schedule, instance).ok


def test_per_metre_certificate_uses_the_time_level(tiny):
    """Under per_metre the lexicographic result is still proven (G1 first bounds lateness)."""
    instance = tiny.with_parameters(energy_model="per_metre")
    result = solve_scenario(instance, Scenario.from_key(instance, KEY))
    assert result.status == "optimal", result.certificate
    assert validate_schedule(result.schedule, instance).objectives == result.objectives


def test_bad_objective_and_weights_are_input_errors(tiny):
    """Unknown objective modes and weights are refused with the field named."""
    scenario = Scenario.from_key(tiny, KEY)
    with pytest.raises(ValueError, match="objective"):
        solve_scenario(tiny, scenario, objective="G5")
    with pytest.raises(ValueError, match="weights"):
        solve_scenario(tiny, scenario, objective="weighted")


def test_cli_prints_certificate_and_writes_schedule_and_model(tmp_path, capsys):
    """`matec milp` prints status/certificate/objectives/statistics, writes a valid schedule and
    an LP file."""
    out, lp = tmp_path / "s.json", tmp_path / "m.lp"
    code = main(
        [
            "milp",
            "instances/tiny-6x6-3t-2a.json",
            "--scenario",
            KEY,
            "--objective",
            "G1",
            "--out",
            str(out),
            "--lp",
            str(lp),
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert "status       optimal" in text and "certificate" in text and "variables=" in text
    from matec.instance import load_instance

    instance = load_instance("instances/tiny-6x6-3t-2a.json")
    assert validate_schedule(load_schedule(out), instance).ok
    assert "flow" in lp.read_text() and "vertex" in lp.read_text()


def test_cli_bad_scenario_is_one_line_error(capsys):
    """A scenario naming an unknown task exits 1 with the field in the message."""
    code = main(["milp", "instances/tiny-6x6-3t-2a.json", "--scenario", "A1:K3|A2:K9"])
    assert code == 1
    assert "scenario" in capsys.readouterr().err


def test_prioritized_schedule_is_valid_and_an_upper_bound(reference):
    """The horizon-sizing heuristic's schedule passes the validator and lies between the
    relaxation bound and any value (it is a feasible schedule, so never below the bound)."""
    from matec.milp.upper import prioritized_schedule
    from matec.relaxation.bounds import scenario_bound

    scenario = Scenario.from_key(reference, "A1:K1,K2|A2:K3|A3:K4,K5")
    schedule = prioritized_schedule(reference, scenario, 12)
    assert schedule is not None
    report = validate_schedule(schedule, reference)
    assert report.ok, report.summary()
    assert report.objectives == schedule.objectives
    assert schedule.objectives.G1 >= scenario_bound(reference, scenario).objectives.G1


def test_cli_json_with_lp_prints_only_json(tmp_path, capsys):
    """`--json --lp`: stdout is one JSON document (the export note goes to stderr)."""
    code = main(
        [
            "milp",
            "instances/tiny-6x6-3t-2a.json",
            "--scenario",
            KEY,
            "--json",
            "--lp",
            str(tmp_path / "m.lp"),
            "--out",
            str(tmp_path / "s.json"),
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0 and json.loads(out)["status"] == "optimal"
    assert "model written" in err and (tmp_path / "m.lp").exists()


@pytest.mark.solver
def test_cli_paper_formulation_prints_no_solver_notice(capfd):
    """The paper model through Pyomo: nothing from HiGHS reaches the terminal (fd level)."""
    code = main(
        [
            "milp",
            "instances/tiny-6x6-3t-2a.json",
            "--scenario",
            KEY,
            "--formulation",
            "paper",
            "--objective",
            "G1",
        ]
    )
    out, err = capfd.readouterr()
    assert code == 0 and out.startswith("status       optimal")
    assert "Hessian" not in out + err


def test_cli_unproven_result_exits_3(monkeypatch, capsys):
    """A solve stopped by the time limit with a schedule: reported as such, exit code 3."""
    import matec.milp.solve as solve_module
    from matec.errors import ExitCode

    real = solve_module.solve_scenario

    def limited(*args, **kwargs):
        result = real(*args, **kwargs)
        result.status, result.certificate = "time_limit", "time limit (test)"
        return result

    monkeypatch.setattr(solve_module, "solve_scenario", limited)
    code = main(["milp", "instances/tiny-6x6-3t-2a.json", "--scenario", KEY])
    assert code == ExitCode.UNPROVEN == 3
    assert "status       time_limit" in capsys.readouterr().out


def test_heartbeat_prints_progress_lines_while_a_phase_runs(capsys):
    """A long phase prints `matec: <what>: N s elapsed` to stderr; a short one prints nothing."""
    import time

    from matec.commands.progress import heartbeat

    with heartbeat("quick", every=5.0):
        pass
    with heartbeat("MILP of X", every=0.05, detail=lambda: "level 1"):
        time.sleep(0.3)
    err = capsys.readouterr().err
    assert "quick" not in err
    assert err.count("matec: MILP of X: ") >= 2 and "s elapsed, level 1" in err


@pytest.mark.solver
def test_a_g2_descent_stopped_early_still_reports_a_gap(tiny, monkeypatch):
    """When the G2 level stops before its proof (a solver limit), the result is `time_limit`
    and its gap comes from the level's proven floor instead of being unknown."""
    from matec.milp import levels
    from matec.vocabulary import SolverStatus

    floors: list[float] = []

    def low_floor(hb, name, fixed):  # noqa: ANN001, ANN202 - the patched signature
        floors.append(0.0)
        return 0.0  # no level can be skipped by its bound

    monkeypatch.setattr(levels, "level_floor", low_floor)
    monkeypatch.setattr(
        levels, "descend_g2", lambda search, handle, current: (current, SolverStatus.FEASIBLE)
    )
    result = solve_scenario(  # the MILP alone: no search certificate closing the level
        tiny, Scenario.from_key(tiny, "A1:K3|A2:K1,K2"), settings=SolverSettings(search_after=None)
    )
    assert floors and result.status == "time_limit"
    assert result.gap == pytest.approx(1.0)  # (G2 - 0) / G2: the floor 0 is all that is proven
    assert validate_schedule(result.schedule, tiny).ok


@pytest.mark.solver
def test_the_paper_model_adopts_and_keeps_a_start_schedule():
    """The paper model (Pyomo, no encoder) takes a schedule through its loader: as the current
    solution (its values and extraction are the schedule's), and a solve stopped by a limit
    without anything better keeps it (never lose an incumbent)."""
    from matec.milp import levels
    from matec.milp.deadlines import DeadlineSearch
    from matec.milp.handles import Ability
    from matec.milp.solvers import SolveOutcome
    from matec.search.generate import Profile, generate_case
    from matec.search.joint import search_scenario
    from matec.vocabulary import SolverStatus

    case = generate_case(3, profile=Profile.SMALL)
    instance, scenario = case.instance, case.scenario
    start = search_scenario(instance, scenario).schedule
    settings = SolverSettings()
    search = DeadlineSearch(
        instance, scenario, "paper", settings, hz.HorizonBounds.of(instance, scenario)
    )
    search.start = start
    handle = search.build({a: start.values().G2 + 2 for a in search.hb.busy()})
    assert Ability.ADOPT in handle.abilities
    stopped = SolveOutcome(SolverStatus.LIMIT, None, None, 1.0, "time limit")
    kept = levels.keep_start(search, handle, {"G1": 1.0}, stopped)
    assert kept.status == SolverStatus.FEASIBLE and kept.objective == start.values().G1
    assert handle.values() == start.values()
    report = validate_schedule(handle.extract(), instance)
    assert report.ok and report.objectives == start.values()
    tight = search.build({a: 1 for a in search.hb.busy()})  # the start lies outside
    with pytest.raises(ValueError, match="outside the model"):
        tight.adopt(start)


@pytest.mark.solver
def test_a_time_limit_gap_comes_from_a_proven_bound_when_deadlines_cut_the_model():
    """The corridor of three, MILP alone, 3 s: the first level's model cannot hold every
    schedule as good as its incumbent (the deadlines it needs exceed max_slack), so the solver's
    own gap bounds only the schedules inside the model. The first level's gap is the one to the
    relaxation's proven bound, and that bound is at most the search's optimum (116); the result's
    gap is the largest level gap (a later level stopped by the limit, as under load, reports its
    gap to the level's floor, never 1.0 for a bound the solver had not raised yet)."""
    from matec.milp.horizon import HorizonBounds
    from matec.search.generate import corridor_of_three

    instance, scenario = corridor_of_three()
    settings = SolverSettings(time_limit=3, search_after=None)
    result = solve_scenario(instance, scenario, formulation="staged", settings=settings)
    assert result.status == "time_limit" and not result.proof.get("contained")
    assert validate_schedule(result.schedule, instance).ok
    value = result.objectives.G1
    relaxed = HorizonBounds.of(instance, scenario).objectives.G1
    first_gap = result.proof["level_gaps"][0]
    assert first_gap == pytest.approx((value - relaxed) / value)
    assert value * (1 - first_gap) <= 116 + 1e-9
    assert result.gap == pytest.approx(max(result.proof["level_gaps"]))
    assert result.gap < 1.0


def test_a_later_level_stopped_early_reports_its_gap_to_the_level_floor():
    """A later level stopped before its dual bound rose (bound 0): the gap is taken to the level's
    proven floor (value 100, floor 80 -> 0.2), not the solver's 1.0; a solver gap smaller than
    that is kept, and a proven level has gap 0."""
    from matec.milp.solve import later_level_gap
    from matec.milp.solvers import SolveOutcome, SolverStatus

    stopped = SolveOutcome(SolverStatus.FEASIBLE, objective=100.0, bound=0.0, seconds=3.0)
    assert later_level_gap(stopped, 100.0, 80.0) == pytest.approx(0.2)
    close = SolveOutcome(SolverStatus.FEASIBLE, objective=100.0, bound=95.0, seconds=3.0)
    assert later_level_gap(close, 100.0, 80.0) == pytest.approx(0.05)
    proven = SolveOutcome(SolverStatus.OPTIMAL, objective=100.0, bound=100.0, seconds=1.0)
    assert later_level_gap(proven, 100.0, 80.0) == 0.0


@pytest.mark.solver
def test_a_single_objective_at_its_bound_is_proven_and_a_capped_level_ends(reference):
    """Without A3 of `A1:K5,K4|A2:K3|A3:K1,K2`, A1 alone needs 86 s (the relaxation's G2) and
    A2 finishes by 42 + max_slack: the containment deadlines of G2 <= 86 (86 for both) exceed
    A2's cap. Minimising G2 alone, 86 attains the bound: proven, one model. With a later level
    (the model must hold every optimum), the level ends unproven once widening changes nothing
    — the former test rebuilt the same model until a solve stopped."""
    from matec.milp import levels
    from matec.milp.deadlines import DeadlineSearch, quick_start
    from matec.milp.subsets import without_agv

    scenario = Scenario.from_key(reference, "A1:K5,K4|A2:K3|A3:K1,K2")
    smaller, rest = without_agv(reference, scenario, "A3")
    settings = SolverSettings(max_slack=10, slack=0)
    hb = hz.HorizonBounds.of(smaller, rest)
    assert hb.objectives.G2 == 86 and hb.times["A2"] + settings.max_slack < 86
    result = solve_scenario(smaller, rest, objective="G2", settings=settings)
    assert result.status == "optimal" and result.objectives.G2 == 86
    assert result.stats["builds"] == 1
    assert validate_schedule(result.schedule, smaller).objectives.G2 == 86
    search = DeadlineSearch(smaller, rest, "staged", settings, hb)
    assert quick_start(search) is None
    handle, outcome, proof = levels.first_level(search, {"G2": 1.0})
    assert not proof["contained"] and "exceed max_slack" in proof["reason"]
    assert search.builds <= 2 and handle.values().G2 == 86


@pytest.mark.solver
def test_a_solve_without_a_milp_schedule_answers_with_the_planners(tiny, monkeypatch):
    """Where planning on the staged networks finds no start (the 21x47 scenarios: the heuristic
    planner's schedule of a 36-task scenario was lost, `no schedule found` at the time limit) and
    the solver stops without a schedule, the answer is the heuristic planner's validated schedule,
    `time_limit`, with its gap to the relaxation bound; a better MILP schedule is never replaced."""
    from matec.milp import upper
    from matec.milp.deadlines import DeadlineSearch
    from matec.milp.solvers import SolveOutcome
    from matec.search import joint
    from matec.vocabulary import SolverStatus

    scenario = Scenario.from_key(tiny, KEY)
    proven = solve_scenario(tiny, scenario, settings=SolverSettings(search_after=None))
    monkeypatch.setattr(upper, "prioritized_schedule", lambda *args, **kwargs: None)
    monkeypatch.setattr(joint, "probe_scenario", lambda *args, **kwargs: None)
    monkeypatch.setattr(
        DeadlineSearch,
        "solve",
        lambda self, handle, weights: SolveOutcome(SolverStatus.LIMIT, None, None, 0.0, "limit"),
    )
    result = solve_scenario(tiny, scenario, settings=SolverSettings(search_after=None))
    assert result.status == "time_limit" and result.schedule is not None
    assert "heuristic planner" in result.certificate and result.proof["incumbent"] == "planner"
    report = validate_schedule(result.schedule, tiny)
    assert report.ok and report.objectives == result.objectives
    bound = hz.HorizonBounds.of(tiny, scenario).objectives.G1
    g1 = result.objectives.G1
    assert g1 >= proven.objectives.G1
    assert result.gap == pytest.approx(max(0.0, g1 - bound) / g1)
    from dataclasses import replace

    from matec.milp.solve import keep_planned

    search = DeadlineSearch(
        tiny, scenario, "staged", SolverSettings(), hz.HorizonBounds.of(tiny, scenario)
    )
    search.planned = result.schedule
    stopped = replace(proven, status="time_limit")  # a MILP schedule at least as good
    assert keep_planned(search, [{"G1": 1.0}, {"G3": 1.0}], stopped) is stopped


def test_prioritized_planning_spends_at_most_its_work_budget(tiny, monkeypatch):
    """The earliest-route passes are capped by arc visits (a 100-task scenario's networks got 48
    failing passes of minutes): with a budget below one network's arcs, one pass runs."""
    from matec.milp import upper

    passes: list[tuple[str, ...]] = []

    def counted(instance, scenario, nets, order, blocked, hold=0):  # noqa: ANN001, ANN202
        passes.append(order)
        return None  # every pass fails, as on the 21x47 scenarios

    monkeypatch.setattr(upper, "_plan_order", counted)
    scenario = Scenario.from_key(tiny, KEY)
    assert upper.prioritized_schedule(tiny, scenario, 8) is None
    assert len(passes) == 2 * 4  # both orders of two AGVs, four depot holds
    passes.clear()
    monkeypatch.setattr(upper, "ORDER_WORK", 1)
    assert upper.prioritized_schedule(tiny, scenario, 8) is None and len(passes) == 1


@pytest.mark.solver
def test_a_model_beyond_the_available_memory_is_not_built(tiny, monkeypatch, capsys):
    """The staged networks project the model's memory before it is built: beyond what the
    machine has available the solve answers with its start schedule (`time_limit`, the reason,
    the gap to the relaxation bound), and without any schedule `matec milp` says why in one
    line and exits non-zero."""
    from matec.errors import ExitCode
    from matec.milp import staged, upper
    from matec.milp.deadlines import planner_start
    from matec.search import joint

    scenario = Scenario.from_key(tiny, KEY)
    monkeypatch.setattr(staged, "available_bytes", lambda: 10_000)
    result = solve_scenario(tiny, scenario, settings=SolverSettings(search_after=None))
    assert result.status == "time_limit" and result.proof["incumbent"] == "start"
    assert "no MILP: its MILP would have about" in result.certificate
    assert result.stats["builds"] == 0
    report = validate_schedule(result.schedule, tiny)
    assert report.ok and report.objectives == result.objectives
    bound = hz.HorizonBounds.of(tiny, scenario).objectives.G1
    assert result.gap == pytest.approx(
        max(0.0, result.objectives.G1 - bound) / result.objectives.G1
    )
    assert planner_start(tiny, scenario) is not None
    monkeypatch.setattr(upper, "prioritized_schedule", lambda *args, **kwargs: None)
    monkeypatch.setattr(joint, "probe_scenario", lambda *args, **kwargs: None)
    monkeypatch.setattr("matec.milp.deadlines.planner_start", lambda *args: None)
    code = main(["milp", "instances/tiny-6x6-3t-2a.json", "--scenario", KEY])
    err = capsys.readouterr().err
    assert code != ExitCode.OK and "Traceback" not in err
    assert "scenario: its MILP would have about" in err and "GB" in err
