"""The plug-in interface between a MILP *formulation* and the solve layer.

A formulation (``staged``, ``paper``) only builds a Pyomo model of the *constraints* of one
scenario; it never sets an objective and never calls a solver. The solve layer
(:mod:`matec.milp.solve`) adds the objective components G1..G4 (maxima through auxiliary
variables), the lexicographic loop, weighted sums and epsilon constraints on top of *any*
:class:`BuiltModel`, solves it, and calls :attr:`BuiltModel.extract` to get a schedule.

How to write a formulation (the contract the solve layer relies on)
-------------------------------------------------------------------
A formulation is a module ``matec.milp.<name>`` with a function::

    def build(instance: Instance, scenario: Scenario | None, horizon: int, *,
              deadlines: dict[str, int] | None = None, **options) -> BuiltModel

* ``horizon`` is the last second of the time grid (times ``0 .. horizon``). ``deadlines`` optionally
  gives each AGV a latest finish time ``<= horizon`` (the solve layer passes the relaxation bound
  plus a slack); a formulation may ignore it, and then reports ``deadlines = {a: horizon}``.
* **Completeness**: the feasible set of the model must be *exactly* the valid schedules (in the
  sense of :func:`matec.validator.validate_schedule`) of the scenario in which every AGV ``a``
  finishes at or before ``BuiltModel.deadlines[a]`` — no more (every integer solution extracts to
  a valid schedule) and no less (every such schedule is a solution). The horizon certificates of
  the solve layer are only correct under this contract. Finished AGVs occupy their final cell until
  ``horizon`` (which equals "until every AGV has finished", because nothing moves afterwards).
* ``scenario=None`` means assignment free (the ``paper`` formulation on tiny instances); the
  extracted schedule then also decides the task lists.
* ``finish[a]`` is a linear Pyomo expression equal to AGV ``a``'s running time (PROBLEM.md:
  the second it finishes; 0 for an idle AGV); ``energy[a]`` its energy in J under the instance's
  energy model (``per_second``: every second from 0 to finish at the loaded / unloaded rate;
  ``per_metre``: moves only). Both must be exact on integer solutions: the tests compare them with
  the validator's recomputation.
* ``extract()`` reads the *current* variable values of ``model`` (after a solve) and returns a
  :class:`~matec.schedule.Schedule` (positions for ``t = 0 .. finish``, lift / station / release
  events, objectives left ``None``: the solve layer recomputes them). Round values with a 0.5
  threshold; do not trust them to be exactly 0/1.
* Optional ``encode(schedule)``: the variable values (a list of ``(VarData, value)`` pairs covering
  every variable of the formulation) that represent a given valid schedule of the scenario; the
  solve layer passes them to the solver as a MIP start (e.g. from a prioritized-planning schedule).
  Leave it ``None`` if the formulation cannot do that.
* Constraint and variable names should say what they mean (``eq17_vertex``, ``flow_balance``...).
* Keep heavy imports (pyomo) inside functions of the builder module if it is imported by the CLI.

The solve layer dispatches ``formulation="staged" | "paper"`` through :func:`get_builder`, importing
``matec.milp.<name>`` lazily.

Optional fast path: a formulation module may also provide ``build_matrix(instance, scenario,
horizon, *, deadlines=None) -> LinearModel`` — the *same* model as plain sparse arrays, which the
solve layer hands straight to highspy (``SolverSettings.backend = "direct"``), skipping Pyomo's
expression system. Formulations without it are always solved through Pyomo.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from matec.display import number
from matec.errors import MatecInputError
from matec.vocabulary import Relaxation, Status, parse

if TYPE_CHECKING:
    import pyomo.environ as pyo

    from matec.instance import Instance
    from matec.objectives import Objectives
    from matec.scenario import Scenario
    from matec.schedule import Schedule

FORMULATIONS = ("staged", "paper")
SOLVERS = ("highs", "cpsat", "scip", "search")


@dataclass
class BuiltModel:
    """A formulation's model of one scenario, ready for the solve layer to add an objective.

    Attributes:
        model: the Pyomo ConcreteModel with variables and constraints, no objective.
        finish: AGV id -> linear expression of its running time (s).
        energy: AGV id -> linear expression of its energy (J).
        extract: reads the solved variable values into a Schedule (objectives None).
        horizon: last second of the time grid.
        deadlines: AGV id -> latest finish time the model allows (see the completeness contract).
        formulation: the formulation's name (``"staged"``, ``"paper"``).
        stats: sizes and build facts the formulation wants reported (e.g. ``{"nodes": ..}``);
            the solve layer adds ``variables``, ``constraints``, ``build_seconds``.
        encode: optional; schedule -> values of all formulation variables (a MIP start).
        load: optional; sets every variable to the values describing a schedule (a warm start,
            or a test that a valid schedule is a solution of the model).
    """

    model: pyo.ConcreteModel
    finish: dict[str, Any]
    energy: dict[str, Any]
    extract: Callable[[], Schedule]
    horizon: int
    deadlines: dict[str, int]
    formulation: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    encode: Callable[[Schedule], list[tuple[Any, float]]] | None = None
    load: Callable[[Schedule], None] | None = None


@dataclass
class LinearModel:
    """A formulation's model as sparse arrays (row-wise CSR), for the direct HiGHS path.

    Same contract as :class:`BuiltModel`: columns are the variables (``integer`` marks the
    integer ones), rows ``row_lower <= A x <= row_upper``; ``finish[a]`` and ``energy[a]`` are
    ``(column indices, coefficients)`` of the linear expressions; ``extract(values)`` turns a
    solution vector into a Schedule, ``encode(schedule)`` a schedule into a solution vector.
    """

    col_lower: Any  # numpy arrays
    col_upper: Any
    integer: Any
    row_start: Any
    row_index: Any
    row_value: Any
    row_lower: Any
    row_upper: Any
    finish: dict[str, tuple[Any, Any]]
    energy: dict[str, tuple[Any, Any]]
    extract: Callable[[Any], Schedule]
    horizon: int
    deadlines: dict[str, int]
    formulation: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    encode: Callable[[Schedule], Any] | None = None
    #: () -> {AGV: (columns, least energy, least finish time of any route through each column's
    #: arc)} (:func:`matec.milp.network.route_minima`, computed when first asked), for pruning
    #: a front's zones; None: the formulation has no per-AGV route networks
    route_minima: Callable[[], dict[str, tuple[Any, Any, Any]]] | None = None

    @property
    def n_cols(self) -> int:
        return len(self.col_lower)

    @property
    def n_rows(self) -> int:
        return len(self.row_lower)


class Builder(Protocol):
    """The ``build`` function every formulation module provides."""

    def __call__(
        self,
        instance: Instance,
        scenario: Scenario | None,
        horizon: int,
        *,
        deadlines: dict[str, int] | None = None,
        **options: Any,
    ) -> BuiltModel: ...


def load_schedule(built: BuiltModel, schedule: Schedule) -> None:
    """Set ``built``'s variables to the values describing ``schedule`` (where it can load one)."""
    if built.load is None:
        raise ValueError(f"the {built.formulation} formulation cannot load a schedule")
    built.load(schedule)


def get_builder(formulation: str) -> Builder:
    """The ``build`` function of ``matec.milp.<formulation>`` (imported lazily)."""
    if formulation not in FORMULATIONS:
        raise MatecInputError(
            "formulation", f"must be one of {list(FORMULATIONS)}, got {formulation!r}"
        )
    module = importlib.import_module(f"matec.milp.{formulation}")
    return module.build


@dataclass(frozen=True)
class SolverSettings:
    """How to solve: solver, limits, options and the horizon search. Hashable; see :meth:`as_dict`.

    Attributes:
        solver: ``"highs"`` (through Pyomo's persistent HiGHS interface), ``"cpsat"`` (OR-Tools
            CP-SAT on the MPS export), ``"scip"`` (pyscipopt on the MPS export, if installed) or
            ``"search"`` (no MILP: the exact joint-state search of :mod:`matec.search`, for
            small scenarios; lexicographic or single objectives only).
        time_limit: seconds per solver call (None: no limit).
        mip_gap: relative MIP gap at which the solver may stop (0: prove optimality).
        threads: solver threads (None: solver default).
        presolve: ``"off"``, ``"on"`` or ``"choose"`` (solver default); measured faster off for
            the staged models (scripts/bench_milp_solvers.py).
        backend: ``"direct"`` (default: formulations with a ``build_matrix`` go straight to
            highspy; about 10x less overhead than Pyomo) or ``"pyomo"`` (always through Pyomo's
            persistent HiGHS interface). CP-SAT and SCIP always read the Pyomo model's MPS export.
        log_file: write the solver log here (appended); None: no log.
        verbose: echo the solver log to stdout.
        mip_start: hand a quick prioritized-planning schedule (and each lexicographic level's
            solution to the next level) to the solver as a start (HiGHS only).
        slack: per-AGV slack (s) over the relaxation bound of its running time, used when no
            quick prioritized-planning schedule is found to size the horizon (generous on
            purpose: HiGHS proves infeasibility of too-short horizons slowly, so one big feasible
            model followed by an exact rebuild is cheaper than many small infeasible ones).
        slack_step: the least growth of the slack when a horizon is infeasible (it at least
            doubles).
        max_slack: give up (status ``time_limit``, "horizon limit") beyond this slack.
        relaxation: the lower bounds behind the horizon argument: ``"capacity"`` (the MDTSP plus
            one AGV at a time per workstation, :mod:`matec.relaxation.capacity`: shorter
            deadlines, smaller models), ``"mdtsp"`` (per-AGV MDTSP bounds only) or ``"auto"``
            (capacity where its combinations are affordable; default).
        search_after: on scenarios small enough for the joint-state search to prove
            (:func:`matec.milp.certify.certifiable`), at most this many seconds per solver call
            and no new level after this many seconds in all; levels the MILP has not proven by
            then are closed by the search's proof, and the result says so
            (:mod:`matec.milp.certify`). None: the MILP alone.
    """

    solver: str = "highs"
    time_limit: float | None = 60.0
    mip_gap: float = 0.0
    threads: int | None = 1
    presolve: str = "off"
    backend: str = "direct"
    log_file: str | None = None
    verbose: bool = False
    mip_start: bool = True
    slack: int = 16
    slack_step: int = 2
    max_slack: int = 40
    relaxation: str = "auto"
    search_after: float | None = 10.0

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise MatecInputError("solver", f"must be one of {list(SOLVERS)}, got {self.solver!r}")
        if self.presolve not in ("off", "on", "choose"):
            raise MatecInputError("presolve", f"must be off, on or choose, got {self.presolve!r}")
        if self.backend not in ("direct", "pyomo"):
            raise MatecInputError("backend", f"must be direct or pyomo, got {self.backend!r}")
        if self.time_limit is not None and not self.time_limit > 0:
            raise MatecInputError("time_limit", f"must be positive, got {self.time_limit!r}")
        if self.search_after is not None and not self.search_after > 0:
            raise MatecInputError(
                "search_after", f"must be positive or None, got {self.search_after!r}"
            )
        if not 0 <= self.mip_gap < 1:
            raise MatecInputError("mip_gap", f"must be in [0, 1), got {self.mip_gap!r}")
        object.__setattr__(self, "relaxation", parse(Relaxation, self.relaxation, "relaxation"))
        if self.slack < 0 or self.slack_step < 1 or self.max_slack < self.slack:
            raise MatecInputError("slack", "need 0 <= slack <= max_slack and slack_step >= 1")

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (a stable part of result-store keys)."""
        return asdict(self)


@dataclass
class MilpResult:
    """The outcome of solving one scenario (team contract).

    Attributes:
        status: ``"optimal"`` (proven, horizon-independent), ``"time_limit"`` (a solver time limit
            or the horizon limit stopped the proof; a schedule may still be given), ``"infeasible"``
            (proven: no valid schedule at any horizon) or ``"error"``.
        objectives: G1..G4 recomputed from the schedule by the validator (None without one).
        schedule: the validated schedule (None without one).
        gap: relative MIP gap of the last level solved (0.0 when proven; None when unknown).
        horizon: the last second of the time grid of the final model.
        certificate: a human-readable proof (or the reason there is none).
        stats: sizes and timings: variables, constraints, build_seconds, solve_seconds, ...
        proof: structured certificate fields (slack, deadlines, per-level thresholds, ...).
        scenario: the scenario key.
        formulation: the formulation used.
    """

    status: Status
    objectives: Objectives | None
    schedule: Schedule | None
    gap: float | None
    horizon: int
    certificate: str
    stats: dict[str, Any] = field(default_factory=dict)
    proof: dict[str, Any] = field(default_factory=dict)
    scenario: str = ""
    formulation: str = "staged"

    def __post_init__(self) -> None:
        self.status = parse(Status, self.status, "status")
        if self.status == Status.OPTIMAL and self.schedule is None:
            raise ValueError("an optimal result carries its schedule")
        if self.status == Status.INFEASIBLE and self.schedule is not None:
            raise ValueError("an infeasible result carries no schedule")
        if self.schedule is not None and self.schedule.objectives != self.objectives:
            raise ValueError("the result's objectives are its schedule's recomputed ones")

    @property
    def optimal(self) -> bool:
        """True when the result is proven optimal."""
        return self.status == "optimal"

    def summary(self) -> str:
        """A few lines for people: status, objectives, certificate."""
        objs = (
            "  ".join(f"{k}={number(v)}" for k, v in self.objectives.as_dict().items())
            if self.objectives
            else "no schedule"
        )
        gap = "-" if self.gap is None else f"{self.gap:.3g}"
        return (
            f"status {self.status}  horizon {self.horizon}  gap {gap}\n{objs}\n"
            f"certificate: {self.certificate}"
        )
