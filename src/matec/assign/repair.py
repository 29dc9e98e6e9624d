"""Relaxation-guided repairs: re-optimise one or two AGVs' tasks by routing, keep the rest.

A repair picks one or two AGVs from the running times the evaluator reported (the planner's, with
waits), gives the union of their tasks to OR-Tools routing (:func:`~matec.relaxation.routing.
solve_routes`) on the collision-free relaxation of just those AGVs, starting from their current
routes, and writes the routes it returns back in place. Every other AGV keeps its tasks and order.
The result is a new solution for the evaluator to judge like any neighbour; a repair that changes
nothing returns ``None``, like an operator that does not apply.

Each repair has the operators' signature ``repair(sequences, context, rng) -> sequences | None``
(:mod:`matec.assign.operators`); the relaxation's costs are bound when it is built:

``repair_balance``
    the slowest and the fastest AGV; minimise the larger of their two running times (G2 of the
    pair, ties by their total), each AGV's time counted with the waits the evaluator saw on top of
    its relaxation time (a start offset), so work moves from the AGV that sets the makespan;
``repair_pair``
    the slowest AGV and a random other one; minimise their total running time (G1 of the pair):
    better orders and a better split between the two;
``repair_order``
    the slowest AGV alone; minimise its running time (a single-vehicle tour of its tasks).

Routing runs in greedy-descent mode with a solution limit, so a repair depends only on its input.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from matec.assign.operators import Operator, OperatorContext, Sequences
from matec.relaxation.routing import solve_routes
from matec.relaxation.vectorised import RelaxationCosts

BALANCE = {"G1": 0.01, "G2": 1.0}
TOTAL = {"G1": 1.0}


@dataclass(frozen=True)
class RoutingRepair:
    """One repair (module docstring); ``pick`` chooses the AGVs, ``weights`` the sub-objective."""

    costs: RelaxationCosts
    pick: str  # "balance", "pair" or "order"
    weights: Mapping[str, float]
    allow_idle: bool
    solution_limit: int = 60
    time_limit: float = 2.0

    def __post_init__(self) -> None:
        if self.pick not in ("balance", "pair", "order"):
            raise ValueError(f"unknown repair pick {self.pick!r}")

    def __call__(
        self, sequences: Sequences, context: OperatorContext, rng: np.random.Generator
    ) -> Sequences | None:
        agvs = self._agvs(sequences, context.agv_times, rng)
        return None if agvs is None else self.reroute(sequences, context.agv_times, agvs)

    def reroute(
        self, sequences: Sequences, agv_times: Sequence[float], agvs: tuple[int, ...]
    ) -> Sequences | None:
        """Re-optimise the tasks of ``agvs`` (positions in ``sequences``) by routing, keep the
        rest; ``agv_times`` are the evaluator's (for the balance offsets). None if unchanged."""
        index_of = {task: i for i, task in enumerate(self.costs.task_ids)}
        tasks = [index_of[t] for a in agvs for t in sequences[a]]
        local = {k: i for i, k in enumerate(tasks)}
        start = [[local[index_of[t]] for t in sequences[a]] for a in agvs]
        sub = self.costs.subset(list(agvs), tasks)
        offsets = None
        if self.pick == "balance":
            offsets = [
                max(0, round(agv_times[a] - route_time(sub, v, route)))
                for v, (a, route) in enumerate(zip(agvs, start, strict=True))
            ]
        found = solve_routes(
            sub,
            self.weights,
            idle=self.allow_idle,
            descent=True,
            solution_limit=self.solution_limit,
            time_limit=self.time_limit,
            start=start,
            time_offsets=offsets,
        )
        changed = {
            a: tuple(sub.task_ids[k] for k in route)
            for a, route in zip(agvs, found.routes, strict=True)
        }
        if all(changed[a] == sequences[a] for a in agvs):
            return None
        return tuple(changed.get(i, seq) for i, seq in enumerate(sequences))

    def _agvs(
        self, sequences: Sequences, times: Sequence[float], rng: np.random.Generator
    ) -> tuple[int, ...] | None:
        """The AGV(s) to re-optimise, or None when the repair cannot apply."""
        m = len(sequences)
        noise = rng.random(m) * 1e-9  # ties at random
        order = np.argsort(-(np.asarray(times, dtype=float) + noise))
        slowest = int(order[0])
        if self.pick == "order":
            return (slowest,) if len(sequences[slowest]) >= 2 else None
        if m < 2:
            return None
        if self.pick == "balance":
            other = int(order[-1])
        else:
            other = int(rng.choice([i for i in range(m) if i != slowest]))
        if not sequences[slowest] and not sequences[other]:
            return None
        return slowest, other


def route_time(costs: RelaxationCosts, vehicle: int, route: Sequence[int]) -> int:
    """The relaxation's running time of one vehicle serving ``route`` (task indices) in order."""
    if not route:
        return 0
    p = costs.parameters
    legs = int(costs.depot_to_task[vehicle, route[0]])
    legs += int(costs.task_to_depot[vehicle, route[-1]])
    legs += sum(int(costs.task_to_task[a, b]) for a, b in zip(route, route[1:], strict=False))
    fixed = sum(int(costs.loaded_metres[k]) for k in route) + p.service_time * len(route)
    return legs + fixed


def relaxation_repairs(costs: RelaxationCosts, allow_idle: bool) -> dict[str, Operator]:
    """The three repairs by name, bound to the instance's relaxation costs."""
    return {
        "repair_balance": RoutingRepair(costs, "balance", BALANCE, allow_idle),
        "repair_pair": RoutingRepair(costs, "pair", TOTAL, allow_idle),
        "repair_order": RoutingRepair(costs, "order", TOTAL, allow_idle),
    }
