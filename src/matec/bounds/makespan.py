"""Lower bounds on the largest AGV's time (G2) and energy (G4) over all scenarios and schedules.

Three arguments (proofs in docs/bounds.md):

* **average**: the largest of ``m`` numbers is at least their mean, so ``G2 >= G1 / m`` and
  ``G4 >= G3 / m`` for every schedule (idle AGVs count with 0); with a bound on G1 (G3) this is
  a bound on G2 (G4).
* **single task**: the AGV that serves task ``k`` starts at its depot, reaches and serves ``k``
  and (with ``return_to_depot``) comes back; its relaxation cost is at least the cheapest such
  chain through ``k``, computed by shortest paths over the legs (any tasks in between, each with
  its own cost). The largest AGV is at least the dearest task's cheapest chain.
* **workstation capacity**: a workstation cell holds one AGV at a time, so the station dwells
  at one workstation start at least ``station_time + 1`` seconds apart. The first cannot start
  before the earliest arrival there, and after the last one its AGV still has to carry the pod
  back, release it and return. Spreading the tasks over the workstations as well as possible
  gives the bound (bisection over the finish time).

Under ``per_second`` every second costs at least ``min(E_L, E_UL)``, so a time bound ``T`` on an
AGV is also the energy bound ``min(E_L, E_UL) * T`` (waiting included).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from matec.bounds.arcs import ArcCosts


@dataclass(frozen=True)
class ChainCosts:
    """Cheapest relaxation costs of route pieces, one weighting of time and energy."""

    to_finish: np.ndarray  # (m, n) start_i -> ... -> task k served (k's own cost included)
    from_finish: np.ndarray  # (n, m) task k served -> ... -> end_j
    to_arrival: np.ndarray  # (m, n) start_i -> ... -> arrival at pod k (k not yet served)


def _closure_from(start: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Least ``start[i, a] + step[a, b] + ... + step[., k]`` over chains (Bellman-Ford)."""
    best = start.copy()
    for _ in range(step.shape[0]):
        better = np.minimum(best, (best[:, :, None] + step[None, :, :]).min(axis=1))
        if np.array_equal(better, best):
            break
        best = better
    return best


def chain_costs(arcs: ArcCosts, time_weight: float, energy_weight: float) -> ChainCosts:
    """Shortest route pieces over the relaxation's legs (module docstring, "single task")."""
    start = arcs.start_cost(time_weight, energy_weight)
    inner = arcs.inner_cost(time_weight, energy_weight).copy()
    np.fill_diagonal(inner, np.inf)
    end = arcs.end_cost(time_weight, energy_weight)
    to_finish = _closure_from(start, inner)
    from_finish = _closure_from(end.T, inner.T).T  # reversed chains
    own = time_weight * arcs.task_time + energy_weight * arcs.task_energy
    moves = inner - own[None, :]  # the trip k -> l without l's own cost
    np.fill_diagonal(moves, np.inf)
    to_arrival = np.minimum(
        start - own[None, :], (to_finish[:, :, None] + moves[None, :, :]).min(axis=1)
    )
    return ChainCosts(to_finish, from_finish, to_arrival)


def single_task_bound(arcs: ArcCosts, time_weight: float, energy_weight: float) -> float:
    """``max over tasks k of min over AGVs i`` of the cheapest route of ``i`` through ``k``."""
    chains = chain_costs(arcs, time_weight, energy_weight)
    through = chains.to_finish + chains.from_finish.T  # (m, n)
    return float(through.min(axis=0).max())


@dataclass(frozen=True)
class StationWindows:
    """Per workstation: the earliest dwell start and the least time after a dwell starts."""

    earliest_start: np.ndarray  # (S,) seconds
    least_after: np.ndarray  # (S,) seconds from a dwell's start to its AGV's finish
    spacing: int  # seconds between the starts of two dwells at one workstation


def station_windows(
    arcs: ArcCosts, pod_to_station: np.ndarray, station_to_pod: np.ndarray
) -> StationWindows:
    """Earliest dwell starts and least tails per workstation (any task may use any station)."""
    p = arcs.parameters
    chains = chain_costs(arcs, 1.0, 0.0)
    arrival = chains.to_arrival.min(axis=0)  # (n,) earliest arrival at each pod
    served = chains.from_finish.min(axis=1)  # (n,) least time from a release to the finish
    # from_finish[k] counts nothing of k itself: pod k -> ... -> a depot after k's release
    earliest = (arrival[:, None] + p.lift_time + pod_to_station).min(axis=0)
    after = (p.station_time + station_to_pod.T + p.release_time + served[:, None]).min(axis=0)
    return StationWindows(earliest.astype(np.int64), after.astype(np.int64), p.station_time + 1)


def capacity_bound(windows: StationWindows, n_tasks: int) -> int:
    """Least finish ``T`` at which the workstations can hold ``n_tasks`` dwells (bisection)."""

    def holds(finish: int) -> int:
        room = finish - windows.earliest_start - windows.least_after
        return int(np.where(room >= 0, room // windows.spacing + 1, 0).sum())

    low = int((windows.earliest_start + windows.least_after).min())
    high = low + windows.spacing * n_tasks
    while low < high:
        mid = (low + high) // 2
        if holds(mid) >= n_tasks:
            high = mid
        else:
            low = mid + 1
    return low


def average_bound(total_bound: float, n_agvs: int, integral: bool) -> float:
    """``total / m`` (rounded up when the objective is a whole number)."""
    value = total_bound / n_agvs
    return float(math.ceil(value - 1e-9)) if integral else value
