"""Atomic output files: a failed or interrupted write leaves nothing partial behind."""

from __future__ import annotations

import os

import pytest

from mm_fac.files import atomic_open, write_text_atomic


def test_atomic_open_replaces_only_when_done(tmp_path):
    target = tmp_path / "sub" / "table.csv"
    write_text_atomic(target, "old\n")
    with pytest.raises(RuntimeError):
        with atomic_open(target, "w") as stream:
            stream.write("partial")
            raise RuntimeError("disk full")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["table.csv"]  # no temp left
    with atomic_open(target, "wb") as stream:
        stream.write(b"new\n")
    assert target.read_bytes() == b"new\n"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_interrupted_write_leaves_no_file(tmp_path):
    target = tmp_path / "figure.png"
    with pytest.raises(KeyboardInterrupt):
        with atomic_open(target, "wb") as stream:
            stream.write(b"\x89PNG")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
