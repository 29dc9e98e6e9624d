"""Start solutions from the relaxation: its optimum under several weightings of G1..G4.

Each weighting ``lambda`` (:data:`WEIGHTINGS`: total time, makespan, energy, peak energy and mixes
between them) is turned into weights ``w_i = lambda_i / scale_i`` so that the four objectives
count alike: ``scale`` is the relaxation's fixed work of all tasks (loaded trips and dwells) in
seconds for G1 and in joules for G3, and that divided by the number of AGVs for G2 and G4 (the
perfectly balanced share). The scenario minimising ``sum(w_i G_i)`` of the collision-free relaxation
is then found

- **exactly** by enumerating every scenario's bound
  (:func:`~matec.relaxation.enumerate.scenario_table`) when there are at most ``exact_limit``
  scenarios; then the ``per_weighting`` best scenarios of each weighting are seeds, followed by
  the relaxation's Pareto layers (non-dominated sorting of the ``layer_candidates`` best scenarios
  of every weighting; rank 0 first, then by G1, G2), ``exact_seeds`` in all: on the reference case
  the first four layers (82 scenarios) hold a scenario of every exact front vector. Between the two
  come the relaxation front's extreme points, the lexicographic minimum of each objective alone
  (ties by G1, G2, G3, G4; a weighting's small tie-breaking weight can trade a little of its main
  objective for much of the other, so its optimum need not be this extreme);
- otherwise by OR-Tools routing (:func:`~matec.relaxation.routing.solve_routes`) in greedy-descent
  mode with a solution limit (4 per task), so the seeds depend only on the instance (reproducible
  under an evaluation budget), not on the machine's speed, as long as the safety time limit (15 s
  per weighting) is not reached. Under a time budget (never reproducible) the seeds get at most
  half of it (``budget_share``), split over the weightings by :data:`TIME_SHARES` (the two
  makespan-led ones get twice the others' share: their descents converge slowest).

Seeds are distinct scenarios, in the order of :data:`WEIGHTINGS`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.relaxation.vectorised import RelaxationCosts

Sequences = tuple[tuple[str, ...], ...]

# (G1, G2, G3, G4) emphasis; the small entries break ties toward the other objective
WEIGHTINGS: dict[str, tuple[float, float, float, float]] = {
    "total_time": (1.0, 0.0, 0.0, 0.0),
    "makespan": (0.05, 1.0, 0.0, 0.0),
    "energy": (0.0, 0.0, 1.0, 0.0),
    "peak_energy": (0.0, 0.0, 0.05, 1.0),
    "time_makespan": (1.0, 1.0, 0.0, 0.0),
    "time_mostly": (3.0, 1.0, 0.0, 0.0),
    "makespan_mostly": (1.0, 3.0, 0.0, 0.0),
    "energy_peak": (0.0, 0.0, 1.0, 1.0),
}  # (1, 1, 1, 1) is left out: two span costs at once slow routing down ten-fold
#: under a time budget, each weighting's share of the seeds' time, relative: the makespan
#: descents converge slowest (a span cost) and are the G2 side's starts, so they get double
TIME_SHARES: dict[str, float] = {name: 1.0 for name in WEIGHTINGS} | {
    "makespan": 2.0,
    "makespan_mostly": 2.0,
}


@dataclass(frozen=True)
class SeedSettings:
    """How the seeds are found."""

    exact_limit: int = 1_000_000  # enumerate when there are at most this many scenarios
    per_weighting: int = 3  # exact mode: best scenarios per weighting
    exact_seeds: int = 100  # exact mode: at most this many seeds
    layer_candidates: int = 5000  # exact mode: best per weighting that the layers are taken from
    solutions_per_task: int = 4  # routing mode: a descent stops after 4 x tasks solutions
    time_limit: float = 15.0  # routing mode: safety limit per weighting (seconds)
    budget_share: float = 0.5  # under a time budget: at most this share of it for the seeds
    chain: bool = False  # routing mode: the makespan chain follows (matec.assign.candidates)
    chain_share: float = 0.25  # under a time budget: at most this share of it for the chain
    capped: bool = True  # without the chain: capped min-max solves follow (matec.assign.minmax)

    def __post_init__(self) -> None:
        counts = (
            self.per_weighting,
            self.exact_seeds,
            self.layer_candidates,
            self.solutions_per_task,
        )
        if self.exact_limit < 0 or min(counts) < 1:
            raise ValueError(
                "exact_limit >= 0; per_weighting, exact_seeds, layer_candidates and "
                "solutions_per_task >= 1"
            )
        if not self.time_limit > 0 or not 0 < self.budget_share <= 1:
            raise ValueError("time_limit must be positive and budget_share in (0, 1]")
        if not 0 < self.chain_share < 1:
            raise ValueError("chain_share must be in (0, 1)")

    def descent_seconds(self, budget_seconds: float | None, weighting: str | None = None) -> float:
        """The time limit of one routing descent: the safety limit, or under a time budget its
        share split over the weightings (in proportion to :data:`TIME_SHARES`; ``weighting``
        None: an even split), whichever is smaller."""
        if budget_seconds is None:
            return self.time_limit
        share = TIME_SHARES[weighting] if weighting is not None else 1.0
        total = sum(TIME_SHARES.values()) if weighting is not None else len(WEIGHTINGS)
        return min(self.time_limit, self.budget_share * budget_seconds * share / total)


@dataclass(frozen=True)
class Seed:
    """One start solution and where it came from."""

    sequences: Sequences
    weighting: str
    method: str  # "enumeration" or "routing"

    def __post_init__(self) -> None:
        if self.method not in ("enumeration", "routing"):
            raise ValueError(f"unknown seed method {self.method!r}")


def objective_weights(costs: RelaxationCosts, emphasis: tuple[float, ...]) -> dict[str, float]:
    """Weights ``lambda_i / scale_i`` on G1..G4 (module docstring), scaled so the largest is 1."""
    p = costs.parameters
    seconds = float(costs.loaded_seconds_total() + p.lift_time * costs.n_tasks)
    if p.energy_model == "per_second":
        joules = (
            p.energy_loaded * costs.loaded_seconds_total()
            + p.energy_unloaded * p.lift_time * costs.n_tasks
        )
    else:
        joules = p.energy_loaded * float(costs.loaded_metres.sum())
    m = costs.n_agvs
    scale = np.array([seconds, seconds / m, joules, joules / m], dtype=float)
    weights = np.asarray(emphasis, dtype=float) / np.maximum(scale, 1.0)
    weights /= weights.max()
    return dict(zip(OBJECTIVE_NAMES, weights.tolist(), strict=True))


def relaxation_seeds(
    instance: Instance,
    settings: SeedSettings | None = None,
    costs: RelaxationCosts | None = None,
    *,
    budget_seconds: float | None = None,
) -> Iterator[Seed]:
    """Distinct start solutions, one or more per weighting (module docstring).

    A generator: routing seeds are solved one at a time, so a search under a time budget can stop
    between two of them; ``budget_seconds`` (a time budget) caps the time of each descent
    (:meth:`SeedSettings.descent_seconds`).
    """
    from matec.relaxation.enumerate import count_for

    settings = settings or SeedSettings()
    costs = costs or RelaxationCosts.from_instance(instance)
    exact = count_for(instance) <= settings.exact_limit
    seen: set[Sequences] = set()
    for seed in (
        _enumerated(instance, costs, settings)
        if exact
        else _routed(instance, costs, settings, budget_seconds)
    ):
        if seed.sequences not in seen:
            seen.add(seed.sequences)
            yield seed


def _enumerated(instance: Instance, costs: RelaxationCosts, settings: SeedSettings) -> list[Seed]:
    """The best scenarios per weighting, then the relaxation's Pareto layers (module docstring)."""
    import moocore

    from matec.relaxation.enumerate import scenario_table
    from matec.scenario import Scenario

    table = scenario_table(instance)
    values = table[list(OBJECTIVE_NAMES)].to_numpy(dtype=float)
    keys = table["key"].tolist()
    chosen: list[tuple[int, str]] = []
    candidates: set[int] = set()
    for name, emphasis in WEIGHTINGS.items():
        w = np.array(list(objective_weights(costs, emphasis).values()))
        order = np.lexsort((values[:, 0], values @ w))
        chosen += [(int(i), name) for i in order[: settings.per_weighting]]
        candidates.update(int(i) for i in order[: settings.layer_candidates])
    for column, name in enumerate(OBJECTIVE_NAMES):  # the relaxation front's extreme points
        others = [values[:, j] for j in reversed(range(len(OBJECTIVE_NAMES))) if j != column]
        chosen.append((int(np.lexsort((*others, values[:, column]))[0]), f"least_{name}"))
    pool = np.array(sorted(candidates))
    ranks = np.asarray(moocore.pareto_rank(values[pool]))
    layered = pool[np.lexsort((values[pool, 1], values[pool, 0], ranks))]
    chosen += [(int(i), "relaxation_layers") for i in layered]
    unique = list(dict.fromkeys(i for i, _ in chosen))[: settings.exact_seeds]
    names = dict(reversed(chosen))  # the first weighting that chose a scenario
    return [
        Seed(Scenario.from_key(instance, keys[i]).sequences, names[i], "enumeration")
        for i in unique
    ]


def _routed(
    instance: Instance,
    costs: RelaxationCosts,
    settings: SeedSettings,
    budget_seconds: float | None,
) -> Iterator[Seed]:
    """One routing descent per weighting, each within its
    :meth:`~SeedSettings.descent_seconds`."""
    from matec.relaxation.routing import solve_routes

    for name, emphasis in WEIGHTINGS.items():
        found = solve_routes(
            costs,
            objective_weights(costs, emphasis),
            idle=instance.parameters.allow_idle_agvs,
            descent=True,
            solution_limit=settings.solutions_per_task * costs.n_tasks,
            time_limit=settings.descent_seconds(budget_seconds, name),
        )
        sequences = tuple(tuple(costs.task_ids[k] for k in route) for route in found.routes)
        yield Seed(sequences, name, "routing")
