"""numba caches mm_fac's kernels per user, never inside the installed package (README bug)."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import mm_fac
from mm_fac.fac import kernels


def _dispatchers():
    return [value for value in vars(kernels).values() if hasattr(value, "_cache")]


def test_kernels_cache_outside_the_package():
    package = pathlib.Path(mm_fac.__file__).resolve().parent
    root = kernels.cache_dir()
    assert len(_dispatchers()) == 10
    for dispatcher in _dispatchers():
        path = pathlib.Path(dispatcher._cache.cache_path).resolve()
        assert path.is_relative_to(root.resolve()) and not path.is_relative_to(package)


_PROBE = ("import numba.core.config as c, mm_fac.fac.kernels as k; "
          "print(k.cache_dir()); print(k.count_kernel._cache.cache_path); print(repr(c.CACHE_DIR))")


def _probe(**env):
    clean = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    result = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                            check=True, env={**clean, **env},
                            cwd=pathlib.Path(mm_fac.__file__).resolve().parents[1])
    return result.stdout.splitlines()


def test_cache_dir_follows_xdg_and_numba_cache_dir(tmp_path):
    root, path, config = _probe(XDG_CACHE_HOME=str(tmp_path))
    assert root == str(tmp_path / "mm_fac" / "numba") and path.startswith(root + os.sep)
    assert config == "''"  # numba's own setting is restored after decorating the kernels
    root, path, config = _probe(XDG_CACHE_HOME="relative/ignored", HOME=str(tmp_path))
    assert root == str(tmp_path / ".cache" / "mm_fac" / "numba")
    own = tmp_path / "numba-own"
    root, path, config = _probe(NUMBA_CACHE_DIR=str(own), XDG_CACHE_HOME=str(tmp_path))
    assert root == str(own) and path.startswith(str(own) + os.sep) and config == repr(str(own))
