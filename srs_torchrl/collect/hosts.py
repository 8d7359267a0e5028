"""Which requests the server answers: its own ``Host``, and for a change, its own ``Origin``.

A server on 127.0.0.1 is still reachable from any web page the participant's browser opens:
a page can POST a form to ``http://127.0.0.1:8000/start`` or ``fetch`` it in ``no-cors`` mode
(cross-site request forgery), and a name the attacker controls can be pointed at 127.0.0.1
(DNS rebinding), after which the attacker's page is "same-origin" with the server under its own
name. :class:`HostGuard` refuses both with 403, before the app sees the request:

- every request whose ``Host`` header names a host other than the served ones (the names of
  the address the server listens on, and those given with ``--allow-host``);
- every state-changing request (``POST``, ``PUT``, ``PATCH``, ``DELETE``) that a browser marks
  as coming from elsewhere: an ``Origin`` other than the request's own ``Host`` (and not an
  allowed host), ``Origin: null``, or ``Sec-Fetch-Site: cross-site``.

A request without ``Origin`` (curl, a script) is not a browser's cross-site request and passes
the second test. :func:`served_hosts` gives the host names of a listening address.
"""
from __future__ import annotations

import ipaddress
import json
import socket
from collections.abc import Iterable
from urllib.parse import urlsplit

from starlette.types import ASGIApp, Receive, Scope, Send

__all__ = ["HostGuard", "LOOPBACK_HOSTS", "is_loopback", "network_addresses", "served_hosts"]

#: The names of this machine's loopback interface.
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")

_UNSAFE_METHODS = {"POST", "PUT", "PATCH", "DELETE"}


def is_loopback(host: str) -> bool:
    """True for an address or name of this machine's loopback interface.

    Examples:
        >>> is_loopback("127.0.0.1"), is_loopback("localhost"), is_loopback("0.0.0.0"), is_loopback("10.0.0.2")
        (True, True, False, False)
    """
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def network_addresses() -> list[str]:
    """This machine's non-loopback IP addresses, as far as it knows them (may be empty)."""
    found = []
    try:
        infos = socket.getaddrinfo(socket.gethostname(), None)
    except OSError:
        infos = []
    for info in infos:
        found.append(info[4][0])
    try:  # the address of the default route: no packet is sent by connecting a UDP socket
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))
            found.append(s.getsockname()[0])
    except OSError:
        pass
    return [a for a in dict.fromkeys(found) if not is_loopback(a) and a not in ("0.0.0.0", "::")]


def served_hosts(bind_host: str, allowed: Iterable[str] = ()) -> list[str]:
    """The ``Host`` names the server answers when it listens on ``bind_host``, plus ``allowed``.

    Loopback (the default): its names. Every interface (``0.0.0.0``, ``::``): the loopback names
    and :func:`network_addresses`. Another address: that address. Host names (a reverse
    proxy's public name, this machine's DNS name) must be given with ``--allow-host``.

    Examples:
        >>> served_hosts("127.0.0.1")
        ['127.0.0.1', 'localhost', '::1']
        >>> served_hosts("127.0.0.1", ["study.example.org"])
        ['127.0.0.1', 'localhost', '::1', 'study.example.org']
    """
    if is_loopback(bind_host):
        hosts = [*LOOPBACK_HOSTS]
    elif bind_host in ("0.0.0.0", "::", ""):
        hosts = [*LOOPBACK_HOSTS, *network_addresses()]
    else:
        hosts = [bind_host]
    return list(dict.fromkeys([*hosts, *(_hostname(h) for h in allowed)]))


def _hostname(netloc: str) -> str:
    """The host part of ``host[:port]`` (or ``[v6]:port``), lower-case."""
    netloc = netloc.strip().lower()
    if netloc.startswith("["):
        return netloc[1:].split("]", 1)[0]
    return netloc.rsplit(":", 1)[0] if netloc.count(":") == 1 else netloc


class HostGuard:
    """ASGI middleware: 403 for a foreign ``Host``, and for a state change from a foreign ``Origin``.

    Args:
        app: the app it guards.
        hosts: the host names (no port) the server answers to, e.g. :func:`served_hosts`.
        allowed: the names given with ``--allow-host`` (a proxy's public name): also accepted as
            the host of an ``Origin`` (a proxy may pass the request on with its own ``Host``).

    Examples:
        >>> import tempfile; from pathlib import Path
        >>> from fastapi.testclient import TestClient
        >>> from srs_torchrl.collect import SubmissionStore, create_app, make_task
        >>> app = create_app(make_task(), SubmissionStore(Path(tempfile.mkdtemp()) / "db.sqlite"))
        >>> client = TestClient(app, base_url="http://127.0.0.1:8000")
        >>> client.post("/api/participants").status_code
        201
        >>> r = client.post("/api/participants", headers={"origin": "https://evil.example"})
        >>> r.status_code, r.json()["detail"]
        (403, "refused: this request comes from the page 'https://evil.example', not from this server's own pages")
        >>> client.get("/", headers={"host": "evil.example:8000"}).status_code
        403
    """

    def __init__(self, app: ASGIApp, hosts: Iterable[str], allowed: Iterable[str] = ()):
        self.app = app
        self.allowed = {_hostname(h) for h in allowed}  # a name given with a port counts without it
        self.hosts = {_hostname(h) for h in hosts} | self.allowed

    async def _refuse(self, send: Send, detail: str) -> None:
        body = json.dumps({"detail": detail}).encode()
        await send({"type": "http.response.start", "status": 403,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})

    def refusal(self, method: str, headers: dict[bytes, bytes]) -> str | None:
        """Why a request with this method and these headers is refused, or None."""
        host = headers.get(b"host", b"").decode("latin-1")
        if _hostname(host) not in self.hosts:
            return (f"refused: this server answers to {', '.join(sorted(self.hosts))}, not to the host {host!r} "
                    f"(a server behind a proxy or with a public name needs --allow-host NAME)")
        if method.upper() not in _UNSAFE_METHODS:
            return None
        origin = headers.get(b"origin")
        if origin is not None:
            shown = origin.decode("latin-1")
            parts = urlsplit(shown)
            same = parts.scheme in ("http", "https") and (parts.netloc.lower() == host.lower()
                                                          or _hostname(parts.netloc) in self.allowed)
            if not same:
                return f"refused: this request comes from the page {shown!r}, not from this server's own pages"
        if headers.get(b"sec-fetch-site", b"").lower() == b"cross-site":
            return "refused: this request comes from another site, not from this server's own pages"
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        reason = self.refusal(scope["method"], dict(scope["headers"]))
        if reason:
            return await self._refuse(send, reason)
        await self.app(scope, receive, send)
