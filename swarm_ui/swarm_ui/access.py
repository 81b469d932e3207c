"""Who may use the browser tool: its own address only (``Host``, ``Origin``), and the run's token for the WebSocket.

Pure (standard library only; ``swarmgail sim`` imports it to make the token it prints).

* Every request (the page, its static files, the WebSocket) must name the address served in
  its ``Host`` header: ``127.0.0.1:PORT``, ``localhost:PORT``, ``[::1]:PORT``, and the bound
  host when it is a specific one (a wildcard bind, ``0.0.0.0`` or ``::``, adds no name). A
  page of another site that a DNS rebinding points at this port sends its own name, and is refused.
* A request with an ``Origin`` header (a browser sends one with every WebSocket) must come from
  ``http://`` + one of those hosts: a page of any other site open in the same browser is refused.
  No ``Origin`` at all (tests, scripts: not a browser) is fine.
* The WebSocket must carry ``?token=<the run's token>``, compared in constant time: another local
  user, or a page of this machine's own address served by something else, cannot connect.

The token is made per run (:func:`new_token`) or given in the environment variable
:data:`TOKEN_ENV` (for a page that must reconnect across restarts, and for tests and benchmarks
that need a known one). It travels only in the environment of the UI node (never a ROS parameter,
which any process of the ROS domain may read through the parameter services, nor the command
line, which ``/proc`` shows to every user, nor the parameters file kept with the node logs) and in
the URL the user opens.
"""
from __future__ import annotations

import hmac
import secrets
from collections.abc import Mapping

TOKEN_ENV = "SWARM_UI_TOKEN"
"""Environment variable holding the token the UI node requires ("" or unset: the node makes one)."""
TOKEN_BYTES = 32
"""Random bytes of a new token (43 URL-safe characters)."""
MIN_TOKEN_LENGTH = 16
"""The shortest token accepted from :data:`TOKEN_ENV`."""
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
WILDCARD_HOSTS = ("", "0.0.0.0", "::")


def new_token() -> str:
    """A fresh random token (URL-safe text)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def token_from(env: Mapping[str, str]) -> str | None:
    """The token :data:`TOKEN_ENV` gives in ``env``, or None when it is unset or empty.

    ValueError naming the variable when it is shorter than :data:`MIN_TOKEN_LENGTH` characters.
    """
    token = env.get(TOKEN_ENV, "")
    if not token:
        return None
    if len(token) < MIN_TOKEN_LENGTH:
        raise ValueError(f"{TOKEN_ENV} must be at least {MIN_TOKEN_LENGTH} characters long, got {len(token)}")
    return token


def accepted_hosts(host: str, port: int) -> frozenset[str]:
    """The ``Host`` header values (lower case) of a server bound to ``host:port``."""
    names = set(LOOPBACK_NAMES)
    if host.lower() not in WILDCARD_HOSTS:
        names.add(f"[{host.lower()}]" if ":" in host else host.lower())
    hosts = {f"{name}:{port}" for name in names}
    if port == 80:  # the default port may be left out
        hosts |= names
    return frozenset(hosts)


def refusal(headers: Mapping[str, str], hosts: frozenset[str]) -> str | None:
    """Why a request with these headers is refused (its ``Host`` or ``Origin`` is not ours), or None."""
    host = headers.get("Host")
    if host is None:
        return "no Host header"
    if host.lower() not in hosts:
        return f"foreign Host {_shown(host)}"
    origin = headers.get("Origin")
    if origin is not None and origin.lower() not in {f"http://{h}" for h in hosts}:
        return f"foreign Origin {_shown(origin)}"
    return None


def _shown(value: str, limit: int = 80) -> str:
    """A header value as a log line may show it: quoted and escaped, and cut after ``limit`` characters."""
    return repr(value) if len(value) <= limit else repr(value[:limit]) + "..."


def token_refusal(given: str | None, token: str) -> str | None:
    """Why the WebSocket token ``given`` (None: none) is refused, or None when it is the run's ``token``."""
    if not given:
        return "no token"
    if not hmac.compare_digest(given.encode(), token.encode()):
        return "wrong token"
    return None
