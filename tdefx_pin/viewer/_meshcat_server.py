"""Run meshcat 0.3.2's server bound to 127.0.0.1 only; started as a script by ``server.py``.

meshcat's own launcher has three problems this one fixes:

- its web/websocket port listens on all interfaces (``app.listen(port)`` with no address):
  here tornado's ``Application.listen`` is given ``address="127.0.0.1"``;
- it prints a line per browser connection into a pipe nobody reads, and hangs once the pipe
  is full (a few hundred connections): here the two URL lines are printed, then stdout and
  stderr go to /dev/null;
- if its parent is killed hard it lives on as an orphan holding its ports: here a thread
  exits the process as soon as the parent that started it is gone.

Run as a file (not ``-m``) so that starting it does not import tdefx_pin and Pinocchio.
Usage: ``python _meshcat_server.py PARENT_PID``.
"""

import functools
import os
import sys
import threading
import time
import warnings


def _exit_when_orphaned(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(0.5)
    os._exit(0)


def main() -> None:
    """Start the loopback-only bridge, print its URLs, serve until killed."""
    # Run as a script, this file's folder heads sys.path: its modules must not shadow others.
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != here]
    parent_pid = int(sys.argv[1]) if len(sys.argv) > 1 else os.getppid()
    warnings.simplefilter("ignore")  # zmq.eventloop deprecation from meshcat's import
    import tornado.web

    # patching tornado's method is the point here: every server it starts binds to loopback
    tornado.web.Application.listen = functools.partialmethod(  # type: ignore[method-assign,assignment]
        tornado.web.Application.listen, address="127.0.0.1"
    )
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    bridge = ZMQWebSocketBridge(host="127.0.0.1")
    sys.stdout.write(f"zmq_url={bridge.zmq_url}\nweb_url={bridge.web_url}\n")
    sys.stdout.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    threading.Thread(target=_exit_when_orphaned, args=(parent_pid,), daemon=True).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
