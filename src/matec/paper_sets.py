"""The paper's nine 21x47 task sets as shipped in ``instances/``: short names and files."""

from __future__ import annotations

from pathlib import Path

from matec.errors import MatecInputError
from matec.instance import Instance, load_instance

#: short names of the sets, ``<tasks>t-<agvs>a``, in the paper's order
PAPER_SETS: tuple[str, ...] = tuple(f"{n}t-{m}a" for n in (36, 72, 100) for m in (5, 8, 10))


def parse_paper_sets(text: str, option: str = "--instances") -> list[str]:
    """The comma-separated set names of ``text``; an unknown one is a :class:`MatecInputError`
    on ``option``."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in PAPER_SETS]
    if unknown:
        raise MatecInputError(option, f"unknown set(s) {unknown}; choose from {list(PAPER_SETS)}")
    if not names:  # a run over no set used to end in a traceback on the empty table
        raise MatecInputError(option, f"names no set; choose from {list(PAPER_SETS)}")
    return names


def load_paper_set(root: Path, name: str) -> Instance:
    """The instance of set ``name`` (one of :data:`PAPER_SETS`) in the ``instances/`` folder of
    the repository at ``root``."""
    if name not in PAPER_SETS:
        raise ValueError(f"unknown set {name!r}; one of {PAPER_SETS}")
    return load_instance(Path(root) / "instances" / f"paper-21x47-{name}.json")
