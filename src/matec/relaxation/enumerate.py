"""All scenarios of an instance: CP-SAT enumeration, a direct generator, and the bounds table.

A scenario is an ordered task list per AGV (Algorithm 1, lines 3-4). With ``n`` tasks and ``m``
AGVs there are ``n! * C(n-1, m-1)`` scenarios in which every AGV has a task (720 for 5 tasks and 3
AGVs, as in the paper) and ``n! * C(n+m-1, m-1)`` when AGVs may stay idle.

Two enumerators give the same set:

* ``method="cpsat"`` — an OR-Tools CP-SAT model whose solutions are in bijection with scenarios,
  enumerated with ``enumerate_all_solutions`` and streamed out of a ``CpSolverSolutionCallback``.
  The model is the MDTSP's giant tour: one Hamiltonian circuit over the ``m`` depot nodes and the
  ``n`` task nodes in which depot ``i`` is followed by AGV ``i``'s tasks in order and then by depot
  ``i+1`` (cyclically). A label variable per task (the AGV serving it) enforces that order: an arc
  into a task copies the label of its tail, an arc into depot ``j`` requires label ``j-1``. The
  labels and successors are functions of the arcs, so every scenario is one solution, once.
* ``method="direct"`` — permutations x compositions (see :mod:`matec.relaxation.vectorised`).

:func:`scenario_table` evaluates all scenarios with numpy in bounded-memory chunks (Algorithm 1,
lines 6-11) and agrees exactly with :func:`~matec.relaxation.bounds.scenario_bound` row by row.
"""

from __future__ import annotations

import itertools
import math
import queue
import threading
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pandas as pd

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.scenario import Scenario
from matec.travel import TravelGraph

from .vectorised import (
    BlockBounds,
    PermutationBlock,
    RelaxationCosts,
    block_keys,
    decode,
    encode,
    evaluate_encoded,
)

METHODS = ("cpsat", "direct")
ENUMERATION_LIMIT = 5_000_000  # beyond this the CLI suggests --routing
DEFAULT_CHUNK = 1 << 15  # permutations per numpy block


# ----- counting and the direct generator ------------------------------------------------------
def scenario_count(n_tasks: int, n_agvs: int, allow_idle: bool = False) -> int:
    """Number of scenarios: ``n! C(n-1, m-1)``, or ``n! C(n+m-1, m-1)`` with idle AGVs."""
    if n_agvs < 1 or n_tasks < 0:
        return 0
    if allow_idle:
        return math.factorial(n_tasks) * math.comb(n_tasks + n_agvs - 1, n_agvs - 1)
    return math.factorial(n_tasks) * math.comb(n_tasks - 1, n_agvs - 1) if n_tasks else 0


def compositions(total: int, parts: int, allow_zero: bool = False) -> Iterator[tuple[int, ...]]:
    """All ordered ways to write ``total`` as ``parts`` counts (>= 1 each unless ``allow_zero``)."""
    low = 0 if allow_zero else 1
    if parts == 1:
        if total >= low:
            yield (total,)
        return
    for first in range(low, total - low * (parts - 1) + 1):
        for rest in compositions(total - first, parts - 1, allow_zero):
            yield (first, *rest)


def _idle(instance: Instance, allow_idle: bool | None) -> bool:
    return instance.parameters.allow_idle_agvs if allow_idle is None else allow_idle


def count_for(instance: Instance, allow_idle: bool | None = None) -> int:
    """Number of scenarios of an instance (idle AGVs as the instance says unless overridden)."""
    return scenario_count(len(instance.tasks), len(instance.agvs), _idle(instance, allow_idle))


def _direct(instance: Instance, allow_idle: bool) -> Iterator[Scenario]:
    agv_ids = tuple(a.id for a in instance.agvs)
    task_ids = [k.id for k in instance.tasks]
    comps = list(compositions(len(task_ids), len(agv_ids), allow_idle))
    for perm in itertools.permutations(task_ids):
        for comp in comps:
            bounds = np.cumsum((0, *comp))
            yield Scenario(agv_ids, tuple(perm[bounds[i]:bounds[i + 1]] for i in range(len(comp))))


# ----- CP-SAT ----------------------------------------------------------------------------------
def build_cpsat_model(instance: Instance, allow_idle: bool) -> tuple[Any, list[Any]]:
    """The giant-tour circuit model; returns ``(model, successor variables per node)``.

    Nodes ``0..m-1`` are the depots, ``m..m+n-1`` the tasks in instance order.
    """
    from ortools.sat.python import cp_model

    m, n = len(instance.agvs), len(instance.tasks)
    nodes = m + n
    model = cp_model.CpModel()
    label = [model.NewConstant(i) for i in range(m)]
    label += [model.NewIntVar(0, m - 1, f"agv_of_{k.id}") for k in instance.tasks]
    successor = [model.NewIntVar(0, nodes - 1, f"next_{u}") for u in range(nodes)]
    arcs = []
    for u in range(nodes):
        for v in range(nodes):
            if u == v:
                continue
            if u < m and v < m and (m == 1 or v != (u + 1) % m or not allow_idle):
                continue  # depot -> depot only as "AGV u is idle", and only if allowed
            arc = model.NewBoolVar(f"arc_{u}_{v}")
            arcs.append((u, v, arc))
            model.Add(successor[u] == v).OnlyEnforceIf(arc)
            if v >= m:
                model.Add(label[v] == label[u]).OnlyEnforceIf(arc)
            else:
                model.Add(label[u] == (v - 1) % m).OnlyEnforceIf(arc)
    model.AddCircuit(arcs)
    return model, successor


def _tour_to_scenario(instance: Instance, succ: list[int]) -> Scenario:
    m = len(instance.agvs)
    sequences = []
    for depot in range(m):
        seq, node = [], succ[depot]
        while node >= m:
            seq.append(instance.tasks[node - m].id)
            node = succ[node]
        sequences.append(tuple(seq))
    return Scenario(tuple(a.id for a in instance.agvs), tuple(sequences))


def cpsat_solve_all(instance: Instance, allow_idle: bool,
                    on_scenario: Callable[[Scenario], bool], *, workers: int = 1) -> str:
    """Run the enumeration, calling ``on_scenario`` per solution (return False to stop).

    Returns the CP-SAT status name (``OPTIMAL`` when the enumeration completed).
    """
    from ortools.sat.python import cp_model

    model, successor = build_cpsat_model(instance, allow_idle)

    class Streamer(cp_model.CpSolverSolutionCallback):
        def on_solution_callback(self) -> None:
            scenario = _tour_to_scenario(instance, [self.Value(s) for s in successor])
            if not on_scenario(scenario):
                self.StopSearch()

    solver = cp_model.CpSolver()
    solver.parameters.enumerate_all_solutions = True
    solver.parameters.num_workers = workers
    status = solver.Solve(model, Streamer())
    return solver.StatusName(status)


def _cpsat(instance: Instance, allow_idle: bool, buffer: int = 4096) -> Iterator[Scenario]:
    """Stream CP-SAT's solutions through a bounded queue filled by the solver thread."""
    items: queue.Queue[Any] = queue.Queue(maxsize=buffer)
    stop = threading.Event()
    done = object()
    failure: list[BaseException] = []

    def push(scenario: Scenario) -> bool:
        while not stop.is_set():
            try:
                items.put(scenario, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def run() -> None:
        try:
            cpsat_solve_all(instance, allow_idle, push)
        except BaseException as exc:  # re-raised in the consumer
            failure.append(exc)
        finally:
            while True:
                try:
                    items.put(done, timeout=0.1)
                    break
                except queue.Full:
                    if stop.is_set():
                        break

    thread = threading.Thread(target=run, name="matec-cpsat-enumeration", daemon=True)
    thread.start()
    try:
        while True:
            item = items.get()
            if item is done:
                break
            yield item
    finally:
        stop.set()
        thread.join()
    if failure:
        raise failure[0]


def enumerate_scenarios(instance: Instance, *, method: str = "cpsat",
                        allow_idle: bool | None = None) -> Iterator[Scenario]:
    """Every scenario of the instance, once each, streamed (``allow_idle=None``: the instance's)."""
    if method not in METHODS:
        raise MatecInputError("method", f"must be one of {list(METHODS)}, got {method!r}")
    idle = _idle(instance, allow_idle)
    if not idle and len(instance.tasks) < len(instance.agvs):
        raise MatecInputError("allow_idle", "fewer tasks than AGVs: some AGV must be idle")
    return _cpsat(instance, idle) if method == "cpsat" else _direct(instance, idle)


# ----- the bounds table ------------------------------------------------------------------------
def permutation_chunks(n: int, size: int = DEFAULT_CHUNK) -> Iterator[np.ndarray]:
    """All permutations of ``range(n)`` in lexicographic order, ``size`` rows at a time."""
    source = itertools.permutations(range(n))
    while True:
        flat = np.fromiter(itertools.chain.from_iterable(itertools.islice(source, size)),
                           dtype=np.intp)
        if not len(flat):
            return
        yield flat.reshape(-1, n)


def iter_bound_blocks(instance: Instance, *, allow_idle: bool | None = None,
                      chunk: int = DEFAULT_CHUNK, costs: RelaxationCosts | None = None,
                      ) -> Iterator[tuple[np.ndarray, tuple[int, ...], BlockBounds]]:
    """``(perms, composition, bounds)`` blocks covering every scenario once (bounded memory)."""
    costs = costs or RelaxationCosts.from_instance(instance)
    comps = list(compositions(costs.n_tasks, costs.n_agvs, _idle(instance, allow_idle)))
    for perms in permutation_chunks(costs.n_tasks, chunk):
        block = PermutationBlock(costs, perms)
        for comp in comps:
            yield perms, comp, block.bounds(comp)


def _frame(keys: list[str], bounds: BlockBounds, agv_ids: tuple[str, ...],
           per_agv: bool) -> pd.DataFrame:
    g = bounds.objectives()
    data: dict[str, Any] = {"key": keys, "G1": g[:, 0].astype(np.int64),
                            "G2": g[:, 1].astype(np.int64), "G3": g[:, 2], "G4": g[:, 3]}
    if per_agv:
        for i, agv in enumerate(agv_ids):
            data[f"time_{agv}"] = bounds.times[:, i]
            data[f"energy_{agv}"] = bounds.energies[:, i]
    return pd.DataFrame(data)


def iter_scenario_tables(instance: Instance, *, method: str = "direct",
                         allow_idle: bool | None = None, per_agv: bool = False,
                         chunk: int = DEFAULT_CHUNK) -> Iterator[pd.DataFrame]:
    """The bounds table in pieces (key, G1..G4[, time_A/energy_A per AGV]) for streaming use."""
    costs = RelaxationCosts.from_instance(instance)
    if method == "direct":
        for perms, comp, bounds in iter_bound_blocks(instance, allow_idle=allow_idle,
                                                     chunk=chunk, costs=costs):
            yield _frame(block_keys(costs, perms, comp), bounds, costs.agv_ids, per_agv)
        return
    stream = enumerate_scenarios(instance, method=method, allow_idle=allow_idle)
    while batch := list(itertools.islice(stream, chunk)):
        perms, counts = encode(costs, batch)
        yield _frame([s.key for s in batch], evaluate_encoded(costs, perms, counts),
                     costs.agv_ids, per_agv)


def scenario_table(instance: Instance, *, method: str = "direct", allow_idle: bool | None = None,
                   per_agv: bool = False, chunk: int = DEFAULT_CHUNK) -> pd.DataFrame:
    """All scenarios with their relaxation bounds: columns key, G1, G2, G3, G4 (+ per AGV).

    ``method="direct"`` evaluates permutation blocks per composition (fastest); ``"cpsat"`` streams
    the CP-SAT enumeration and evaluates it in chunks. Rows follow the enumeration order.
    """
    if method not in METHODS:
        raise MatecInputError("method", f"must be one of {list(METHODS)}, got {method!r}")
    pieces = list(iter_scenario_tables(instance, method=method, allow_idle=allow_idle,
                                       per_agv=per_agv, chunk=chunk))
    if not pieces:
        columns = ["key", *OBJECTIVE_NAMES]
        return pd.DataFrame({c: [] for c in columns})
    return pd.concat(pieces, ignore_index=True)


def evaluate_scenarios(instance: Instance, scenarios: list[Scenario], *,
                       per_agv: bool = False) -> pd.DataFrame:
    """The bounds table of given scenarios, vectorised (same columns as :func:`scenario_table`)."""
    costs = RelaxationCosts.from_instance(instance, TravelGraph(instance))
    perms, counts = encode(costs, scenarios)
    return _frame([s.key for s in scenarios], evaluate_encoded(costs, perms, counts),
                  costs.agv_ids, per_agv)


__all__ = [
    "ENUMERATION_LIMIT", "METHODS", "compositions", "count_for", "decode", "enumerate_scenarios",
    "evaluate_scenarios", "iter_bound_blocks", "iter_scenario_tables", "scenario_count",
    "scenario_table",
]
