"""The Meshcat server process and the zmq connection that feeds it.

:class:`MeshcatServer` starts meshcat's server (``_meshcat_server.py``) with both ports on
127.0.0.1, reads the URLs it reports (so a busy port, which the server skips, is handled), and
stops it for good. :class:`MeshcatConnection` sends recorded commands over zmq with timeouts,
to a server of ours or to one the user runs (``meshcat-server``).
"""

from __future__ import annotations

import atexit
import logging
import os
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ..exceptions import ViewerError
from ..wording import label
from .recorder import Command

__all__ = ["MeshcatConnection", "MeshcatServer", "check_zmq_url"]

log = logging.getLogger(__name__)

_LAUNCHER = Path(__file__).with_name("_meshcat_server.py")


class MeshcatServer:
    """A Meshcat server subprocess bound to 127.0.0.1 (web, websocket and zmq ports).

    The process runs in its own session (a Ctrl-C meant for the parent does not reach it), is
    killed by :meth:`stop`, at interpreter exit, and exits by itself when its parent dies.

    Attributes:
        zmq_url: Where commands go, e.g. ``tcp://127.0.0.1:6000``.
        web_url: The page to open, e.g. ``http://127.0.0.1:7000/static/``.
    """

    def __init__(self, timeout: float = 20.0) -> None:
        """Start the server and wait (at most ``timeout`` seconds) for its URLs.

        Raises:
            ViewerError: The server exited or did not report its URLs in time.
        """
        self._proc: subprocess.Popen[bytes] | None = subprocess.Popen(
            [sys.executable, "-u", str(_LAUNCHER), str(os.getpid())],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        atexit.register(self.stop)
        try:
            urls = self._read_urls(timeout)
        except BaseException:
            self.stop()
            raise
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]
        log.info("meshcat server pid %d: %s, %s", self.pid, self.zmq_url, self.web_url)

    @property
    def pid(self) -> int | None:
        """Process id of the server, None once stopped."""
        return None if self._proc is None else self._proc.pid

    def alive(self) -> bool:
        """Whether the server process is still running."""
        return self._proc is not None and self._proc.poll() is None

    def _read_urls(self, timeout: float) -> dict[str, str]:
        assert self._proc is not None and self._proc.stdout is not None
        out = self._proc.stdout
        urls: dict[str, str] = {}
        buffer = b""
        deadline = time.monotonic() + timeout
        with selectors.DefaultSelector() as sel:
            sel.register(out, selectors.EVENT_READ)
            while len(urls) < 2:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ViewerError(f"the meshcat server did not report its URLs in {timeout} s")
                if not sel.select(left):
                    continue
                chunk = os.read(out.fileno(), 4096)
                if not chunk:
                    code = self._proc.wait()
                    raise ViewerError(
                        f"the meshcat server exited with code {code} before reporting its URLs; "
                        "check that meshcat is installed (pip install meshcat)"
                    )
                buffer += chunk
                *lines, buffer = buffer.split(b"\n")
                for line in lines:
                    key, sep, value = line.decode(errors="replace").strip().partition("=")
                    if sep and key in ("zmq_url", "web_url"):
                        urls[key] = value
        # The launcher sends everything after these two lines to /dev/null: nothing more will
        # come down this pipe, so closing it cannot block the server.
        out.close()
        return urls

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the server (SIGTERM, then SIGKILL) and reap it; safe to call twice."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        atexit.unregister(self.stop)
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if proc.stdout is not None and not proc.stdout.closed:
            proc.stdout.close()
        log.info("meshcat server pid %d stopped (code %s)", proc.pid, proc.returncode)


def check_zmq_url(zmq_url: str) -> None:
    """Refuse a ``--zmq-url`` zmq cannot connect to, before the run (zmq's own parser decides).

    A zmq connect is asynchronous: it checks the address (``tcp://HOST:PORT``) and returns,
    whether or not a server listens there. Without zmq installed nothing is checked here (the
    viewer says what to install when it starts).

    Raises:
        ConfigError: zmq refuses the address.
    """
    from ..exceptions import ConfigError

    try:
        import zmq
    except ImportError:
        return
    sock: Any = zmq.Context.instance().socket(zmq.REQ)
    try:
        sock.connect(zmq_url)
    except zmq.ZMQError as exc:
        raise ConfigError(
            f"{label('--zmq-url', 'zmq_url=')} {zmq_url!r} is not a zmq address ({exc}); "
            "give one such as "
            "tcp://127.0.0.1:6000, where a meshcat-server listens"
        ) from None
    finally:
        sock.close(linger=0)


class MeshcatConnection:
    """A zmq REQ socket to a Meshcat server, with timeouts (a dead server raises, never hangs).

    Args:
        zmq_url: The server's zmq URL, e.g. ``tcp://127.0.0.1:6000``.
        timeout: Seconds to wait for each reply.
    """

    def __init__(self, zmq_url: str, timeout: float = 10.0) -> None:
        import zmq

        self.zmq_url = zmq_url
        self._timeout_ms = int(timeout * 1000)
        self._context: Any = zmq.Context.instance()
        self._socket: Any = None
        self._connect()

    def _connect(self) -> None:
        import zmq

        if self._socket is not None:
            self._socket.close(linger=0)
        sock = self._context.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.RCVTIMEO, self._timeout_ms)
        sock.setsockopt(zmq.SNDTIMEO, self._timeout_ms)
        try:
            sock.connect(self.zmq_url)
        except zmq.ZMQError as exc:
            sock.close(linger=0)
            raise ViewerError(
                f"cannot connect to a meshcat server at {self.zmq_url!r}: {exc}; "
                "give a zmq URL such as tcp://127.0.0.1:6000"
            ) from None
        self._socket = sock

    def _request(self, frames: list[bytes]) -> bytes:
        import zmq

        try:
            self._socket.send_multipart(frames)
            return bytes(self._socket.recv())
        except zmq.Again:
            self._connect()  # a REQ socket that missed its reply is unusable
            own = label("drop --zmq-url to let tdefx-sim", "call serve() without zmq_url= to")
            raise ViewerError(
                f"no meshcat server answered at {self.zmq_url} within "
                f"{self._timeout_ms / 1000:g} s (start one with `meshcat-server`, "
                f"or {own} start its own)"
            ) from None

    def web_url(self) -> str:
        """Ask the server which URL its page is served at."""
        url = self._request([b"url"]).decode()
        # meshcat's own client reconnects after this request: the server's receive callback
        # misbehaves otherwise (meshcat 0.3.2, ViewerWindow.__init__).
        self._connect()
        return url

    def send(self, commands: list[Command]) -> None:
        """Send recorded commands in order.

        Raises:
            ViewerError: The server did not answer or rejected a command.
        """
        for cmd in commands:
            reply = self._request([cmd.kind.encode(), cmd.path.encode(), cmd.data])
            if reply != b"ok":
                raise ViewerError(f"the meshcat server rejected {cmd.kind} {cmd.path}: {reply!r}")

    def close(self) -> None:
        """Close the socket (the server keeps running)."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
