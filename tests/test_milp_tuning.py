"""The later lexicographic levels on the smaller model implied by the first level's optimum."""

from __future__ import annotations

import pytest

from matec.milp import levels as levels_module
from matec.milp import upper
from matec.milp.formulation import SolverSettings
from matec.milp.horizon import HorizonBounds, containment_deadlines
from matec.milp.solve import solve_scenario
from matec.scenario import Scenario
from matec.search import joint
from matec.validator import validate_schedule

pytestmark = pytest.mark.solver


def test_later_levels_on_shrunk_deadlines_keep_the_optimum(tiny, monkeypatch):
    """Without a planning schedule (nor a joint-state search one) the first model is generous
    (bound + slack); once G1 is known the later levels run on the containment deadlines of G1
    (fewer arcs) and find the same lexicographic optimum as on the first model, with a valid
    schedule."""
    monkeypatch.setattr(upper, "prioritized_schedule", lambda *args, **kwargs: None)
    monkeypatch.setattr(joint, "probe_scenario", lambda *args, **kwargs: None)
    scenario = Scenario.from_key(tiny, "A1:K3|A2:K1,K2")
    shrunk = solve_scenario(tiny, scenario)
    monkeypatch.setattr(levels_module, "SHRINK_LATER_LEVELS", False)
    plain = solve_scenario(tiny, scenario)
    assert shrunk.status == plain.status == "optimal", shrunk.certificate
    assert shrunk.objectives == plain.objectives
    assert any("later levels on deadlines" in line for line in shrunk.proof["search"])
    assert not any("later levels" in line for line in plain.proof["search"])
    assert shrunk.stats["variables"] < plain.stats["variables"]
    assert shrunk.stats["builds"] == plain.stats["builds"] + 1
    report = validate_schedule(shrunk.schedule, tiny)
    assert report.ok and report.objectives == shrunk.objectives
    hb = HorizonBounds.of(tiny, scenario)  # the capacity replays (default)
    needed = containment_deadlines(hb, {"G1": 1.0}, shrunk.objectives.G1)
    assert {a: shrunk.proof["deadlines"][a] for a in hb.busy()} == needed
    monkeypatch.setattr(levels_module, "SHRINK_LATER_LEVELS", True)
    mdtsp = solve_scenario(tiny, scenario, settings=SolverSettings(relaxation="mdtsp"))
    assert mdtsp.objectives == shrunk.objectives
    late = mdtsp.objectives.G1 - mdtsp.proof["bound"]["G1"]  # MDTSP: each AGV's allowed delay
    assert {a: mdtsp.proof["deadlines"][a] for a in hb.busy()} == {
        a: hb.times[a] + late for a in hb.busy()
    }
    assert all(needed[a] <= mdtsp.proof["deadlines"][a] for a in hb.busy())
