"""Where matec writes: safe default folders, writability checks, and which files a run owns.

* :func:`folder_name` turns an instance name into a single, harmless folder name (a name from an
  input file never becomes a path: no separators, no ``..``, no leading dot, bounded length).
* :func:`default_folder` is ``out/<folder name>`` under the current directory — the one place
  every command derives its default output folder from.
* :func:`check_file` / :func:`check_folder` check that an output path can be written *before*
  any work starts; a problem is a :class:`~matec.errors.MatecInputError` naming the option.
* :class:`Manifest` records the files a run wrote into a folder (name and SHA-256), so that a
  later run removes only stale files it wrote itself and never a file someone else put there.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import os
import re
from collections.abc import Iterable
from pathlib import Path

from matec.errors import MatecInputError

OUTPUT_ROOT = Path("out")
NAME_LIMIT = 64
MANIFEST = ".matec-outputs.json"
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
PICTURE_SUFFIXES = (".png", ".svg", ".pdf")


def folder_name(name: str) -> str:
    """A folder name for an instance name: ``[A-Za-z0-9._-]``, no leading dot, at most 64 chars.

    A name that is already safe is kept as it is; any other gets a short hash of the original
    appended, so that two different names never share a folder.
    """
    slug = _UNSAFE.sub("-", name).lstrip(".-")[:NAME_LIMIT].rstrip(".-")
    if slug == name and slug:
        return slug
    digest = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{slug[: NAME_LIMIT - 9] or 'instance'}-{digest}"


def default_folder(instance_name: str, *parts: str) -> Path:
    """``out/<folder name>[/parts...]``: the default output folder of an instance."""
    return OUTPUT_ROOT.joinpath(folder_name(instance_name), *parts)


def _nearest_existing(path: Path) -> Path:
    """The path itself or its closest ancestor that exists."""
    probe = path.absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def _writable_dir(folder: Path) -> bool:
    return os.access(folder, os.W_OK | os.X_OK)


def check_file(path: str | Path, option: str, *, suffixes: Iterable[str] | None = None) -> Path:
    """Check that a file can be written at ``path`` (its folder exists and is writable).

    ``suffixes`` (lower case, with the dot) restricts the file name's extension.
    """
    path = Path(path)
    if suffixes is not None:
        allowed = tuple(suffixes)
        if path.suffix.lower() not in allowed:
            raise MatecInputError(
                option, f"{str(path)!r} needs one of the extensions {', '.join(allowed)}"
            )
    if path.is_dir():
        raise MatecInputError(option, f"{str(path)!r} is a folder, expected a file name")
    parent = path.absolute().parent
    if not parent.is_dir():
        existing = _nearest_existing(parent)
        why = (
            f"{str(existing)!r} is a file, not a folder"
            if existing.exists() and not existing.is_dir()
            else f"folder {str(parent)!r} does not exist"
        )
        raise MatecInputError(option, f"cannot write {str(path)!r}: {why}")
    if not _writable_dir(parent) or (path.exists() and not os.access(path, os.W_OK)):
        raise MatecInputError(option, f"cannot write {str(path)!r}: permission denied")
    _probe(path, option)
    return path


def _probe(path: Path, option: str) -> None:
    """Open ``path`` for appending (nothing is written); a file made by the probe is removed."""
    existed = path.exists()
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_NONBLOCK", 0)
    try:
        os.close(os.open(path, flags, 0o644))  # non-blocking: a FIFO without a reader fails
    except OSError as exc:
        raise MatecInputError(
            option, f"cannot write {str(path)!r} ({exc.strerror or exc})"
        ) from None
    if not existed:
        path.unlink(missing_ok=True)


def check_folder(path: str | Path, option: str) -> Path:
    """Check that ``path`` is (or can be created as) a writable folder."""
    path = Path(path)
    existing = _nearest_existing(path)
    if not existing.is_dir():
        raise MatecInputError(
            option, f"cannot use {str(path)!r} as output folder: {str(existing)!r} is a file"
        )
    if not _writable_dir(existing):
        raise MatecInputError(
            option, f"cannot write to folder {str(existing)!r}: permission denied"
        )
    return path


def check_no_links(folder: str | Path, names: Iterable[str], option: str) -> None:
    """No entry of ``folder`` whose name matches one of ``names`` (shell patterns: the files a
    command writes there) is a symbolic link: writing it would write the file the link points
    to, outside the folder (a :class:`~matec.errors.MatecInputError` naming ``option``)."""
    folder = Path(folder)
    patterns = tuple(names)
    if not patterns or not folder.is_dir():
        return
    for entry in sorted(folder.iterdir()):
        if entry.is_symlink() and any(fnmatch.fnmatch(entry.name, p) for p in patterns):
            raise MatecInputError(
                option,
                f"{str(entry)!r} is a symbolic link (to {os.readlink(entry)!r}) where this "
                "command writes a file, and would write outside the folder; remove the link "
                "or choose another folder",
            )


def make_folder(path: str | Path, option: str, writes: Iterable[str] = ()) -> Path:
    """Create an output folder (and its parents) after :func:`check_folder` and, for the file
    names ``writes`` (shell patterns), :func:`check_no_links`."""
    path = check_folder(path, option)
    check_no_links(path, writes, option)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MatecInputError(
            option, f"cannot create folder {str(path)!r} ({exc.strerror})"
        ) from None
    return path


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class Manifest:
    """The files matec wrote into one folder, with their SHA-256 (``.matec-outputs.json``)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / MANIFEST
        self.previous = self._read()

    def _read(self) -> dict[str, str]:
        """Recorded names and digests; anything malformed is ignored (then nothing is removed)."""
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}
        files = data.get("files") if isinstance(data, dict) else None
        if not isinstance(files, dict):
            return {}
        return {
            name: digest
            for name, digest in files.items()
            if isinstance(name, str)
            and isinstance(digest, str)
            and name == Path(name).name
            and name not in ("", ".", "..", MANIFEST)
        }

    def remove_stale(self, pattern: str, keep: Iterable[str] = ()) -> list[str]:
        """Remove earlier outputs matching ``pattern`` (glob) that this tool wrote and nobody
        changed since; returns the names removed."""
        keep = set(keep)
        removed = []
        for name, digest in self.previous.items():
            target = self.folder / name
            if (
                name in keep
                or not Path(name).match(pattern)
                or not target.is_file()
                or target.is_symlink()
            ):
                continue
            if _sha256(target) == digest:
                target.unlink()
                removed.append(name)
        return removed

    def record(self, written: Iterable[Path]) -> None:
        """Write the manifest: the files of this run (and earlier ones still present unchanged)."""
        files = {
            name: digest
            for name, digest in self.previous.items()
            if (self.folder / name).is_file() and _sha256(self.folder / name) == digest
        }
        for path in written:
            path = Path(path)
            if path.parent.absolute() == self.folder.absolute() and path.is_file():
                files[path.name] = _sha256(path)
        text = json.dumps(
            {"format": "matec-outputs/1", "files": dict(sorted(files.items()))}, indent=1
        )
        self.path.write_text(text + "\n", encoding="utf-8")
