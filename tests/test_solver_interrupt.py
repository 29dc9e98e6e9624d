"""Ctrl-C and SIGTERM stop a HiGHS solve at once, not when its time limit runs out.

A plain ``Highs.run()`` keeps Python's signal handlers waiting until the solver returns: ``matec
solve`` under ``timeout 600`` went on for 14 minutes (one MILP call of its 300 s limit), and
``matec milp --time-limit 120`` took the whole 120 s after a SIGTERM.
"""

from __future__ import annotations

import signal
import threading
import time

import numpy as np
import pytest

from conftest import INSTANCES
from matec.milp import solvers
from matec.scenario import Scenario

pytestmark = pytest.mark.solver


def _hard_knapsack(seconds: float):  # noqa: ANN202 - a highspy.Highs
    """A 300-item, 30-row multi-knapsack that HiGHS does not close in a minute (one thread;
    HiGHS 1.16 closes the 150-item, 15-row one in 4 s)."""
    import highspy

    rng = np.random.default_rng(0)
    n, m = 300, 30
    weights, values = rng.integers(10, 100, (m, n)), rng.integers(10, 100, n)
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("time_limit", seconds)
    cols = np.arange(n, dtype=np.int32)
    for _ in range(n):
        h.addVar(0, 1)
    h.changeColsIntegrality(n, cols, np.array([highspy.HighsVarType.kInteger] * n))
    h.changeColsCost(n, cols, -values.astype(float))
    for row in weights:
        h.addRow(-highspy.kHighsInf, float(row.sum() // 2), n, cols, row.astype(float))
    return h


def test_a_task_beside_the_solve_cancels_it_and_the_next_solve_runs_whole() -> None:
    """Inside :func:`~matec.milp.solvers.beside` the task runs while HiGHS solves (the solver is
    still running when the task looks), its True cancels the solve at once and makes the block
    moot; a later solve of the same model is not stopped by that cancel (HiGHS keeps a raised
    interrupt across runs unless lowered) and runs to its own limit."""
    h = _hard_knapsack(2.0)
    seen: list[bool] = []

    def task(solver_done) -> bool:  # noqa: ANN001 - the solve's done check
        time.sleep(0.3)
        seen.append(solver_done())
        return True

    started = time.perf_counter()
    with solvers.beside(task):
        assert not solvers.moot()
        solvers.run_interruptibly(h)
        assert solvers.moot()
        solvers.run_interruptibly(h)  # the task ran once: this solve runs alone, to its limit
    assert seen == [False]
    assert not solvers.moot()
    statuses = h.getModelStatus()
    assert statuses == statuses.kTimeLimit
    assert 2.0 < time.perf_counter() - started < 15
    solvers.run_interruptibly(h)
    assert h.getModelStatus() == statuses.kTimeLimit  # not interrupted


def test_a_task_that_does_not_answer_leaves_the_solve_alone() -> None:
    """A task returning False (it stopped once the solver had) leaves the solve to finish."""
    h = _hard_knapsack(1.0)
    polls: list[int] = []

    def task(solver_done) -> bool:  # noqa: ANN001
        while not solver_done():
            polls.append(1)
            time.sleep(0.01)
        return False

    with solvers.beside(task):
        solvers.run_interruptibly(h)
        assert not solvers.moot()
    assert len(polls) > 10
    assert h.getModelStatus() == h.getModelStatus().kTimeLimit


def test_a_signal_stops_a_long_solve_at_once() -> None:
    """A signal 0.5 s into a 60 s solve reaches the caller within seconds, the solver stopped."""

    def interrupt(signum, frame):  # noqa: ANN001, ARG001
        raise KeyboardInterrupt

    h = _hard_knapsack(60.0)
    previous = signal.signal(signal.SIGUSR1, interrupt)
    timer = threading.Timer(0.5, signal.raise_signal, (signal.SIGUSR1,))
    started = time.perf_counter()
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            solvers.run_interruptibly(h)
    finally:
        timer.cancel()
        signal.signal(signal.SIGUSR1, previous)
    assert time.perf_counter() - started < 15
    assert not h.is_solver_running()
    assert h.getModelStatus() == h.getModelStatus().kInterrupt


def test_the_milp_and_the_routing_bound_solve_interruptibly(tiny, monkeypatch) -> None:
    """Every long HiGHS call of matec goes through run_interruptibly (a plain run() would
    not be seen here)."""
    from matec.bounds.arcs import ArcCosts
    from matec.bounds.routing import routing_bound
    from matec.milp.formulation import SolverSettings
    from matec.milp.solve import solve_scenario

    calls: list[str] = []
    real = solvers.run_interruptibly

    def spy(h):  # noqa: ANN001, ANN202
        calls.append(type(h).__name__)
        return real(h)

    monkeypatch.setattr(solvers, "run_interruptibly", spy)
    monkeypatch.setattr("matec.bounds.routing.run_interruptibly", spy)
    solve_scenario(tiny, Scenario.from_key(tiny, "A1:K1,K3|A2:K2"))
    milp_calls = len(calls)
    assert milp_calls > 0
    pyomo = SolverSettings(backend="pyomo", search_after=None)
    solve_scenario(tiny, Scenario.from_key(tiny, "A1:K1,K3|A2:K2"), settings=pyomo)
    assert len(calls) > milp_calls  # Pyomo's persistent HiGHS too
    milp_calls = len(calls)
    routing_bound(ArcCosts.from_instance(tiny), time_limit=10)
    assert len(calls) > milp_calls


def test_a_signal_stops_the_routing_search_at_once() -> None:
    """OR-Tools' routing search holds the interpreter until its time limit: Ctrl-C 4 s into a
    60 s guided local search (its setup takes about 1.5 s) used to wait the whole minute
    (``matec relax --routing``, the bound set's and the heuristics' routing starts). It now
    ends the search at its next solution and reaches the caller; the handler of SIGINT is the
    caller's again afterwards."""
    from matec.instance import load_instance
    from matec.relaxation.routing import solve_routes
    from matec.relaxation.vectorised import RelaxationCosts

    instance = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    costs = RelaxationCosts.from_instance(instance)
    # Python's own Ctrl-C handler, as in a shell; a pytest-xdist worker ignores SIGINT, and an
    # ignored signal is (rightly) left alone by the search
    outer = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(4.0, signal.raise_signal, (signal.SIGINT,))
    started = time.perf_counter()
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            solve_routes(costs, {"G1": 1.0}, idle=False, time_limit=60)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, outer)
    assert time.perf_counter() - started < 30


def _small_knapsack():  # noqa: ANN202 - a highspy.Highs
    """A 30-item knapsack HiGHS closes in well under a second."""
    import highspy

    rng = np.random.default_rng(1)
    n = 30
    weights, values = rng.integers(10, 100, n), rng.integers(10, 100, n)
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("time_limit", 30.0)
    cols = np.arange(n, dtype=np.int32)
    for _ in range(n):
        h.addVar(0, 1)
    h.changeColsIntegrality(n, cols, np.array([highspy.HighsVarType.kInteger] * n))
    h.changeColsCost(n, cols, -values.astype(float))
    h.addRow(-highspy.kHighsInf, float(weights.sum() // 3), n, cols, weights.astype(float))
    return h


def _waiting(solver_done) -> bool:  # noqa: ANN001 - the solve's done check
    """A beside task that waits for the solve and does not answer."""
    while not solver_done():
        time.sleep(0.01)
    return False


def test_a_solve_in_a_child_process_reports_what_a_solve_here_does() -> None:
    """The forked child's run (:func:`~matec.milp.child_solve.run_in_child`) of a model gives the
    same status, objective, bound and columns as running it in this process, and leaves no
    process behind."""
    import multiprocessing

    from matec.milp.child_solve import HighsRun, run_in_child

    h = _small_knapsack()
    child = run_in_child(h, _waiting)
    assert not multiprocessing.active_children()
    h.run()
    here = HighsRun.read(h)
    assert child.status == here.status == h.getModelStatus().kOptimal
    assert child.feasible and not child.ended_by_task
    assert child.objective == pytest.approx(here.objective)
    assert child.dual_bound == pytest.approx(here.dual_bound)
    assert child.x is not None and here.x is not None
    assert np.allclose(child.x, here.x)
    assert float(np.dot(-h.getLp().col_cost_, np.round(child.x))) == pytest.approx(-here.objective)


def test_a_task_that_answers_ends_the_child_solve_at_once() -> None:
    """A task answering 0.3 s into a 60 s solve ends the child process: the run is ended (no
    solution, no bound) within seconds and no process is left."""
    import multiprocessing

    from matec.milp.child_solve import run_in_child

    h = _hard_knapsack(60.0)
    seen: list[bool] = []

    def task(solver_done) -> bool:  # noqa: ANN001
        time.sleep(0.3)
        seen.append(solver_done())
        return True

    started = time.perf_counter()
    run = run_in_child(h, task)
    assert time.perf_counter() - started < 10
    assert seen == [False]
    assert run.ended_by_task and not run.feasible and run.dual_bound is None
    assert not multiprocessing.active_children()


def test_a_child_solve_that_dies_is_an_error_not_a_hang() -> None:
    """A child killed before it reports is a RuntimeError naming its exit code (no wait for a
    report that never comes)."""
    import multiprocessing
    import os

    from matec.milp.child_solve import run_in_child

    def kill_the_child(solver_done) -> bool:  # noqa: ANN001
        for child in multiprocessing.active_children():
            os.kill(child.pid, signal.SIGKILL)
        return _waiting(solver_done)

    started = time.perf_counter()
    with pytest.raises(RuntimeError, match="exit code -9"):
        run_in_child(_hard_knapsack(60.0), kill_the_child)
    assert time.perf_counter() - started < 10
    assert not multiprocessing.active_children()


def test_ctrl_c_beside_a_child_solve_ends_the_child_and_reaches_the_caller() -> None:
    """KeyboardInterrupt raised in the beside task reaches the caller, the child ended."""
    import multiprocessing

    from matec.milp.child_solve import run_in_child

    def interrupted(solver_done) -> bool:  # noqa: ANN001, ARG001
        time.sleep(0.2)
        raise KeyboardInterrupt

    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        run_in_child(_hard_knapsack(60.0), interrupted)
    assert time.perf_counter() - started < 10
    assert not multiprocessing.active_children()


def test_a_daemonic_process_solves_in_its_own_thread(monkeypatch) -> None:
    """multiprocessing forbids a daemonic process (a Dask worker) children: there the solve
    stays in HiGHS's thread."""
    import types

    from matec.milp import child_solve

    monkeypatch.setattr(child_solve, "SOLVE_IN_CHILD", True)
    assert child_solve.available()
    daemonic = types.SimpleNamespace(daemon=True)
    monkeypatch.setattr(child_solve.multiprocessing, "current_process", lambda: daemonic)
    assert not child_solve.available()
