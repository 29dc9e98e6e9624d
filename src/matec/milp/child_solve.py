"""A HiGHS run in a forked child process, which ends at once when it is no longer wanted.

HiGHS 1.16 looks at its interrupt callbacks in the MIP's branch-and-bound and in a plain LP's
simplex, not inside the MIP's root LP: a solve cancelled there goes on for as long as that LP
takes (7 s of a 22 s lexicographic solve, models/staged.md, "Where the slowest lexicographic
scenario waits"; this module: "A solve that ends at once"). Where a search runs beside the
solve (:func:`matec.milp.solvers.beside`) and proves the level first, the solve is moot; run in
a child process forked from this one, it is ended with a signal. The fork copies the model, its
options and its MIP start as they stand: nothing is serialised on the way in, and only the
run's status, values and column values come back.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

#: run a beside solve in a forked child (where the platform forks); False: in HiGHS's own
#: thread, cancelled when HiGHS next looks (benchmark variant ``thread``)
SOLVE_IN_CHILD = hasattr(os, "fork") and sys.platform.startswith("linux")

#: the message of a run ended because the search beside it answered
ENDED = "interrupted: the search beside the solve answered (its process ended)"


@dataclass(frozen=True)
class HighsRun:
    """What a finished (or ended) HiGHS run reports: its model status and the text HiGHS gives
    it, whether it holds a feasible solution, the objective, the MIP dual bound and the column
    values (None without a solution)."""

    status: Any  # a highspy.HighsModelStatus
    message: str
    feasible: bool
    objective: float | None
    dual_bound: float | None
    x: np.ndarray | None

    def __post_init__(self) -> None:
        if self.feasible != (self.x is not None):
            raise ValueError("a run holds column values exactly when it has a feasible solution")

    @property
    def ended_by_task(self) -> bool:
        """Was the run ended because the task beside it answered (:meth:`ended`)?"""
        return self.message == ENDED

    @classmethod
    def read(cls, h: Any) -> HighsRun:
        """The run that ``h`` (a ``highspy.Highs``) has just finished."""
        import highspy

        status = h.getModelStatus()
        info = h.getInfo()
        feasible = info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible
        bound = info.mip_dual_bound
        return cls(
            status,
            h.modelStatusToString(status),
            feasible,
            info.objective_function_value if feasible else None,
            bound if abs(bound) < 1e30 else None,
            np.array(h.getSolution().col_value) if feasible else None,
        )

    @classmethod
    def ended(cls) -> HighsRun:
        """A run ended from outside before it reported: no solution, no bound."""
        import highspy

        return cls(highspy.HighsModelStatus.kInterrupt, ENDED, False, None, None, None)


def available() -> bool:
    """May this process run a solve in a child (:data:`SOLVE_IN_CHILD`, and not itself a
    daemonic process, which multiprocessing forbids to have children: a Dask worker's)?"""
    return SOLVE_IN_CHILD and not multiprocessing.current_process().daemon


def _die_with_parent() -> None:
    """Ask Linux to kill this process when its parent dies (an orphaned solve would run on to
    its time limit)."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)


def _child(h: Any, sender: Any) -> None:
    """The child's work: run ``h`` and send back its :class:`HighsRun` (or the error's text).
    Ctrl-C reaches the parent, which ends this process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    try:
        h.HandleUserInterrupt = False  # no Python signal checks in here: the parent ends it
        h.run()
        sender.send(HighsRun.read(h))
    except BaseException as error:  # noqa: BLE001 - reported to the parent, never raised here
        sender.send(f"{type(error).__name__}: {error}")
    finally:
        sender.close()


def run_in_child(h: Any, task: Any) -> HighsRun:
    """Run ``h`` (a ``highspy.Highs``) in a forked child while this thread runs ``task`` (the
    :data:`~matec.milp.solvers.BesideTask` of a beside block, called with a check that is true
    once the child has reported). The task's True ends the child at once and gives
    :meth:`HighsRun.ended`; so does any exception here (Ctrl-C), which is raised again. A child
    that dies without reporting is a RuntimeError naming its exit code."""
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(target=_child, args=(h, sender), daemon=True)
    child.start()
    sender.close()
    try:
        if task(lambda: receiver.poll() or not child.is_alive()):
            return HighsRun.ended()
        return _report(receiver, child)
    finally:
        if child.is_alive():
            child.kill()
        child.join()
        receiver.close()


def _report(receiver: Any, child: Any) -> HighsRun:
    """The child's report, waited for (in short polls, so that signals reach this thread)."""
    while not receiver.poll(0.1):
        if not child.is_alive() and not receiver.poll():
            raise RuntimeError(f"the HiGHS solve process ended with exit code {child.exitcode}")
    try:
        report = receiver.recv()
    except EOFError:
        child.join()
        raise RuntimeError(
            f"the HiGHS solve process ended with exit code {child.exitcode}"
        ) from None
    if isinstance(report, str):
        raise RuntimeError(f"the HiGHS solve failed in its process: {report}")
    return report
