"""A store of best-known schedules: one validated schedule file per instance and objective.

The store is a folder (the repository's is ``docs/data/best/``) of ``matec-schedule/1`` files
named ``<key>-<objective>.json``, where ``key`` is a name the *caller* chooses from its own
list (e.g. ``36t-10a``; :data:`KEY_PATTERN`), never a name read from a file. Each file's
``meta`` says how the schedule was found (``found_by``, one line) and may carry the command
(``command``).

Nothing stored is trusted: :func:`load_best` checks that a file is the instance's (its
``instance`` field), runs the validator (:func:`~matec.validator.validate_schedule`) and
recomputes G1..G4 from the positions; a file that does not parse, belongs to another instance,
breaks a rule or states objectives other than the recomputed ones is refused with one
:class:`~matec.errors.MatecInputError` naming the file and the reason. :func:`offer_best`
writes a schedule only when it is valid and strictly better than the stored one in that
objective (ties: the other objectives in order G1..G4), atomically, as one line of JSON.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.schedule import Schedule, load_schedule, schedule_to_dict
from matec.validator import validate_schedule

KEY_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
#: the longest ``found_by`` a store file may carry (it ends up in a table cell)
FOUND_BY_LIMIT = 300


@dataclass(frozen=True)
class StoredBest:
    """A stored schedule that passed the validator, with its recomputed objectives."""

    objective: str
    path: Path
    schedule: Schedule  # carries the recomputed objectives
    found_by: str

    @property
    def objectives(self) -> Objectives:
        """G1..G4 recomputed by the validator."""
        return self.schedule.values()

    @property
    def label(self) -> str:
        """Where it comes from, for a table's "from" column: the file and how it was found."""
        return f"store {self.path.name} ({self.found_by})"


def store_file(store: Path, key: str, objective: str) -> Path:
    """The file of ``key`` and ``objective`` in ``store`` (``key`` as :data:`KEY_PATTERN`)."""
    if not KEY_PATTERN.fullmatch(key):
        raise ValueError(f"store key {key!r} must match {KEY_PATTERN.pattern}")
    if objective not in OBJECTIVE_NAMES:
        raise ValueError(f"objective must be one of {OBJECTIVE_NAMES}, got {objective!r}")
    return Path(store) / f"{key}-{objective}.json"


def ranking(objectives: Objectives, objective: str) -> tuple[float, ...]:
    """The order schedules of one objective are compared in: that objective, then G1..G4."""
    values = objectives.as_dict()
    return (values[objective], *objectives.as_tuple())


def checked_schedule(
    schedule: Schedule, instance: Instance, where: str, *, stated: bool = True
) -> Schedule:
    """``schedule`` carrying the objectives the validator recomputes; a
    :class:`MatecInputError` on ``where`` when it is another instance's, breaks a rule, or
    (``stated``) carries objectives other than the recomputed ones."""
    if schedule.instance != instance.name:
        raise MatecInputError(
            where, f"is a schedule of instance {schedule.instance!r}, not {instance.name!r}"
        )
    report = validate_schedule(replace(schedule, objectives=None), instance)
    if not report.ok:
        first = report.violations[0]
        raise MatecInputError(
            where, f"fails validation ({len(report.violations)} violation(s); first: {first})"
        )
    if stated and schedule.objectives is not None:
        for name, given, real in zip(
            OBJECTIVE_NAMES,
            schedule.objectives.as_tuple(),
            report.objectives.as_tuple(),
            strict=True,
        ):
            if not abs(given - real) <= 1e-6 * max(1.0, abs(real)):  # NaN too
                raise MatecInputError(
                    where, f"states {name} = {given:g} but its routes give {real:g}"
                )
    return schedule.with_values(report.objectives)


def is_found_by(text: object) -> bool:
    """True when ``text`` can say how a schedule was found: one line of at most
    :data:`FOUND_BY_LIMIT` characters, no '|' (it ends up in a markdown table cell)."""
    return (
        isinstance(text, str)
        and bool(text.strip())
        and len(text) <= FOUND_BY_LIMIT
        and not any(c in text for c in "|\n\r")
    )


def _found_by(schedule: Schedule, where: str) -> str:
    found = schedule.meta.get("found_by")
    if not isinstance(found, str) or not is_found_by(found):
        raise MatecInputError(
            f"{where}: meta.found_by",
            f"must say how the schedule was found (one line, at most {FOUND_BY_LIMIT} "
            "characters, no '|')",
        )
    return found.strip()


def load_one(store: Path, key: str, objective: str, instance: Instance) -> StoredBest | None:
    """The stored best of ``objective`` for ``key`` (None when there is no file), validated."""
    path = store_file(store, key, objective)
    if not path.exists():
        return None
    where = f"best-known store file {path.name}"
    try:
        schedule = load_schedule(path)
    except MatecInputError as exc:
        reason = exc.reason if exc.field == str(path) else f"{exc.field}: {exc.reason}"
        raise MatecInputError(where, reason) from None
    found_by = _found_by(schedule, where)
    return StoredBest(objective, path, checked_schedule(schedule, instance, where), found_by)


def load_best(store: Path, key: str, instance: Instance) -> dict[str, StoredBest]:
    """Every stored best of ``key`` (by objective), each validated and recomputed."""
    out = {}
    for objective in OBJECTIVE_NAMES:
        found = load_one(store, key, objective, instance)
        if found is not None:
            out[objective] = found
    return out


def offer_best(
    store: Path,
    key: str,
    objective: str,
    instance: Instance,
    schedule: Schedule,
    found_by: str,
    command: str = "",
) -> bool:
    """Write ``schedule`` as the best of ``objective`` when it is valid and ranks strictly
    before the stored one (:func:`ranking`); True when written."""
    if (
        not found_by.strip()
        or len(found_by) > FOUND_BY_LIMIT
        or any(c in found_by for c in "|\n\r")
    ):
        raise ValueError(
            f"found_by must be one line of at most {FOUND_BY_LIMIT} characters, no '|'"
        )
    path = store_file(store, key, objective)
    candidate = checked_schedule(schedule, instance, "offered schedule", stated=False)
    current = load_one(store, key, objective, instance)
    if current is not None and ranking(current.objectives, objective) <= ranking(
        candidate.values(), objective
    ):
        return False
    meta = {"found_by": found_by.strip(), **({"command": command} if command else {})}
    written = Schedule(candidate.instance, candidate.agvs, candidate.objectives, meta)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    try:
        Path(temporary).write_text(
            json.dumps(schedule_to_dict(written), separators=(",", ":")) + "\n", encoding="utf-8"
        )
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return True
