"""Argument types shared by every subcommand: numbers and texts are checked by the parser.

Each function is an argparse ``type=``: it returns the parsed value or raises
:class:`argparse.ArgumentTypeError`, which argparse turns into a usage error (exit 2) naming the
option. NaN, infinities, negative counts and empty texts never reach the library.
"""

from __future__ import annotations

import argparse
import fnmatch
import math
import os
from collections.abc import Callable, Sequence
from enum import StrEnum
from itertools import combinations
from pathlib import Path
from typing import Any, TypeVar

from matec.vocabulary import ScenarioObjective

#: Largest time limit in seconds any option accepts (one week): beyond it a limit means nothing.
MAX_SECONDS = 7 * 24 * 3600.0
#: Largest count any option accepts (scenario limits, seeds).
MAX_COUNT = 10**12
#: Local worker processes or solver threads per CPU of this machine at most: beyond that they
#: only compete for the cores (and every process costs memory; 100,000 HiGHS threads stall a run).
PER_CPU = 8


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _whole(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def positive_seconds(text: str) -> float:
    """A time limit: a finite number of seconds > 0 and at most :data:`MAX_SECONDS`."""
    value = _number(text)
    if not 0 < value <= MAX_SECONDS:
        raise argparse.ArgumentTypeError(f"must be > 0 and <= {MAX_SECONDS:.0f} s, got {text}")
    return value


def count_limit(text: str) -> float:
    """A limit on a count, written as a number such as 5e6: finite, from 1 to
    :data:`MAX_COUNT` (a limit of 0.5 scenarios used to be taken and reported as "the 0 that
    can be enumerated")."""
    value = _number(text)
    if not 1 <= value <= MAX_COUNT:
        raise argparse.ArgumentTypeError(f"must be >= 1 and <= {MAX_COUNT:.0e}, got {text}")
    return value


def fraction(text: str) -> float:
    """A finite number in [0, 1], e.g. a relative MIP gap."""
    value = _number(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, got {text}")
    return value


def nonnegative_int(text: str) -> int:
    """A whole number >= 0 (at most :data:`MAX_COUNT`), e.g. a seed or a worker count."""
    value = _whole(text)
    if not 0 <= value <= MAX_COUNT:
        raise argparse.ArgumentTypeError(
            f"must be a whole number from 0 to {MAX_COUNT:.0e}, got {text}"
        )
    return value


def positive_int(text: str) -> int:
    """A whole number >= 1 (at most :data:`MAX_COUNT`), e.g. a number of tasks or threads."""
    value = _whole(text)
    if not 1 <= value <= MAX_COUNT:
        raise argparse.ArgumentTypeError(
            f"must be a whole number from 1 to {MAX_COUNT:.0e}, got {text}"
        )
    return value


def tasks_by_agvs(text: str) -> tuple[int, int]:
    """A layout size ``TxV`` (e.g. ``8x3``): whole numbers of tasks and AGVs >= 1."""
    parts = text.lower().split("x")
    try:
        sizes = tuple(positive_int(part) for part in parts)
    except argparse.ArgumentTypeError:
        sizes = ()
    if len(sizes) != 2:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not TxV (tasks x AGVs, whole numbers >= 1, e.g. 8x3)"
        )
    return sizes[0], sizes[1]


def size_list(text: str) -> list[tuple[int, int]]:
    """Comma-separated layout sizes ``5x3,6x3`` (:func:`tasks_by_agvs`), at least one."""
    parts = [part.strip() for part in text.split(",") if part.strip()]
    if not parts:
        raise argparse.ArgumentTypeError("must name at least one size TxV, e.g. 8x3")
    return [tasks_by_agvs(part) for part in parts]


def local_count(minimum: int) -> Callable[[str], int]:
    """An argparse ``type=`` for a number of local worker processes or solver threads: a whole
    number from ``minimum`` to :data:`PER_CPU` per CPU of this machine."""
    limit = PER_CPU * (os.cpu_count() or 1)

    def parse(text: str) -> int:
        value = _whole(text)
        if not minimum <= value <= limit:
            raise argparse.ArgumentTypeError(
                f"must be a whole number from {minimum} to {limit} ({PER_CPU} per CPU of this "
                f"machine), got {text}"
            )
        return value

    parse.__name__ = "count"
    return parse


def budget(text: str) -> str:
    """A search budget, ``500evals`` or ``60s`` (:meth:`matec.assign.front.Budget.parse`: at most
    a week or a billion evaluations), checked here so that no work starts before a bad one."""
    from matec.assign.front import Budget
    from matec.errors import MatecInputError

    try:
        Budget.parse(text)
    except MatecInputError as exc:
        raise argparse.ArgumentTypeError(exc.reason) from None
    return text


def objective_list(text: str) -> tuple[str, ...]:
    """``G1,G3``: a non-empty subset of G1..G4 in the order given (repeats dropped)."""
    from matec.objectives import OBJECTIVE_NAMES

    names = tuple(dict.fromkeys(name.strip() for name in text.split(",")))
    if not names or not set(names) <= set(OBJECTIVE_NAMES):
        raise argparse.ArgumentTypeError(
            f"must be comma-separated objectives among {', '.join(OBJECTIVE_NAMES)}, got {text!r}"
        )
    return names


def source_tree(path: str | Path, option: str) -> Path:
    """``path`` when it is a source tree of matec (it has ``src/matec``), for the benchmarks
    that run an older tree against this one; a :class:`~matec.errors.MatecInputError` on
    ``option`` otherwise (the child process would import the installed matec instead and
    measure the wrong tree)."""
    from matec.errors import MatecInputError

    path = Path(path)
    if not (path / "src" / "matec").is_dir():
        raise MatecInputError(option, f"{str(path)!r} is no source tree of matec (no src/matec)")
    return path


def sample_indices(population: int, n: int, seed: int, option: str = "--n") -> list[int]:
    """``n`` distinct indices of ``range(population)`` drawn with ``seed`` (numpy's generator,
    as the benchmarks always drew them); more than ``population`` is a
    :class:`~matec.errors.MatecInputError` on ``option`` (it was numpy's traceback)."""
    import numpy as np

    from matec.errors import MatecInputError

    if n > population:
        raise MatecInputError(option, f"{n} scenarios asked, the instance has only {population:,}")
    return [int(i) for i in np.random.default_rng(seed).choice(population, n, replace=False)]


def choice_list(allowed: Sequence[str]) -> Callable[[str], list[str]]:
    """An argparse ``type=`` for ``nsga2,alns``: a non-empty comma-separated subset of
    ``allowed`` in the order given (repeats dropped), checked before any work."""

    def parse(text: str) -> list[str]:
        names = list(dict.fromkeys(name.strip() for name in text.split(",") if name.strip()))
        if not names or not set(names) <= set(allowed):
            raise argparse.ArgumentTypeError(
                f"must be comma-separated names among {', '.join(allowed)}, got {text!r}"
            )
        return names

    parse.__name__ = "list"
    return parse


def scenario_objective(args: argparse.Namespace) -> ScenarioObjective:
    """``--objective`` of solve / validate, with ``--per-scenario-front`` (its old spelling of
    ``front``); the two contradicting each other is a usage error."""
    from matec.errors import MatecUsageError

    if args.per_scenario_front and args.objective == ScenarioObjective.LEX:
        raise MatecUsageError("--per-scenario-front contradicts --objective lex; give one of them")
    return ScenarioObjective.FRONT if args.per_scenario_front else ScenarioObjective(args.objective)


def nonempty_text(text: str) -> str:
    """A text that is not empty or blank, e.g. a scenario key."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty")
    return text


def weights(text: str) -> dict[str, float]:
    """``G1=1,G3=0.001``: finite weights >= 0 on G1..G4, not all zero."""
    from matec.errors import MatecInputError
    from matec.objectives import parse_weights

    try:
        return parse_weights(text)
    except MatecInputError as exc:
        raise argparse.ArgumentTypeError(exc.reason) from None


E = TypeVar("E", bound=StrEnum)


def member_of(vocabulary: type[E]) -> Callable[[str], E]:
    """An argparse ``type=`` for a vocabulary (a StrEnum): the member named by the text, or a
    usage error that lists the vocabulary's values (not their Python reprs)."""

    def parse(text: str) -> E:
        try:
            return vocabulary(text)
        except ValueError:
            values = ", ".join(member.value for member in vocabulary)
            raise argparse.ArgumentTypeError(
                f"invalid choice: {text!r} (choose from {values})"
            ) from None

    parse.__name__ = vocabulary.__name__
    return parse


class InputPath(str):
    """A file the command reads (an instance, a schedule, a map): no output may land on it."""


class OutputPath(str):
    """A file the command writes, given by an option (``--out``, ``--log``, ``--store``, ...)."""


class OutputFolder(str):
    """A folder the command writes its files into (``--out DIR``); ``writes`` are the file
    names it may write there (shell patterns such as ``front-*.json``)."""

    writes: tuple[str, ...] = ()


def output_folder(*writes: str) -> Callable[[str], OutputFolder]:
    """An argparse ``type=`` marking an output folder and the file names written into it, so
    that an input file of the same name in that folder is refused before the work."""

    def parse(text: str) -> OutputFolder:
        if not text.strip():
            raise argparse.ArgumentTypeError("must not be empty")
        folder = OutputFolder(text)
        folder.writes = writes
        return folder

    return parse


def parse_checked(
    parser: argparse.ArgumentParser,
    argv: Sequence[str] | None = None,
    *,
    files: Sequence[str] = (),
    folders: Sequence[str] = (),
) -> argparse.Namespace:
    """``parser.parse_args(argv)``, then the outputs checked before any work (the scripts'
    rule, as the commands'): the options in ``files`` name files that can be written, those in
    ``folders`` folders that can be made; a problem is a :class:`~matec.errors.MatecInputError`
    naming the option."""
    from matec.outputs import check_file, check_folder

    args = parser.parse_args(argv)
    check_outputs_spare_inputs(args)
    for options, check in ((files, check_file), (folders, check_folder)):
        for option in options:
            value = getattr(args, option.removeprefix("--").replace("-", "_"))
            if value is not None:
                check(value, option)
    return args


def refuse_given(
    parser: argparse.ArgumentParser, args: argparse.Namespace, options: Sequence[str], why: str
) -> None:
    """Each of ``options`` whose value is not the parser's default (given as a value, not as a
    text to convert) is a :class:`~matec.errors.MatecInputError` naming it, ``why`` saying
    why it does not apply: an option another option makes meaningless is refused, not ignored
    (e.g. a benchmark's run options with ``--from-csv``, which only prints)."""
    from matec.errors import MatecInputError

    for option in options:
        dest = option.removeprefix("--").replace("-", "_")
        if getattr(args, dest) != parser.get_default(dest):
            raise MatecInputError(option, why)


def input_path(text: str) -> InputPath:
    """An argparse ``type=`` marking a file the command reads."""
    return InputPath(text)


def read_result_table(
    path: str | Path,
    option: str,
    columns: Sequence[str],
    *,
    json_lines: bool = False,
    numbers: Sequence[str] = (),
) -> Any:
    """A results table an option names (a CSV, or JSON lines), as a ``pandas.DataFrame``; a
    file that cannot be read, is not such a table, lacks one of ``columns`` or holds a value
    other than a number (or an empty cell) in one of ``numbers`` is a
    :class:`~matec.errors.MatecInputError` naming the option and the file (a script's summary
    of earlier runs used to end in a pandas traceback)."""
    import pandas as pd

    from matec.errors import MatecInputError

    try:
        table = pd.read_json(path, lines=True) if json_lines else pd.read_csv(path)
    except OSError as exc:
        raise MatecInputError(option, f"cannot read {path} ({exc.strerror})") from None
    except (UnicodeDecodeError, ValueError, pd.errors.ParserError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MatecInputError(option, f"{path} is not a results table ({reason})") from None
    missing = [c for c in (*columns, *numbers) if c not in table.columns]
    if missing:
        raise MatecInputError(
            option, f"{path} is not a results table of this script (no column {missing[0]!r})"
        )
    for column in numbers:
        values = pd.to_numeric(table[column], errors="coerce")
        bad = table[column][values.isna() & table[column].notna()]
        if len(bad):
            raise MatecInputError(
                option,
                f"{path}: column {column!r} holds {str(bad.iloc[0])[:40]!r} (row "
                f"{int(bad.index[0]) + 1}), not a number",
            )
        table[column] = values
    return table


def output_path(text: str) -> OutputPath:
    """An argparse ``type=`` marking a file the command writes (not empty)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty")
    return OutputPath(text)


def same_file(first: str, second: str) -> bool:
    """True when two paths name one file: the same file on disk (links included), or, for a
    file not there yet, the same resolved path."""
    try:
        if os.path.exists(first) and os.path.exists(second):
            return os.path.samefile(first, second)
    except OSError:
        pass
    return Path(first).resolve() == Path(second).resolve()


def check_outputs_spare_inputs(args: argparse.Namespace) -> None:
    """No output file of a command is one of its input files or another of its outputs, and
    no file it writes into an output folder is a symbolic link there.

    Called before the command runs, so the work never starts; a collision is a
    :class:`~matec.errors.MatecInputError` naming the output option.
    """
    from matec.errors import MatecInputError
    from matec.outputs import check_no_links

    values = vars(args).items()
    inputs = [(name, str(v)) for name, v in values if isinstance(v, InputPath)]
    outputs = [
        ("--" + name.replace("_", "-"), str(v)) for name, v in values if isinstance(v, OutputPath)
    ]
    for option, path in outputs:
        for name, read in inputs:
            if same_file(path, read):
                raise MatecInputError(
                    option,
                    f"{path!r} is the input {name} of this command and would be overwritten; "
                    "choose another file",
                )
    folders = [
        ("--" + name.replace("_", "-"), v) for name, v in values if isinstance(v, OutputFolder)
    ]
    for option, folder in folders:
        check_no_links(folder, folder.writes, option)
        for name, read in inputs:
            inside = same_file(str(Path(read).parent), str(folder))
            if inside and any(fnmatch.fnmatch(Path(read).name, w) for w in folder.writes):
                raise MatecInputError(
                    option,
                    f"the input {name} {read!r} lies in {str(folder)!r} under a name this "
                    "command writes there and would be overwritten; choose another folder",
                )
    for (first, one), (second, other) in combinations(outputs, 2):
        if same_file(one, other):
            raise MatecInputError(
                second, f"{other!r} is also the file of {first}; give each output its own file"
            )
