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
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
from collections.abc import Iterable
from dataclasses import asdict, is_dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from matec.refine.evaluation import Evaluation, SolvedPoint

PROVEN = ("optimal", "infeasible")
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
    elif is_dataclass(settings):
        data = asdict(settings)
    else:
        data = dict(settings)
    return {k: v for k, v in data.items() if k not in IGNORED_SETTINGS}


def config_of(mode: str, settings: Any, evaluator: str) -> dict[str, Any]:
    """The configuration of a solve: the key part (mode, settings, evaluator) and its time limit."""
    limit = getattr(settings, "time_limit", None)
    if isinstance(settings, dict):
        limit = settings.get("time_limit")
    return {"mode": mode, "settings": settings_dict(settings), "evaluator": evaluator,
            "time_limit": limit}


def config_hash(config: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of a configuration (its time limit left out)."""
    identity = {k: v for k, v in config.items() if k != "time_limit"}
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def reusable(status: str, stored_limit: float | None, wanted_limit: float | None) -> bool:
    """May a stored result stand in for a new solve under ``wanted_limit`` seconds?"""
    if status in PROVEN:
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


class ResultStore:
    """Finished solves of any number of instances and configurations in one SQLite file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, timeout=30)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute(SCHEMA)
        columns = {row[1] for row in self._db.execute("PRAGMA table_info(solves)")}
        if "time_limit" not in columns:  # a store written before the column existed
            self._db.execute("ALTER TABLE solves ADD COLUMN time_limit REAL")
        self._db.commit()

    def close(self) -> None:
        """Close the database connection."""
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def put(self, instance_hash: str, instance_name: str, config: dict[str, Any],
            evaluation: Evaluation) -> None:
        """Write (or replace) one finished solve and commit at once."""
        points = json.dumps([p.as_dict() for p in evaluation.points], separators=(",", ":"))
        self._db.execute(
            "INSERT OR REPLACE INTO solves VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
            (instance_hash, config_hash(config), evaluation.key, evaluation.status, points,
             float(evaluation.wall), evaluation.message, json.dumps(evaluation.stats, default=str),
             json.dumps(config, sort_keys=True, default=str), instance_name,
             datetime.now(UTC).isoformat(timespec="seconds"), config.get("time_limit")),
        )
        self._db.commit()

    def get_many(self, instance_hash: str, config: dict[str, Any],
                 keys: Iterable[str] | None = None, *, reusable_only: bool = True
                 ) -> dict[str, Evaluation]:
        """Stored evaluations of one instance and configuration (optionally only these keys)."""
        rows = self._db.execute(
            f"SELECT {COLUMNS} FROM solves WHERE instance_hash=? AND config_hash=?",
            (instance_hash, config_hash(config)),
        ).fetchall()
        wanted = None if keys is None else set(keys)
        limit = config.get("time_limit")
        return {e.key: e for e, stored_limit in map(_evaluation, rows)
                if (wanted is None or e.key in wanted)
                and (not reusable_only or reusable(e.status, stored_limit, limit))}

    def get(self, instance_hash: str, config: dict[str, Any], key: str) -> Evaluation | None:
        """One stored, reusable evaluation, or ``None``."""
        row = self._db.execute(
            f"SELECT {COLUMNS} FROM solves WHERE instance_hash=? AND config_hash=? AND scenario=?",
            (instance_hash, config_hash(config), key),
        ).fetchone()
        if row is None:
            return None
        evaluation, stored_limit = _evaluation(row)
        return evaluation if reusable(evaluation.status, stored_limit, config.get("time_limit")) \
            else None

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
        return int(self._db.execute(sql, args).fetchone()[0])
