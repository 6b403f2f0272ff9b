"""A meshcat server bound to 127.0.0.1 in a subprocess, and the client that feeds it a scene."""

from __future__ import annotations

import select
import subprocess
import sys
import time

from mm_fac.viz.meshcat.commands import SceneCommand, ViewError

_SERVER_CODE = """
import tornado.web
from meshcat.servers import zmqserver as z

class App(tornado.web.Application):
    def listen(self, port, address="127.0.0.1", **kwargs):
        return super().listen(port, address="127.0.0.1", **kwargs)

class Bridge(z.ZMQWebSocketBridge):
    def make_app(self):
        return App([(r"/static/(.*)", z.StaticFileHandlerNoCache,
                     {"path": z.VIEWER_ROOT, "default_filename": z.VIEWER_HTML}),
                    (r"/", z.WebSocketHandler, {"bridge": self})])

bridge = Bridge(host="127.0.0.1")
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


class ServedScene:
    """A meshcat server subprocess (HTTP, websocket and ZMQ on 127.0.0.1) and its client."""

    def __init__(self, timeout: float = 30.0):
        import zmq

        self._socket = None
        self._proc = subprocess.Popen([sys.executable, "-u", "-c", _SERVER_CODE],
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, bufsize=0,
                                      stdin=subprocess.DEVNULL, start_new_session=True)
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        assert self._proc.stdout is not None
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            ready = remaining > 0 and select.select([self._proc.stdout], [], [], remaining)[0]
            line = self._proc.stdout.readline().decode("utf-8").strip() if ready else ""
            if not line and (not ready or self._proc.poll() is not None):
                self.close()
                raise ViewError(f"the meshcat server did not start within {timeout:g} s")
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]
        self._socket = zmq.Context.instance().socket(zmq.REQ)
        self._socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(self.zmq_url)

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

    def close(self) -> None:
        """Stop the server process and close the client socket."""
        if self._socket is not None:
            self._socket.close(linger=0)
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(timeout=5)
        if self._proc.stdout is not None:
            self._proc.stdout.close()

    def __enter__(self) -> ServedScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
