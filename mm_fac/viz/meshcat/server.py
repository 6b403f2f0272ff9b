"""A meshcat server bound to 127.0.0.1 in a subprocess, and the client that feeds it a scene."""

from __future__ import annotations

import os
import select
import subprocess
import time

from mm_fac.processes import LIFELINE_CODE, python_child, stop_child
from mm_fac.viz.meshcat.commands import SceneCommand, ViewError

PORT_VARIABLE = "MM_FAC_VIEW_PORT"
"""Environment variable with the web page's port: a number, 0 for any free port (the OS picks
it); unset, the first free one from 7000 up (meshcat's default)."""

_SERVER_CODE = LIFELINE_CODE + """
import sys

import tornado.httpserver
import tornado.netutil
import tornado.web
import zmq
from meshcat.servers import zmqserver as z

class App(tornado.web.Application):
    port = None

    def listen(self, port, address="127.0.0.1", **kwargs):
        sockets = tornado.netutil.bind_sockets(port, address="127.0.0.1")
        server = tornado.httpserver.HTTPServer(self, **kwargs)
        server.add_sockets(sockets)
        self.port = sockets[0].getsockname()[1]
        return server

class Bridge(z.ZMQWebSocketBridge):
    def make_app(self):
        return App([(r"/static/(.*)", z.StaticFileHandlerNoCache,
                     {"path": z.VIEWER_ROOT, "default_filename": z.VIEWER_HTML}),
                    (r"/", z.WebSocketHandler, {"bridge": self})])

    def setup_zmq(self, url):
        socket, stream, _ = super().setup_zmq(url)
        return socket, stream, socket.getsockopt_string(zmq.LAST_ENDPOINT)

port = int(sys.argv[1]) if sys.argv[1] else None
try:  # the ZMQ port is any free one: only this server's client uses it
    bridge = Bridge(host="127.0.0.1", zmq_url="tcp://127.0.0.1:*", port=port)
except OSError as error:
    print(f"error=port {port} on 127.0.0.1: {error.strerror or error}", flush=True)
    sys.exit(1)
watch_lifeline(bridge.ioloop)
print("zmq_url=" + bridge.zmq_url, flush=True)
print(f"web_url=http://127.0.0.1:{bridge.app.port}/static/", flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


def _port(port: int | None) -> int | None:
    """The web port asked for: ``port``, else :data:`PORT_VARIABLE`, else ``None``."""
    where = "port"
    if port is None:
        text = os.environ.get(PORT_VARIABLE, "").strip()
        if not text:
            return None
        where = f"{PORT_VARIABLE}={text!r}"
        try:
            port = int(text)
        except ValueError:
            port = -1
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ViewError(f"{where} must be a port number in [0, 65535] (0: any free port), "
                        f"got {port!r}")
    return port


class ServedScene:
    """A meshcat server subprocess (HTTP, websocket and ZMQ on 127.0.0.1) and its client.

    The server ends with this object (:meth:`close`, the context manager) and, if this process
    dies without closing it, on its own (:mod:`mm_fac.processes`).

    Parameters
    ----------
    timeout : float
        Seconds to wait for the server to start, and for each answer.
    port : int, optional
        Port of the web page: a number, 0 for any free port; default :data:`PORT_VARIABLE`,
        else the first free one from 7000 up. The ZMQ port is always a free one.
    """

    def __init__(self, timeout: float = 30.0, port: int | None = None):
        import zmq

        self._socket = None
        port = _port(port)
        self._proc = python_child(_SERVER_CODE, "" if port is None else str(port),
                                  stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, bufsize=0)
        try:
            self.zmq_url, self.web_url = self._read_urls(timeout)
            self._socket = zmq.Context.instance().socket(zmq.REQ)
            self._socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.connect(self.zmq_url)
        except BaseException:
            self.close()
            raise

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return self._proc.pid

    def _read_urls(self, timeout: float) -> tuple[str, str]:
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        stdout = self._proc.stdout
        assert stdout is not None
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            ready = remaining > 0 and select.select([stdout], [], [], remaining)[0]
            raw = stdout.readline() if ready else b""
            line = raw.decode("utf-8", "replace").strip()
            key, _, value = line.partition("=")
            if key == "error":
                raise ViewError(f"the meshcat server could not start: {value}")
            if ready and not raw:  # end of its output: it is exiting
                try:
                    code = f"code {self._proc.wait(timeout=5)}"
                except subprocess.TimeoutExpired:
                    code = "closed its output"
                raise ViewError(f"the meshcat server exited ({code}) before it started")
            if not ready:
                raise ViewError(f"the meshcat server did not start within {timeout:g} s")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
        return urls["zmq_url"], urls["web_url"]

    def _request(self, frames: list[bytes]) -> bytes:
        import zmq

        try:
            self._socket.send_multipart(frames)
            return self._socket.recv()
        except zmq.ZMQError as error:
            raise ViewError(f"meshcat server at {self.zmq_url} did not answer: {error}") from None

    def send(self, command: SceneCommand) -> None:
        """Send one recorded command."""
        self._request([command.type.encode(), command.path.encode(), command.data])

    def static_html(self) -> str:
        """The server's own static page of the scene (meshcat's ``get_scene``)."""
        return self._request([b"get_scene"]).decode("utf-8")

    def alive(self) -> bool:
        """Whether the server process is running."""
        return self._proc.poll() is None

    def close(self, grace: float = 5.0) -> None:
        """Stop the server (SIGTERM, after ``grace`` seconds SIGKILL) and close the client."""
        try:
            if self._socket is not None:
                self._socket.close(linger=0)
                self._socket = None
        finally:
            stop_child(self._proc, grace)

    def __enter__(self) -> ServedScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
