"""All scenarios of an instance: CP-SAT enumeration, a direct generator, and the bounds table.

A scenario is an ordered task list per AGV (Algorithm 1, lines 3-4). With ``n`` tasks and ``m``
AGVs there are ``n! * C(n-1, m-1)`` scenarios in which every AGV has a task (720 for 5 tasks and 3
AGVs, as in the paper) and ``n! * C(n+m-1, m-1)`` when AGVs may stay idle.

Two enumerators give the same set:

* ``method="cpsat"`` — an OR-Tools CP-SAT model whose solutions are in bijection with scenarios,
  enumerated with ``enumerate_all_solutions`` and streamed out of a ``CpSolverSolutionCallback``
  (the solver runs in a thread and hands batches through a bounded queue). Two models:

  - ``"position"`` (default): ``order[0..n-1]`` AllDifferent (the task lists concatenated in AGV
    order) and ``count[i]`` tasks per AGV (>= 1, or >= 0 with idle AGVs, summing to ``n``). A
    scenario determines both uniquely, and each solution decodes to a different scenario.
  - ``"circuit"``: the MDTSP's giant tour, one Hamiltonian circuit over the ``m`` depot nodes and
    the ``n`` task nodes in which depot ``i`` is followed by AGV ``i``'s tasks in order and then
    by depot ``i+1`` (cyclically); a depot -> next depot arc means "AGV idle" and exists only
    when allowed. A label per task (the AGV serving it) fixes the depot order: an arc into a task
    copies the label of its tail, an arc into depot ``j`` requires label ``j-1``. Labels and
    successors are functions of the arcs, so every scenario is one solution, once. It is about
    twice as slow to enumerate as the position model (scripts/bench_relaxation.py).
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
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from matec.errors import MatecError, MatecInputError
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
from .workload import ENUMERATION_LIMIT

METHODS = ("cpsat", "direct")
CPSAT_MODELS = ("position", "circuit")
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
    cuts = [
        tuple(itertools.pairwise(itertools.accumulate(comp, initial=0)))
        for comp in compositions(len(task_ids), len(agv_ids), allow_idle)
    ]
    for perm in itertools.permutations(task_ids):
        for pieces in cuts:
            yield Scenario(agv_ids, tuple(perm[a:b] for a, b in pieces))


# ----- CP-SAT ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class CpsatModel:
    """A CP-SAT model whose solutions are the scenarios, the variables to read, and the decoder."""

    model: Any
    variables: list[Any]
    decode: Callable[[list[int]], Scenario]


def build_position_model(instance: Instance, allow_idle: bool) -> CpsatModel:
    """``order[j]`` = task at position ``j`` of the concatenated lists (AllDifferent) and
    ``count[i]`` = tasks of AGV ``i`` (>= 1 unless idle AGVs are allowed, sum ``n``)."""
    from ortools.sat.python import cp_model

    n = len(instance.tasks)
    model = cp_model.CpModel()
    order = [model.new_int_var(0, n - 1, f"task_at_{j}") for j in range(n)]
    model.add_all_different(order)
    least = 0 if allow_idle else 1
    counts = [model.new_int_var(least, n, f"tasks_of_{a.id}") for a in instance.agvs]
    model.add(sum(counts) == n)
    agv_ids = tuple(a.id for a in instance.agvs)
    task_ids = [k.id for k in instance.tasks]

    def decode(values: list[int]) -> Scenario:
        sequences, start = [], 0
        for count in values[n:]:
            sequences.append(tuple(task_ids[k] for k in values[start : start + count]))
            start += count
        return Scenario(agv_ids, tuple(sequences))

    return CpsatModel(model, order + counts, decode)


def build_circuit_model(instance: Instance, allow_idle: bool) -> CpsatModel:
    """The MDTSP giant tour: one circuit over depots ``0..m-1`` and tasks ``m..m+n-1``."""
    from ortools.sat.python import cp_model

    m, n = len(instance.agvs), len(instance.tasks)
    nodes = m + n
    model = cp_model.CpModel()
    label = [model.new_constant(i) for i in range(m)]
    label += [model.new_int_var(0, m - 1, f"agv_of_{k.id}") for k in instance.tasks]
    successor = [model.new_int_var(0, nodes - 1, f"next_{u}") for u in range(nodes)]
    arcs = []
    for u in range(nodes):
        for v in range(nodes):
            if u == v:
                continue
            if u < m and v < m and (m == 1 or v != (u + 1) % m or not allow_idle):
                continue  # depot -> depot only as "AGV u is idle", and only if allowed
            arc = model.new_bool_var(f"arc_{u}_{v}")
            arcs.append((u, v, arc))
            model.add(successor[u] == v).only_enforce_if(arc)
            if v >= m:
                model.add(label[v] == label[u]).only_enforce_if(arc)
            else:
                model.add(label[u] == (v - 1) % m).only_enforce_if(arc)
    model.add_circuit(arcs)
    agv_ids = tuple(a.id for a in instance.agvs)

    def decode(succ: list[int]) -> Scenario:
        sequences = []
        for depot in range(m):
            seq, node = [], succ[depot]
            while node >= m:
                seq.append(instance.tasks[node - m].id)
                node = succ[node]
            sequences.append(tuple(seq))
        return Scenario(agv_ids, tuple(sequences))

    return CpsatModel(model, successor, decode)


def build_cpsat_model(instance: Instance, allow_idle: bool, kind: str = "position") -> CpsatModel:
    """One of :data:`CPSAT_MODELS`."""
    if kind not in CPSAT_MODELS:
        raise MatecInputError("cpsat_model", f"must be one of {list(CPSAT_MODELS)}, got {kind!r}")
    build = build_position_model if kind == "position" else build_circuit_model
    return build(instance, allow_idle)


def cpsat_solve_all(built: CpsatModel, on_values: Callable[[list[int]], bool]) -> str:
    """Enumerate every solution, calling ``on_values`` with the variables' values (False: stop).

    Linearisation, probing and symmetry detection are switched off: they cost time per solution
    and never change the solution set. Returns the status name (``OPTIMAL`` = all enumerated).
    """
    from ortools.sat.python import cp_model

    variables = built.variables

    class Streamer(cp_model.CpSolverSolutionCallback):
        def on_solution_callback(self) -> None:
            if not on_values([self.Value(v) for v in variables]):
                self.StopSearch()

    solver = cp_model.CpSolver()
    solver.parameters.enumerate_all_solutions = True
    solver.parameters.num_workers = 1
    solver.parameters.linearization_level = 0
    solver.parameters.cp_model_probing_level = 0
    solver.parameters.symmetry_level = 0
    status = solver.Solve(built.model, Streamer())
    return solver.StatusName(status)


def _cpsat(
    instance: Instance, allow_idle: bool, kind: str, batch: int = 2048, buffered_batches: int = 4
) -> Iterator[Scenario]:
    """Stream CP-SAT's solutions: the solver thread fills a bounded queue with batches of values."""
    built = build_cpsat_model(instance, allow_idle, kind)
    batches: queue.Queue[Any] = queue.Queue(maxsize=buffered_batches)
    stop = threading.Event()
    done = object()
    failure: list[BaseException] = []
    pending: list[list[int]] = []

    def put(item: Any) -> bool:
        while not stop.is_set():
            try:
                batches.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def collect(values: list[int]) -> bool:
        pending.append(values)
        if len(pending) < batch:
            return True
        full = pending.copy()
        pending.clear()
        return put(full)

    def run() -> None:
        try:
            status = cpsat_solve_all(built, collect)
            if status != "OPTIMAL" and not stop.is_set():  # a partial table would pass as all
                raise MatecError(
                    f"CP-SAT ended the scenario enumeration early (status {status}): the "
                    "table of scenarios would be incomplete"
                )
            if pending:
                put(pending.copy())
        except BaseException as exc:  # handed to the consumer
            failure.append(exc)
        finally:
            put(done)

    thread = threading.Thread(target=run, name="matec-cpsat-enumeration", daemon=True)
    thread.start()
    try:
        while (item := batches.get()) is not done:
            for values in item:
                yield built.decode(values)
    finally:
        stop.set()
        thread.join()
    if failure:
        raise failure[0]


def enumerate_scenarios(
    instance: Instance,
    *,
    method: str = "cpsat",
    allow_idle: bool | None = None,
    cpsat_model: str = "position",
) -> Iterator[Scenario]:
    """Every scenario of the instance, once each, streamed (``allow_idle=None``: the instance's).

    ``cpsat_model`` picks the CP-SAT formulation (``"position"`` or the MDTSP ``"circuit"``).
    """
    if method not in METHODS:
        raise MatecInputError("method", f"must be one of {list(METHODS)}, got {method!r}")
    if cpsat_model not in CPSAT_MODELS:
        raise MatecInputError(
            "cpsat_model", f"must be one of {list(CPSAT_MODELS)}, got {cpsat_model!r}"
        )
    idle = _idle(instance, allow_idle)
    if not idle and len(instance.tasks) < len(instance.agvs):
        raise MatecInputError("allow_idle", "fewer tasks than AGVs: some AGV must be idle")
    return _cpsat(instance, idle, cpsat_model) if method == "cpsat" else _direct(instance, idle)


# ----- the bounds table ------------------------------------------------------------------------
def permutation_chunks(n: int, size: int = DEFAULT_CHUNK) -> Iterator[np.ndarray]:
    """All permutations of ``range(n)`` in lexicographic order, ``size`` rows at a time."""
    source = itertools.permutations(range(n))
    while True:
        flat = np.fromiter(
            itertools.chain.from_iterable(itertools.islice(source, size)), dtype=np.intp
        )
        if not len(flat):
            return
        yield flat.reshape(-1, n)


def iter_bound_blocks(
    instance: Instance,
    *,
    allow_idle: bool | None = None,
    chunk: int = DEFAULT_CHUNK,
    costs: RelaxationCosts | None = None,
) -> Iterator[tuple[np.ndarray, tuple[int, ...], BlockBounds]]:
    """``(perms, composition, bounds)`` blocks covering every scenario once (bounded memory)."""
    costs = costs or RelaxationCosts.from_instance(instance)
    comps = list(compositions(costs.n_tasks, costs.n_agvs, _idle(instance, allow_idle)))
    for perms in permutation_chunks(costs.n_tasks, chunk):
        block = PermutationBlock(costs, perms)
        for comp in comps:
            yield perms, comp, block.bounds(comp)


def _frame(
    keys: list[str], bounds: BlockBounds, agv_ids: tuple[str, ...], per_agv: bool
) -> pd.DataFrame:
    g = bounds.objectives()
    data: dict[str, Any] = {
        "key": keys,
        "G1": g[:, 0].astype(np.int64),
        "G2": g[:, 1].astype(np.int64),
        "G3": g[:, 2],
        "G4": g[:, 3],
    }
    if per_agv:
        for i, agv in enumerate(agv_ids):
            data[f"time_{agv}"] = bounds.times[:, i]
            data[f"energy_{agv}"] = bounds.energies[:, i]
    return pd.DataFrame(data)


def iter_scenario_tables(
    instance: Instance,
    *,
    method: str = "direct",
    allow_idle: bool | None = None,
    per_agv: bool = False,
    chunk: int = DEFAULT_CHUNK,
    cpsat_model: str = "position",
) -> Iterator[pd.DataFrame]:
    """The bounds table in pieces (key, G1..G4[, time_A/energy_A per AGV]) for streaming use."""
    costs = RelaxationCosts.from_instance(instance)
    if method == "direct":
        for perms, comp, bounds in iter_bound_blocks(
            instance, allow_idle=allow_idle, chunk=chunk, costs=costs
        ):
            yield _frame(block_keys(costs, perms, comp), bounds, costs.agv_ids, per_agv)
        return
    stream = enumerate_scenarios(
        instance, method=method, allow_idle=allow_idle, cpsat_model=cpsat_model
    )
    while batch := list(itertools.islice(stream, chunk)):
        perms, counts = encode(costs, batch)
        yield _frame(
            [s.key for s in batch], evaluate_encoded(costs, perms, counts), costs.agv_ids, per_agv
        )


def scenario_table(
    instance: Instance,
    *,
    method: str = "direct",
    allow_idle: bool | None = None,
    per_agv: bool = False,
    chunk: int = DEFAULT_CHUNK,
    cpsat_model: str = "position",
) -> pd.DataFrame:
    """All scenarios with their relaxation bounds: columns key, G1, G2, G3, G4 (+ per AGV).

    ``method="direct"`` evaluates permutation blocks per composition (fastest); ``"cpsat"`` streams
    the CP-SAT enumeration and evaluates it in chunks. Rows follow the enumeration order.
    """
    if method not in METHODS:
        raise MatecInputError("method", f"must be one of {list(METHODS)}, got {method!r}")
    pieces = list(
        iter_scenario_tables(
            instance,
            method=method,
            allow_idle=allow_idle,
            per_agv=per_agv,
            chunk=chunk,
            cpsat_model=cpsat_model,
        )
    )
    if not pieces:
        columns = ["key", *OBJECTIVE_NAMES]
        return pd.DataFrame({c: [] for c in columns})
    return pd.concat(pieces, ignore_index=True)


def evaluate_scenarios(
    instance: Instance, scenarios: list[Scenario], *, per_agv: bool = False
) -> pd.DataFrame:
    """The bounds table of given scenarios, vectorised (same columns as :func:`scenario_table`)."""
    costs = RelaxationCosts.from_instance(instance, TravelGraph(instance))
    perms, counts = encode(costs, scenarios)
    return _frame(
        [s.key for s in scenarios], evaluate_encoded(costs, perms, counts), costs.agv_ids, per_agv
    )


__all__ = [
    "CPSAT_MODELS",
    "ENUMERATION_LIMIT",
    "METHODS",
    "build_cpsat_model",
    "compositions",
    "count_for",
    "decode",
    "enumerate_scenarios",
    "evaluate_scenarios",
    "iter_bound_blocks",
    "iter_scenario_tables",
    "scenario_count",
    "scenario_table",
]
