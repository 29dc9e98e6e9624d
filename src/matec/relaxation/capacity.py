"""A tighter relaxation: the MDTSP bound plus the capacity of the workstations.

The MDTSP relaxation (:mod:`matec.relaxation.bounds`) lets every AGV use its nearest workstation
at once. On a small layout that is where most of the true cost hides: a workstation cell holds one
AGV at a time (a vertex conflict), so two AGVs that both want it within ``station_time`` seconds
cannot both have their relaxation times.

**The capacity relaxation.** Keep the MDTSP's shortest legs and dwells and its free waiting, drop
every collision rule except one: the station dwells at the same workstation do not overlap. An
AGV dwelling at a workstation from second ``s`` occupies its cell at ``s .. s + station_time``, so
the next dwell there starts at ``s + station_time + 1`` at the earliest (following is allowed).
The workstation of every task is free, as in the full problem.

**Why it is a lower bound.** Take any feasible schedule of the scenario. It picks a workstation
per task and its dwells happen in some global order of start seconds. Replay that choice and
order with every leg at its shortest distance and every dwell as early as the order allows: by
induction over the order each dwell starts no later than in the schedule, so every AGV finishes
no later (finish times are componentwise minimal). Energy, per AGV with finish ``T``:
``per_second`` costs at least ``E_L·L + E_UL·U + min(E_L, E_UL)·(T - L - U)`` for the minimal
loaded/unloaded seconds ``L``, ``U`` of the chosen stations (the extra seconds are waits, at the
cheaper rate); ``per_metre`` charges the moves only, so waiting adds nothing. Both are increasing
in ``T``, so the replay's vector is below the schedule's in G1..G4 at once. Minimising each
objective separately over all station choices and orders therefore gives a lower bound on each,
and the vector of those minima is a valid bound vector, never below the MDTSP's (its combination
with the nearest stations is one of those minimised over). It is exact arithmetic on integers
and float sums in a fixed order.

**Cost.** Per scenario ``|W|^n`` station choices times the interleavings of the AGVs' visit
orders (``n! / (c_1! ... c_m!)``), evaluated as numpy arrays: 960 per scenario of the 10x10
reference case (0.1-0.3 s for all 720). :func:`combinations_per_scenario` says how many an
instance needs so that callers can fall back to the MDTSP bound where it is too many.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from matec.instance import Instance
from matec.pareto import nondominated_mask
from matec.relaxation.vectorised import RelaxationCosts, objective_columns
from matec.travel import TravelGraph

if TYPE_CHECKING:
    import pandas as pd

#: Largest number of (station choice, order) combinations evaluated per scenario by default.
DEFAULT_MAX_COMBINATIONS = 200_000
#: Largest number of combinations evaluated for a whole table (about 50 s at the 390,000 per
#: second that scripts/bench_limits.py measures on a 2-core machine).
CAPACITY_WORK_LIMIT = 20_000_000
#: Array elements per numpy block (scenarios x combinations), to bound memory.
BLOCK_ELEMENTS = 2_000_000


@dataclass(frozen=True)
class StationCosts:
    """The distances the capacity relaxation needs beyond the MDTSP's (instance order)."""

    base: RelaxationCosts
    pod_to_station: np.ndarray  # (n, S) metres, loaded
    station_to_pod: np.ndarray  # (S, n) metres, loaded

    @classmethod
    def from_instance(cls, instance: Instance, travel: TravelGraph | None = None) -> StationCosts:
        """Read the distances once."""
        travel = travel or TravelGraph(instance)
        base = RelaxationCosts.from_instance(instance, travel)
        pods = [k.pod for k in instance.tasks]
        cells = [w.cell for w in instance.workstations]
        to_station = np.array([[travel.distance(p, w) for w in cells] for p in pods], np.int64)
        to_pod = np.array([[travel.distance(w, p) for p in pods] for w in cells], np.int64)
        return cls(
            base, to_station.reshape(len(pods), len(cells)), to_pod.reshape(len(cells), len(pods))
        )

    @property
    def n_stations(self) -> int:
        """Number of workstations."""
        return self.pod_to_station.shape[1]


def interleavings(counts: Sequence[int]) -> np.ndarray:
    """All orders of the AGVs' visits: rows of AGV indices, AGV ``i`` ``counts[i]`` times."""
    return _interleavings(tuple(int(c) for c in counts))


@cache
def _interleavings(counts: tuple[int, ...]) -> np.ndarray:
    """Cached :func:`interleavings` (depth-first, AGV order)."""
    rows: list[tuple[int, ...]] = []

    def extend(prefix: list[int], left: list[int]) -> None:
        if not any(left):
            rows.append(tuple(prefix))
            return
        for agv, remaining in enumerate(left):
            if remaining:
                left[agv] -= 1
                prefix.append(agv)
                extend(prefix, left)
                prefix.pop()
                left[agv] += 1

    extend([], list(counts))
    return np.array(rows, dtype=np.intp).reshape(len(rows), sum(counts))


def combinations_per_scenario(n_stations: int, counts: Sequence[int]) -> int:
    """Station choices times visit orders of one scenario with these tasks per AGV."""
    n = sum(counts)
    orders = math.factorial(n) // math.prod(math.factorial(c) for c in counts)
    return n_stations**n * orders


@dataclass(frozen=True)
class _Combinations:
    """The (order, station choice) combinations of one composition, one entry per step."""

    agv: np.ndarray  # (n, C) AGV of the j-th visit
    slot: np.ndarray  # (n, C) position of that visit's task in the concatenated task lists
    first: np.ndarray  # (n, C) True when it is the AGV's first task
    station: np.ndarray  # (n, C) workstation index


def _combinations(counts: tuple[int, ...], n_stations: int) -> _Combinations:
    """Every visit order of the composition times every station per task, step by step."""
    orders = _interleavings(counts)
    n = orders.shape[1]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)
    slots = np.empty_like(orders)
    seen = np.zeros((len(orders), len(counts)), dtype=np.intp)
    rows = np.arange(len(orders))
    for j in range(n):
        agv = orders[:, j]
        slots[:, j] = starts[agv] + seen[rows, agv]
        seen[rows, agv] += 1
    choices = np.array(list(itertools.product(range(n_stations), repeat=n)), dtype=np.intp)
    choices = choices.reshape(n_stations**n, n)  # station per slot
    o = np.repeat(np.arange(len(orders)), len(choices))
    w = np.tile(np.arange(len(choices)), len(orders))
    slot = slots[o].T  # (n, C)
    station = choices[w[None, :], slot]  # station of the slot visited at step j
    first = slot == starts[orders[o].T]
    return _Combinations(orders[o].T.copy(), slot.copy(), first, station)


def _block_arrays(
    costs: StationCosts, perms: np.ndarray, counts: tuple[int, ...], combos: _Combinations
) -> tuple[np.ndarray, np.ndarray]:
    """Per scenario, combination and AGV: the replay's finish time and least energy.

    Both ``(N, C, m)``; idle AGVs have 0 and 0.
    """
    base, p = costs.base, costs.base.parameters
    n_scen, (n, n_comb), m = len(perms), combos.agv.shape, len(counts)
    ready = np.zeros((n_scen, n_comb, m), dtype=np.int64)
    free = np.zeros((n_scen, n_comb, costs.n_stations), dtype=np.int64)
    loaded_m = np.zeros((n_scen, n_comb, m), dtype=np.int64)
    unloaded_m = np.zeros((n_scen, n_comb, m), dtype=np.int64)
    last_task = np.zeros((n_scen, n_comb, m), dtype=np.intp)
    occupy = p.station_time + 1
    for j in range(n):
        agv, slot, station = combos.agv[j], combos.slot[j], combos.station[j]
        task = perms[:, slot]  # (N, C)
        previous = perms[:, np.maximum(slot - 1, 0)]
        approach = np.where(
            combos.first[j][None, :],
            base.depot_to_task[agv[None, :], task],
            base.task_to_task[previous, task],
        )
        go = costs.pod_to_station[task, station[None, :]]
        back = costs.station_to_pod[station[None, :], task]
        at = np.take_along_axis(ready, agv[None, :, None], axis=2)[..., 0]
        arrive = at + approach + p.lift_time + go
        opens = np.take_along_axis(free, station[None, :, None], axis=2)[..., 0]
        start = np.maximum(arrive, opens)
        np.put_along_axis(free, station[None, :, None], (start + occupy)[..., None], axis=2)
        done = start + p.station_time + back + p.release_time
        np.put_along_axis(ready, agv[None, :, None], done[..., None], axis=2)
        for target, add in ((loaded_m, go + back), (unloaded_m, approach)):
            current = np.take_along_axis(target, agv[None, :, None], axis=2)[..., 0]
            np.put_along_axis(target, agv[None, :, None], (current + add)[..., None], axis=2)
        np.put_along_axis(last_task, agv[None, :, None], task[..., None], axis=2)
    busy = np.array(counts) > 0
    home = base.task_to_depot[np.arange(m)[None, None, :], last_task] * busy
    times = np.where(busy, ready + home, 0)
    energies = _energies(costs, times, loaded_m, unloaded_m + home, np.array(counts))
    return times, np.where(busy, energies, 0.0)


def _reduce(times: np.ndarray, energies: np.ndarray) -> np.ndarray:
    """``(N, 4)``: per scenario the least G1, G2, G3, G4 over its combinations."""
    return objective_columns(times, energies).min(axis=1)


def _energies(
    costs: StationCosts,
    times: np.ndarray,
    loaded_m: np.ndarray,
    unloaded_m: np.ndarray,
    counts: np.ndarray,
) -> np.ndarray:
    """Least energy per AGV for the given finish times (see the module docstring)."""
    p = costs.base.parameters
    if p.energy_model != "per_second":
        return p.energy_loaded * loaded_m.astype(np.float64) + p.energy_unloaded * unloaded_m
    loaded_s = loaded_m + (p.station_time + p.release_time) * counts
    unloaded_s = unloaded_m + p.lift_time * counts
    waits = times - loaded_s - unloaded_s
    return (
        p.energy_loaded * loaded_s.astype(np.float64)
        + p.energy_unloaded * unloaded_s
        + min(p.energy_loaded, p.energy_unloaded) * waits
    )


def capacity_bounds(costs: StationCosts, perms: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``(N, 4)`` G1..G4 capacity bounds of encoded scenarios (see :mod:`.vectorised`)."""
    perms = np.asarray(perms, dtype=np.intp)
    counts = np.asarray(counts, dtype=np.int64)
    out = np.empty((len(perms), 4), dtype=np.float64)
    for composition, rows in _by_composition(counts):
        combos = _combinations(composition, costs.n_stations)
        step = max(1, BLOCK_ELEMENTS // max(1, combos.agv.shape[1]))
        for lo in range(0, len(rows), step):
            chunk = rows[lo : lo + step]
            out[chunk] = _reduce(*_block_arrays(costs, perms[chunk], composition, combos))
    return out


def scenario_combinations(
    costs: StationCosts, perm: Sequence[int], counts: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Finish times and least energies ``(C, m)`` of every combination of one scenario.

    Only the combinations no other one beats in every AGV's time and energy are kept: a lower
    bound over "some combination" needs no others. This is what the MILP's horizon argument uses
    (:class:`matec.milp.horizon.HorizonBounds`).
    """
    composition = tuple(int(c) for c in counts)
    combos = _combinations(composition, costs.n_stations)
    times, energies = _block_arrays(
        costs, np.asarray(perm, dtype=np.intp)[None, :], composition, combos
    )
    rows = np.unique(np.concatenate([times[0], energies[0]], axis=1), axis=0)
    m = len(composition)
    keep = nondominated_mask(rows, keep_duplicates=False)  # rows are distinct
    return rows[keep, :m].astype(np.int64), rows[keep, m:]


def _by_composition(counts: np.ndarray) -> Iterator[tuple[tuple[int, ...], np.ndarray]]:
    """Row indices grouped by their tasks-per-AGV vector."""
    if len(counts) == 0:
        return
    unique, inverse = np.unique(counts, axis=0, return_inverse=True)
    for index, composition in enumerate(unique):
        yield tuple(int(c) for c in composition), np.flatnonzero(inverse.reshape(-1) == index)


def tighten_table(
    instance: Instance, table: pd.DataFrame, relaxation: str = "auto"
) -> pd.DataFrame:
    """The bound table (``key``, G1..G4 per scenario) with capacity bounds where asked for.

    ``relaxation``: ``"capacity"``, ``"mdtsp"`` (the table as it is) or ``"auto"`` (capacity if
    :func:`affordable`). ``table.attrs["relaxation"]`` says which one the rows hold.
    """
    from matec.relaxation.vectorised import encode
    from matec.scenario import Scenario

    used = "mdtsp"
    if relaxation == "auto" and not affordable_instance(instance):
        relaxation = "mdtsp"  # decided from the counts alone, before reading any key
    if relaxation != "mdtsp" and len(table):
        costs = StationCosts.from_instance(instance)
        perms, counts = encode(costs.base, (Scenario.from_key(instance, k) for k in table["key"]))
        if relaxation == "capacity" or affordable(costs, counts):
            tight = capacity_bounds(costs, perms, counts)
            table = table.copy()
            table["G1"] = tight[:, 0].astype(np.int64)
            table["G2"] = tight[:, 1].astype(np.int64)
            table["G3"], table["G4"] = tight[:, 2], tight[:, 3]
            used = "capacity"
    table.attrs["relaxation"] = used
    return table


def affordable(
    costs: StationCosts, counts: np.ndarray, max_combinations: int = DEFAULT_MAX_COMBINATIONS
) -> bool:
    """True when no scenario of these compositions needs more than ``max_combinations`` and all
    together need at most :data:`CAPACITY_WORK_LIMIT`."""
    per = [
        (combinations_per_scenario(costs.n_stations, c), len(rows))
        for c, rows in _by_composition(np.asarray(counts, dtype=np.int64))
    ]
    return (
        all(p <= max_combinations for p, _ in per)
        and sum(p * n for p, n in per) <= CAPACITY_WORK_LIMIT
    )


def affordable_instance(
    instance: Instance, max_combinations: int = DEFAULT_MAX_COMBINATIONS
) -> bool:
    """:func:`affordable` for all scenarios of the instance, from the counts alone."""
    from matec.relaxation.workload import enumeration_work

    work = enumeration_work(instance, capacity=True)
    return (
        work.capacity_per_scenario is not None
        and work.capacity_per_scenario <= max_combinations
        and (work.capacity_combinations or 0) <= CAPACITY_WORK_LIMIT
    )
