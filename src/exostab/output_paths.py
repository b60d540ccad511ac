"""Checks of where results will go, made before any long work starts.

A command that would solve for minutes and then fail to write its result checks its output
paths first: :func:`check_output_dir` for a results folder, :func:`check_output_file` for one
file. Neither creates anything: a folder that does not exist yet must be creatable, i.e. its
nearest existing ancestor must be a writable directory. Writability is probed by opening an
anonymous temporary file there (removed at once), which is what the writers will need, also for
users for whom permission bits mean nothing (root on a read-only mount).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from exostab.errors import OutputError


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def _check_writable_dir(folder: Path, flag: str, path: Path) -> None:
    if not folder.is_dir():
        raise OutputError(f"{flag} {path}: {folder} exists and is not a directory")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as error:
        raise OutputError(f"{flag} {path}: cannot write in {folder} ({error.strerror or error})") from None


def check_output_dir(path: str | Path, flag: str = "--out") -> Path:
    """``path`` as a results folder: an existing writable directory, or a path whose nearest
    existing ancestor is one. ``flag`` names the option in the one-line :class:`OutputError`."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{flag} {path}: exists and is not a directory")
    _check_writable_dir(_nearest_existing(path), flag, path)
    return path


def check_output_file(path: str | Path, flag: str = "--out") -> Path:
    """``path`` as a result file: not a directory, and its folder writable or creatable (see
    :func:`check_output_dir`)."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{flag} {path}: is a directory, expected a file name")
    _check_writable_dir(_nearest_existing(path.parent), flag, path)
    return path
