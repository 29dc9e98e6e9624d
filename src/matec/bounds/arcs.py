"""The routing relaxation as a graph: depots, task nodes and arc costs in time and energy.

A route of AGV ``i`` is ``start_i -> k_1 -> ... -> k_c -> end_i``. Entering task ``k`` costs
the unloaded trip to its pod plus the task's own seconds (lift, the loaded round trip to its
nearest workstation, station and release dwells); entering ``end_i`` costs the unloaded return
(zero without ``return_to_depot``). Summed along a route this is exactly the MDTSP relaxation's
time and energy of :func:`matec.relaxation.bounds.agv_bound`, so the cost of a whole scenario is
its relaxation G1 (time weights) or G3 (energy weights). See docs/bounds.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from matec.instance import Instance, Parameters
from matec.relaxation.vectorised import RelaxationCosts
from matec.travel import TravelGraph


@dataclass(frozen=True)
class ArcCosts:
    """Time and energy of every arc kind, tasks and AGVs in instance order."""

    costs: RelaxationCosts
    task_time: np.ndarray  # (n,) seconds of a task itself (dwells + loaded round trip)
    task_energy: np.ndarray  # (n,) J of a task itself (lift unloaded, the rest loaded)
    unloaded_rate: float  # J per unloaded metre (per_second: also per unloaded second)

    @classmethod
    def from_instance(cls, instance: Instance, travel: TravelGraph | None = None) -> ArcCosts:
        """Read the distances once."""
        costs = RelaxationCosts.from_instance(instance, travel)
        p = instance.parameters
        loaded = costs.loaded_metres.astype(np.int64)
        task_time = loaded + p.service_time
        return cls(costs, task_time, task_energy(p, loaded), float(p.energy_unloaded))

    @property
    def parameters(self) -> Parameters:
        """The instance's parameters."""
        return self.costs.parameters

    @property
    def n_tasks(self) -> int:
        """Number of tasks."""
        return self.costs.n_tasks

    @property
    def n_agvs(self) -> int:
        """Number of AGVs."""
        return self.costs.n_agvs

    def start_cost(self, time_weight: float, energy_weight: float) -> np.ndarray:
        """``(m, n)`` weighted cost of ``start_i -> k``."""
        return self._enter(self.costs.depot_to_task, time_weight, energy_weight)

    def inner_cost(self, time_weight: float, energy_weight: float) -> np.ndarray:
        """``(n, n)`` weighted cost of ``k -> l`` (the diagonal is meaningless)."""
        return self._enter(self.costs.task_to_task, time_weight, energy_weight)

    def end_cost(self, time_weight: float, energy_weight: float) -> np.ndarray:
        """``(n, m)`` weighted cost of ``k -> end_j`` (the unloaded return)."""
        metres = self.costs.task_to_depot.T.astype(np.float64)
        return (time_weight + energy_weight * self.unloaded_rate) * metres

    def _enter(self, metres: np.ndarray, time_weight: float, energy_weight: float) -> np.ndarray:
        move = (time_weight + energy_weight * self.unloaded_rate) * metres.astype(np.float64)
        own = time_weight * self.task_time + energy_weight * self.task_energy
        return move + own[None, :]


def task_energy(p: Parameters, loaded_metres: np.ndarray) -> np.ndarray:
    """Energy of each task itself in the relaxation (the unloaded trip to its pod excluded)."""
    loaded = loaded_metres.astype(np.float64)
    if p.energy_model == "per_second":
        return p.energy_unloaded * p.lift_time + p.energy_loaded * (
            loaded + p.station_time + p.release_time
        )
    return p.energy_loaded * loaded
