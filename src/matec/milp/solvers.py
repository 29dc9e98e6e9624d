"""Solver plumbing: HiGHS through Pyomo's persistent interface; CP-SAT and SCIP via an MPS export.

:class:`SolverSession` wraps one model for its whole life (all lexicographic levels): with HiGHS
it keeps a persistent :class:`pyomo.contrib.solver.solvers.highs.Highs` so that the re-solves only
send the changes (new objective, one new constraint). CP-SAT (OR-Tools model builder) and SCIP
(pyscipopt, the optional ``scip`` extra) read the model from an MPS file written with symbolic
names and put their values back onto the Pyomo variables, so extraction is the same for all three.
"""

from __future__ import annotations

import contextlib
import tempfile
import time
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from matec.milp import child_solve
from matec.milp.child_solve import HighsRun
from matec.milp.formulation import SolverSettings
from matec.vocabulary import SolverStatus

#: status, objective, bound and variable values of a solve through an exported MPS file
ExportedRun = tuple[SolverStatus, float | None, float | None, dict[str, float]]


@dataclass
class SolveOutcome:
    """What one solver call found."""

    status: SolverStatus
    objective: float | None
    bound: float | None
    seconds: float
    message: str = ""

    def __post_init__(self) -> None:
        self.status = SolverStatus(self.status)
        if self.status in (SolverStatus.OPTIMAL, SolverStatus.FEASIBLE) and self.objective is None:
            raise ValueError(f"a {self.status} outcome needs its objective value")

    @property
    def has_solution(self) -> bool:
        return self.status in (SolverStatus.OPTIMAL, SolverStatus.FEASIBLE)

    @property
    def gap(self) -> float | None:
        """Relative gap |obj - bound| / max(1, |obj|)."""
        if self.objective is None or self.bound is None:
            return None
        return abs(self.objective - self.bound) / max(1.0, abs(self.objective))


def export_model(model: Any, path: str | Path) -> Path:
    """Write the model as ``.lp`` or ``.mps`` (by suffix) with readable names."""
    path = Path(path)
    fmt = {".lp": "lp", ".mps": "mps"}.get(path.suffix.lower())
    if fmt is None:
        from matec.errors import MatecInputError

        raise MatecInputError(str(path), "model export needs a .lp or .mps file name")
    model.write(str(path), format=fmt, io_options={"symbolic_solver_labels": True})
    return path


#: work of the calling thread beside a HiGHS solve (:func:`beside`)
BesideTask = Callable[[Callable[[], bool]], bool]


@dataclass
class _Beside:
    """The task of a :func:`beside` block: has it run, and has its answer made the block moot."""

    task: BesideTask
    ran: bool = False
    answered: bool = False


_BESIDE: ContextVar[_Beside | None] = ContextVar("beside", default=None)


@contextlib.contextmanager
def beside(task: BesideTask) -> Iterator[None]:
    """Inside the block, the first HiGHS solve runs ``task(solver_done)`` in this thread while
    the solver works in its own (two cores busy: for where one is spare,
    :func:`matec.machine.spare_core`). ``solver_done()`` is true once the solver has stopped;
    the task returns True when its own answer makes the solve moot, and the solve is then
    cancelled (a stopped outcome; the caller holds the task's answer) and :func:`moot` true
    for the rest of the block."""
    token = _BESIDE.set(_Beside(task))
    try:
        yield
    finally:
        _BESIDE.reset(token)


def moot() -> bool:
    """True inside a :func:`beside` block once its task has answered: a routine of several
    solves may stop."""
    state = _BESIDE.get()
    return state is not None and state.answered


def take_beside_task() -> BesideTask | None:
    """The task of the enclosing :func:`beside` block if no solve has run it yet (it is then
    this solve's: the block's answer is recorded by :func:`answered`), else None."""
    state = _BESIDE.get()
    if state is None or state.ran:
        return None
    state.ran = True
    return state.task


def answered() -> None:
    """The task of the enclosing :func:`beside` block has answered: the block is moot."""
    state = _BESIDE.get()
    assert state is not None, "answered() outside a beside block"
    state.answered = True


def _lower_interrupt(event: Any) -> None:
    """HiGHS keeps the interrupt of a cancelled run raised in the runs after it: lower it at
    each of its checks, before highspy's own check raises it for a cancelled one."""
    event.interrupt(False)


def run_interruptibly(h: Any) -> None:
    """``h.run()`` of a ``highspy.Highs`` in HiGHS's solver thread while this thread waits (or
    runs the task of :func:`beside`), so that Ctrl-C or SIGTERM stop the solver at once and
    reach the caller (a plain ``run()`` holds them until the solver returns: up to its whole
    time limit)."""
    if not getattr(h, "matec_interrupts", False):
        h.HandleUserInterrupt = False  # its check is subscribed again after this one
        h.cbSimplexInterrupt += _lower_interrupt
        h.cbIpmInterrupt += _lower_interrupt
        h.cbPdlpInterrupt += _lower_interrupt
        h.cbMipInterrupt += _lower_interrupt
        h.matec_interrupts = True
    h.HandleUserInterrupt = True  # highspy's check, after the one above: raise when cancelled
    task = take_beside_task()
    h.startSolve()
    try:
        if task is not None and task(lambda: not h.is_solver_running()):
            answered()
            h.cancelSolve()
        while not h.wait(0.1)[0]:
            pass
    except BaseException:
        h.cancelSolve()
        h.joinSolve()
        raise


@contextlib.contextmanager
def quiet_stdout(quiet: bool) -> Iterator[None]:
    """Silence C-level stdout (HiGHS' banner) while the block runs."""
    import os
    import sys

    if not quiet:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class SolverSession:
    """One model, one solver, many solves."""

    def __init__(self, model: Any, settings: SolverSettings) -> None:
        self.model = model
        self.settings = settings
        self._highs: Any = None
        self._start: list[tuple[Any, float]] | None = None
        if settings.solver == "scip":
            try:
                import pyscipopt  # noqa: F401
            except ImportError:
                from matec.errors import MatecInputError

                raise MatecInputError(
                    "solver", "scip needs pyscipopt (pip install matec[scip])"
                ) from None

    def set_start(self, values: list[tuple[Any, float]] | None) -> None:
        """Give the next solve a MIP start (values of variables; HiGHS only)."""
        self._start = values

    def solve(self) -> SolveOutcome:
        """Solve the model's active objective and load the solution onto its variables."""
        if self.settings.solver == "highs":
            return self._solve_highs()
        return self._solve_exported()

    # ----- HiGHS ------------------------------------------------------------------------------
    def _solve_highs(self) -> SolveOutcome:
        from pyomo.contrib.solver.common.results import SolutionStatus, TerminationCondition

        s = self.settings
        if self._highs is None:
            self._highs = _StartingHighs()
        self._highs.pending_start = self._start
        options: dict[str, Any] = {"presolve": s.presolve, "mip_rel_gap": s.mip_gap}
        tee: list[Any] = []
        with contextlib.ExitStack() as stack:
            if s.log_file:
                tee.append(stack.enter_context(open(s.log_file, "a", encoding="utf-8")))
            if s.verbose:
                import sys

                tee.append(sys.stdout)
            start = time.perf_counter()
            res = self._highs.solve(
                self.model,
                tee=tee,
                time_limit=s.time_limit,
                threads=s.threads,
                solver_options=options,
                load_solutions=False,
                raise_exception_on_nonoptimal_result=False,
            )
            seconds = time.perf_counter() - start
        tc = res.termination_condition
        has = res.solution_status in (SolutionStatus.optimal, SolutionStatus.feasible)
        if has:
            res.solution_loader.load_vars()
            if s.mip_start:
                self._start = [
                    (v, v.value)
                    for v in self.model.component_data_objects(pyo_var())
                    if v.value is not None
                ]
        obj = res.incumbent_objective if has else None
        bound = res.objective_bound
        if tc == TerminationCondition.convergenceCriteriaSatisfied and has:
            status = SolverStatus.OPTIMAL if s.mip_gap == 0 else SolverStatus.FEASIBLE
        elif tc in (
            TerminationCondition.provenInfeasible,
            TerminationCondition.infeasibleOrUnbounded,
        ):
            status = SolverStatus.INFEASIBLE
        elif tc in (
            TerminationCondition.maxTimeLimit,
            TerminationCondition.iterationLimit,
            TerminationCondition.interrupted,
        ):
            status = SolverStatus.FEASIBLE if has else SolverStatus.LIMIT
        else:
            status = SolverStatus.ERROR
        return SolveOutcome(
            status,
            obj,
            bound if bound is not None and abs(bound) < 1e30 else None,
            seconds,
            str(tc),
        )

    # ----- CP-SAT / SCIP through an MPS file --------------------------------------------------
    def _solve_exported(self) -> SolveOutcome:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "model.mps"
            _, smap_id = self.model.write(
                str(path), format="mps", io_options={"symbolic_solver_labels": True}
            )
            symbols = self.model.solutions.symbol_map[smap_id]
            start = time.perf_counter()
            if self.settings.solver == "cpsat":
                status, obj, bound, values = _run_cpsat(path, self.settings)
            else:
                status, obj, bound, values = _run_scip(path, self.settings)
            seconds = time.perf_counter() - start
        if values:
            for name, val in values.items():
                var = symbols.bySymbol.get(name)
                if var is not None and not var.is_fixed():
                    var.set_value(round(val) if var.is_integer() else val, skip_validation=True)
        return SolveOutcome(status, obj, bound, seconds, self.settings.solver)


def pyo_var() -> Any:
    """pyomo.environ.Var (imported lazily)."""
    import pyomo.environ as pyo

    return pyo.Var


def _starting_highs_class() -> type:
    from pyomo.contrib.solver.solvers.highs import Highs

    class StartingHighs(Highs):
        """Pyomo's persistent HiGHS that hands a MIP start to HiGHS right before it runs."""

        pending_start: list[tuple[Any, float]] | None = None

        def _solve(self):
            start = self.pending_start
            if start:
                import numpy as np

                index = self._pyomo_var_to_solver_var_map
                pairs = [(index[id(v)], val) for v, val in start if id(v) in index]
                if pairs:
                    cols = np.array([p[0] for p in pairs], dtype=np.int32)
                    vals = np.array([p[1] for p in pairs], dtype=np.float64)
                    self._solver_model.setSolution(len(pairs), cols, vals)
            # Pyomo calls a plain run(), which holds Ctrl-C and SIGTERM until the solver returns
            highs = self._solver_model
            highs.run = lambda: run_interruptibly(highs)
            try:
                return super()._solve()
            finally:
                del highs.run

        def _set_objective(self, obj):
            # Pyomo passes an empty Hessian with every linear objective, and HiGHS prints a
            # notice about it to the console: keep HiGHS quiet while the objective is set.
            highs = self._solver_model
            flag = highs.getOptionValue("output_flag")
            flag = flag[-1] if isinstance(flag, tuple) else flag  # (status, value) in some versions
            highs.setOptionValue("output_flag", False)
            try:
                super()._set_objective(obj)
            finally:
                highs.setOptionValue("output_flag", flag)

    return StartingHighs


def _StartingHighs() -> Any:  # noqa: N802 - a factory standing in for the class
    global _STARTING_HIGHS
    if _STARTING_HIGHS is None:
        _STARTING_HIGHS = _starting_highs_class()
    return _STARTING_HIGHS()


_STARTING_HIGHS: type | None = None


def _run_cpsat(path: Path, s: SolverSettings) -> ExportedRun:
    from ortools.linear_solver.python import model_builder as mb

    model = mb.Model()
    model.import_from_mps_file(str(path))
    solver = mb.Solver("sat")
    if s.time_limit is not None:
        solver.set_time_limit_in_seconds(s.time_limit)
    params = [f"num_workers:{s.threads or 1}"]
    if s.mip_gap:
        params.append(f"relative_gap_limit:{s.mip_gap}")
    solver.set_solver_specific_parameters(",".join(params))
    if s.verbose:
        solver.enable_output(True)
    result = solver.solve(model)
    codes = mb.SolveStatus
    if result == codes.OPTIMAL:
        status = SolverStatus.OPTIMAL
    elif result == codes.FEASIBLE:
        status = SolverStatus.FEASIBLE
    elif result == codes.INFEASIBLE:
        return SolverStatus.INFEASIBLE, None, None, {}
    else:
        return SolverStatus.LIMIT, None, None, {}
    values = {str(v.name): float(solver.value(v)) for v in model.get_variables()}
    return status, float(solver.objective_value), float(solver.best_objective_bound), values


def _run_scip(path: Path, s: SolverSettings) -> ExportedRun:
    import pyscipopt

    model = pyscipopt.Model()
    model.hideOutput(not s.verbose)
    model.readProblem(str(path))
    if s.time_limit is not None:
        model.setParam("limits/time", s.time_limit)
    model.setParam("limits/gap", s.mip_gap)
    if s.threads:
        model.setParam("parallel/maxnthreads", s.threads)
    model.optimize()
    st = model.getStatus()
    if st == "infeasible":
        return SolverStatus.INFEASIBLE, None, None, {}
    if model.getNSols() == 0:
        return SolverStatus.LIMIT, None, None, {}
    values = {v.name: model.getVal(v) for v in model.getVars()}
    status = SolverStatus.OPTIMAL if st == "optimal" else SolverStatus.FEASIBLE
    return status, model.getObjVal(), model.getDualbound(), values


#: Extra HiGHS options set on every direct-backend model after the ones from SolverSettings.
#: Empty: no option tried beat HiGHS' defaults on the staged models (scripts/bench_milp_tuning.py
#: sets them per variant; see models/staged.md).
HIGHS_OPTIONS: dict[str, Any] = {}
#: Stop a single-objective solve once the dual bound is within one step of the incumbent, where
#: every value the objective can take is a multiple of that step (:meth:`DirectHighs.value_step`);
#: exact, see models/staged.md (benchmark variant ``noabsgap``).
INTEGRAL_GAP = True
#: HiGHS' own default absolute gap (used for objectives without a step)
DEFAULT_ABS_GAP = 1e-6


class DirectHighs:
    """A :class:`~matec.milp.formulation.LinearModel` loaded straight into highspy.

    Adds the auxiliary maxima (columns ``G2``, ``G4`` with rows ``G2 >= finish_a``, ``G4 >=
    energy_a``), swaps objectives by changing column costs and fixes lexicographic levels by adding
    rows, all on one persistent HiGHS object. Each solve starts from the previous solution.
    """

    def __init__(self, lm: Any, settings: SolverSettings) -> None:
        import highspy
        import numpy as np

        self.lm = lm
        self.settings = settings
        n = lm.n_cols
        self.n = n
        self.g2, self.g4 = n, n + 1
        agvs = list(lm.finish)
        aux_rows = [(self.g2, lm.finish[a]) for a in agvs] + [(self.g4, lm.energy[a]) for a in agvs]
        index, value = [lm.row_index], [lm.row_value]
        end = int(lm.row_start[-1])
        extra_start = []
        for col, (cols, coefs) in aux_rows:
            extra_start.append(end)
            index += [np.array([col], dtype=np.int32), np.asarray(cols, dtype=np.int32)]
            value += [np.ones(1), -np.asarray(coefs, dtype=float)]
            end += 1 + len(cols)
        start = np.concatenate([lm.row_start[:-1], np.array(extra_start + [end], dtype=np.int64)])
        lp = highspy.HighsLp()
        lp.num_col_ = n + 2
        lp.num_row_ = lm.n_rows + len(aux_rows)
        lp.col_cost_ = np.zeros(n + 2)
        lp.col_lower_ = np.concatenate([lm.col_lower, [0.0, 0.0]])
        lp.col_upper_ = np.concatenate([lm.col_upper, [highspy.kHighsInf] * 2])
        lp.row_lower_ = np.concatenate(
            [
                np.where(np.isinf(lm.row_lower), -highspy.kHighsInf, lm.row_lower),
                np.zeros(len(aux_rows)),
            ]
        )
        lp.row_upper_ = np.concatenate([lm.row_upper, [highspy.kHighsInf] * len(aux_rows)])
        lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
        lp.a_matrix_.num_col_ = n + 2
        lp.a_matrix_.num_row_ = lp.num_row_
        lp.a_matrix_.start_ = start.astype(np.int32)
        lp.a_matrix_.index_ = np.concatenate(index).astype(np.int32)
        lp.a_matrix_.value_ = np.concatenate(value).astype(float)
        lp.integrality_ = [
            highspy.HighsVarType.kInteger if b else highspy.HighsVarType.kContinuous
            for b in lm.integer
        ] + [highspy.HighsVarType.kContinuous] * 2
        with quiet_stdout(not settings.verbose):
            h = highspy.Highs()  # prints a banner on stdout the first time
        h.setOptionValue("output_flag", bool(settings.verbose or settings.log_file))
        h.setOptionValue("log_to_console", bool(settings.verbose))
        if settings.log_file:
            h.setOptionValue("log_file", str(settings.log_file))
        h.setOptionValue("presolve", settings.presolve)
        h.setOptionValue("mip_rel_gap", settings.mip_gap)
        if settings.time_limit is not None:
            h.setOptionValue("time_limit", float(settings.time_limit))
        if settings.threads:
            h.setOptionValue("threads", int(settings.threads))
        for key, val in HIGHS_OPTIONS.items():
            h.setOptionValue(key, val)
        h.passModel(lp)
        self.h = h
        self.x: Any = None
        self._start: Any = None
        self.step: float | None = None

    def _terms(self, name: str) -> tuple[Any, Any]:
        import numpy as np

        if name == "G2":
            return np.array([self.g2], dtype=np.int32), np.ones(1)
        if name == "G4":
            return np.array([self.g4], dtype=np.int32), np.ones(1)
        parts = self.lm.finish if name == "G1" else self.lm.energy
        cols = [np.asarray(c, dtype=np.int32) for c, _ in parts.values()]
        vals = [np.asarray(v, dtype=float) for _, v in parts.values()]
        return (
            np.concatenate(cols) if cols else np.zeros(0, dtype=np.int32),
            np.concatenate(vals) if vals else np.zeros(0),
        )

    def set_objective(self, weights: dict[str, float]) -> None:
        import numpy as np

        cost = np.zeros(self.n + 2)
        for name, w in weights.items():
            cols, vals = self._terms(name)
            np.add.at(cost, cols, w * vals)
        self.h.changeColsCost(self.n + 2, np.arange(self.n + 2, dtype=np.int32), cost)
        self.step = self.value_step(weights) if INTEGRAL_GAP else None
        gap = DEFAULT_ABS_GAP if self.step is None else max(DEFAULT_ABS_GAP, 0.999 * self.step)
        self.h.setOptionValue("mip_abs_gap", gap)

    def value_step(self, weights: dict[str, float]) -> float | None:
        """A step every value of the objective ``weights`` is a multiple of, or None.

        Only for one objective whose expression (per AGV) has integer columns and integer
        coefficients: G1 and G3 are then integer combinations of them, and the maxima G2 and G4
        each equal one AGV's expression at an optimum (their auxiliary column is continuous, so a
        feasible value above the maximum is possible; the recomputed value of the schedule is
        still a multiple). Hence once ``incumbent - dual bound < step`` no multiple lies
        strictly between the optimum and a recomputed incumbent: HiGHS may stop.
        """
        if len(weights) != 1:
            return None
        name, w = next(iter(weights.items()))
        parts = self.lm.finish if name in ("G1", "G2") else self.lm.energy
        coefs = []
        for cols, vals in parts.values():
            cols = np.asarray(cols, dtype=np.int64)
            if len(cols) and not np.all(np.asarray(self.lm.integer)[cols]):
                return None
            coefs.append(np.asarray(vals, dtype=float))
        every = np.concatenate(coefs) if coefs else np.zeros(0)
        if not len(every) or not np.allclose(every, np.round(every)) or w <= 0:
            return None
        step = int(np.gcd.reduce(np.abs(np.round(every)).astype(np.int64)))
        return float(w * step) if step > 0 else None

    def bound_above(self, name: str, value: float) -> None:
        import highspy

        from matec.milp.horizon import tolerance

        cols, vals = self._terms(name)
        self.h.addRow(-highspy.kHighsInf, value + tolerance(value), len(cols), cols, vals)

    def set_start(self, x: Any) -> None:
        self._start = x

    def set_upper(self, name: str, value: float | None) -> None:
        """Changeable bound ``G_name <= value`` (None: no bound); G2 and G4 per AGV."""
        import highspy

        if not hasattr(self, "_upper_rows"):
            self._upper_rows: dict[str, list[int]] = {}
        if name == "G2":
            self.cap_finish(float("inf") if value is None else value)
            return
        if name not in self._upper_rows:
            parts = [self._terms(name)] if name in ("G1", "G3") else list(self.lm.energy.values())
            rows = []
            for cols, vals in parts:
                rows.append(self.h.getNumRow())
                cols = np.asarray(cols, dtype=np.int32)
                self.h.addRow(
                    -highspy.kHighsInf,
                    highspy.kHighsInf,
                    len(cols),
                    cols,
                    np.asarray(vals, dtype=float),
                )
            self._upper_rows[name] = rows
        bound = highspy.kHighsInf if value is None else value
        for row in self._upper_rows[name]:
            self.h.changeRowBounds(row, -highspy.kHighsInf, bound)

    def exclude(self, cols: Any) -> None:
        """Fix these columns to 0 until the next call (the columns of the call before are freed
        again, finish arcs as :meth:`cap_finish` allows them)."""
        before = getattr(self, "_excluded", None)
        if before is not None and len(before):
            n = len(before)
            self.h.changeColsBounds(n, before, np.zeros(n), np.ones(n))
            latest = getattr(self, "_latest", None)
            if latest is not None:
                self.cap_finish(latest)
        cols = np.asarray(cols, dtype=np.int32)
        self._excluded = cols
        if len(cols):
            self.h.changeColsBounds(len(cols), cols, np.zeros(len(cols)), np.zeros(len(cols)))

    def cap_finish(self, latest: float) -> None:
        """Allow only finish arcs at or before ``latest`` (column bounds; i.e. ``G2 <= latest``)."""
        self._latest = latest
        for cols, times in self.lm.finish.values():
            cols, times = np.asarray(cols, dtype=np.int32), np.asarray(times)
            if len(cols):
                upper = np.where(times > latest + 1e-9, 0.0, 1.0)
                self.h.changeColsBounds(len(cols), cols, np.zeros(len(cols)), upper)

    def solve(self) -> SolveOutcome:
        start = self._start if self._start is not None else self.x
        if start is not None and len(start) == self.h.getNumCol():
            self.h.setSolution(
                len(start), np.arange(len(start), dtype=np.int32), np.asarray(start, dtype=float)
            )
        self._start = None
        began = time.perf_counter()
        run = self._run()
        seconds = time.perf_counter() - began
        if run.x is not None:
            self.x = run.x
        return self._outcome(run, seconds)

    def _run(self) -> HighsRun:
        """Run HiGHS: in a forked child where a search runs beside this solve
        (:mod:`matec.milp.child_solve`: it ends at once when the search answers), else in
        HiGHS's own thread (:func:`run_interruptibly`)."""
        task = take_beside_task() if child_solve.available() else None
        if task is None:
            run_interruptibly(self.h)
            return HighsRun.read(self.h)
        run = child_solve.run_in_child(self.h, task)
        if run.ended_by_task:
            answered()
        return run

    def _outcome(self, run: HighsRun, seconds: float) -> SolveOutcome:
        """The outcome of ``run``, a solve of ``seconds``."""
        import highspy

        status, has = run.status, run.feasible
        ms = highspy.HighsModelStatus
        if status == ms.kOptimal and has:
            kind = SolverStatus.OPTIMAL if self.settings.mip_gap == 0 else SolverStatus.FEASIBLE
        elif status in (ms.kInfeasible, ms.kUnboundedOrInfeasible):
            kind = SolverStatus.INFEASIBLE
        elif status in (ms.kTimeLimit, ms.kIterationLimit, ms.kInterrupt, ms.kSolutionLimit):
            kind = SolverStatus.FEASIBLE if has else SolverStatus.LIMIT
        else:
            kind = SolverStatus.ERROR
        bound = run.dual_bound
        step = getattr(self, "step", None)
        if bound is not None and step:  # the least multiple of the step at or above the bound
            bound = step * np.ceil(bound / step - 1e-6)
        return SolveOutcome(kind, run.objective, bound, seconds, run.message)

    def agv_values(self) -> tuple[list[float], list[float]]:
        """Per-AGV running times and energies of the current solution."""
        x = self.x
        times = [
            float(np.dot(np.asarray(v), x[np.asarray(c, dtype=np.int64)])) if len(c) else 0.0
            for c, v in self.lm.finish.values()
        ]
        energies = [
            float(np.dot(np.asarray(v), x[np.asarray(c, dtype=np.int64)])) if len(c) else 0.0
            for c, v in self.lm.energy.values()
        ]
        return times, energies
