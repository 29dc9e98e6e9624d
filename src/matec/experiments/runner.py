"""Run a protocol's tasks locally (a process pool) or on a Dask cluster, into CSV files.

Every finished task's rows are appended to ``<table>.csv`` in the output folder at once, then its id
to ``tasks.csv``: a task is done when it is in ``tasks.csv``, and rows of a task that is not (an
interrupted write) are ignored when reading. Running the same protocol into the same folder again
first removes those rows (the task runs again, so its rows are never there twice), then runs only
the tasks not done yet, so an interrupted run loses nothing already computed. The folder's
``protocol.json`` says which protocol its files belong to; another protocol, or a damaged file,
is refused.

Where the tasks run
    ``scheduler="tcp://host:8786"``: one Dask task per (set, arm, seed, combination) run, per
    priority-rule combination and per bound set, on the cluster's workers (``dask scheduler`` /
    ``dask worker``; every worker needs this package installed); ``workers > 1``: a local process
    pool; ``workers == 1``: in this process.
"""

from __future__ import annotations

import csv
import json
import os
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from matec.errors import MatecError, MatecInputError
from matec.experiments.protocol import Protocol
from matec.experiments.tasks import TABLES, Rows, Task, protocol_tasks, run_task

PROTOCOL_FILE = "protocol.json"
TASKS_FILE = "tasks.csv"
#: seconds to wait for a Dask scheduler before giving up
CONNECT_TIMEOUT = 20


class TaskFailed(MatecError):
    """A task raised: its id and the error (one argument, so it crosses process boundaries)."""


def timed_task(task: Task) -> tuple[Task, Rows, float]:
    """Run a task and measure it (what a worker executes); an error names the task."""
    started = time.perf_counter()
    try:
        rows = run_task(task)
    except Exception as exc:  # noqa: BLE001 - re-raised with the task's id, picklable
        raise TaskFailed(f"task {task.id} failed: {type(exc).__name__}: {exc}") from None
    return task, rows, time.perf_counter() - started


class ResultFolder:
    """The CSV files of one protocol run (module docstring)."""

    def __init__(self, folder: Path, protocol: Protocol) -> None:
        self.folder = folder
        self.protocol = protocol
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise MatecInputError("--out", f"cannot create {folder}: {exc.strerror}") from None
        marker = folder / PROTOCOL_FILE
        if marker.exists():
            written = read_marker(marker, "--out")
            if written != json.loads(json.dumps(protocol.to_dict())):
                raise MatecInputError(
                    "--out",
                    f"{folder} holds the files of protocol {written.get('name')!r} with other "
                    "settings; choose another folder",
                )
        else:
            try:
                marker.write_text(json.dumps(protocol.to_dict(), indent=1) + "\n", encoding="utf-8")
            except OSError as exc:
                raise MatecInputError(
                    "--out", f"cannot write to {folder}: {exc.strerror}"
                ) from None
        self._drop_unfinished()

    def done(self) -> set[str]:
        """Ids of the finished tasks."""
        return {row[0] for row in _rows(self.folder / TASKS_FILE, "task")[1:]}

    def _drop_unfinished(self) -> None:
        """Remove the rows of tasks not in ``tasks.csv`` (and torn lines) from every table: such
        a task runs again now, and its rows must not be there twice."""
        done = self.done()
        for table in (*TABLES, TASKS_FILE.removesuffix(".csv")):
            path = self.folder / f"{table}.csv"
            rows = _rows(path, "task")
            if not rows:
                continue
            header, body = rows[0], rows[1:]
            column = header.index("task")
            kept = [r for r in body if len(r) == len(header) and r[column] in done]
            if len(kept) == len(body) and path.read_bytes().endswith(b"\n"):
                continue
            partial = path.with_name(path.name + ".partial")
            with partial.open("w", newline="", encoding="utf-8") as file:
                csv.writer(file, lineterminator="\n").writerows([header, *kept])
            os.replace(partial, path)

    def record(self, task: Task, rows: Rows, seconds: float) -> None:
        """Append a finished task's rows, then mark it done (with its wall time)."""
        for table, records in rows.items():
            if records:
                self._append(table, records)
        kind = type(task).__name__.removesuffix("Task").lower()
        row = {"task": task.id, "kind": kind, "seconds": round(seconds, 3)}
        self._append(TASKS_FILE.removesuffix(".csv"), [row])

    def _append(self, table: str, records: list[dict[str, Any]]) -> None:
        """The rows in one write (an interruption leaves all of them or none of them)."""
        path = self.folder / f"{table}.csv"
        fresh = not path.exists() or path.stat().st_size == 0
        text = pd.DataFrame(records).to_csv(header=fresh, index=False)
        with path.open("a", encoding="utf-8", newline="") as file:
            file.write(text)


def read_marker(marker: Path, option: str) -> dict[str, Any]:
    """The protocol a folder's ``protocol.json`` names; a damaged file is an input error of
    ``option`` naming it."""
    try:
        written = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else str(exc)
        raise MatecInputError(
            option, f"{marker} is not a protocol file this runner wrote ({reason})"
        ) from None
    if not isinstance(written, dict):
        raise MatecInputError(option, f"{marker} is not a protocol file this runner wrote")
    return written


def check_finished(folder: Path, protocol: Protocol) -> None:
    """Refuse a run that has not finished every task of its protocol (its tables would compare
    arms, sets and seeds on unequal samples): one line with how far it got and how to resume."""
    done = {row[0] for row in _rows(folder / TASKS_FILE, "task", "--results")[1:]}
    tasks = protocol_tasks(protocol)
    todo = [task.id for task in tasks if task.id not in done]
    if todo:
        raise MatecInputError(
            "--results",
            f"{folder} is an unfinished run of protocol {protocol.name!r} ({len(tasks) - len(todo)}"
            f" of {len(tasks)} tasks done); resume it with `scripts/experiments.py run "
            f"--protocol {protocol.name} --out {folder}`",
        )


def _rows(path: Path, column: str, option: str = "--out") -> list[list[str]]:
    """A result CSV's rows, header first ([] when absent); a file without ``column`` in its
    header, or unreadable, is an input error of ``option`` naming it."""
    if not path.exists():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as file:
            rows = list(csv.reader(file))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else str(exc)
        raise MatecInputError(option, f"cannot read {path} ({reason})") from None
    if rows and column not in rows[0]:
        raise MatecInputError(
            option, f"{path} is not a result table of this runner (no {column!r} column)"
        )
    return rows


def read_table(folder: Path, table: str) -> pd.DataFrame:
    """One table of a result folder, rows of finished tasks only."""
    if table not in TABLES:
        raise ValueError(f"unknown table {table!r}; one of {TABLES}")
    path = folder / f"{table}.csv"
    if not path.exists():
        return pd.DataFrame()
    frame = pd.read_csv(path, keep_default_na=False, na_values=[""])
    done_path = folder / TASKS_FILE
    done = set(pd.read_csv(done_path)["task"]) if done_path.exists() else set()
    return frame[frame["task"].isin(done)].reset_index(drop=True)


def _local(tasks: list[Task], workers: int) -> Iterator[tuple[Task, Rows, float]]:
    if workers == 1:
        for task in tasks:
            yield timed_task(task)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from matec.refine.execute import terminate_pool

    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = [pool.submit(timed_task, task) for task in tasks]
        try:
            for future in as_completed(futures):
                yield future.result()
        except BaseException:  # Ctrl-C, SIGTERM, a failed task: the running tasks are stopped
            terminate_pool(pool)  # (cancelling only the waiting ones left Ctrl-C waiting for them)
            raise


def _dask(tasks: list[Task], scheduler: str) -> Iterator[tuple[Task, Rows, float]]:
    try:
        from distributed import Client, as_completed
    except ModuleNotFoundError:
        raise MatecInputError(
            "--scheduler", "needs Dask: pip install 'matec[distributed]'"
        ) from None
    from matec.refine.execute import check_scheduler_address

    check_scheduler_address(scheduler)
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        raise MatecInputError(
            "--scheduler", f"no Dask scheduler at {scheduler} ({type(exc).__name__}: {exc})"
        ) from None
    try:
        futures = [
            client.submit(timed_task, task, pure=False, priority=len(tasks) - i)
            for i, task in enumerate(tasks)
        ]
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()


def pending_tasks(protocol: Protocol, out: Path) -> list[Task]:
    """The protocol's tasks not yet done in ``out`` (read only: nothing is created)."""
    done = {row[0] for row in _rows(out / TASKS_FILE, "task")[1:]}
    return [task for task in protocol_tasks(protocol) if task.id not in done]


def execute(
    protocol: Protocol,
    out: Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
) -> int:
    """Run every task of ``protocol`` not yet done in ``out``; returns how many ran."""
    if workers < 1:
        raise MatecInputError("--workers", f"must be at least 1, got {workers}")
    todo = pending_tasks(protocol, out)
    folder = ResultFolder(out, protocol)
    done = folder.done()
    results: Iterable[tuple[Task, Rows, float]] = (
        _dask(todo, scheduler) if scheduler else _local(todo, workers)
    )
    bar = tqdm(
        total=len(todo) + len(done),
        initial=len(done),
        desc=protocol.name,
        unit="task",
        file=sys.stderr,
        disable=not progress,
    )
    try:
        for task, rows, seconds in results:
            folder.record(task, rows, seconds)
            bar.set_postfix_str(task.id[-48:], refresh=False)
            bar.update(1)
    finally:
        bar.close()
    return len(todo)
