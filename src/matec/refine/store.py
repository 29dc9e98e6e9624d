"""SQLite results store: every finished per-scenario solve is written at once, so runs resume.

A row is keyed by (instance content hash, configuration hash, scenario key). The configuration is
the canonical JSON of everything that changes a solve's answer: the objective mode (``lex`` or
``front``), the solver settings (``SolverSettings.as_dict()`` without ``log_file`` and
``time_limit``) and the name of the evaluate function. Each :meth:`ResultStore.put` commits
immediately (WAL journal), so a run killed at any moment loses at most the solves still running.

The time limit is kept in its own column, because a proven answer does not depend on it. On
resume, stored ``optimal`` and ``infeasible`` results are reused under any time limit; a
``time_limit`` result only when it had at least the time now allowed (so a rerun with a longer
``--time-limit`` solves exactly the unproven scenarios again); ``error`` rows are solved again (an
error may have been transient, e.g. a killed worker).

A store is never trusted blindly: a file that is not SQLite, is damaged, or is another program's
database is refused with one line naming it (:func:`open_store` with ``fresh=True`` sets an
unreadable file aside and starts a new store); a row that cannot be parsed is left out and listed
in :attr:`ResultStore.rejected`, and the runner re-validates every stored schedule against the
instance before it uses a row (:func:`matec.refine.evaluation.recheck`).
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import sys
from collections.abc import Iterable
from dataclasses import asdict, is_dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from matec.errors import MatecInputError
from matec.refine.evaluation import Evaluation, SolvedPoint
from matec.vocabulary import PROVEN_STATUSES

IGNORED_SETTINGS = ("log_file", "time_limit")

SCHEMA = """
CREATE TABLE IF NOT EXISTS solves (
    instance_hash TEXT NOT NULL,
    config_hash   TEXT NOT NULL,
    scenario      TEXT NOT NULL,
    status        TEXT NOT NULL,
    points        TEXT NOT NULL,
    wall          REAL NOT NULL,
    message       TEXT NOT NULL,
    stats         TEXT NOT NULL,
    config        TEXT NOT NULL,
    instance_name TEXT NOT NULL,
    written       TEXT NOT NULL,
    time_limit    REAL,
    PRIMARY KEY (instance_hash, config_hash, scenario)
)
"""


def settings_dict(settings: Any) -> dict[str, Any]:
    """The result-relevant fields of solver settings (``None`` -> ``{}``)."""
    if settings is None:
        return {}
    if hasattr(settings, "as_dict"):
        data = dict(settings.as_dict())
    elif is_dataclass(settings) and not isinstance(settings, type):
        data = asdict(settings)
    else:
        data = dict(settings)
    return {k: v for k, v in data.items() if k not in IGNORED_SETTINGS}


def config_of(mode: str, settings: Any, evaluator: str) -> dict[str, Any]:
    """The configuration of a solve: the key part (mode, settings, evaluator) and its time limit."""
    limit = getattr(settings, "time_limit", None)
    if isinstance(settings, dict):
        limit = settings.get("time_limit")
    return {
        "mode": mode,
        "settings": settings_dict(settings),
        "evaluator": evaluator,
        "time_limit": limit,
    }


def config_hash(config: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of a configuration (its time limit left out)."""
    identity = {k: v for k, v in config.items() if k != "time_limit"}
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def reusable(status: str, stored_limit: float | None, wanted_limit: float | None) -> bool:
    """May a stored result stand in for a new solve under ``wanted_limit`` seconds?"""
    if status in PROVEN_STATUSES:
        return True
    if status == "time_limit":
        return stored_limit is None or (wanted_limit is not None and stored_limit >= wanted_limit)
    return False


COLUMNS = "scenario, status, points, wall, message, stats, time_limit"


def _evaluation(row: tuple[Any, ...]) -> tuple[Evaluation, float | None]:
    key, status, points, wall, message, stats, limit = row
    solved = tuple(SolvedPoint.from_dict(p) for p in json.loads(points))
    evaluation = Evaluation(key, status, solved, wall, message, json.loads(stats), from_store=True)
    return evaluation, limit


class UnreadableStore(MatecInputError):
    """The store file is not a readable SQLite database (garbage, truncated, damaged)."""

    def __init__(self, path: Path, reason: str) -> None:
        self.path = path
        self.cause = reason
        super().__init__(
            "--store",
            f"{str(path)!r} is not a readable results store ({reason}); "
            "move or delete it, give another --store, or run again with --fresh "
            "(which sets it aside)",
        )


class ResultStore:
    """Finished solves of any number of instances and configurations in one SQLite file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.rejected: list[tuple[str, str]] = []  # (scenario key, why) of unparsable rows
        if self.path.is_dir():
            raise MatecInputError("--store", f"{str(self.path)!r} is a folder; give a file name")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(self.path, timeout=30)
        except sqlite3.Error as exc:
            raise MatecInputError("--store", f"cannot open {str(self.path)!r} ({exc})") from None
        try:
            self._open()
        except sqlite3.DatabaseError as exc:
            self._db.close()
            if isinstance(exc, sqlite3.OperationalError) and "locked" in str(exc):
                raise MatecInputError(
                    "--store",
                    f"{str(self.path)!r} is locked by another "
                    "process; wait for it or give another --store",
                ) from None
            if isinstance(exc, sqlite3.OperationalError) and "readonly" in str(exc):
                raise MatecInputError(
                    "--store", f"{str(self.path)!r} cannot be written ({exc}); give another --store"
                ) from None
            raise UnreadableStore(self.path, str(exc)) from None

    def _open(self) -> None:
        """Check the file is an intact SQLite database of ours, create the table if new."""
        if self._db.execute("PRAGMA quick_check").fetchone()[0] != "ok":
            raise sqlite3.DatabaseError("database disk image is malformed")
        tables = {
            row[0] for row in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }
        if tables and "solves" not in tables:
            self._db.close()
            raise MatecInputError(
                "--store",
                f"{str(self.path)!r} is a SQLite database but not "
                "a matec results store; give another --store",
            )
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute(SCHEMA)
        columns = {row[1] for row in self._db.execute("PRAGMA table_info(solves)")}
        if "time_limit" not in columns:  # a store written before the column existed
            self._db.execute("ALTER TABLE solves ADD COLUMN time_limit REAL")
        self._db.commit()

    def _rows(self, sql: str, args: tuple[Any, ...]) -> list[tuple[Any, ...]]:
        try:
            return self._db.execute(sql, args).fetchall()
        except sqlite3.DatabaseError as exc:
            raise UnreadableStore(self.path, str(exc)) from None

    def _parsed(self, rows: list[tuple[Any, ...]]) -> list[tuple[Evaluation, float | None]]:
        """Rows as evaluations; a row that does not parse is recorded in :attr:`rejected`."""
        out = []
        for row in rows:
            try:
                out.append(_evaluation(row))
            except (ValueError, TypeError, KeyError, AttributeError) as exc:
                self.rejected.append((str(row[0]), f"unreadable row ({type(exc).__name__})"))
        return out

    def close(self) -> None:
        """Close the database connection."""
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def put(
        self, instance_hash: str, instance_name: str, config: dict[str, Any], evaluation: Evaluation
    ) -> None:
        """Write (or replace) one finished solve and commit at once."""
        points = json.dumps([p.as_dict() for p in evaluation.points], separators=(",", ":"))
        self._db.execute(
            "INSERT OR REPLACE INTO solves VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                instance_hash,
                config_hash(config),
                evaluation.key,
                evaluation.status,
                points,
                float(evaluation.wall),
                evaluation.message,
                json.dumps(evaluation.stats, default=str),
                json.dumps(config, sort_keys=True, default=str),
                instance_name,
                datetime.now(UTC).isoformat(timespec="seconds"),
                config.get("time_limit"),
            ),
        )
        self._db.commit()

    def get_many(
        self,
        instance_hash: str,
        config: dict[str, Any],
        keys: Iterable[str] | None = None,
        *,
        reusable_only: bool = True,
    ) -> dict[str, Evaluation]:
        """Stored evaluations of one instance and configuration (optionally only these keys)."""
        rows = self._rows(
            f"SELECT {COLUMNS} FROM solves WHERE instance_hash=? AND config_hash=?",
            (instance_hash, config_hash(config)),
        )
        self.rejected = []  # of this read only
        wanted = None if keys is None else set(keys)
        limit = config.get("time_limit")
        return {
            e.key: e
            for e, stored_limit in self._parsed(rows)
            if (wanted is None or e.key in wanted)
            and (not reusable_only or reusable(e.status, stored_limit, limit))
        }

    def get(self, instance_hash: str, config: dict[str, Any], key: str) -> Evaluation | None:
        """One stored, reusable evaluation, or ``None``."""
        parsed = self._parsed(
            self._rows(
                f"SELECT {COLUMNS} FROM solves "
                "WHERE instance_hash=? AND config_hash=? AND scenario=?",
                (instance_hash, config_hash(config), key),
            )
        )
        if not parsed:
            return None
        evaluation, stored_limit = parsed[0]
        return (
            evaluation
            if reusable(evaluation.status, stored_limit, config.get("time_limit"))
            else None
        )

    def count(self, instance_hash: str | None = None, config: dict[str, Any] | None = None) -> int:
        """Number of stored rows (of one instance / configuration when given)."""
        sql, args = "SELECT COUNT(*) FROM solves", []
        clauses = []
        if instance_hash is not None:
            clauses.append("instance_hash=?")
            args.append(instance_hash)
        if config is not None:
            clauses.append("config_hash=?")
            args.append(config_hash(config))
        if clauses:
            sql += " WHERE " + " AND ".join(clauses)
        return int(self._rows(sql, tuple(args))[0][0])


def _set_aside(path: Path) -> Path:
    """Rename an unreadable store (and its journal files) to a free ``<name>.unreadable[-n]``."""
    n = 0
    while True:
        aside = path.with_name(f"{path.name}.unreadable{f'-{n}' if n else ''}")
        if not aside.exists():
            break
        n += 1
    path.rename(aside)
    for suffix in ("-wal", "-shm"):
        journal = path.with_name(path.name + suffix)
        if journal.is_file():
            journal.rename(aside.with_name(aside.name + suffix))
    return aside


def open_store(path: str | Path, *, fresh: bool = False) -> ResultStore:
    """Open (or create) the store at ``path``; a bad file is one clear error.

    With ``fresh=True`` (stored results are not wanted) an unreadable file is renamed to
    ``<name>.unreadable`` — kept, not deleted — and a new store is started in its place.
    """
    path = Path(path)
    try:
        return ResultStore(path)
    except UnreadableStore as exc:
        if not fresh:
            raise
        aside = _set_aside(path)
        print(
            f"matec: warning: results store {str(path)!r} was unreadable ({exc.cause}); moved "
            f"it to {str(aside)!r} and started a new one",
            file=sys.stderr,
        )
        return ResultStore(path)
