"""The code as text: lint, formatting and types, checked with the tools the [test] extra installs.

These run the same commands a developer runs by hand (README, Development), so a type error, an
unformatted file or a lint finding fails the default test run and CI.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TREES = ["src", "tests", "scripts", "models"]


def _tool(name: str) -> str:
    """The tool next to this interpreter (the project's virtual environment), else on PATH."""
    here = Path(sys.executable).with_name(name)
    found = str(here) if here.exists() else shutil.which(name)
    if found is None:
        pytest.fail(f"{name} is not installed: install the [test] extra")
    return found


def _run(*command: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_ruff_finds_nothing() -> None:
    """`ruff check` (the rules in pyproject.toml) is clean on every tree."""
    done = _run(_tool("ruff"), "check", *TREES)
    assert done.returncode == 0, done.stdout[-3000:]


def test_every_file_is_formatted() -> None:
    """`ruff format --check` would change no file."""
    done = _run(_tool("ruff"), "format", "--check", *TREES)
    assert done.returncode == 0, done.stdout[-3000:]


def test_mypy_finds_no_type_error() -> None:
    """mypy (settings in pyproject.toml: strict optional, no implicit optional) passes on the
    package."""
    done = _run(_tool("mypy"))
    assert done.returncode == 0, done.stdout[-3000:]
