"""Running per-scenario solves: executors (in-process, process pool, Dask) and the solve runner.

The solves of the refinement are independent, so they go through a :mod:`concurrent.futures`
executor: :class:`InlineExecutor` (``workers=0``: in this process, for debugging and small tests),
a local :class:`~concurrent.futures.ProcessPoolExecutor` (``workers=N``, the default) or a Dask
distributed cluster (``scheduler="tcp://host:8786"``, via ``Client.get_executor()``).

:class:`SolveRunner` keeps up to ``max_in_flight`` solves running, serves stored results from the
:class:`~matec.refine.store.ResultStore` without solving, and writes every finished solve to the
store *at once* (from the main process, as results arrive), so an interrupted run loses nothing.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.machine import share_machine
from matec.refine.evaluation import Evaluate, Evaluation, milp_evaluate, recheck
from matec.refine.store import ResultStore, config_of


class InlineExecutor(Executor):
    """Runs each submitted call at once in the calling process (no parallelism)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # KeyboardInterrupt must reach the caller
            if isinstance(exc, KeyboardInterrupt):
                raise
            future.set_exception(exc)
        return future


def _init_worker(parent: int, workers: int = 1) -> None:
    """Worker initializer: Ctrl-C is the main process's business (it stops the workers); SIGTERM
    ends the worker at once; the worker ends when its parent ``parent`` dies, even by kill -9
    (Linux: the kernel's parent-death signal; elsewhere a watchdog thread polling the parent);
    and its solves may use ``1 / workers`` of the available memory and cores, since its
    ``workers`` siblings solve at the same time."""
    share_machine(workers)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent)


PR_SET_PDEATHSIG = 1
PARENT_POLL_SECONDS = 0.5


def _die_with_parent(parent: int) -> None:
    """End this process when process ``parent`` is gone."""
    with contextlib.suppress(OSError, AttributeError):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="matec-parent-watchdog", daemon=True).start()


def _pool_context() -> multiprocessing.context.BaseContext:
    """``fork`` where available (fast start, nothing to re-import), else ``spawn``."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


@dataclass
class ExecutorSpec:
    """Where solves run: ``scheduler`` (Dask address) wins over ``workers`` (0 = in-process)."""

    workers: int = field(default_factory=lambda: max(1, os.cpu_count() or 1))
    scheduler: str | None = None

    @property
    def parallelism(self) -> int:
        """How many solves to keep in flight (Dask: its total worker threads)."""
        return max(1, self.workers)

    def describe(self) -> str:
        """One line for the report."""
        if self.scheduler:
            return f"dask scheduler {self.scheduler}"
        return "in-process" if self.workers == 0 else f"process pool, {self.workers} worker(s)"


@contextlib.contextmanager
def open_executor(spec: ExecutorSpec) -> Iterator[tuple[Executor, int]]:
    """An executor for ``spec`` and the number of solves to keep in flight; shut down on exit.

    On an exception (including Ctrl-C) pending solves are cancelled and pool workers are
    terminated rather than waited for.
    """
    if spec.scheduler:
        client = _dask_client(spec.scheduler)
        try:
            threads = sum(client.nthreads().values()) or 1
            yield client.get_executor(), threads
        finally:
            client.close()
        return
    if spec.workers == 0:
        yield InlineExecutor(), 1
        return
    pool = ProcessPoolExecutor(
        spec.workers,
        mp_context=_pool_context(),
        initializer=_init_worker,
        initargs=(os.getpid(), spec.workers),
    )
    try:
        yield pool, spec.workers
    except BaseException:
        terminate_pool(pool)
        raise
    else:
        pool.shutdown(wait=True)


def check_scheduler_address(address: str) -> None:
    """A Dask scheduler address a client can try: a known scheme and, for tcp and tls, a host and
    a port from 1 to 65535 (a malformed one used to leave a half-made client that hung 20 s and
    printed a traceback at exit)."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import backends

    scheme = address.split("://", 1)[0] if "://" in address else "tcp"
    if scheme not in backends:
        raise MatecInputError(
            "--scheduler",
            f"unknown address scheme {scheme!r} in {address!r} "
            f"(known: {', '.join(sorted(backends))})",
        )
    if scheme in ("tcp", "tls"):
        try:
            _, port = parse_host_port(parse_address(address)[1])
        except ValueError:
            port = 0
        if not 1 <= int(port) <= 65535:
            raise MatecInputError(
                "--scheduler", f"{address!r} needs a host and a port, e.g. tcp://10.0.0.1:8786"
            )


def _dask_client(address: str) -> Any:
    """A Dask client of the scheduler at ``address``; clear errors when that is impossible."""
    try:
        from distributed import Client
    except ModuleNotFoundError:
        raise MatecInputError(
            "--scheduler", 'needs Dask: pip install "matec[distributed]"'
        ) from None
    check_scheduler_address(address)
    try:
        return Client(address, set_as_default=False, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise MatecInputError("--scheduler", f"cannot reach {address!r} ({exc})") from None


def terminate_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a process pool now: cancel what waits, kill what runs."""
    processes = list(getattr(pool, "_processes", {}).values())  # no public API before 3.14
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(Exception):
            process.terminate()
    for process in processes:
        with contextlib.suppress(Exception):
            process.join(timeout=5)


def run_one(
    evaluate: Evaluate, instance: Instance, key: str, mode: str, settings: Any
) -> Evaluation:
    """The unit of work shipped to an executor: one scenario's solve(s)."""
    share_dask_worker()
    return evaluate(instance, key, mode, settings)


def share_dask_worker() -> None:
    """On a Dask worker, give each solve ``1 / threads`` of the machine (:func:`share_machine`:
    the worker's threads solve side by side, as a pool's workers do); elsewhere nothing."""
    if "distributed" not in sys.modules:  # no Dask worker imports nothing of it
        return
    from distributed import get_worker

    try:
        worker = get_worker()
    except ValueError:  # not in a Dask worker
        return
    share_machine(worker.state.nthreads)


class DeadlineReached(Exception):  # noqa: N818 - a signal, not an error
    """:meth:`SolveRunner.drive` passed its deadline; ``keys`` were still being solved."""

    def __init__(self, keys: list[str]) -> None:
        super().__init__(f"deadline reached with {len(keys)} solve(s) running")
        self.keys = keys


Pick = Callable[[], "str | None"]
Done = Callable[[Evaluation], None]


@dataclass
class RunStats:
    """What a runner did: new solves, results reused from the store, failures, stored rows that
    failed re-validation."""

    solved: int = 0
    reused: int = 0
    failed: int = 0
    rejected: int = 0
    solve_seconds: float = 0.0


class SolveRunner:
    """Evaluates scenarios through an executor, with the results store in front of it.

    ``drive(pick, done)`` asks ``pick()`` for the next scenario key whenever a slot is free
    (``None`` = nothing more for now) and calls ``done(evaluation)`` in the main process for
    every result, in completion order. ``pick`` is called again after each result, so a caller
    can prune its queue with what it has learnt (the bound-and-prune method).

    ``on_result`` (optional) is called for every result after it has been stored
    (``evaluation.from_store`` tells a reused one): the CLI's progress bar, the tests'
    interruption hook. The methods call ``on_total(n)`` (optional) whenever they know better how
    many evaluations the run will need.
    """

    def __init__(
        self,
        instance: Instance,
        executor: Executor,
        *,
        max_in_flight: int = 1,
        evaluate: Evaluate = milp_evaluate,
        mode: str = "lex",
        settings: Any = None,
        store: ResultStore | None = None,
        fresh: bool = False,
        on_result: Callable[[Evaluation], None] | None = None,
        on_total: Callable[[int], None] | None = None,
    ) -> None:
        self.instance = instance
        self.executor = executor
        self.max_in_flight = max(1, max_in_flight)
        self.evaluate = evaluate
        self.mode = mode
        self.settings = settings
        self.store = store
        self.on_result = on_result
        self.on_total = on_total
        self.config = config_of(mode, settings, f"{evaluate.__module__}.{evaluate.__qualname__}")
        self.stats = RunStats()
        self._cached: dict[str, Evaluation] = {}
        if store is not None and not fresh:
            self._cached = self._trusted(store.get_many(instance.content_hash, self.config))

    def _trusted(self, stored: dict[str, Evaluation]) -> dict[str, Evaluation]:
        """The stored evaluations that pass :func:`recheck`; the others are solved again."""
        assert self.store is not None
        rejected = list(self.store.rejected)
        trusted = {}
        for key, evaluation in stored.items():
            try:
                reason = recheck(self.instance, evaluation)
            except Exception as exc:  # noqa: BLE001 - a row that breaks the check is not trusted
                reason = f"cannot be checked ({type(exc).__name__}: {exc})"
            if reason is None:
                trusted[key] = evaluation
            else:
                rejected.append((key, reason))
        self.stats.rejected = len(rejected)
        if rejected:
            key, reason = rejected[0]
            print(
                f"matec: warning: {len(rejected)} stored result(s) in {str(self.store.path)!r} "
                f"failed re-validation and are solved again (first: {key}: {reason})",
                file=sys.stderr,
            )
        return trusted

    @property
    def stored_keys(self) -> set[str]:
        """Keys whose results were found in the store at start."""
        return set(self._cached)

    def announce_total(self, total: int) -> None:
        """Tell the progress display how many evaluations the run expects (may change)."""
        if self.on_total is not None:
            self.on_total(total)

    def drive(self, pick: Pick, done: Done, *, deadline: float | None = None) -> None:
        """Run until ``pick`` has nothing more and every submitted solve has finished.

        ``deadline`` (a ``time.perf_counter()`` value): raise :class:`DeadlineReached` when it
        passes with solves still running (they are cancelled; a caller leaving the executor's
        context then stops the workers).
        """
        in_flight: dict[Future, tuple[str, float]] = {}
        try:
            while True:
                while len(in_flight) < self.max_in_flight and (key := pick()) is not None:
                    cached = self._cached.pop(key, None)
                    if cached is not None:
                        self.stats.reused += 1
                        if self.on_result is not None:
                            self.on_result(cached)
                        done(cached)
                        continue
                    future = self.executor.submit(
                        run_one, self.evaluate, self.instance, key, self.mode, self.settings
                    )
                    in_flight[future] = (key, time.perf_counter())
                if not in_flight:
                    return
                left = None if deadline is None else max(0.0, deadline - time.perf_counter())
                finished, _ = wait(list(in_flight), timeout=left, return_when=FIRST_COMPLETED)
                if not finished:
                    raise DeadlineReached(sorted(key for key, _ in in_flight.values()))
                for future in finished:
                    key, started = in_flight.pop(future)
                    evaluation = self._collect(future, key, started)
                    done(evaluation)
        except BaseException:
            for future in in_flight:
                future.cancel()
            raise

    def _collect(self, future: Future, key: str, started: float) -> Evaluation:
        try:
            evaluation = future.result()
        except BrokenProcessPool:
            raise
        except Exception as exc:  # noqa: BLE001 - recorded, the run goes on
            evaluation = Evaluation(
                key,
                "error",
                (),
                time.perf_counter() - started,
                message=f"{type(exc).__name__}: {exc}",
            )
        self.stats.solved += 1
        self.stats.solve_seconds += evaluation.wall
        if evaluation.status == "error":
            self.stats.failed += 1
        if self.store is not None:
            self.store.put(self.instance.content_hash, self.instance.name, self.config, evaluation)
        if self.on_result is not None:
            self.on_result(evaluation)
        return evaluation
