"""A scenario's model written as an LP/MPS file, at the deadlines a solve would start from."""

from __future__ import annotations

from pathlib import Path

from matec.instance import Instance
from matec.milp import horizon as hz
from matec.milp.formulation import get_builder
from matec.milp.handles import ObjectiveTerms
from matec.milp.solvers import export_model
from matec.milp.upper import prioritized_schedule
from matec.scenario import Scenario
from matec.vocabulary import Relaxation


def start_deadlines(
    instance: Instance, scenario: Scenario, relaxation: str = Relaxation.AUTO
) -> dict[str, int]:
    """Per-AGV deadlines holding every schedule at least as good in G1 as a prioritized plan
    (bound + 4 s where planning finds none); idle AGVs get 0."""
    hb = hz.HorizonBounds.of(instance, scenario, relaxation)
    start = prioritized_schedule(instance, scenario, 12)
    deadlines = hz.containment_deadlines(hb, {"G1": 1.0}, start.values().G1) if start else None
    deadlines = deadlines or {a: hb.times[a] + 4 for a in hb.busy()}
    return {a: deadlines.get(a, 0) for a in hb.times}


def export_start_model(
    instance: Instance,
    scenario: Scenario,
    formulation: str,
    path: str | Path,
    relaxation: str = Relaxation.AUTO,
) -> dict[str, int]:
    """Write the model minimising G1 at :func:`start_deadlines`; returns those deadlines."""
    deadlines = start_deadlines(instance, scenario, relaxation)
    built = get_builder(formulation)(
        instance, scenario, max(deadlines.values()), deadlines=deadlines
    )
    ObjectiveTerms(built).set_objective({"G1": 1.0})
    export_model(built.model, path)
    return deadlines
