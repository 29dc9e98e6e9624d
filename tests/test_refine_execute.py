"""Executors and the solve runner: in-process, process pool, Dask; failures; interrupt + resume."""

from __future__ import annotations

import pytest

from matec.refine.algorithm import solve_front
from matec.refine.evaluation import Evaluation
from matec.refine.execute import ExecutorSpec, InlineExecutor, SolveRunner, open_executor
from matec.refine.store import ResultStore


def explode_on_k1_first(instance, key, mode, settings):  # noqa: ANN001
    """An evaluate function that fails for every scenario where A1 starts with K1."""
    if key.startswith("A1:K1"):
        raise RuntimeError("simulated solver crash")
    from matec.refine.evaluation import milp_evaluate

    return milp_evaluate(instance, key, mode, settings)


def test_inline_executor_runs_at_once_and_keeps_exceptions():
    """The in-process executor returns finished futures; exceptions stay in the future."""
    executor = InlineExecutor()
    assert executor.submit(pow, 2, 5).result() == 32
    failed = executor.submit(int, "x")
    assert isinstance(failed.exception(), ValueError)


def test_open_executor_in_process_and_pool():
    """workers=0 is in-process with one slot; workers=2 a process pool with two slots."""
    with open_executor(ExecutorSpec(workers=0)) as (executor, slots):
        assert isinstance(executor, InlineExecutor) and slots == 1
    with open_executor(ExecutorSpec(workers=2)) as (executor, slots):
        assert slots == 2
        assert sorted(executor.map(abs, [-3, 2])) == [2, 3]


def test_runner_keeps_at_most_max_in_flight(tiny):
    """The runner never asks for more scenarios than it has free slots."""
    in_flight = []
    picked = iter(["A1:K1|A2:K2,K3", "A1:K2|A2:K1,K3", "A1:K3|A2:K1,K2"])

    def fake(instance, key, mode, settings):  # noqa: ANN001
        return Evaluation(key, "infeasible")

    runner = SolveRunner(tiny, InlineExecutor(), max_in_flight=1, evaluate=fake)
    runner.drive(lambda: next(picked, None), lambda e: in_flight.append(e.key))
    assert in_flight == ["A1:K1|A2:K2,K3", "A1:K2|A2:K1,K3", "A1:K3|A2:K1,K2"]
    assert runner.stats.solved == 3 and runner.stats.reused == 0
