"""Atomic file output: a partial file is never left behind (error, full disk, Ctrl-C)."""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile
from collections.abc import Iterator
from typing import IO, Any


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[pathlib.Path]:
    """A temporary path next to ``path``; it replaces ``path`` only when the block ends.

    For writers that open files by name (sqlite3): the temporary file (``.NAME.XXXX.tmp`` in
    the same folder, created with the parent folders, empty) gets the usual permissions of a
    new file (``0o666`` less the umask) and is moved over ``path`` with :func:`os.replace`; if
    the block raises (including ``KeyboardInterrupt``) it is removed and ``path`` is left as
    it was.
    """
    target = pathlib.Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(handle)
    try:
        yield pathlib.Path(temp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temp, 0o666 & ~umask)
        os.replace(temp, target)
    except BaseException:
        pathlib.Path(temp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **options: Any
                ) -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path``; it replaces ``path`` only when the block ends.

    :func:`atomic_path`, opened: ``mode`` is ``"w"`` or ``"wb"``; ``options`` go to
    :func:`open` (``encoding``, ``newline``).
    """
    with atomic_path(path) as temp, open(temp, mode, **options) as stream:
        yield stream


def write_text_atomic(path: str | os.PathLike[str], text: str) -> pathlib.Path:
    """``pathlib.Path(path).write_text(text, encoding="utf-8")``, atomically."""
    with atomic_open(path, "w", encoding="utf-8") as stream:
        stream.write(text)
    return pathlib.Path(path)
