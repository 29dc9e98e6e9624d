"""Executors and the solve runner: in-process, process pool, Dask; failures; interrupt + resume."""

from __future__ import annotations

import pytest

from matec.refine.algorithm import bound_table, solve_front
from matec.refine.evaluation import Evaluation, checked_point
from matec.refine.execute import ExecutorSpec, InlineExecutor, SolveRunner, open_executor
from matec.refine.store import ResultStore


def planned(instance, key, mode, settings):  # noqa: ANN001
    """A cheap stand-in for the MILP (plumbing tests only): the planner's validated schedule,
    reported as 'optimal' (a resumed run re-validates stored rows, so points need schedules)."""
    from matec.heuristics.planner import plan
    from matec.scenario import Scenario

    result = plan(instance, Scenario.from_key(instance, key))
    assert result.ok, result.message
    return Evaluation(key, "optimal", (checked_point(instance, result.schedule, "optimal", 0.0),))


def crash_when_a1_starts_with_k1(instance, key, mode, settings):  # noqa: ANN001
    """Like :func:`planned`, but raises for every scenario where A1 starts with K1."""
    if key.startswith("A1:K1,"):
        raise RuntimeError("simulated solver crash")
    return planned(instance, key, mode, settings)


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


def test_runner_asks_for_work_only_when_a_slot_is_free(tiny):
    """With one slot the runner picks, solves and reports one scenario at a time, in order."""
    keys = ["A1:K1|A2:K2,K3", "A1:K2|A2:K1,K3", "A1:K3|A2:K1,K2"]
    picked, done = iter(keys), []

    def fake(instance, key, mode, settings):  # noqa: ANN001
        assert len(done) == keys.index(key)  # the previous one is reported before this starts
        return Evaluation(key, "infeasible")

    runner = SolveRunner(tiny, InlineExecutor(), max_in_flight=1, evaluate=fake)
    runner.drive(lambda: next(picked, None), lambda e: done.append(e.key))
    assert done == keys
    assert (runner.stats.solved, runner.stats.reused) == (3, 0)


def test_failed_solves_in_a_pool_are_recorded_and_the_run_goes_on(reference, tmp_path):
    """Scenarios whose evaluation raises in a worker process become 'error' rows in the store;
    the other solves finish and the front is built from them."""
    store = tmp_path / "r.sqlite"
    result = solve_front(
        reference,
        method="algorithm1",
        workers=2,
        store=store,
        evaluate=crash_when_a1_starts_with_k1,
        bounds=bound_table(reference, "mdtsp"),
    )
    errors = [k for k, e in result.evaluations.items() if e.status == "error"]
    assert errors and all(k.startswith("A1:K1,") for k in errors)
    assert all("simulated solver crash" in result.evaluations[k].message for k in errors)
    assert result.front and not result.exact and set(result.unresolved) == set(errors)
    assert result.stats.failed == len(errors)
    with ResultStore(store) as opened:
        assert opened.count(reference.content_hash) == len(result.evaluations)


class Interrupt(KeyboardInterrupt):
    """What Ctrl-C raises, raised by the test after some solves."""


@pytest.mark.parametrize("workers", [0, 2])
def test_interrupted_run_resumes_with_the_same_front(reference, tmp_path, workers):
    """Stop a run (as Ctrl-C would) after 5 new solves: they are in the store; the resumed run
    reuses them, solves only the rest and finds the front of an uninterrupted run."""
    bounds = bound_table(reference, "mdtsp")
    whole = solve_front(reference, method="prune", workers=workers, evaluate=planned, bounds=bounds)
    seen = []

    def stop_after_five(evaluation: Evaluation) -> None:
        seen.append(evaluation.key)
        if len(seen) == 5:
            raise Interrupt

    store = tmp_path / "r.sqlite"
    with pytest.raises(KeyboardInterrupt):
        solve_front(
            reference,
            method="prune",
            workers=workers,
            evaluate=planned,
            bounds=bounds,
            store=store,
            on_result=stop_after_five,
        )
    with ResultStore(store) as opened:
        stored = opened.count(reference.content_hash)
    assert 5 <= stored < len(whole.evaluations)
    resumed = solve_front(
        reference, method="prune", workers=workers, evaluate=planned, bounds=bounds, store=store
    )
    assert resumed.stats.reused == stored  # every stored solve is used again
    assert resumed.distinct_vectors == whole.distinct_vectors
    assert resumed.stats.solved + resumed.stats.reused == len(resumed.evaluations)


# ----- the real MILP: in-process vs process pool vs Dask -------------------------------------
@pytest.fixture(scope="module")
def tiny_inline(tiny):
    """Bound-and-prune on the tiny instance with the MILP, in process."""
    return solve_front(tiny, method="prune", workers=0)


@pytest.mark.solver
@pytest.mark.parametrize("method", ["prune", "bnb"])
def test_dask_cluster_gives_the_same_front(tiny, tiny_inline, method):
    """A LocalCluster started here (one worker thread, in process: Pyomo model building is not
    thread-safe) solves the scenarios through a scheduler address and finds the in-process
    front, by bound-and-prune and by branch-and-bound; the schedules are valid."""
    distributed = pytest.importorskip("distributed")
    from matec.schedule import schedule_from_dict
    from matec.validator import validate_schedule

    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        result = solve_front(tiny, method=method, scheduler=cluster.scheduler_address)
    assert result.stats.solved == len(result.evaluations) > 0
    assert result.distinct_vectors == tiny_inline.distinct_vectors
    for point in result.front:
        assert validate_schedule(schedule_from_dict(point.schedule), tiny).ok


def test_a_dask_worker_shares_the_machine_among_its_threads():
    """A solve on a Dask worker of 2 threads takes half the machine's memory and cores, as a
    pool worker of 2 does (before, each assumed the whole machine)."""
    distributed = pytest.importorskip("distributed")
    from matec.machine import solves_side_by_side
    from matec.refine.execute import share_dask_worker

    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        assert client.submit(solves_side_by_side, pure=False).result() == 1
        client.submit(share_dask_worker, pure=False).result()
        assert client.submit(solves_side_by_side, pure=False).result() == 2
    share_dask_worker()  # not on a worker: nothing changes here
    assert solves_side_by_side() == 1
