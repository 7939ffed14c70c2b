"""A meshcat server bound to 127.0.0.1, as a child process.

:class:`LocalServer` starts ``python -m pingrasp.viz.meshcat.server HOST``, whose
:func:`main` runs meshcat's ZeroMQ/websocket bridge listening on ``HOST`` only and exits
when its parent dies. meshcat is optional (``pip install "pingrasp[viz]"``):
:func:`require_meshcat` imports it with an error that says how to install it.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import selectors
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from types import ModuleType
from typing import Any

from ...exceptions import PinGraspError, ViewerUnavailableError

#: The command that installs the viewer's optional dependency.
INSTALL_HINT = 'pip install "pingrasp[viz]"'


#: Address the meshcat server listens on (never another interface).
SERVER_HOST = "127.0.0.1"


def require_meshcat() -> ModuleType:
    """Import meshcat (with its geometry and animation modules).

    Raises:
        ViewerUnavailableError: meshcat is not installed (the message says how to).
    """
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    except ImportError as exc:
        raise ViewerUnavailableError(
            f"the meshcat viewer needs the optional package meshcat; install it with "
            f"`{INSTALL_HINT}`"
        ) from exc
    return meshcat


def main(argv: Sequence[str] | None = None) -> None:
    """Run meshcat's bridge on ``argv[0]`` (a host address) until the parent process dies.

    Prints ``zmq_url=...`` and ``web_url=...`` (one line each) once listening; this is the
    child process of :class:`LocalServer` (``python -m pingrasp.viz.meshcat.server HOST``).
    """
    import meshcat.servers.zmqserver as z
    import tornado.ioloop
    import tornado.web

    host = (sys.argv[1:] if argv is None else list(argv))[0]
    parent = os.getppid()

    class LocalBridge(z.ZMQWebSocketBridge):
        def make_app(self) -> Any:
            app: Any = tornado.web.Application(
                [
                    (
                        r"/static/(.*)",
                        _host_checked(z.StaticFileHandlerNoCache, self),
                        {"path": z.VIEWER_ROOT, "default_filename": z.VIEWER_HTML},
                    ),
                    (r"/", _host_checked(z.WebSocketHandler, self), {"bridge": self}),
                ]
            )
            listen = app.listen

            def listen_local(port: int, **kwargs: Any) -> Any:
                kwargs["address"] = host
                return listen(port, **kwargs)

            app.listen = listen_local
            return app

    bridge = LocalBridge(zmq_url=None, host=host)
    print("zmq_url=" + bridge.zmq_url, flush=True)
    print("web_url=" + bridge.web_url, flush=True)

    def watch_parent() -> None:
        if os.getppid() != parent:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(watch_parent, 1000).start()
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


def allowed_hosts(port: int) -> frozenset[str]:
    """The ``Host`` headers the viewer's server accepts: ``127.0.0.1:PORT``, ``localhost:PORT``.

    Any other host (a DNS name that a page on another origin made resolve to 127.0.0.1:
    DNS rebinding) is refused with 403 before any handler runs, HTTP and WebSocket alike;
    the WebSocket's origin check (tornado's: the ``Origin`` must match the ``Host``) stays.
    """
    return frozenset({f"{SERVER_HOST}:{port}", f"localhost:{port}"})


def _host_checked(handler: Any, bridge: Any) -> type:
    """A subclass of a tornado handler that refuses requests whose Host is not local."""
    import tornado.web

    def prepare(self: Any) -> Any:
        port = getattr(bridge, "fileserver_port", None)  # set once listening
        host = (self.request.headers.get("Host") or "").strip().lower()
        if port is None or host not in allowed_hosts(int(port)):
            raise tornado.web.HTTPError(403, "Host not allowed: %s", host)
        return handler.prepare(self)

    return type(f"Local{handler.__name__}", (handler,), {"prepare": prepare})


class LocalServer:
    """A meshcat server in a child process, listening on 127.0.0.1 only.

    meshcat's own ``meshcat.Visualizer()`` server reports a 127.0.0.1 URL but its web
    server listens on every interface; this one binds both its ZeroMQ socket and its web
    server to :data:`SERVER_HOST`. The process runs in its own session (a Ctrl-C in the
    terminal reaches only pingrasp, which then stops it) and exits by itself when its
    parent dies.

    Attributes:
        zmq_url: the ZeroMQ address commands are sent to (``tcp://127.0.0.1:...``).
        web_url: the page to open in a browser (``http://127.0.0.1:.../static/``).
        process: the server process.
    """

    def __init__(self, timeout: float = 120.0) -> None:
        """Start the server; wait at most ``timeout`` [s] for it to report its URLs.

        It reports them in about a second on an idle machine; the bound is generous
        because a child Python importing meshcat, tornado and zmq on a saturated machine
        can take tens of seconds (it only matters when the server cannot start).

        Raises:
            ViewerUnavailableError: meshcat is not installed.
            PinGraspError: the server did not start (the message has its error output).
        """
        require_meshcat()
        self._stderr = tempfile.TemporaryFile()
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "pingrasp.viz.meshcat.server", SERVER_HOST],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            start_new_session=True,
        )
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        stdout = self.process.stdout
        if stdout is None:  # pragma: no cover - Popen(stdout=PIPE) always sets it
            raise PinGraspError("viewer: no output pipe from the meshcat server")
        fd = stdout.fileno()
        pending = b""
        with selectors.DefaultSelector() as sel:
            sel.register(fd, selectors.EVENT_READ)
            while len(urls) < 2:
                left = deadline - time.monotonic()
                if left <= 0 or self.process.poll() is not None:
                    errors = self._errors()
                    self.close()
                    raise PinGraspError(f"viewer: the meshcat server did not start: {errors}")
                if not sel.select(timeout=min(left, 0.5)):
                    continue
                chunk = os.read(fd, 4096)  # unbuffered: select() sees every byte
                pending += chunk
                *lines, pending = pending.split(b"\n")
                for line in lines:
                    key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                    if key in ("zmq_url", "web_url"):
                        urls[key] = value
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]
        threading.Thread(target=_drain, args=(stdout,), daemon=True).start()
        atexit.register(self.close)

    def _errors(self) -> str:
        self._stderr.seek(0)
        text = self._stderr.read().decode("utf-8", "replace").strip()
        return text.splitlines()[-1] if text else "no error output"

    @property
    def running(self) -> bool:
        """The server process is alive."""
        return self.process.poll() is None

    def close(self, timeout: float = 5.0) -> None:
        """Stop the server (terminate, then kill after ``timeout`` [s])."""
        atexit.unregister(self.close)
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout)
        self._stderr.close()


def _drain(stream: Any) -> None:
    with contextlib.suppress(OSError, ValueError):
        for _ in iter(stream.readline, b""):
            pass


def connect(server: LocalServer, timeout_ms: int = 60000) -> Any:
    """A ``meshcat.Visualizer`` connected to ``server`` (requests time out)."""
    meshcat = require_meshcat()
    import zmq

    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL itself
        vis = meshcat.Visualizer(zmq_url=server.zmq_url)
    for sock in (vis.window.zmq_socket,):
        sock.setsockopt(zmq.RCVTIMEO, timeout_ms)
        sock.setsockopt(zmq.SNDTIMEO, timeout_ms)
        sock.setsockopt(zmq.LINGER, 0)
    return vis


if __name__ == "__main__":
    main()
