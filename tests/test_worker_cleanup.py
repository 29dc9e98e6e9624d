"""No solver worker outlives ``matec solve``: SIGTERM and kill -9 of the parent end the pool."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "instances" / "paper-10x10-5t-3a.json"

pytestmark = pytest.mark.solver


def _start_solve(out: Path) -> tuple[subprocess.Popen, list[psutil.Process]]:
    """A long `matec solve` (84 MILP solves) with two pool workers, once both are running."""
    command = [
        sys.executable,
        "-c",
        "import sys; from matec.cli import main; sys.exit(main())",
        "solve",
        str(REFERENCE),
        "--workers",
        "2",
        "--relaxation",
        "mdtsp",
        "--fresh",
        "--no-picture",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(
        command,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    deadline = time.monotonic() + 120
    children: list[psutil.Process] = []
    while time.monotonic() < deadline and proc.poll() is None:
        children = psutil.Process(proc.pid).children(recursive=True)
        if len(children) >= 2:
            break
        time.sleep(0.2)
    assert len(children) >= 2, "the solve never started its two workers"
    time.sleep(1.0)  # let the workers pick up solves
    return proc, children


def _alive(processes: list[psutil.Process]) -> list[psutil.Process]:
    alive = []
    for p in processes:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p)
        except psutil.NoSuchProcess:
            pass
    return alive


@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "kill-9"])
def test_workers_end_with_the_solve(tmp_path, how):
    """After SIGTERM (exit 130, the store kept) or kill -9 of the parent, every worker process is
    gone within a few seconds (today's fix: a parent-death signal and a watchdog in each worker,
    a SIGTERM handler in the parent)."""
    proc, children = _start_solve(tmp_path / "out")
    try:
        os.kill(proc.pid, how)
        code = proc.wait(timeout=30)
        deadline = time.monotonic() + 5
        while _alive(children) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(children), f"workers still running: {[p.pid for p in children]}"
        if how == signal.SIGTERM:
            stderr = proc.stderr.read().decode()
            assert code == 130, stderr
            assert "Traceback" not in stderr
            assert (tmp_path / "out" / "results.sqlite").is_file()
        else:
            assert code == -signal.SIGKILL
    finally:
        for p in _alive(children):
            p.kill()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
