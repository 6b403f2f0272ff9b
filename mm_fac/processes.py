"""Child processes that end with the command that started them, however it is stopped.

Three layers, each covering what the one before cannot:

1. :func:`stop_signals` turns SIGTERM (a process manager, ``kill``) and SIGHUP (a closed
   terminal) into :class:`Stopped`, a :class:`KeyboardInterrupt`, exactly as Python already
   turns SIGINT (Ctrl-C) into one: the ``finally`` blocks and context managers that stop the
   children run for all three. Without it, Python dies on SIGTERM/SIGHUP at once and its
   children live on.
2. :func:`stop_child` ends a child started by :func:`start_child` and the child's whole
   process group: SIGTERM, a grace period, then SIGKILL, the group killed before the child is
   reaped (so its id cannot have been reused), and robust to a second signal arriving meanwhile.
3. A lifeline for a parent that dies hard (SIGKILL, a crash, the OOM killer): the child's
   stdin is a pipe whose only writer is the parent; the kernel closes it when the parent dies,
   whatever the cause, and the child ends on the end of file (:data:`LIFELINE_CODE`). Unlike
   ``prctl(PR_SET_PDEATHSIG)`` this has no race with the parent dying before the child is set
   up (an end of file stays readable), needs no ``preexec_fn`` (unsafe with threads), does not
   fire when merely the thread that started the child ends, and is not Linux-only.

The child runs in its own session (``start_new_session``): a Ctrl-C in the terminal reaches
only the command, which then stops the child in order, and the child's own children share its
process group, so :func:`stop_child` ends them too.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

__all__ = ["LIFELINE_CODE", "STOP_SIGNALS", "Stopped", "python_child", "start_child",
           "stop_child", "stop_signals"]

STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
"""The signals :func:`stop_signals` turns into :class:`Stopped` (SIGINT already raises)."""

LIFELINE_CODE = """
def watch_lifeline(ioloop):
    import os, sys
    fd = sys.stdin.fileno()

    def on_read(fd, events):
        if not os.read(fd, 4096):  # end of file: the parent is gone
            ioloop.remove_handler(fd)
            ioloop.stop()

    ioloop.add_handler(fd, on_read, ioloop.READ)
"""
"""Python source of ``watch_lifeline(ioloop)`` for a child running a tornado IOLoop: stops the
loop when the parent's end of the child's stdin closes (see the module docstring)."""


class Stopped(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived (:func:`stop_signals`); ``signum`` says which.

    A :class:`KeyboardInterrupt`, so code that ends cleanly on Ctrl-C ends the same way, and
    ``except Exception`` does not swallow it.
    """

    def __init__(self, signum: int):
        self.signum = int(signum)
        super().__init__(f"stopped by {signal.Signals(self.signum).name}")


def _raise_stopped(signum: int, frame: Any) -> None:
    raise Stopped(signum)


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise :class:`Stopped` in the main thread.

    A signal the process ignores (``nohup`` ignores SIGHUP) stays ignored; the previous
    handlers come back when the block ends. Outside the main thread (where Python cannot set
    handlers) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    try:
        for signum in STOP_SIGNALS:
            if signal.getsignal(signum) is not signal.SIG_IGN:
                previous[signum] = signal.signal(signum, _raise_stopped)
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


def start_child(args: Sequence[str], **popen: Any) -> subprocess.Popen[bytes]:
    """Start ``args`` in its own session, its stdin the lifeline pipe (module docstring).

    ``popen`` goes to :class:`subprocess.Popen` (``stdin`` and ``start_new_session`` are set
    here). Stop the child with :func:`stop_child`.
    """
    return subprocess.Popen(list(args), stdin=subprocess.PIPE,
                            start_new_session=hasattr(os, "killpg"), **popen)


def _exited(proc: subprocess.Popen[bytes]) -> bool:
    """Whether ``proc`` has exited, without reaping it (its id stays taken)."""
    if proc.returncode is not None:
        return True
    if not hasattr(os, "waitid"):  # pragma: no cover - no waitid: reap (then no group kill)
        return proc.poll() is not None
    try:
        return os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is not None
    except ChildProcessError:
        return True


def _kill_group(proc: subprocess.Popen[bytes], signum: int) -> None:
    """Send ``signum`` to the process group of ``proc`` (the child alone without groups)."""
    if proc.returncode is not None:  # reaped: its id may belong to another process now
        return
    try:
        if hasattr(os, "killpg"):
            os.killpg(proc.pid, signum)
        else:  # pragma: no cover - Windows
            proc.send_signal(signum)
    except (ProcessLookupError, PermissionError):
        pass


def stop_child(proc: subprocess.Popen[bytes], grace: float = 5.0) -> None:
    """End ``proc`` (from :func:`start_child`) and its process group; reap it.

    Closes the lifeline and sends SIGTERM to the group, waits up to ``grace`` seconds for the
    child to exit, then sends SIGKILL to what is left of the group (the child is reaped only
    after that, so the group id is still its own). A second signal arriving meanwhile cannot
    leave the child running: the SIGKILL is sent in a ``finally``.
    """
    try:
        if proc.stdin is not None:
            with contextlib.suppress(OSError):
                proc.stdin.close()
        _kill_group(proc, signal.SIGTERM)
        deadline = time.monotonic() + grace
        while not _exited(proc) and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        _kill_group(proc, getattr(signal, "SIGKILL", signal.SIGTERM))
        if proc.returncode is None:
            proc.wait()
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()


def python_child(code: str, *args: str, **popen: Any) -> subprocess.Popen[bytes]:
    """:func:`start_child` of ``python -u -c CODE ARGS...`` with this interpreter."""
    return start_child([sys.executable, "-u", "-c", code, *args], **popen)
