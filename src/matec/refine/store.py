"""SQLite results store: every finished per-scenario solve is written at once, so runs resume.

A row is keyed by (instance content hash, configuration hash, scenario key). The configuration is
the canonical JSON of everything that changes a solve's answer: the objective mode (``lex`` or
``front``), the solver settings (``SolverSettings.as_dict()``, without ``log_file``) and the name of
the evaluate function. Each :meth:`ResultStore.put` commits immediately (WAL journal), so a run
killed at any moment loses at most the solves that were still running.

On resume, stored ``optimal``, ``time_limit`` and ``infeasible`` results are reused; ``error``
rows are solved again (an error may have been transient, e.g. a killed worker).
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

REUSABLE = ("optimal", "time_limit", "infeasible")
IGNORED_SETTINGS = ("log_file",)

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
    """The configuration part of a store key."""
    return {"mode": mode, "settings": settings_dict(settings), "evaluator": evaluator}


def config_hash(config: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of a configuration."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


COLUMNS = "scenario, status, points, wall, message, stats"


def _evaluation(row: tuple[Any, ...]) -> Evaluation:
    key, status, points, wall, message, stats = row
    return Evaluation(key, status, tuple(SolvedPoint.from_dict(p) for p in json.loads(points)),
                      wall, message, json.loads(stats), from_store=True)


class ResultStore:
    """Finished solves of any number of instances and configurations in one SQLite file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, timeout=30)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute(SCHEMA)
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
            "INSERT OR REPLACE INTO solves VALUES (?,?,?,?,?,?,?,?,?,?,?)",
            (instance_hash, config_hash(config), evaluation.key, evaluation.status, points,
             float(evaluation.wall), evaluation.message, json.dumps(evaluation.stats, default=str),
             json.dumps(config, sort_keys=True, default=str), instance_name,
             datetime.now(UTC).isoformat(timespec="seconds")),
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
        evaluations = (_evaluation(row) for row in rows)
        return {e.key: e for e in evaluations
                if (wanted is None or e.key in wanted)
                and (not reusable_only or e.status in REUSABLE)}

    def get(self, instance_hash: str, config: dict[str, Any], key: str) -> Evaluation | None:
        """One stored, reusable evaluation, or ``None``."""
        row = self._db.execute(
            f"SELECT {COLUMNS} FROM solves WHERE instance_hash=? AND config_hash=? AND scenario=?",
            (instance_hash, config_hash(config), key),
        ).fetchone()
        evaluation = None if row is None else _evaluation(row)
        return evaluation if evaluation is not None and evaluation.status in REUSABLE else None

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
