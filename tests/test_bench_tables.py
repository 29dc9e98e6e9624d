"""The benchmark scripts that update a results CSV (bench_bounds, bench_ngroutes) keep what
they computed and write only what the user chose.

They used to read the CSV they update only after every set was computed (a file that was no
table of theirs ended in a pandas traceback and the new rows were lost), wrote it only at the
end (Ctrl-C lost every set done), and bench_bounds rewrote the table in docs/experiments.md
from whatever ``--csv`` named.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

from script_support import load_script


def _run_main(module, monkeypatch, argv: list[str]) -> None:
    monkeypatch.setattr(sys, "argv", [f"{module.__name__}.py", *argv])
    module.main()


def _bounds_row(name: str, objective: str) -> dict:
    return {
        "set": name,
        "tasks": 36,
        "agvs": 5,
        "objective": objective,
        "bound": 100.0,
        "method": "routing_relaxation",
        "status": "proven_optimum",
        "best_known": 110.0,
        "best_source": "test",
        "certified_gap": 0.1,
        "bound_set_seconds": 1.0,
        "bound_set_proven": True,
        "least_relaxation": 100.0,
        "relaxation_part": 0.0,
    }


def _interrupted_after(first: str, make_rows):
    """A ``bench_set`` that returns rows for ``first`` and is interrupted on the next set."""

    def bench_set(name: str, *args, **kwargs) -> list[dict]:
        if name != first:
            raise KeyboardInterrupt
        return make_rows(name)

    return bench_set


def test_bench_bounds_keeps_every_set_done_when_interrupted(monkeypatch, tmp_path: Path) -> None:
    """The CSV is written after every set: Ctrl-C on the second set keeps the first's rows."""
    bench = load_script("bench_bounds")
    rows = lambda name: [_bounds_row(name, g) for g in ("G1", "G2", "G3", "G4")]  # noqa: E731
    monkeypatch.setattr(bench, "bench_set", _interrupted_after("36t-5a", rows))
    csv = tmp_path / "bounds.csv"
    with pytest.raises(KeyboardInterrupt):
        _run_main(bench, monkeypatch, ["--instances", "36t-5a,36t-8a", "--csv", str(csv)])
    kept = pd.read_csv(csv)
    assert list(kept["set"]) == ["36t-5a"] * 4 and list(kept.columns) == list(bench.COLUMNS)


def test_bench_bounds_refuses_a_csv_of_another_table_before_the_work(
    monkeypatch, tmp_path: Path
) -> None:
    """An existing --csv that is no table of bench_bounds: one error naming --csv, no set run."""
    from matec.errors import MatecInputError

    bench = load_script("bench_bounds")
    ran = []
    monkeypatch.setattr(bench, "bench_set", lambda name, *a, **k: ran.append(name) or [])
    csv = tmp_path / "other.csv"
    csv.write_text("set,budget\n72t-10a,37\n")
    with pytest.raises(MatecInputError) as refused:
        _run_main(bench, monkeypatch, ["--instances", "36t-5a", "--csv", str(csv)])
    assert refused.value.field == "--csv" and "no column 'tasks'" in refused.value.reason
    assert ran == [] and csv.read_text() == "set,budget\n72t-10a,37\n"


def test_bench_bounds_writes_the_doc_table_only_from_the_repository_csv(
    monkeypatch, tmp_path: Path
) -> None:
    """--csv elsewhere: docs/experiments.md is left as it is (it used to be rewritten from that
    file); the repository's CSV: the table is regenerated."""
    bench = load_script("bench_bounds")
    written = []
    monkeypatch.setattr(bench, "write_doc", lambda frame: written.append(len(frame)))
    mine = tmp_path / "mine.csv"
    pd.read_csv(bench.CSV).head(2).to_csv(mine, index=False)
    _run_main(bench, monkeypatch, ["--from-csv", "--csv", str(mine)])
    assert written == []
    _run_main(bench, monkeypatch, ["--from-csv"])
    assert written == [len(pd.read_csv(bench.CSV))]


def test_bench_ngroutes_keeps_every_set_done_when_interrupted(monkeypatch, tmp_path: Path) -> None:
    """As bench_bounds: the rows of the sets done are in the CSV after Ctrl-C."""
    bench = load_script("bench_ngroutes")

    def rows(name: str) -> list[dict]:
        return [
            dict.fromkeys(bench.COLUMNS, 1) | {"set": name, "variant": v} for v in ("plain", "ng")
        ]

    monkeypatch.setattr(bench, "bench_set", _interrupted_after("72t-10a", rows))
    csv = tmp_path / "ng.csv"
    with pytest.raises(KeyboardInterrupt):
        _run_main(bench, monkeypatch, ["--instances", "72t-10a,100t-8a", "--csv", str(csv)])
    kept = pd.read_csv(csv)
    assert list(kept["set"]) == ["72t-10a"] * 2 and list(kept.columns) == list(bench.COLUMNS)


def test_bench_milp_tuning_reads_its_default_ranking_from_any_folder(
    monkeypatch, tmp_path: Path
) -> None:
    """--rank's default is the repository's docs/data/front_rank.csv wherever the script runs
    (it was a path relative to the current folder: "cannot read docs/data/front_rank.csv")."""
    bench = load_script("bench_milp_tuning")
    drawn = []

    class Drawn(Exception):
        pass

    def sweep_sample(instance, n, seed, hardest=None):
        drawn.append(hardest)
        raise Drawn

    monkeypatch.setattr(bench, "sweep_sample", sweep_sample)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(Drawn):
        _run_main(bench, monkeypatch, ["--sweep", "--hardest", "2", "--out", "t.csv"])
    ranked = pd.read_csv(Path(bench.ROOT) / "docs" / "data" / "front_rank.csv")
    assert drawn == [list(ranked["scenario"][:2])]


def test_bench_milp_tuning_summarises_its_rows_without_a_run(
    monkeypatch, tmp_path: Path, capsys
) -> None:
    """--table-only without --sweep prints the summary of the rows in --out: per variant the
    median, the runs under the issue's target (20 s for a front), the proven ones and the
    ones with base's value, the variants in the rows' order."""
    bench = load_script("bench_milp_tuning")
    rows = [
        ("s1", "thread", 30.0, "optimal", "v1"),
        ("s1", "base", 10.0, "optimal", "v1"),
        ("s2", "base", 25.0, "time_limit", "v2"),
        ("s2", "thread", 15.0, "optimal", "v3"),
    ]
    csv = tmp_path / "rows.csv"
    pd.DataFrame(
        [
            {"scenario": k, "rep": 0, "variant": v, "wall": w, "status": st, "value": val}
            for k, v, w, st, val in rows
        ]
    ).to_csv(csv, index=False)
    monkeypatch.setattr(bench, "run_front", None)  # no run: a call would fail
    _run_main(bench, monkeypatch, ["--front", "--table-only", "--out", str(csv)])
    lines = capsys.readouterr().out.splitlines()
    head = next(line for line in lines if line.split()[:1] == ["variant"] and "median" in line)
    assert "< 20 s" in head
    summary = {line.split()[0]: line.split()[1:] for line in lines[lines.index(head) + 1 :]}
    # median, mean, max, ratio median, under 20 s, proven, same value
    assert summary["base"] == ["17.50", "17.50", "25.00", "1.00", "1", "1", "2/2"]
    assert summary["thread"] == ["22.50", "22.50", "30.00", "1.80", "1", "2", "1/2"]
