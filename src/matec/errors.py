"""Error types shared by the whole toolkit.

Every problem with user input is raised as :class:`MatecInputError`, whose message names the
offending field (a JSON path such as ``agvs[1].start``) and the reason. The CLI turns it into one
line on stderr and exit code 1, never a traceback.
"""

from __future__ import annotations

from enum import IntEnum


class MatecError(Exception):
    """Base class of every error matec raises on purpose."""


class MatecInputError(MatecError, ValueError):
    """Bad input: the message says which field is wrong and why."""

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")

    def __reduce__(self) -> tuple[type[MatecInputError], tuple[str, str]]:
        """Pickled by its two fields, so it crosses a process pool or Dask intact."""
        return (type(self), (self.field, self.reason))


class MatecUsageError(MatecError):
    """A combination of options the parser cannot check (e.g. none of two outputs): exit 2."""


class ExitCode(IntEnum):
    """The exit codes of the ``matec`` command (the README's "Limits" section lists them)."""

    OK = 0
    """Finished; every result it reports is proven (or needs no proof)."""
    INVALID = 1
    """Invalid input, work too large, a failed validation, or no answer (an empty heuristic
    front): one line naming the reason."""
    USAGE = 2
    """Usage error: unknown command or option, missing or malformed argument."""
    UNPROVEN = 3
    """Finished with a valid result that is not proven optimal (a solver time limit was hit)."""
    INTERRUPTED = 130
    """Interrupted (Ctrl-C); everything already computed is kept."""
