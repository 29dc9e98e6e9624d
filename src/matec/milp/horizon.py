"""Horizon arguments: how late can an AGV of a good schedule finish? (the certificates' maths)

The staged model with deadlines ``D_a`` contains exactly the valid schedules in which every AGV
``a`` finishes by ``D_a`` (the completeness contract of :mod:`matec.milp.formulation`). Any other
schedule has some AGV finishing at ``T_a + delta`` with ``delta > D_a - T_a``, where ``T_a`` is the
relaxation's bound of that AGV's running time. Such a schedule is bounded below, in every objective,
by the vector :func:`delayed_bound` ``L(a, delta)``:

* ``G1 >= LB_G1 + delta`` (the other AGVs need at least their bounds);
* ``G2 >= max(max_b T_b, T_a + delta)``;
* under ``per_second``: AGV ``a``'s loaded seconds are at least the bound's, its unloaded ones too,
  and its ``delta`` extra seconds cost at least ``r = min(E_L, E_UL)`` each, so
  ``G3 >= LB_G3 + r * delta`` and ``G4 >= max(max_b E_b, E_a + r * delta)``;
* under ``per_metre`` waiting is free: a late AGV costs no more energy than its bound, so the
  energies give ``G3 >= LB_G3``, ``G4 >= LB_G4`` and no horizon argument of their own.

All four are non-decreasing in ``delta``. Hence for a (non-negatively) weighted objective ``w.G``
and a value ``v`` reached by some schedule, :func:`containment_deadlines` gives per AGV the latest
finish ``T_a + delta_a`` with ``w.L(a, delta_a) <= v``: every schedule with ``w.G <= v`` lies inside
the model with these deadlines. If the model's deadlines are at least these, its optimum is the
global optimum, and so are all later lexicographic levels (they optimise inside ``w.G = v*``). For a
front, a point set ``P`` is complete when for every AGV ``a`` the vector ``L(a, D_a - T_a + 1)``
is weakly dominated by some point of ``P`` (:func:`uncovered_agvs`): every schedule outside the
model is then weakly dominated by a point already found.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.vectorised import objective_columns
from matec.scenario import Scenario
from matec.vocabulary import Relaxation, parse

if TYPE_CHECKING:
    from matec.relaxation.capacity import StationCosts

CAP = 100_000  # seconds of delay beyond which an argument is treated as "unbounded"


@dataclass(frozen=True)
class HorizonBounds:
    """Per-AGV lower bounds, the replays of the capacity relaxation, and the cost of one second.

    ``times``/``energies`` are the MDTSP's per-AGV bounds. ``replay_times``/``replay_energies``
    (``(C, m)``, AGVs in ``times`` order) are the capacity relaxation's replays
    (:func:`matec.relaxation.capacity.scenario_combinations`): every schedule is at least one of
    them in every AGV's finish time and energy. Without them (one row: the MDTSP's own) the
    arguments below are the plain MDTSP ones.
    """

    times: dict[str, int]
    energies: dict[str, float]
    second_cost: float  # least energy of one extra second (0 under per_metre: waiting is free)
    replay_times: np.ndarray | None = None
    replay_energies: np.ndarray | None = None
    #: AGV -> G1..G4 lower bounds of the other AGVs' part of every schedule
    #: (:func:`matec.milp.subsets.others_bound`), for the AGVs where they were computed
    others: dict[str, np.ndarray] | None = None

    @classmethod
    def of(
        cls,
        instance: Instance,
        scenario: Scenario,
        relaxation: str = "auto",
        costs: StationCosts | None = None,
    ) -> HorizonBounds:
        """Bounds of the scenario's AGVs (idle ones have time and energy 0).

        ``relaxation``: ``"capacity"``, ``"mdtsp"`` or ``"auto"`` (capacity when its
        combinations are affordable, see :func:`matec.relaxation.capacity.affordable`).
        ``costs``: the instance's station distances, when a caller has them already (loops over
        many scenarios).
        """
        bound = scenario_bound(instance, scenario)
        p = instance.parameters
        rate = min(p.energy_loaded, p.energy_unloaded) if p.energy_model == "per_second" else 0.0
        times = {b.agv: b.time for b in bound.agvs}
        energies = {b.agv: b.energy for b in bound.agvs}
        replays = _replays(instance, scenario, relaxation, costs)
        return cls(times, energies, rate, *(replays or (None, None)))

    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The replays' times and energies, or the MDTSP row alone."""
        if self.replay_times is None or self.replay_energies is None:
            return (
                np.array([list(self.times.values())], dtype=np.int64),
                np.array([list(self.energies.values())], dtype=np.float64),
            )
        return self.replay_times, self.replay_energies

    @property
    def objectives(self) -> Objectives:
        """The relaxation's G1..G4 (the capacity bound when replays are given)."""
        return delayed_bound(self, None, 0)

    def busy(self) -> list[str]:
        """AGVs with at least one task (idle ones never move, so they have no horizon issue)."""
        return [a for a, t in self.times.items() if t > 0]


def _replays(
    instance: Instance, scenario: Scenario, relaxation: str, costs: StationCosts | None
) -> tuple[np.ndarray, np.ndarray] | None:
    """The capacity relaxation's replays of the scenario, or None (MDTSP arguments only)."""
    from matec.relaxation import capacity
    from matec.relaxation.vectorised import encode

    if parse(Relaxation, relaxation, "relaxation") == Relaxation.MDTSP:
        return None
    counts = [len(tasks) for _, tasks in scenario.items()]
    costs = costs or capacity.StationCosts.from_instance(instance)
    if relaxation == "auto" and not capacity.affordable(costs, np.array([counts])):
        return None
    perms, counts_array = encode(costs.base, [scenario])
    return capacity.scenario_combinations(costs, perms[0], counts_array[0])


def _late_rows(hb: HorizonBounds, agv: str | None, delta: int) -> np.ndarray:
    """``(C, 4)``: G1..G4 of each replay with ``agv`` finishing ``delta`` s after its bound."""
    times, energies = hb.rows()
    if agv is not None:
        i = list(hb.times).index(agv)
        late = np.maximum(times[:, i], hb.times[agv] + delta)
        extra = late - times[:, i]
        times, energies = times.copy(), energies.copy()
        times[:, i] = late
        energies[:, i] = energies[:, i] + hb.second_cost * extra
        if hb.others and agv in hb.others:
            return _with_others(hb, agv, delta, objective_columns(times, energies))
    return objective_columns(times, energies)


def _with_others(hb: HorizonBounds, agv: str, delta: int, rows: np.ndarray) -> np.ndarray:
    """Late rows raised by the others' bounds: ``agv`` itself needs at least ``T_a + delta``
    seconds and ``E_a + r delta`` J, the others their part (G1, G3 add up; G2, G4 are maxima)."""
    assert hb.others is not None
    g1, g2, g3, g4 = hb.others[agv]
    own_time = hb.times[agv] + delta
    own_energy = hb.energies[agv] + hb.second_cost * delta
    floor = np.array([own_time + g1, max(own_time, g2), own_energy + g3, max(own_energy, g4)])
    return np.maximum(rows, floor)


def late_rows(hb: HorizonBounds, agv: str, delta: int) -> np.ndarray:
    """``(C, 4)`` G1..G4 lower bounds covering every schedule with ``agv`` finishing at least
    ``delta`` s after its bound (each such schedule is at least one row; rows grow with
    ``delta``)."""
    return _late_rows(hb, agv, delta)


def replay_objectives(hb: HorizonBounds) -> np.ndarray:
    """``(C, 4)``: G1..G4 of each replay; every schedule of the scenario is at least one row."""
    return _late_rows(hb, None, 0)


def zone_is_empty(rows: np.ndarray, upper: dict[str, float]) -> bool:
    """True when no schedule can meet ``G_n <= upper[n]`` for all ``n``: every row (a lower
    bound vector of some schedules, together covering all) exceeds one of the bounds."""
    columns = {n: i for i, n in enumerate(OBJECTIVE_NAMES)}
    over = np.zeros(len(rows), dtype=bool)
    for name, bound in upper.items():
        over |= rows[:, columns[name]] > bound + tolerance(bound)
    return bool(over.all())


def delayed_bound(hb: HorizonBounds, agv: str | None, delta: int) -> Objectives:
    """Lower bound of G1..G4 over schedules where ``agv`` finishes ``delta`` s after its bound.

    Per objective the least value over the replays (``agv=None``: no AGV late, the bound).
    """
    low = _late_rows(hb, agv, delta).min(axis=0)
    return Objectives(G1=int(low[0]), G2=int(low[1]), G3=float(low[2]), G4=float(low[3]))


def delayed_value(hb: HorizonBounds, agv: str, delta: int, weights: dict[str, float]) -> float:
    """Lower bound of ``w.G`` over schedules where ``agv`` finishes ``delta`` s late: the least
    weighted value over the replays (tighter than ``w.delayed_bound``)."""
    rows = _late_rows(hb, agv, delta)
    w = np.array([weights.get(n, 0.0) for n in OBJECTIVE_NAMES])
    return float((rows * w).sum(axis=1).min())


def g3_floor(hb: HorizonBounds, g1: float) -> float:
    """Lower bound of G3 over schedules with ``G1 = g1``: a schedule at least replay ``c`` has
    ``G1 >= sum F_c`` and each of its extra seconds costs at least ``second_cost``."""
    rows = _late_rows(hb, None, 0)
    fits = rows[:, 0] <= g1 + tolerance(g1)
    if not fits.any():
        return float("inf")  # no schedule has this G1
    return float((rows[fits, 2] + hb.second_cost * (g1 - rows[fits, 0])).min())


def weighted(obj: Objectives, weights: dict[str, float]) -> float:
    """``sum_i w_i G_i``."""
    values = obj.as_dict()
    return sum(w * values[name] for name, w in weights.items())


def tolerance(value: float) -> float:
    """Absolute tolerance used when comparing objective values."""
    return 1e-6 * max(1.0, abs(value))


def max_delay(hb: HorizonBounds, agv: str, weights: dict[str, float], value: float) -> int | None:
    """Largest ``delta`` with ``w.L(agv, delta) <= value`` (None: unbounded; -1: none at all)."""
    limit = value + tolerance(value)
    if delayed_value(hb, agv, 0, weights) > limit:
        return -1
    if delayed_value(hb, agv, CAP, weights) <= limit:
        return None
    lo, hi = 0, CAP  # f(lo) <= limit < f(hi)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if delayed_value(hb, agv, mid, weights) <= limit:
            lo = mid
        else:
            hi = mid
    return lo


def containment_deadlines(
    hb: HorizonBounds, weights: dict[str, float], value: float
) -> dict[str, int] | None:
    """Per AGV the latest finish of any schedule with ``w.G <= value`` (None: no such bound)."""
    out = {}
    for agv in hb.busy():
        delta = max_delay(hb, agv, weights, value)
        if delta is None:
            return None
        out[agv] = hb.times[agv] + max(delta, 0)
    return out


def covers(deadlines: dict[str, int], needed: dict[str, int]) -> bool:
    """True when every AGV's model deadline is at least the needed one."""
    return all(deadlines.get(a, 0) >= d for a, d in needed.items())


def uncovered_agvs(
    hb: HorizonBounds, deadlines: dict[str, int], points: list[Objectives], names: tuple[str, ...]
) -> list[str]:
    """AGVs whose late schedules (beyond their deadline) are not weakly dominated by a point."""
    out = []
    for agv in hb.busy():
        late = delayed_bound(hb, agv, deadlines[agv] - hb.times[agv] + 1).as_dict()
        if not any(
            all(p.as_dict()[n] <= late[n] + tolerance(late[n]) for n in names) for p in points
        ):
            out.append(agv)
    return out


def front_delay_needed(
    hb: HorizonBounds, agv: str, points: list[Objectives], names: tuple[str, ...]
) -> int | None:
    """Least ``delta`` with ``L(agv, delta + 1)`` weakly dominated by a point (None: none)."""

    def dominated(delta: int) -> bool:
        late = delayed_bound(hb, agv, delta + 1).as_dict()
        return any(
            all(p.as_dict()[n] <= late[n] + tolerance(late[n]) for n in names) for p in points
        )

    if not dominated(CAP):
        return None
    lo, hi = -1, CAP  # not dominated(lo) (or lo = -1), dominated(hi)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if dominated(mid):
            hi = mid
        else:
            lo = mid
    return hi


def unit_weights(name: str) -> dict[str, float]:
    """The weight vector of a single objective."""
    if name not in OBJECTIVE_NAMES:
        raise ValueError(name)
    return {name: 1.0}
