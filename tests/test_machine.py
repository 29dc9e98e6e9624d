"""The memory a solve may plan with: MemAvailable, shared among the pool's workers."""

from __future__ import annotations

from pathlib import Path

import pytest

from matec import machine
from matec.refine import execute


@pytest.fixture
def meminfo(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    path = tmp_path / "meminfo"
    path.write_text("MemTotal: 24000000 kB\nMemAvailable: 8000000 kB\n")
    monkeypatch.setattr(machine, "MEMINFO", path)
    monkeypatch.setattr(machine, "_solves", 1)
    return path


def test_available_bytes_read_memavailable(meminfo: Path) -> None:
    assert machine.available_bytes() == 8_000_000 * 1024


def test_each_pool_worker_plans_with_its_share(meminfo: Path, monkeypatch) -> None:
    # the pool initializer gives each of 2 workers half: two 5 GB models must not both pass
    # a check against the 8 GB both of them see at their start
    monkeypatch.setattr(execute.signal, "signal", lambda *args: None)
    monkeypatch.setattr(execute, "_die_with_parent", lambda parent: None)
    execute._init_worker(0, 2)
    assert machine.available_bytes() == 4_000_000 * 1024
    machine.share_machine(0)  # nonsense shares count as one
    assert machine.available_bytes() == 8_000_000 * 1024


@pytest.mark.parametrize("text", ["", "MemAvailable: lots kB\n", "MemAvailable:\n"])
def test_no_number_means_no_check(meminfo: Path, text: str) -> None:
    meminfo.write_text(text)
    assert machine.available_bytes() is None
