"""One model at given deadlines, behind one interface for both backends.

:class:`SolveHandle` is what the horizon search, the lexicographic levels and the zone search of a
front need of a built model: set an objective, bound objectives above, solve, read G1..G4 and the
schedule, take a MIP start. :class:`PyomoHandle` wraps a Pyomo ``BuiltModel`` (HiGHS, CP-SAT or
SCIP through Pyomo); :class:`DirectHandle` a ``LinearModel`` solved by highspy directly, which can
also adopt a schedule as its current solution and cap every AGV's finish (the G2 descent).
Those extra abilities are declared in :attr:`SolveHandle.abilities`, never guessed.
"""

from __future__ import annotations

import time
from enum import StrEnum
from typing import Any, Protocol

from matec.instance import Instance
from matec.milp import horizon as hz
from matec.milp.formulation import BuiltModel, LinearModel, SolverSettings, get_builder
from matec.milp.solvers import SolveOutcome, SolverSession
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.scenario import Scenario
from matec.schedule import Schedule


class Ability(StrEnum):
    """What a handle can do beyond :class:`SolveHandle`'s common methods."""

    ADOPT = "adopt"  # take a schedule as the current solution (``adopt``)
    CAP_FINISH = "cap_finish"  # forbid finishing after a second (``cap_finish``, ``restore``)
    PRUNE_ZONE = "prune_zone"  # fix the arcs a zone's bounds exclude to 0 (``prune_zone``)


class SolveHandle(Protocol):
    """A built model at fixed deadlines, ready to be solved repeatedly."""

    deadlines: dict[str, int]
    horizon: int
    abilities: frozenset[Ability]

    def size(self) -> dict[str, Any]:
        """Variables, binaries, constraints, the builder's statistics and the backend."""

    def set_objective(self, weights: dict[str, float]) -> None:
        """Minimise ``sum_i w_i G_i`` from now on."""

    def bound_above(self, name: str, value: float) -> None:
        """Add ``G_name <= value`` for good (a fixed lexicographic level)."""

    def set_upper(self, name: str, value: float | None) -> None:
        """A changeable bound ``G_name <= value`` (None: none), for the zones of a front."""

    def solve(self) -> SolveOutcome:
        """Solve with the current objective and bounds."""

    def values(self) -> Objectives:
        """G1..G4 of the current solution."""

    def extract(self) -> Schedule:
        """The current solution as a schedule."""

    def give_start(self, schedule: Schedule) -> None:
        """Use ``schedule`` as the next solve's MIP start (where the model can encode it)."""

    def adopt(self, schedule: Schedule) -> None:
        """Make ``schedule`` the current solution (needs :attr:`Ability.ADOPT`)."""

    def cap_finish(self, latest: float) -> None:
        """Forbid finishing after ``latest`` (needs :attr:`Ability.CAP_FINISH`)."""

    def restore(self) -> None:
        """Back to the solution before the last :meth:`cap_finish` (needs CAP_FINISH)."""

    def prune_zone(
        self, limits: dict[str, float], others: dict[str, tuple[float, float]] | None = None
    ) -> int:
        """Fix to 0 the arcs no schedule with ``G_n <= limits[n]`` uses, freeing those of the call
        before (:mod:`matec.milp.zone_pruning`; ``others``: AGV -> least G1 and G3 of the other
        AGVs' part; needs PRUNE_ZONE); the number fixed."""


def _unable(handle: object, ability: Ability) -> NotImplementedError:
    return NotImplementedError(f"{type(handle).__name__} cannot {ability.value}")


class ObjectiveTerms:
    """G1..G4 as Pyomo expressions on a BuiltModel (maxima through auxiliary variables)."""

    def __init__(self, built: BuiltModel) -> None:
        import pyomo.environ as pyo

        m = built.model
        self.built = built
        agvs = list(built.finish)
        m.G2_max = pyo.Var(domain=pyo.NonNegativeReals, doc="max running time (aux)")
        m.G4_max = pyo.Var(domain=pyo.NonNegativeReals, doc="max energy (aux)")
        m.g2_max = pyo.Constraint(
            agvs,
            rule=lambda _, a: m.G2_max >= built.finish[a],
            doc="G2 is at least every AGV's running time",
        )
        m.g4_max = pyo.Constraint(
            agvs,
            rule=lambda _, a: m.G4_max >= built.energy[a],
            doc="G4 is at least every AGV's energy",
        )
        self.expr = {
            "G1": pyo.quicksum(built.finish.values()),
            "G2": m.G2_max,
            "G3": pyo.quicksum(built.energy.values()),
            "G4": m.G4_max,
        }
        m.fixed_levels = pyo.ConstraintList(doc="lexicographic levels / epsilon constraints")
        self._objective_count = 0

    def set_objective(self, weights: dict[str, float]) -> None:
        """Replace the active objective by ``sum_i w_i G_i``."""
        import pyomo.environ as pyo

        m = self.built.model
        for obj in list(m.component_objects(pyo.Objective, active=True)):
            obj.deactivate()
        self._objective_count += 1
        expr = pyo.quicksum(w * self.expr[n] for n, w in weights.items() if w)
        m.add_component(f"objective_{self._objective_count}", pyo.Objective(expr=expr))

    def bound_above(self, name: str, value: float) -> Any:
        """Add ``G_name <= value`` (with a small tolerance); returns the constraint."""
        return self.built.model.fixed_levels.add(self.expr[name] <= value + hz.tolerance(value))

    def set_upper(self, name: str, value: float | None) -> None:
        """Changeable bound ``G_name <= value`` (None: none), per AGV for G2 and G4."""
        import pyomo.environ as pyo

        m = self.built.model
        if not hasattr(m, "front_upper"):
            big = 1e12
            m.front_upper = pyo.Param(
                list(OBJECTIVE_NAMES),
                mutable=True,
                initialize=big,
                doc="search-zone bounds of the front",
            )
            agvs = list(self.built.finish)
            m.front_g1 = pyo.Constraint(expr=self.expr["G1"] <= m.front_upper["G1"])
            m.front_g3 = pyo.Constraint(expr=self.expr["G3"] <= m.front_upper["G3"])
            m.front_g2 = pyo.Constraint(
                agvs, rule=lambda _, a: self.built.finish[a] <= m.front_upper["G2"]
            )
            m.front_g4 = pyo.Constraint(
                agvs, rule=lambda _, a: self.built.energy[a] <= m.front_upper["G4"]
            )
        m.front_upper[name] = 1e12 if value is None else value

    def values(self) -> Objectives:
        """G1..G4 from the current variable values (maxima over AGVs, not the aux variables)."""
        import pyomo.environ as pyo

        times = [pyo.value(e) for e in self.built.finish.values()]
        energies = [pyo.value(e) for e in self.built.energy.values()]
        return Objectives.from_agvs(times, energies)


def model_size(model: Any) -> dict[str, int]:
    """Numbers of variables, binaries and constraints of a Pyomo model."""
    import pyomo.environ as pyo

    variables = list(model.component_data_objects(pyo.Var, active=True))
    return {
        "variables": len(variables),
        "binaries": sum(v.is_binary() for v in variables),
        "constraints": sum(1 for _ in model.component_data_objects(pyo.Constraint, active=True)),
    }


class PyomoHandle:
    """A BuiltModel with objective terms and a solver session (HiGHS, CP-SAT or SCIP)."""

    def __init__(self, built: BuiltModel, settings: SolverSettings) -> None:
        self.built = built
        self.terms = ObjectiveTerms(built)
        self.session = SolverSession(built.model, settings)
        self.deadlines, self.horizon = built.deadlines, built.horizon
        self.abilities: frozenset[Ability] = frozenset(
            {Ability.ADOPT} if built.load is not None else ()
        )

    def size(self) -> dict[str, Any]:
        return {**model_size(self.built.model), **self.built.stats, "backend": "pyomo"}

    def set_objective(self, weights: dict[str, float]) -> None:
        self.terms.set_objective(weights)

    def bound_above(self, name: str, value: float) -> None:
        self.terms.bound_above(name, value)

    def solve(self) -> SolveOutcome:
        return self.session.solve()

    def values(self) -> Objectives:
        return self.terms.values()

    def set_upper(self, name: str, value: float | None) -> None:
        self.terms.set_upper(name, value)

    def extract(self) -> Schedule:
        return self.built.extract()

    def give_start(self, schedule: Schedule) -> None:
        if self.built.encode is not None:
            values = self.built.encode(schedule)
        elif self.built.load is not None:
            values = self._loaded(schedule)
        else:
            return
        m = self.built.model
        objectives = schedule.values()
        values += [(m.G2_max, objectives.G2), (m.G4_max, objectives.G4)]
        self.session.set_start(values)

    def _loaded(self, schedule: Schedule) -> list[tuple[Any, float]]:
        """Set the formulation's variables to ``schedule`` (its ``load``) and return them as a
        MIP start; a schedule outside the model raises ValueError."""
        import pyomo.environ as pyo

        assert self.built.load is not None
        m = self.built.model
        before = [(v, v.value) for v in m.component_data_objects(pyo.Var)]
        try:
            self.built.load(schedule)
        except KeyError as missing:
            for v, value in before:  # keep the current solution intact
                v.set_value(value, skip_validation=True)
            raise ValueError(f"the schedule lies outside the model: {missing}") from None
        return [
            (v, v.value)
            for v in m.component_data_objects(pyo.Var)
            if v.value is not None and v is not m.G2_max and v is not m.G4_max
        ]

    def adopt(self, schedule: Schedule) -> None:
        """Make ``schedule`` the current solution and the next solve's start (formulations
        that can load a schedule)."""
        if self.built.load is None:
            raise _unable(self, Ability.ADOPT)
        self.give_start(schedule)
        objectives = schedule.values()
        self.built.model.G2_max.set_value(objectives.G2)
        self.built.model.G4_max.set_value(objectives.G4)

    def cap_finish(self, latest: float) -> None:
        raise _unable(self, Ability.CAP_FINISH)

    def restore(self) -> None:
        raise _unable(self, Ability.CAP_FINISH)

    def prune_zone(
        self, limits: dict[str, float], others: dict[str, tuple[float, float]] | None = None
    ) -> int:
        raise _unable(self, Ability.PRUNE_ZONE)


class DirectHandle:
    """A LinearModel solved by highspy directly."""

    def __init__(self, lm: LinearModel, settings: SolverSettings) -> None:
        from matec.milp.solvers import DirectHighs

        self.lm = lm
        self.solver = DirectHighs(lm, settings)
        self._kept: Any = None
        self.deadlines, self.horizon = lm.deadlines, lm.horizon
        abilities = {Ability.ADOPT, Ability.CAP_FINISH}
        if lm.route_minima is not None:
            abilities.add(Ability.PRUNE_ZONE)
        self.abilities = frozenset(abilities)

    def size(self) -> dict[str, Any]:
        return {
            "variables": self.lm.n_cols + 2,
            "binaries": int(self.lm.integer.sum()),
            "constraints": self.lm.n_rows + 2 * len(self.lm.finish),
            **self.lm.stats,
            "backend": "direct",
        }

    def set_objective(self, weights: dict[str, float]) -> None:
        self.solver.set_objective(weights)

    def bound_above(self, name: str, value: float) -> None:
        self.solver.bound_above(name, value)

    def solve(self) -> SolveOutcome:
        return self.solver.solve()

    def values(self) -> Objectives:
        times, energies = self.solver.agv_values()
        return Objectives.from_agvs(times, energies)

    def set_upper(self, name: str, value: float | None) -> None:
        self.solver.set_upper(name, value)

    def cap_finish(self, latest: float) -> None:
        """Forbid finishing after ``latest`` (remembers the current solution first)."""
        if self.solver.x is not None:
            self._kept = self.solver.x.copy()
        self.solver.cap_finish(latest)

    def restore(self) -> None:
        """Back to the last solution that met the cap in force (after an infeasible check)."""
        self.solver.x = self._kept

    def prune_zone(
        self, limits: dict[str, float], others: dict[str, tuple[float, float]] | None = None
    ) -> int:
        from matec.milp.zone_pruning import excluded_columns

        if self.lm.route_minima is None:
            raise _unable(self, Ability.PRUNE_ZONE)
        cols = excluded_columns(self.lm.route_minima(), limits, others) if limits else []
        self.solver.exclude(cols)
        return len(cols)

    def extract(self) -> Schedule:
        return self.lm.extract(self.solver.x)

    def adopt(self, schedule: Schedule) -> None:
        """Make ``schedule`` the current solution and the next solve's start."""
        import numpy as np

        if self.lm.encode is None:
            raise ValueError("no encoder")
        x = self.lm.encode(schedule)
        objectives = schedule.values()
        self.solver.x = np.concatenate([x, [objectives.G2, objectives.G4]])
        self.solver.set_start(self.solver.x)

    def give_start(self, schedule: Schedule) -> None:
        if self.lm.encode is None:
            return
        import numpy as np

        x = self.lm.encode(schedule)
        objectives = schedule.values()
        self.solver.set_start(np.concatenate([x, [objectives.G2, objectives.G4]]))


def build_handle(
    instance: Instance,
    scenario: Scenario | None,
    formulation: str,
    deadlines: dict[str, int],
    settings: SolverSettings,
    **options: Any,
) -> tuple[SolveHandle, float]:
    """Build on the fastest backend the formulation and solver allow; (handle, seconds).
    ``options``: the formulation's own (e.g. staged ``loaded_slack``)."""
    import importlib

    get_builder(formulation)  # validates the name
    module = importlib.import_module(f"matec.milp.{formulation}")
    horizon = max(deadlines.values(), default=0)
    start = time.perf_counter()
    if (
        settings.solver == "highs"
        and settings.backend == "direct"
        and hasattr(module, "build_matrix")
    ):
        handle: SolveHandle = DirectHandle(
            module.build_matrix(instance, scenario, horizon, deadlines=deadlines, **options),
            settings,
        )
    else:
        handle = PyomoHandle(
            module.build(instance, scenario, horizon, deadlines=deadlines, **options), settings
        )
    return handle, time.perf_counter() - start
