"""Atomic file writes: a crash or an error never leaves a half-written file behind.

Every result file is written under a temporary name in its final folder and renamed into place
once complete: :func:`write_bytes_atomic` / :func:`write_text_atomic` for content in memory,
:func:`save_figure_atomic` for matplotlib figures, and :class:`AtomicPath` for writers that need
a file name of their own (the video encoder). The temporaries are hidden ``.NAME.*.part*``
files; a failed write removes its own. An operating-system error (an unwritable folder, a full
disk) is an :class:`~exostab.errors.OutputError` naming the file, on one line.
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from types import TracebackType
from typing import Any

from exostab.errors import OutputError


def _output_error(path: Path, error: OSError) -> OutputError:
    return OutputError(f"{path}: cannot write ({error.strerror or error})")


def _make_parent(path: Path) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise _output_error(path, error) from None


def _public_permissions(path: Path | str) -> None:
    """The usual permissions (0666 minus the umask), not mkstemp's private 0600."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) atomically; see :func:`write_bytes_atomic`."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_bytes_atomic(path: str | Path, content: bytes) -> Path:
    """Write ``content`` to ``path`` through a temporary file in the same folder and a rename.

    The folder is created if needed; the file gets the usual permissions (0666 minus the umask).
    """
    path = Path(path)
    with AtomicPath(path) as temporary, open(temporary, "wb") as stream:
        stream.write(content)
    return path


def save_figure_atomic(figure: Any, path: str | Path, **savefig: Any) -> Path:
    """``figure.savefig(path, **savefig)``, atomically (rendered in memory, then written with
    :func:`write_bytes_atomic`); the format follows the suffix of ``path``."""
    path = Path(path)
    buffer = io.BytesIO()
    figure.savefig(buffer, format=path.suffix.lstrip(".") or "png", **savefig)
    return write_bytes_atomic(path, buffer.getvalue())


def leftover_temporaries(folder: str | Path) -> list[Path]:
    """The temporaries of :class:`AtomicPath` in ``folder`` that a killed writer left behind
    (``.NAME.<random>.part.SUFFIX``, and ``.NAME.<random>.part`` of files without a suffix or
    of earlier versions)."""
    folder = Path(folder)
    return sorted({*folder.glob(".*.part"), *folder.glob(".*.part.*")})


class AtomicPath:
    """A temporary file name beside ``path`` for a writer that needs a name (e.g. an encoder):
    :meth:`commit` renames it to ``path``, :meth:`discard` removes it.

    As a context manager it yields the temporary path, commits on success and discards on an
    exception. The temporary keeps ``path``'s suffix (encoders choose the format by it):
    ``.NAME.<random>.part.SUFFIX``. It is created (empty) at construction, with the folder.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        _make_parent(self.path)
        try:
            handle, name = tempfile.mkstemp(
                dir=self.path.parent, prefix=f".{self.path.name}.", suffix=f".part{self.path.suffix}"
            )
        except OSError as error:
            raise _output_error(self.path, error) from None
        os.close(handle)
        self.temporary = Path(name)
        self._open = True

    def commit(self) -> Path:
        """Rename the temporary to :attr:`path` (with the usual permissions); returns the path."""
        try:
            _public_permissions(self.temporary)
            os.replace(self.temporary, self.path)
        except OSError as error:
            self.discard()
            raise _output_error(self.path, error) from None
        self._open = False
        return self.path

    def discard(self) -> None:
        """Remove the temporary (nothing is written at :attr:`path`)."""
        self.temporary.unlink(missing_ok=True)
        self._open = False

    def __enter__(self) -> Path:
        return self.temporary

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, traceback: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
            if isinstance(exc, OSError):
                raise _output_error(self.path, exc) from None
