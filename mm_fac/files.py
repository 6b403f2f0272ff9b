"""Atomic file output: a partial file is never left behind (error, full disk, Ctrl-C)."""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile
from collections.abc import Iterator
from typing import IO, Any


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **options: Any
                ) -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path``; it replaces ``path`` only when the block ends.

    The temporary file (``.NAME.XXXX.tmp`` in the same folder, created with the parent
    folders) gets the usual permissions of a new file (``0o666`` less the umask) and is moved
    over ``path`` with :func:`os.replace`; if the block raises (including
    ``KeyboardInterrupt``) it is removed and ``path`` is left as it was. ``mode`` is ``"w"`` or
    ``"wb"``; ``options`` go to :func:`open` (``encoding``, ``newline``).
    """
    target = pathlib.Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, mode, **options) as stream:
            yield stream
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temp, 0o666 & ~umask)
        os.replace(temp, target)
    except BaseException:
        pathlib.Path(temp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike[str], text: str) -> pathlib.Path:
    """``pathlib.Path(path).write_text(text, encoding="utf-8")``, atomically."""
    with atomic_open(path, "w", encoding="utf-8") as stream:
        stream.write(text)
    return pathlib.Path(path)
