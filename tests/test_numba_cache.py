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


_TRY_LOCK = ("import fcntl, mm_fac.fac.kernels as k\n"
             "with open(k.cache_dir() / '.compile.lock', 'a') as f:\n"
             "    try:\n"
             "        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)\n"
             "    except BlockingIOError:\n"
             "        print('held')\n"
             "    else:\n"
             "        print('free')\n")


_HOLD_LOCK = ("import sys, mm_fac.fac.kernels as k\n"
              "with k.compile_lock():\n"
              "    print('locked', flush=True)\n"
              "    sys.stdin.readline()\n")


def test_one_process_at_a_time_compiles_the_kernels(tmp_path):
    """While a process holds compile_lock (its first count), another cannot take it."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    cwd = pathlib.Path(mm_fac.__file__).resolve().parents[1]

    def probe():
        return subprocess.run([sys.executable, "-c", _TRY_LOCK], capture_output=True, text=True,
                              env=env, cwd=cwd, check=True, timeout=120).stdout.strip()

    holder = subprocess.Popen([sys.executable, "-c", _HOLD_LOCK], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env=env, cwd=cwd)
    try:
        assert holder.stdout.readline().strip() == "locked"
        held = probe()
        holder.stdin.write("\n")
        holder.stdin.flush()
        assert holder.wait(timeout=120) == 0
    finally:
        holder.kill()
    assert (held, probe()) == ("held", "free")
