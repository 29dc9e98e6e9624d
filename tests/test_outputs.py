"""Output paths: instance names never become paths, foreign files survive, unwritable paths are
one error line naming the option before any work starts."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest

from matec.cli import main
from matec.outputs import MANIFEST, folder_name

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "instances" / "tiny-6x6-3t-2a.json"
TINY_KEY = "A1:K1,K2|A2:K3"
PROC = Path("/proc")
HOSTILE_NAMES = [
    "/srv/matec-x",
    "../../matec-y",
    "a/b",
    "..",
    "~",
    " ",
    ".",
    ".hidden",
    "..\\..\\w",
    "x" * 300,
    "$HOME",
    "\u00fc/../\u00fc",
]


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()}


# ----- folder names ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", [*HOSTILE_NAMES, "", "paper-10x10-5t-3a", "a..b"])
def test_folder_name_is_one_harmless_component(name):
    """Only [A-Za-z0-9._-], no leading dot, at most 64 characters, never '.' or '..'."""
    folder = folder_name(name)
    assert re.fullmatch(r"[A-Za-z0-9_-][A-Za-z0-9._-]{0,63}", folder), folder
    assert Path(folder).name == folder and folder not in (".", "..")


def test_folder_names_keep_safe_names_and_tell_others_apart():
    """A safe name is kept; names that slug alike get different folders."""
    assert folder_name("paper-10x10-5t-3a") == "paper-10x10-5t-3a"
    assert len({folder_name(n) for n in ["a/b", "a-b", "a:b", "a b", "a\\b"]}) == 5


# ----- solve / validate with hostile instance names ---------------------------------------------
def _named_tiny(tmp_path: Path, name: str) -> Path:
    data = json.loads(TINY.read_text(encoding="utf-8"))
    data["name"] = name
    path = tmp_path / "instance.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


@pytest.mark.solver
@pytest.mark.parametrize("name", ["/srv/matec-x", "../../matec-y", ".."])
def test_solve_writes_only_below_its_derived_folder(tmp_path, monkeypatch, capsys, name):
    """`matec solve` with a name that looks like a path writes out/<safe name>/ under the
    current directory and nothing anywhere else."""
    work = tmp_path / "deep" / "work"
    work.mkdir(parents=True)
    instance = _named_tiny(tmp_path, name)
    monkeypatch.chdir(work)
    before = _files(tmp_path)
    code, out, err = _run(capsys, "solve", str(instance), "--workers", "0", "--no-picture")
    assert code == 0, err
    folder = work / "out" / folder_name(name)
    new = _files(tmp_path) - before
    assert new and all(folder in p.parents for p in new), sorted(map(str, new))
    assert {"summary.json", "front.csv", "results.sqlite"} <= {p.name for p in new}
    assert not Path("/srv/matec-x").exists() and not (tmp_path / "matec-y").exists()


@pytest.mark.solver
def test_validate_writes_only_below_its_derived_folder(tmp_path, monkeypatch, capsys):
    """`matec validate` puts its store and tables under out/<safe name>/ too."""
    work = tmp_path / "work"
    work.mkdir()
    instance = _named_tiny(tmp_path, "../../matec-v")
    monkeypatch.chdir(work)
    before = _files(tmp_path)
    code, _, err = _run(
        capsys,
        "validate",
        str(instance),
        "--algorithm",
        "nsga2",
        "--variant",
        "improved",
        "--budget",
        "6evals",
        "--no-picture",
    )
    assert code == 0, err
    home = work / "out" / folder_name("../../matec-v")
    new = _files(tmp_path) - before
    assert (home / "results.sqlite") in new and (home / "validate" / "validation.csv") in new
    assert all(home in p.parents for p in new), sorted(map(str, new))


@pytest.mark.solver
def test_only_stale_front_files_this_tool_wrote_are_removed(tmp_path, capsys):
    """A rerun removes a front-<i>.json an earlier run wrote (listed, unchanged, in the
    manifest), but keeps a foreign one and one the user edited."""
    out = tmp_path / "out"
    assert (
        _run(capsys, "solve", str(TINY), "--workers", "0", "--no-picture", "--out", str(out))[0]
        == 0
    )
    manifest = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    assert "front-1.json" in manifest["files"] and "summary.json" in manifest["files"]
    ours = (out / "front-1.json").read_text(encoding="utf-8")
    (out / "front-7.json").write_text(ours, encoding="utf-8")  # as if an earlier, longer front
    (out / "front-8.json").write_text(ours, encoding="utf-8")  # as if the user put it there
    (out / "front-9.json").write_text(ours, encoding="utf-8")  # ours, then edited by the user
    import hashlib

    digest = hashlib.sha256(ours.encode()).hexdigest()
    manifest["files"].update(
        {"front-7.json": digest, "front-9.json": digest, "../outside.json": digest}
    )
    (out / MANIFEST).write_text(json.dumps(manifest), encoding="utf-8")
    (out / "front-9.json").write_text(ours + " ", encoding="utf-8")
    outside = tmp_path / "outside.json"
    outside.write_text(ours, encoding="utf-8")
    assert (
        _run(capsys, "solve", str(TINY), "--workers", "0", "--no-picture", "--out", str(out))[0]
        == 0
    )
    assert not (out / "front-7.json").exists()
    assert (out / "front-8.json").exists() and (out / "front-9.json").exists()
    assert outside.exists() and (out / "front-1.json").exists()


# ----- unwritable output paths -------------------------------------------------------------------
@pytest.fixture(scope="module")
def schedule_file(tmp_path_factory) -> Path:
    """A valid tiny schedule (from the planner) for `render`."""
    path = tmp_path_factory.mktemp("schedule") / "s.json"
    assert main(["plan", str(TINY), "--scenario", TINY_KEY, "--out", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def map_file(tmp_path_factory) -> Path:
    """A small MovingAI map for `instance import`."""
    path = tmp_path_factory.mktemp("map") / "hall.map"
    path.write_text(
        "type octile\nheight 5\nwidth 7\nmap\n.......\n.@@@@..\n.......\n.......\n.......\n"
    )
    return path


FILE_OPTIONS = [  # (command line before the option, option, needed suffix)
    (["plan", str(TINY)], "--out", ".json"),
    (["milp", str(TINY), "--scenario", TINY_KEY], "--out", ".json"),
    (["milp", str(TINY), "--scenario", TINY_KEY], "--lp", ".lp"),
    (["milp", str(TINY), "--scenario", TINY_KEY], "--log", ".log"),
    (["render", "{schedule}", str(TINY)], "--png", ".png"),
    (["render", "{schedule}", str(TINY)], "--html", ".html"),
    (["instance", "show", str(TINY)], "--png", ".png"),
    (
        ["instance", "import", "{map}", "--tasks", "2", "--agvs", "1", "--stations", "1"],
        "--out",
        ".json",
    ),
    (["relax", str(TINY)], "--csv", ".csv"),
    (["solve", str(TINY), "--workers", "0"], "--store", ".sqlite"),
    (["validate", str(TINY)], "--store", ".sqlite"),
]
FOLDER_OPTIONS = [
    (["solve", str(TINY), "--workers", "0"], "--out"),
    (["validate", str(TINY)], "--out"),
    (["heuristic", str(TINY), "--seed", "1"], "--out"),
    (["bound", str(TINY)], "--out"),
]


def _bad_file_paths(tmp_path: Path, suffix: str) -> dict[str, Path]:
    (tmp_path / "a-folder").mkdir()
    return {
        "missing parent": tmp_path / "missing" / f"x{suffix}",
        "a folder": tmp_path / "a-folder",
        "parent is a file": TINY / f"x{suffix}",
        "unwritable place": PROC / f"matec-x{suffix}",
    }


def _assert_one_line_error(code: int, err: str, option: str) -> None:
    assert code == 1, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith(f"matec: error: {option}: "), err


def _argv(head: list[str], schedule_file: Path, map_file: Path) -> list[str]:
    return [a.format(schedule=schedule_file, map=map_file) for a in head]


@pytest.mark.parametrize(
    "head,option,suffix",
    FILE_OPTIONS,
    ids=[f"{h[0]}{'-' + h[1] if h[0] == 'instance' else ''}{o}" for h, o, _ in FILE_OPTIONS],
)
@pytest.mark.parametrize(
    "kind", ["missing parent", "a folder", "parent is a file", "unwritable place"]
)
def test_unwritable_file_option_is_one_line(
    tmp_path, capsys, schedule_file, map_file, head, option, suffix, kind
):
    """Every file option: a missing folder, a folder as the file, a file as the folder, a place
    nobody can create files in (/proc, even for root); the reason is the true one (a file as
    the folder used to be "folder ... does not exist")."""
    if kind == "unwritable place" and not PROC.is_dir():
        pytest.skip("no /proc on this system")
    path = _bad_file_paths(tmp_path, suffix)[kind]
    code, _, err = _run(capsys, *_argv(head, schedule_file, map_file), option, str(path))
    _assert_one_line_error(code, err, option)
    says = {
        "missing parent": "does not exist",
        "parent is a file": f"{str(TINY)!r} is a file, not a folder",
    }
    assert says.get(kind, "") in err, err


@pytest.mark.parametrize("head,option", FOLDER_OPTIONS, ids=[h[0] for h, _ in FOLDER_OPTIONS])
def test_an_unusable_output_folder_is_one_line(tmp_path, capsys, head, option):
    """A folder option given an existing file, a path below one, or a folder in /proc."""
    for path in (TINY, TINY / "sub", *([PROC / "matec-x"] if PROC.is_dir() else [])):
        code, _, err = _run(capsys, *head, option, str(path))
        _assert_one_line_error(code, err, option)


@pytest.mark.parametrize(
    "head",
    [["render", "{schedule}", str(TINY)], ["instance", "show", str(TINY)]],
    ids=["render", "show"],
)
@pytest.mark.parametrize("name", ["x.jpeg", "x", "x.png.txt"])
def test_unknown_picture_extension_is_one_line(
    tmp_path, capsys, schedule_file, map_file, head, name
):
    """--png needs .png, .svg or .pdf (matplotlib would otherwise fail or write another file)."""
    code, _, err = _run(
        capsys, *_argv(head, schedule_file, map_file), "--png", str(tmp_path / name)
    )
    _assert_one_line_error(code, err, "--png")
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(
    os.name != "posix" or os.geteuid() == 0,
    reason="permissions are not enforced for root (or off POSIX)",
)
def test_read_only_folder_is_one_line(tmp_path, capsys):
    """A folder without write permission, for a file and for a folder option."""
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        code, _, err = _run(capsys, "plan", str(TINY), "--out", str(locked / "s.json"))
        _assert_one_line_error(code, err, "--out")
        code, _, err = _run(
            capsys, "heuristic", str(TINY), "--seed", "1", "--out", str(locked / "run")
        )
        _assert_one_line_error(code, err, "--out")
    finally:
        locked.chmod(0o755)


@pytest.mark.solver
def test_milp_log_in_a_missing_folder_fails_before_solving(tmp_path, capsys):
    """`matec milp --log /nonexistent/x` used to exit 0 and write nothing."""
    code, out, err = _run(
        capsys,
        "milp",
        str(TINY),
        "--scenario",
        TINY_KEY,
        "--log",
        str(tmp_path / "nonexistent" / "x"),
    )
    _assert_one_line_error(code, err, "--log")
    assert "status" not in out  # nothing was solved


@pytest.mark.parametrize("command", ["solve", "validate"])
def test_a_non_sqlite_store_is_one_line_and_left_alone(tmp_path, capsys, command):
    """--store on a text file: exit 1 naming --store and the file, before any work; the file
    is unchanged."""
    text = tmp_path / "notes.txt"
    text.write_text("my notes\n", encoding="utf-8")
    code, out, err = _run(
        capsys, command, str(TINY), "--store", str(text), "--out", str(tmp_path / "o")
    )
    _assert_one_line_error(code, err, "--store")
    assert str(text) in err and text.read_text(encoding="utf-8") == "my notes\n"
    assert "scenarios" not in out  # no bound table was computed


def test_manifest_removes_only_unchanged_files_it_recorded(tmp_path):
    """The manifest's own rules, as `matec heuristic --out` uses them: recorded and unchanged
    -> removed; recorded but edited, unrecorded, a symlink, or a listed path outside -> kept."""
    from matec.outputs import Manifest

    folder = tmp_path / "run"
    folder.mkdir()
    ours = [folder / f"front-{i}.json" for i in (1, 2, 3, 4)]
    for p in ours:
        p.write_text(p.name, encoding="utf-8")
    Manifest(folder).record(ours)
    (folder / "front-3.json").write_text("edited", encoding="utf-8")
    (folder / "front-4.json").unlink()
    (folder / "front-4.json").symlink_to(folder / "front-2.json")
    (folder / "front-5.json").write_text("foreign", encoding="utf-8")
    removed = Manifest(folder).remove_stale("front-*.json", keep=["front-1.json"])
    assert removed == ["front-2.json"]
    assert sorted(p.name for p in folder.glob("front-*.json")) == [
        "front-1.json",
        "front-3.json",
        "front-4.json",
        "front-5.json",
    ]


@pytest.mark.parametrize("command", ["solve", "validate"])
def test_a_refused_store_leaves_no_default_output_folder(command, tmp_path, monkeypatch, capsys):
    """--store in a missing folder is refused before the default output folder is made: a
    refused command leaves nothing behind in the working folder (it left out/<instance>/...)."""
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, command, str(TINY), "--store", str(tmp_path / "no" / "x.sqlite"))
    assert code == 1 and err.startswith("matec: error: --store: "), err
    assert list(tmp_path.iterdir()) == []


def test_solve_refuses_a_bad_out_before_loading_the_instance(monkeypatch, capsys) -> None:
    """`matec solve --out FILE` is refused before the instance is read and its scenarios
    counted (it was refused after them: 2-3 s of CPU, over 20 s on a busy machine)."""
    import matec.instance

    def loading(*args, **kwargs):
        raise AssertionError("the instance was loaded before --out was checked")

    monkeypatch.setattr(matec.instance, "load_instance", loading)
    code, _, err = _run(capsys, "solve", str(TINY), "--out", str(TINY))
    _assert_one_line_error(code, err, "--out")
