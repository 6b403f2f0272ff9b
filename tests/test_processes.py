"""Every process a command starts ends with it: ``mm-fac view`` stopped by any signal.

Linux only: the processes and their listening sockets are read from ``/proc``. Every viewer
here takes a free port chosen by the OS (``MM_FAC_VIEW_PORT=0``), so tests running in
parallel never share one.
"""

import os
import pathlib
import re
import select
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

import pytest

from mm_fac import processes
from mm_fac.motion.state import State
from mm_fac.viz.meshcat.commands import ViewError
from mm_fac.viz.meshcat.server import PORT_VARIABLE, ServedScene

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads /proc (Linux)")

START_TIMEOUT = 180.0  # s: imports and the scene on a loaded machine
EXIT_TIMEOUT = 60.0  # s

# the CLI as a user runs it; SIGINT restored to raising KeyboardInterrupt, because a shell
# running the tests in the background ignores SIGINT and children inherit that
VIEW_CODE = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler)\n"
             "from planners.cli import main\nsys.exit(main(sys.argv[1:]))\n")


@pytest.fixture(scope="module")
def run_file(record_constant, waves, base_robot, tmp_path_factory):
    state = State(0.5, -0.3, 0.4, v=0.6)
    traj = record_constant(base_robot, waves, state, [0.3, 0.5], [0.1] * 4,
                           {"planner": "greedy", "metric": "fac"}, grid_points=8)
    return traj.save(tmp_path_factory.mktemp("runs") / "run.npz")


# ---------------------------------------------------------------------------------- /proc


def _children(pid):
    """Direct children of ``pid`` (every thread's)."""
    found = []
    for task in pathlib.Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return found


def _descendants(pid):
    out, todo = [], [pid]
    while todo:
        kids = _children(todo.pop())
        out += kids
        todo += kids
    return out


def _running(pid):
    """Whether ``pid`` exists and is not a zombie (an orphan's zombie may wait for init)."""
    try:
        stat = pathlib.Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[0] not in ("Z", "X")


def _listening():
    """``{socket inode: port}`` of every TCP socket listening on this machine (IPv4, IPv6)."""
    found = {}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = pathlib.Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if fields[3] == "0A":  # LISTEN
                found[int(fields[9])] = int(fields[1].rpartition(":")[2], 16)
    return found


def _ports_of(pid):
    """Ports ``pid`` listens on."""
    inodes = set()
    for fd in pathlib.Path(f"/proc/{pid}/fd").glob("*"):
        try:
            match = re.fullmatch(r"socket:\[(\d+)\]", os.readlink(fd))
        except OSError:
            continue
        if match:
            inodes.add(int(match.group(1)))
    return {port for inode, port in _listening().items() if inode in inodes}


def _refused(port):
    with socket.socket() as sock:
        sock.settimeout(5)
        return sock.connect_ex(("127.0.0.1", port)) != 0


def _wait_for(condition, timeout):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


# ---------------------------------------------------------------------------------- viewer


def _start_viewer(run_file):
    env = {**os.environ, PORT_VARIABLE: "0"}
    err = tempfile.TemporaryFile()  # not a pipe: a chatty stderr cannot block the viewer
    proc = subprocess.Popen([sys.executable, "-c", VIEW_CODE, "view", str(run_file)], env=env,
                            stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL)
    proc.err = err
    url, output, deadline = None, b"", time.monotonic() + START_TIMEOUT
    while url is None:
        remaining = deadline - time.monotonic()
        if remaining <= 0 or not select.select([proc.stdout], [], [], remaining)[0]:
            break
        line = proc.stdout.readline()
        if not line:
            break
        output += line
        match = re.search(rb"meshcat viewer: (http://127\.0\.0\.1:(\d+)/static/)", line)
        if match:
            url, port = match.group(1).decode(), int(match.group(2))
    if url is None:
        proc.kill()
        proc.wait(timeout=EXIT_TIMEOUT)
        pytest.fail(f"the viewer did not serve: {output.decode()} {_stderr(proc)}")
    return proc, url, port


def _stderr(proc):
    proc.err.seek(0)
    return proc.err.read().decode("utf-8", "replace")


def _cleanup(proc, pids):
    """Leave nothing behind should the test fail."""
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=EXIT_TIMEOUT)
    proc.stdout.close()
    proc.err.close()
    for pid in pids:
        if _running(pid):
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=lambda s: signal.Signals(s).name)
def test_the_viewer_stopped_by_a_signal_leaves_no_process_and_no_port(run_file, signum):
    proc, url, port = _start_viewer(run_file)
    pids = _descendants(proc.pid)
    try:
        assert len(pids) == 1, f"expected the meshcat server alone, got {pids}"
        (server,) = pids
        ports = _ports_of(server)
        assert port in ports and len(ports) == 2, ports  # the web page and ZMQ
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        proc.send_signal(signum)
        assert proc.wait(timeout=EXIT_TIMEOUT) == 0
        err = _stderr(proc)
        assert "Traceback" not in err, err
        # the viewer reaped its server before it exited: nothing to wait for
        assert not [p for p in pids if _running(p)]
        assert not ports & set(_listening().values())
        assert all(_refused(p) for p in ports)
    finally:
        _cleanup(proc, pids)


def test_a_killed_viewer_s_server_ends_on_its_own(run_file):
    """SIGKILL runs no handler: the server sees its lifeline (stdin) close and exits."""
    proc, url, port = _start_viewer(run_file)
    pids = _descendants(proc.pid)
    try:
        (server,) = pids
        ports = _ports_of(server)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=EXIT_TIMEOUT) == -signal.SIGKILL
        assert _wait_for(lambda: not _running(server), EXIT_TIMEOUT)
        assert _wait_for(lambda: not ports & set(_listening().values()), EXIT_TIMEOUT)
        assert _refused(port)
    finally:
        _cleanup(proc, pids)


# ---------------------------------------------------------------------------------- library


def test_stop_signals_raise_stopped_and_restore_the_handlers():
    if threading.current_thread() is not threading.main_thread():  # the signal would kill us
        pytest.skip("signal handlers run in the main thread only")
    before = {s: signal.getsignal(s) for s in processes.STOP_SIGNALS}
    for signum in processes.STOP_SIGNALS:
        with pytest.raises(KeyboardInterrupt) as caught:
            with processes.stop_signals():
                os.kill(os.getpid(), signum)
                time.sleep(5)  # the handler raises at once
        assert isinstance(caught.value, processes.Stopped)
        assert caught.value.signum == signum and signal.Signals(signum).name in str(caught.value)
    assert {s: signal.getsignal(s) for s in processes.STOP_SIGNALS} == before


def test_stop_signals_keep_an_ignored_signal_ignored():
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    try:
        with processes.stop_signals():
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is not signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGHUP)  # ignored: nothing happens
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, previous)


def test_stop_child_ends_the_child_s_group_even_what_ignores_sigterm():
    # the child starts a grandchild that ignores SIGTERM, prints its pid, then waits
    code = ("import signal, subprocess, sys, time\n"
            "g = subprocess.Popen([sys.executable, '-c', 'import signal, time; "
            "signal.signal(signal.SIGTERM, signal.SIG_IGN); print(1, flush=True); "
            "time.sleep(600)'], stdout=subprocess.PIPE)\n"
            "g.stdout.readline()\n"
            "print(g.pid, flush=True)\ntime.sleep(600)\n")
    child = processes.python_child(code, stdout=subprocess.PIPE)
    grandchild = None
    try:
        assert select.select([child.stdout], [], [], START_TIMEOUT)[0]
        grandchild = int(child.stdout.readline())
        assert os.getpgid(grandchild) == child.pid != os.getpgid(0)  # its own group
        processes.stop_child(child, grace=0.5)  # the group SIGKILLed after the grace period
        assert child.returncode is not None
        assert _wait_for(lambda: not _running(grandchild), EXIT_TIMEOUT)
    finally:
        if child.returncode is None:
            child.kill()
            child.wait()
        if grandchild is not None and _running(grandchild):
            os.kill(grandchild, signal.SIGKILL)


def test_served_scene_takes_the_port_asked_for_and_says_when_it_is_taken(monkeypatch):
    with ServedScene(port=0) as served:
        port = int(re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", served.web_url).group(1))
        assert _ports_of(served.pid) >= {port}
        with pytest.raises(ViewError, match=rf"could not start: port {port} on 127\.0\.0\.1"):
            ServedScene(port=port)
        monkeypatch.setenv(PORT_VARIABLE, str(port))
        with pytest.raises(ViewError, match=rf"port {port}"):
            ServedScene()
    assert not served.alive() and _refused(port)
    for bad in ("seven", "-1", "70000"):
        monkeypatch.setenv(PORT_VARIABLE, bad)
        with pytest.raises(ViewError, match=rf"{PORT_VARIABLE}='{bad}' must be a port number"):
            ServedScene()
    with pytest.raises(ViewError, match="port must be a port number"):
        ServedScene(port=True)


def test_a_server_that_dies_at_start_says_so(monkeypatch):
    from mm_fac.viz.meshcat import server

    monkeypatch.setattr(server, "_SERVER_CODE", "import sys; sys.exit(3)")
    with pytest.raises(ViewError, match=r"the meshcat server exited \(code 3\) before it started"):
        ServedScene(port=0)
