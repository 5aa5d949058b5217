"""The meshcat server's lifecycle: started by us, bound to localhost, killed by us.

meshcat's own ``Visualizer()`` starts its server in a session of its own, binds the web server
to every interface, waits for it without a timeout, and kills it only at a normal interpreter
exit. Here the server is a subprocess started by :func:`start_server` with its web server bound
to ``127.0.0.1``; :func:`connect` gives a ``meshcat.Visualizer`` whose socket times out instead
of blocking; :func:`kill` ends and reaps it, and on Linux the kernel kills it should this
process die first (``PR_SET_PDEATHSIG``: strictly, when the thread that started it ends).

``meshcat`` and ``zmq`` are imported only when used.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator
from typing import Any

from underact.errors import UnderactError

#: Seconds to wait for the meshcat server to start, and for any reply from it.
SERVER_TIMEOUT = 30.0

# The meshcat server, with its web server bound to 127.0.0.1 (meshcat's own listens on every
# interface; its ZeroMQ socket is already on 127.0.0.1).
_SERVER_CODE = """
import sys
if sys.platform.startswith("linux"):  # SIGKILL when the parent dies (PR_SET_PDEATHSIG = 1)
    import ctypes, os, signal
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)
    except Exception:
        pass
    if os.getppid() != int(sys.argv[1]):  # the parent died before the line above
        sys.exit(0)
import tornado.web
_listen = tornado.web.Application.listen
def _listen_localhost(self, port, address=None, **kwargs):
    return _listen(self, port, address="127.0.0.1", **kwargs)
tornado.web.Application.listen = _listen_localhost
sys.argv = ["meshcat-server"]
from meshcat.servers.zmqserver import main
main()
"""


class ViewerError(UnderactError):
    """The meshcat server could not be started or stopped answering."""


# ---------------------------------------------------------------------------------- colours


def start_server(timeout: float = SERVER_TIMEOUT) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start a meshcat server bound to 127.0.0.1.

    Returns:
        The process, its ZeroMQ URL and its web URL.

    Raises:
        ViewerError: the server exited or printed no URLs within ``timeout`` seconds.
    """
    log = tempfile.TemporaryFile()  # noqa: SIM115 - the URLs, and whatever follows; closed below
    # (the child asks for PR_SET_PDEATHSIG itself, after exec: a preexec_fn runs between fork
    # and exec, where a lock another thread of this process held at the fork — an import or
    # malloc lock, with Dask's or BLAS's threads about — can deadlock it; measured: now and
    # then a server that never started within the timeout in a full test run)
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_CODE, str(os.getpid())],
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + timeout
        urls: dict[str, str] = {}
        while time.monotonic() < deadline:
            # read without moving the file's offset, which the child shares and writes at: a
            # seek to 0 here between its two lines made it write the second over the first,
            # and the URLs were never both seen (the server "did not start within 30 s", now
            # and then in a full test run)
            text = os.pread(log.fileno(), os.fstat(log.fileno()).st_size, 0)
            for line in text.decode("utf-8", "replace").splitlines():
                key, sep, value = line.strip().partition("=")
                if sep and key in ("zmq_url", "web_url"):
                    urls[key] = value
            if len(urls) == 2:
                return proc, urls["zmq_url"], urls["web_url"]
            if proc.poll() is not None:
                raise ViewerError(f"the meshcat server exited with status {proc.returncode}")
            time.sleep(0.02)
        raise ViewerError(f"the meshcat server did not start within {timeout:g} s")
    except BaseException:
        kill(proc)
        raise
    finally:
        log.close()


def kill(proc: subprocess.Popen[bytes] | None) -> None:
    """Kill a process and reap it (no zombie left)."""
    if proc is None:
        return
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            proc.kill()
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10.0)


@contextlib.contextmanager
def timeouts_as_viewer_errors() -> Iterator[None]:
    """Turn a ZeroMQ time-out (a server that stopped answering) into :class:`ViewerError`."""
    import zmq

    try:
        yield
    except zmq.Again:
        raise ViewerError(
            f"the meshcat server did not answer within {SERVER_TIMEOUT:g} s"
        ) from None


def connect(zmq_url: str, web_url: str, proc: subprocess.Popen[bytes]) -> Any:
    """A ``meshcat.Visualizer`` on our server, whose socket times out instead of blocking.

    meshcat's own ``ViewerWindow`` constructor prints the URL and waits without a timeout; the
    window is assembled here instead (same attributes: ``zmq_url``, ``web_url``,
    ``zmq_socket``, ``server_proc``).
    """
    import zmq

    with warnings.catch_warnings():  # meshcat imports pyzmq's deprecated zmq.eventloop.ioloop
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        from meshcat.visualizer import ViewerWindow

    window = ViewerWindow.__new__(ViewerWindow)
    window.server_proc = proc
    window.zmq_url = zmq_url
    window.web_url = web_url
    socket = ViewerWindow.context.socket(zmq.REQ)
    ms = int(SERVER_TIMEOUT * 1000)
    socket.setsockopt(zmq.RCVTIMEO, ms)
    socket.setsockopt(zmq.SNDTIMEO, ms)
    socket.setsockopt(zmq.LINGER, 0)
    socket.connect(zmq_url)
    window.zmq_socket = socket
    return meshcat.Visualizer(window=window)
