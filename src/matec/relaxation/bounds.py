"""Lower-bound costs of a scenario from the collision-free MDTSP relaxation.

Per AGV: shortest-path distances for every leg (see :mod:`matec.travel`), the nearest workstation
of each pod, the three dwell times and the return to the depot; no conflicts, no waiting. Every
feasible schedule of the same scenario travels each leg at least this far and dwells at least this
long, and every second/metre costs at least the relaxation's rate for its load status, so each
AGV's time and energy — hence G1..G4 — are bounded below (PROBLEM.md).

Why, per energy model (T = time, L = loaded seconds, U = T - L unloaded seconds of a real route;
starred values are the relaxation's):

* time: every leg is at least its shortest distance, the dwells are fixed, waiting only adds, so
  T >= T*. With ``return_to_depot`` false the route ends at the last release in both.
* ``per_second``: energy = E_L * L + E_UL * U. Between its lift and its release an AGV carries
  the pod to a workstation and back (>= the round trip to the *nearest* one) and dwells at the
  station and for the release, so L >= L*; the unloaded legs (depot -> pod, pod -> pod, pod ->
  depot) last at least their shortest distances and the lift dwells are unloaded, so U >= U*.
  Waiting only adds seconds to one of the two. Hence energy >= E_L L* + E_UL U*.
* ``per_metre``: only moves cost; loaded metres >= the nearest round trips, unloaded metres >= the
  shortest depot/pod/pod/depot distances, so energy >= E_L loaded* + E_UL unloaded*.

Consequence under ``per_second``: L* is the same for every scenario, so G3* = E_UL G1* +
(E_L - E_UL) * sum_k L*_k — G1 and G3 move together in the relaxation.
"""

from __future__ import annotations

from dataclasses import dataclass

from matec.instance import Instance
from matec.objectives import Objectives
from matec.scenario import Scenario
from matec.travel import TravelGraph


@dataclass(frozen=True)
class AGVBound:
    """The relaxation's cost of one AGV's task sequence."""

    agv: str
    time: int
    energy: float
    loaded_metres: int
    unloaded_metres: int
    loaded_seconds: int
    unloaded_seconds: int


@dataclass(frozen=True)
class ScenarioBound:
    """Per-AGV bounds and G1..G4 of a scenario."""

    scenario: Scenario
    agvs: tuple[AGVBound, ...]

    @property
    def objectives(self) -> Objectives:
        """G1..G4 of the relaxation: a lower bound of the full problem's."""
        return Objectives.from_agvs([a.time for a in self.agvs], [a.energy for a in self.agvs])


def agv_bound(travel: TravelGraph, agv_id: str, tasks: tuple[str, ...]) -> AGVBound:
    """Collision-free time and energy of one AGV serving ``tasks`` in order."""
    p = travel.instance.parameters
    loaded_m = unloaded_m = 0
    loaded_s = unloaded_s = 0
    for leg in travel.legs(agv_id, tasks):
        metres = travel.distance(leg.origin, leg.destination)
        if leg.loaded:
            loaded_m += metres
        else:
            unloaded_m += metres
    unloaded_s = unloaded_m + p.lift_time * len(tasks)
    loaded_s = loaded_m + (p.station_time + p.release_time) * len(tasks)
    if p.energy_model == "per_second":
        energy = p.energy_loaded * loaded_s + p.energy_unloaded * unloaded_s
    else:
        energy = p.energy_loaded * loaded_m + p.energy_unloaded * unloaded_m
    return AGVBound(
        agv_id, loaded_s + unloaded_s, energy, loaded_m, unloaded_m, loaded_s, unloaded_s
    )


def scenario_bound(
    instance: Instance, scenario: Scenario, travel: TravelGraph | None = None
) -> ScenarioBound:
    """The relaxation's bound of a whole scenario."""
    travel = travel or TravelGraph(instance)
    return ScenarioBound(scenario, tuple(agv_bound(travel, a, seq) for a, seq in scenario.items()))
