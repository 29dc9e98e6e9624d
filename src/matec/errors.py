"""Error types shared by the whole toolkit.

Every problem with user input is raised as :class:`MatecInputError`, whose message names the
offending field (a JSON path such as ``agvs[1].start``) and the reason. The CLI turns it into one
line on stderr and exit code 1, never a traceback.
"""

from __future__ import annotations


class MatecError(Exception):
    """Base class of every error matec raises on purpose."""


class MatecInputError(MatecError, ValueError):
    """Bad input: the message says which field is wrong and why."""

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")
