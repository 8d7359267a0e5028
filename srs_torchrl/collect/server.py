"""Serving the app with uvicorn: in the foreground (the command line) or in a thread (tests, screenshots).

The socket is bound here, before uvicorn starts, so that ``port=0`` (any free port) works and
the URL printed or yielded is the real one.
"""
from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["bind", "public_warning", "running", "serve", "url_of", "urls_of"]


def bind(host: str = "127.0.0.1", port: int = 8000) -> socket.socket:
    """A listening TCP socket on ``host:port`` (``port=0``: a free port the system picks).

    Examples:
        >>> sock = bind("127.0.0.1", 0)
        >>> sock.getsockname()[1] > 0
        True
        >>> sock.close()
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as e:
        sock.close()
        raise OSError(f"cannot listen on {host}:{port}: {e.strerror or e} (is another server using the port? "
                      f"--port 0 picks a free one)") from None
    sock.listen(128)
    return sock


def url_of(sock: socket.socket) -> str:
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    if host in ("0.0.0.0", "::"):
        shown = "127.0.0.1"  # the address to open on this machine; others use its network address
    return f"http://{shown}:{port}/"


def urls_of(sock: socket.socket) -> list[str]:
    """Every URL the server can be opened at: this machine's first, then its network addresses.

    Examples:
        >>> sock = bind("127.0.0.1", 0)
        >>> urls_of(sock) == [url_of(sock)]
        True
        >>> sock.close()
    """
    from srs_torchrl.collect.hosts import network_addresses

    host, port = sock.getsockname()[:2]
    urls = [url_of(sock)]
    if host in ("0.0.0.0", "::"):
        urls += [f"http://{f'[{a}]' if ':' in a else a}:{port}/" for a in network_addresses()
                 if host == "::" or ":" not in a]  # 0.0.0.0 is IPv4 only
    return urls


def public_warning(host: str) -> str | None:
    """The warning for a server that listens beyond this machine (None on loopback).

    Examples:
        >>> public_warning("127.0.0.1") is None, "WARNING" in public_warning("0.0.0.0")
        (True, True)
    """
    from srs_torchrl.collect.hosts import is_loopback

    if is_loopback(host):
        return None
    where = "every network interface" if host in ("0.0.0.0", "::", "") else f"the network address {host}"
    return (f"WARNING: --host {host} listens on {where}: anyone who can reach this machine can open the study and "
            f"submit. There is no HTTPS and no login; for a study on the internet put a reverse proxy with HTTPS "
            f"(and, if needed, a password) in front of a server on 127.0.0.1, and name its public host with "
            f"--allow-host (see the README, 'Collecting subgoals from people').")


def _config(app):
    import uvicorn

    # access_log off: a participant's id is in the URLs, and it has no place in a log file.
    return uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off")


def serve(app, host: str = "127.0.0.1", port: int = 8000, announce: Callable[[str], None] = print) -> None:
    """Serves ``app`` until Ctrl-C; ``announce`` gets the lines with the URLs to open."""
    import uvicorn

    sock = bind(host, port)
    first, *others = urls_of(sock)
    announce(f"Open {first} in a browser (Ctrl-C stops the server).")
    for url in others:
        announce(f"From other machines: {url}")
    uvicorn.Server(_config(app)).run(sockets=[sock])


@contextmanager
def running(app, host: str = "127.0.0.1", timeout: float = 20.0) -> Iterator[str]:
    """Serves ``app`` on a free port in a background thread; yields its base URL.

    Examples:
        >>> import tempfile, urllib.request; from pathlib import Path
        >>> from srs_torchrl.collect import SubmissionStore, create_app, make_task
        >>> app = create_app(make_task(), SubmissionStore(Path(tempfile.mkdtemp()) / "db.sqlite"))
        >>> with running(app) as url:
        ...     urllib.request.urlopen(url + "api/task").status
        200
    """
    import uvicorn

    sock = bind(host, 0)
    server = uvicorn.Server(_config(app))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + timeout
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            sock.close()
            raise RuntimeError("the collection server did not start")
        time.sleep(0.01)
    try:
        yield url_of(sock)
    finally:
        server.should_exit = True
        thread.join(timeout)
        sock.close()
