"""Vectorised relaxation bounds: many scenarios at once with numpy.

A scenario is encoded as a *permutation* of the task indices plus a *composition* (tasks per AGV,
in instance AGV order): AGV ``i`` serves ``perm[s_i : s_i + c_i]`` with ``s_i = c_0 + .. +
c_{i-1}``. Every scenario has exactly one such encoding, so "all permutations x all compositions"
is "all scenarios" without duplicates.

The costs come from one distance matrix (:meth:`TravelGraph.matrix` over
:meth:`TravelGraph.key_cells`): depot -> pod and pod -> depot (unloaded), pod -> pod (unloaded),
and per task a fixed loaded round trip to its nearest workstation plus the three dwells. The
arithmetic is the same as :func:`matec.relaxation.bounds.agv_bound` (integers for metres and
seconds, the same order of float operations for energy), so the results agree exactly.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from matec.instance import Instance, Parameters
from matec.scenario import Scenario
from matec.travel import TravelGraph


@dataclass(frozen=True)
class RelaxationCosts:
    """The relaxation's data of one instance as arrays (tasks and AGVs in instance order)."""

    agv_ids: tuple[str, ...]
    task_ids: tuple[str, ...]
    depot_to_task: np.ndarray  # (m, n) metres, unloaded
    task_to_depot: np.ndarray  # (m, n) metres, unloaded; zeros without return_to_depot
    task_to_task: np.ndarray  # (n, n) metres, unloaded
    loaded_metres: np.ndarray  # (n,) pod -> nearest workstation -> pod
    nearest_station: tuple[str, ...]  # workstation id per task
    parameters: Parameters

    @classmethod
    def from_instance(
        cls, instance: Instance, travel: TravelGraph | None = None
    ) -> RelaxationCosts:
        """Read all distances once from the travel graph."""
        travel = travel or TravelGraph(instance)
        m, n = len(instance.agvs), len(instance.tasks)
        matrix = travel.matrix(travel.key_cells())
        depots, pods, stations = slice(0, m), slice(m, m + n), slice(m + n, None)
        to_station = matrix[pods, stations]
        nearest = np.argmin(to_station, axis=1)  # first minimum = instance order, as travel.py
        rows = np.arange(n)
        loaded = to_station[rows, nearest] + matrix[stations, pods][nearest, rows]
        back = matrix[pods, depots].T.copy()
        if not instance.parameters.return_to_depot:
            back[:] = 0
        return cls(
            agv_ids=tuple(a.id for a in instance.agvs),
            task_ids=tuple(k.id for k in instance.tasks),
            depot_to_task=matrix[depots, pods].copy(),
            task_to_depot=back,
            task_to_task=matrix[pods, pods].copy(),
            loaded_metres=loaded.astype(np.int64),
            nearest_station=tuple(instance.workstations[int(w)].id for w in nearest),
            parameters=instance.parameters,
        )

    def subset(self, agvs: Sequence[int], tasks: Sequence[int]) -> RelaxationCosts:
        """The costs of some AGVs and tasks only (indices, in the order given)."""
        a, k = np.asarray(agvs, dtype=int), np.asarray(tasks, dtype=int)
        return RelaxationCosts(
            agv_ids=tuple(self.agv_ids[i] for i in a),
            task_ids=tuple(self.task_ids[j] for j in k),
            depot_to_task=self.depot_to_task[np.ix_(a, k)],
            task_to_depot=self.task_to_depot[np.ix_(a, k)],
            task_to_task=self.task_to_task[np.ix_(k, k)],
            loaded_metres=self.loaded_metres[k],
            nearest_station=tuple(self.nearest_station[j] for j in k),
            parameters=self.parameters,
        )

    @property
    def n_tasks(self) -> int:
        """Number of tasks."""
        return len(self.task_ids)

    @property
    def n_agvs(self) -> int:
        """Number of AGVs."""
        return len(self.agv_ids)

    def loaded_seconds_total(self) -> int:
        """Loaded seconds of all tasks together: the same for every scenario."""
        p = self.parameters
        return int(self.loaded_metres.sum()) + (p.station_time + p.release_time) * self.n_tasks


@dataclass(frozen=True)
class BlockBounds:
    """Per-AGV relaxation times and energies of a block of scenarios (one row per scenario)."""

    times: np.ndarray  # (N, m) int64 seconds
    energies: np.ndarray  # (N, m) float64 J

    def objectives(self) -> np.ndarray:
        """``(N, 4)`` float array of G1..G4 (sums in AGV order, as ``Objectives.from_agvs``)."""
        return objective_columns(self.times, self.energies)


def objective_columns(times: np.ndarray, energies: np.ndarray) -> np.ndarray:
    """``(..., 4)`` float array of G1..G4 from per-AGV times and energies on the last axis.

    Energies are summed left to right, exactly like Python's ``sum()`` in
    ``Objectives.from_agvs``, so that equal schedules give bit-identical values.
    """
    total = np.zeros(energies.shape[:-1])
    for i in range(energies.shape[-1]):
        total = total + energies[..., i]
    return np.stack(
        [
            times.sum(axis=-1),
            times.max(axis=-1, initial=0),
            total,
            energies.max(axis=-1, initial=0),
        ],
        axis=-1,
    ).astype(np.float64)


def _energy(
    p: Parameters, loaded_m: np.ndarray, unloaded_m: np.ndarray, count: np.ndarray | int
) -> tuple[np.ndarray, np.ndarray]:
    """Time and energy of AGVs from their loaded/unloaded metres and task counts."""
    unloaded_s = unloaded_m + p.lift_time * count
    loaded_s = loaded_m + (p.station_time + p.release_time) * count
    if p.energy_model == "per_second":
        energy = p.energy_loaded * loaded_s.astype(np.float64) + p.energy_unloaded * unloaded_s
    else:
        energy = p.energy_loaded * loaded_m.astype(np.float64) + p.energy_unloaded * unloaded_m
    return loaded_s + unloaded_s, energy


class PermutationBlock:
    """Permutation-dependent partial sums, reused for every composition of the same permutations."""

    def __init__(self, costs: RelaxationCosts, perms: np.ndarray) -> None:
        self.costs = costs
        self.perms = np.asarray(perms, dtype=np.intp)
        rows, n = self.perms.shape
        self.arc_cum = np.zeros((rows, n), dtype=np.int64)  # arc_cum[:, j] = arcs before position j
        if n > 1:
            arcs = costs.task_to_task[self.perms[:, :-1], self.perms[:, 1:]]
            np.cumsum(arcs, axis=1, out=self.arc_cum[:, 1:])
        self.load_cum = np.zeros((rows, n + 1), dtype=np.int64)
        np.cumsum(costs.loaded_metres[self.perms], axis=1, out=self.load_cum[:, 1:])

    def bounds(self, composition: Sequence[int]) -> BlockBounds:
        """Bounds of every permutation of the block under one composition (column slicing only)."""
        costs, p = self.costs, self.costs.parameters
        rows = len(self.perms)
        times = np.zeros((rows, costs.n_agvs), dtype=np.int64)
        energies = np.zeros((rows, costs.n_agvs), dtype=np.float64)
        start = 0
        for i, count in enumerate(composition):
            if count == 0:
                continue
            end = start + count
            first, last = self.perms[:, start], self.perms[:, end - 1]
            inner = self.arc_cum[:, end - 1] - self.arc_cum[:, start]
            unloaded = costs.depot_to_task[i, first] + inner + costs.task_to_depot[i, last]
            loaded = self.load_cum[:, end] - self.load_cum[:, start]
            times[:, i], energies[:, i] = _energy(p, loaded, unloaded, count)
            start = end
        return BlockBounds(times, energies)


def evaluate_encoded(costs: RelaxationCosts, perms: np.ndarray, counts: np.ndarray) -> BlockBounds:
    """Bounds of arbitrary encoded scenarios: ``perms`` (N, n), ``counts`` (N, m), one row each."""
    block = PermutationBlock(costs, perms)
    counts = np.asarray(counts, dtype=np.int64)
    rows = np.arange(len(block.perms))
    n = costs.n_tasks
    ends = np.cumsum(counts, axis=1)
    starts = ends - counts
    times = np.zeros(counts.shape, dtype=np.int64)
    energies = np.zeros(counts.shape, dtype=np.float64)
    for i in range(costs.n_agvs):
        count, start, end = counts[:, i], starts[:, i], ends[:, i]
        busy = count > 0
        s = np.minimum(start, n - 1)
        e = np.maximum(end - 1, 0)
        first, last = block.perms[rows, s], block.perms[rows, e]
        unloaded = (
            costs.depot_to_task[i, first]
            + block.arc_cum[rows, e]
            - block.arc_cum[rows, s]
            + costs.task_to_depot[i, last]
        )
        unloaded = np.where(busy, unloaded, 0)
        loaded = block.load_cum[rows, end] - block.load_cum[rows, start]
        times[:, i], energies[:, i] = _energy(costs.parameters, loaded, unloaded, count)
    return BlockBounds(times, energies)


def encode(costs: RelaxationCosts, scenarios: Iterable[Scenario]) -> tuple[np.ndarray, np.ndarray]:
    """``(perms, counts)`` of scenarios (their task lists concatenated in AGV order)."""
    index = {t: i for i, t in enumerate(costs.task_ids)}
    perms: list[list[int]] = []
    counts: list[list[int]] = []
    for scenario in scenarios:
        perms.append([index[t] for seq in scenario.sequences for t in seq])
        counts.append([len(seq) for seq in scenario.sequences])
    shape = (len(perms), costs.n_tasks)
    return (
        np.array(perms, dtype=np.intp).reshape(shape),
        np.array(counts, dtype=np.int64).reshape(len(counts), costs.n_agvs),
    )


def decode(costs: RelaxationCosts, perm: Sequence[int], composition: Sequence[int]) -> Scenario:
    """The scenario of one permutation and composition."""
    sequences, start = [], 0
    for count in composition:
        sequences.append(tuple(costs.task_ids[int(k)] for k in perm[start : start + count]))
        start += count
    return Scenario(costs.agv_ids, tuple(sequences))


def block_keys(costs: RelaxationCosts, perms: np.ndarray, composition: Sequence[int]) -> list[str]:
    """Scenario keys (``A1:K2,K5|A2:K1|...``) of all permutations under one composition."""
    if len({len(t) for t in costs.task_ids}) == 1:
        return _fixed_width_keys(costs, perms, composition)
    from numpy.dtypes import StringDType

    tokens = np.array(costs.task_ids, dtype=StringDType())
    keys: np.ndarray = np.full(len(perms), "", dtype=StringDType())
    for piece, column in _key_layout(costs, composition):
        keys = np.strings.add(keys, piece)
        if column is not None:
            keys = np.strings.add(keys, tokens[perms[:, column]])
    return keys.tolist()


def _key_layout(costs: RelaxationCosts, composition: Sequence[int]) -> list[tuple[str, int | None]]:
    """The key as (fixed text, permutation column or None) pieces, e.g. ``("A1:", 0), (",", 1)``."""
    pieces: list[tuple[str, int | None]] = []
    start = 0
    for i, count in enumerate(composition):
        head = ("|" if i else "") + f"{costs.agv_ids[i]}:"
        if count == 0:
            pieces.append((head + "-", None))
        for j in range(start, start + count):
            pieces.append((head if j == start else ",", j))
        start += count
    return pieces


def _fixed_width_keys(
    costs: RelaxationCosts, perms: np.ndarray, composition: Sequence[int]
) -> list[str]:
    """Keys when every task id has the same length: UCS-4 code points assembled column-wise."""
    width = len(costs.task_ids[0])
    codes = np.array([[ord(c) for c in t] for t in costs.task_ids], dtype=np.uint32)
    layout = _key_layout(costs, composition)
    length = sum(len(text) + (width if column is not None else 0) for text, column in layout)
    out = np.empty((len(perms), length), dtype=np.uint32)
    at = 0
    for text, column in layout:
        out[:, at : at + len(text)] = [ord(c) for c in text]
        at += len(text)
        if column is not None:
            out[:, at : at + width] = codes[perms[:, column]]
            at += width
    return out.view(f"<U{length}").ravel().tolist()
