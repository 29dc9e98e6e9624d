"""The SQLite results store: keys, durability, reuse rules, and resuming a refinement."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pytest

from matec.objectives import Objectives
from matec.refine.algorithm import algorithm1, bound_table
from matec.refine.evaluation import Evaluation, SolvedPoint, checked_point
from matec.refine.execute import InlineExecutor, SolveRunner
from matec.refine.store import SCHEMA, ResultStore, config_hash, config_of

HASH = "0" * 64
LEX = config_of("lex", {"time_limit": 10.0, "log_file": "a.log"}, "tests.fake")


def point(*values: float, status: str = "optimal") -> SolvedPoint:
    return SolvedPoint(Objectives(*values), status, {"format": "matec-schedule/1", "agvs": []}, 0.0)


def test_round_trip_keeps_points_and_status(tmp_path):
    """What is put comes back equal (points, schedules, status, message), marked from_store."""
    evaluation = Evaluation(
        "A1:K1|A2:K2",
        "optimal",
        (point(1, 2, 3, 4), point(2, 1, 4, 3)),
        wall=1.5,
        message="ok",
        stats={"solves": 2},
    )
    with ResultStore(tmp_path / "r.sqlite") as store:
        store.put(HASH, "tiny", LEX, evaluation)
    with ResultStore(tmp_path / "r.sqlite") as store:  # a new connection: it was committed
        back = store.get(HASH, LEX, "A1:K1|A2:K2")
    assert back is not None and back.from_store
    assert back.points == evaluation.points and back.status == "optimal"
    assert (back.wall, back.message, back.stats) == (1.5, "ok", {"solves": 2})


def test_key_separates_instance_settings_and_mode(tmp_path):
    """Another instance hash, other solver settings, another objective mode or another evaluate
    function miss the row; the log file name is not part of the key."""
    with ResultStore(tmp_path / "r.sqlite") as store:
        store.put(HASH, "tiny", LEX, Evaluation("k", "optimal", (point(1, 1, 1, 1),)))
        assert store.get(HASH, LEX, "k") is not None
        assert store.get("1" * 64, LEX, "k") is None
        other_gap = config_of("lex", {"time_limit": 10.0, "mip_gap": 0.1}, "tests.fake")
        assert store.get(HASH, other_gap, "k") is None
        assert store.get(HASH, config_of("front", {"time_limit": 10.0}, "tests.fake"), "k") is None
        assert store.get(HASH, config_of("lex", {"time_limit": 10.0}, "tests.other"), "k") is None
        same = config_of("lex", {"time_limit": 10.0, "log_file": "other.log"}, "tests.fake")
        assert config_hash(same) == config_hash(LEX)
        assert store.get(HASH, same, "k") is not None
        assert store.count(HASH) == 1 and store.count() == 1


def test_errors_are_stored_but_solved_again(tmp_path):
    """Time-limited and infeasible results are reused on resume; error rows are kept for the
    record but not reused (an error may have been transient)."""
    with ResultStore(tmp_path / "r.sqlite") as store:
        limited = point(5, 5, 5, 5, status="time_limit")
        store.put(HASH, "x", LEX, Evaluation("a", "time_limit", (limited,)))
        store.put(HASH, "x", LEX, Evaluation("b", "infeasible"))
        store.put(HASH, "x", LEX, Evaluation("c", "error", message="boom"))
        assert set(store.get_many(HASH, LEX)) == {"a", "b"}
        assert set(store.get_many(HASH, LEX, reusable_only=False)) == {"a", "b", "c"}
        assert store.get(HASH, LEX, "c") is None
        assert store.count(HASH, LEX) == 3


def test_time_limit_decides_what_is_reused(tmp_path):
    """Proven results are reused under any time limit; a time-limited one only when it had at
    least the time now allowed, so a rerun with a longer limit re-solves just the unproven."""

    def under(limit):  # noqa: ANN001, ANN202
        return config_of("lex", {"time_limit": limit}, "tests.fake")

    with ResultStore(tmp_path / "r.sqlite") as store:
        store.put(HASH, "x", under(10.0), Evaluation("proven", "optimal", (point(1, 1, 1, 1),)))
        store.put(
            HASH,
            "x",
            under(10.0),
            Evaluation("stuck", "time_limit", (point(2, 2, 2, 2, status="time_limit"),)),
        )
        assert set(store.get_many(HASH, under(5.0))) == {"proven", "stuck"}
        assert set(store.get_many(HASH, under(10.0))) == {"proven", "stuck"}
        assert set(store.get_many(HASH, under(60.0))) == {"proven"}
        assert set(store.get_many(HASH, under(None))) == {"proven"}
        assert store.get(HASH, under(60.0), "stuck") is None


def test_a_put_replaces_the_old_row(tmp_path):
    """Solving a scenario again (after an error, or with --fresh) overwrites its row."""
    with ResultStore(tmp_path / "r.sqlite") as store:
        store.put(HASH, "x", LEX, Evaluation("a", "error", message="boom"))
        store.put(HASH, "x", LEX, Evaluation("a", "optimal", (point(1, 1, 1, 1),)))
        assert store.count() == 1
        assert store.get(HASH, LEX, "a").status == "optimal"


def test_rows_are_readable_while_a_run_writes(tmp_path):
    """Each put is committed at once: another connection sees it immediately (WAL)."""
    path = tmp_path / "r.sqlite"
    with ResultStore(path) as store:
        store.put(HASH, "x", LEX, Evaluation("a", "optimal", (point(1, 1, 1, 1),)))
        other = sqlite3.connect(path)
        assert other.execute("SELECT COUNT(*) FROM solves").fetchone()[0] == 1
        other.close()


def planned(instance, key, mode, settings):  # noqa: ANN001
    """A stand-in for the MILP for store bookkeeping tests: the planner's validated schedule
    (a resumed run re-validates stored rows, so every point needs its schedule)."""
    from matec.heuristics.planner import plan
    from matec.scenario import Scenario

    result = plan(instance, Scenario.from_key(instance, key))
    assert result.ok, result.message
    return Evaluation(key, "optimal", (checked_point(instance, result.schedule, "optimal", 0.0),))


@pytest.mark.parametrize("fresh", [False, True])
def test_second_run_reads_the_store(tmp_path, reference, fresh):
    """A repeated refinement takes every result from the store (no new solve) and finds the same
    front; with ``fresh`` it ignores the store and solves everything again."""
    bounds = bound_table(reference, "mdtsp")
    with ResultStore(tmp_path / "r.sqlite") as store:
        first = algorithm1(
            bounds, SolveRunner(reference, InlineExecutor(), evaluate=planned, store=store)
        )
        again = algorithm1(
            bounds,
            SolveRunner(reference, InlineExecutor(), evaluate=planned, store=store, fresh=fresh),
        )
        assert store.count(reference.content_hash) == len(first.evaluations)
    assert first.stats.solved == len(first.evaluations) > 0
    assert (again.stats.solved, again.stats.reused) == (
        (len(first.evaluations), 0) if fresh else (0, len(first.evaluations))
    )
    assert again.distinct_vectors == first.distinct_vectors


def test_a_store_without_the_time_limit_column_is_upgraded(tmp_path):
    """A store written before the time_limit column existed opens, gains it, keeps its rows."""
    path = tmp_path / "old.sqlite"
    with sqlite3.connect(path) as db:
        old_schema = SCHEMA.replace("    time_limit    REAL,\n", "")
        db.execute(old_schema)
        db.execute(
            "INSERT INTO solves VALUES (?,?,?,?,?,?,?,?,?,?,?)",
            (
                HASH,
                config_hash(LEX),
                "k",
                "optimal",
                '[{"objectives": {"G1": 1, "G2": 1, "G3": 1, "G4": 1}, "status": "optimal"}]',
                1.0,
                "",
                "{}",
                "{}",
                "x",
                "2026-01-01",
            ),
        )
    with ResultStore(path) as store:
        assert store.get(HASH, LEX, "k").points[0].objectives.G1 == 1
        store.put(HASH, "x", LEX, Evaluation("k2", "infeasible"))
        assert store.count() == 2


# ----- a store is re-validated before it is trusted ---------------------------------------------
TINY_FILE = Path(__file__).resolve().parents[1] / "instances" / "tiny-6x6-3t-2a.json"


def _solve(capsys, *extra: str) -> tuple[int, str, str]:
    from matec.cli import main

    code = main(["solve", str(TINY_FILE), "--workers", "0", "--no-picture", *extra])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def tiny_solved_once(tmp_path_factory) -> Path:
    """One finished tiny run (shared; tests work on copies)."""
    from matec.cli import main

    out = tmp_path_factory.mktemp("tiny") / "out"
    assert main(["solve", str(TINY_FILE), "--workers", "0", "--no-picture", "--out", str(out)]) == 0
    return out


@pytest.fixture
def tiny_solved(tiny_solved_once, tmp_path) -> Path:
    """A copy of the finished tiny run's output folder (with results.sqlite)."""
    import shutil

    return Path(shutil.copytree(tiny_solved_once, tmp_path / "out"))


def _front_g1(out: Path) -> list[float]:
    import pandas as pd

    return list(pd.read_csv(out / "front.csv")["G1"])


@pytest.mark.solver
def test_tampered_objectives_in_the_store_are_not_reported(tiny_solved, capsys):
    """Every stored row's objectives set to 1,1,1,1: the resumed solve re-validates each row,
    discards them (with one warning line), solves again and reports the true front."""
    truth = _front_g1(tiny_solved)
    db = sqlite3.connect(tiny_solved / "results.sqlite")
    for key, points in db.execute("SELECT scenario, points FROM solves").fetchall():
        data = json.loads(points)
        for p in data:
            p["objectives"] = {"G1": 1, "G2": 1, "G3": 1, "G4": 1}
        db.execute("UPDATE solves SET points=? WHERE scenario=?", (json.dumps(data), key))
    db.commit()
    db.close()
    code, out, err = _solve(capsys, "--out", str(tiny_solved))
    assert code == 0, err
    assert 1 not in _front_g1(tiny_solved) and _front_g1(tiny_solved) == truth
    summary = json.loads((tiny_solved / "summary.json").read_text(encoding="utf-8"))
    assert summary["counts"]["rejected"] == summary["counts"]["new_solves"] > 0
    warning = [line for line in err.splitlines() if "failed re-validation" in line]
    assert len(warning) == 1 and "differ from the recomputed" in warning[0]


@pytest.mark.solver
def test_a_row_with_a_schedule_of_another_scenario_is_not_trusted(tiny, tiny_solved):
    """A stored schedule must serve the row's own scenario and pass the validator."""
    from matec.refine.evaluation import recheck

    with ResultStore(tiny_solved / "results.sqlite") as store:
        rows = store._db.execute("SELECT config FROM solves").fetchone()
        config = json.loads(rows[0])
        stored = store.get_many(tiny.content_hash, config)
    first, second = list(stored.values())[:2]
    assert recheck(tiny, first) is None and recheck(tiny, second) is None
    swapped = Evaluation(first.key, first.status, second.points, from_store=True)
    assert "another scenario" in recheck(tiny, swapped)
    point = first.points[0]
    broken = dict(point.schedule)
    broken["agvs"] = [dict(r, positions=r["positions"][:3]) for r in broken["agvs"]]
    bad = Evaluation(first.key, "optimal", (SolvedPoint(point.objectives, "optimal", broken),))
    assert "validator" in recheck(tiny, bad)
    no_schedule = Evaluation(first.key, "optimal", (SolvedPoint(point.objectives, "optimal"),))
    assert "no schedule" in recheck(tiny, no_schedule)
    nan = Objectives(float("nan"), *point.objectives.as_tuple()[1:])
    assert "differ" in recheck(
        tiny, Evaluation(first.key, "optimal", (SolvedPoint(nan, "optimal", point.schedule),))
    )


@pytest.mark.solver
def test_bad_json_in_a_row_is_discarded_and_solved_again(tiny_solved, capsys):
    """A row whose JSON does not parse is left out (warning) and solved again."""
    db = sqlite3.connect(tiny_solved / "results.sqlite")
    db.execute("UPDATE solves SET points='[{\"objectives\": ' WHERE rowid=1")
    db.commit()
    db.close()
    code, _, err = _solve(capsys, "--out", str(tiny_solved))
    assert code == 0 and "unreadable row" in err and "Traceback" not in err


def _garbage(path: Path, how: str) -> None:
    if how == "garbage":
        path.write_bytes(bytes(range(256)) * 40)
    elif how == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 3])


@pytest.mark.solver
@pytest.mark.parametrize("how", ["garbage", "truncated"])
def test_a_corrupt_store_is_one_line_and_fresh_recovers(tiny_solved, capsys, how):
    """A damaged store: exit 1 with one line naming the file and what to do; --fresh sets the
    file aside (kept as results.sqlite.unreadable) and solves."""
    store = tiny_solved / "results.sqlite"
    for journal in ("results.sqlite-wal", "results.sqlite-shm"):
        (tiny_solved / journal).unlink(missing_ok=True)
    _garbage(store, how)
    damaged = store.read_bytes()
    code, out, err = _solve(capsys, "--out", str(tiny_solved))
    assert code == 1 and err.count("\n") == 1 and "Traceback" not in err
    assert str(store) in err and "--fresh" in err and out == ""
    code, _, err = _solve(capsys, "--out", str(tiny_solved), "--fresh")
    assert code == 0, err
    assert (tiny_solved / "results.sqlite.unreadable").read_bytes() == damaged
    assert _solve(capsys, "--out", str(tiny_solved))[0] == 0  # the new store is readable


def test_a_foreign_sqlite_database_is_refused_untouched(tmp_path):
    """Another program's SQLite file is not taken over (no table added), even with --fresh."""
    from matec.errors import MatecInputError
    from matec.refine.store import open_store

    path = tmp_path / "other.db"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE things (a)")
    db.commit()
    db.close()
    before = path.read_bytes()
    with pytest.raises(MatecInputError, match="not a matec results store"):
        open_store(path, fresh=True)
    assert path.read_bytes() == before


@pytest.mark.solver
def test_a_row_turned_infeasible_is_refuted(tiny, tiny_solved):
    """A row whose status was changed to 'infeasible' (dropping its point) is not trusted: the
    planner finds a valid schedule for that scenario."""
    from matec.refine.evaluation import recheck

    db = sqlite3.connect(tiny_solved / "results.sqlite")
    key = db.execute("SELECT scenario FROM solves").fetchone()[0]
    db.close()
    assert "planner finds a valid schedule" in recheck(tiny, Evaluation(key, "infeasible"))
