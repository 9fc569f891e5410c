"""The security model of a server that may be bound to any address (Jupyter Server is the reference).

One pure ASGI middleware, `SecurityMiddleware`, checks every HTTP request and websocket handshake, in order:

1. **Host** (DNS rebinding): the Host header must name an allowed host — `localhost`, a loopback IP (`127.x`,
   `[::1]`), any port, plus `allowed_hosts` (`*` = any). On a non-loopback bind `allowed_hosts` defaults to `*`
   (the token protects it). Refused: 403 `host_not_allowed`.
2. **Origin** (cross-site writes): on every request other than GET/HEAD/OPTIONS and on every websocket
   handshake, `Sec-Fetch-Site: cross-site | same-site` is refused, and so is an `Origin` whose
   scheme://host:port is not the request's own (its scheme and Host header) nor in `allowed_origins`.
   Clients that send neither header (curl, httpx, Python) pass. Refused: 403 `cross_origin`.
3. **Rate limits**: per client address token buckets, one for all requests (`rate_limit`, `rate_burst`) and
   a lower one for uploads and deletes (`write_rate_limit`, `write_rate_burst`); loopback clients are not
   limited unless `rate_limit_loopback`. Refused: 429 `rate_limited` with `Retry-After`.
4. **Token** (token mode: a non-loopback bind, or `HANDBENCH_TOKEN` set): every request under `/api/v1/` and
   `/workbench` (pages and websocket) and every non-GET request needs the token, given as
   `Authorization: Bearer <t>` (or `token <t>`), `?token=<t>`, or the cookie a `?token=` request sets
   (HttpOnly, SameSite=Strict, Path=/). Always open: `/api/v1/health`, the landing page, `/docs`. With
   `public_reads`, GETs of hands and objects, `POST /grasp-plans` and the hand analyses are open too.
   Refused: 401 `unauthorized`.

A peer that is not an IP address (an in-process ASGI client such as Starlette's TestClient; a Unix socket) is
*local*: it cannot be a browser reached by DNS rebinding, so the Host check is skipped for it (loopback peers
are checked: a rebinding browser is one), and it counts as a loopback client for the rate limits and the
sessions view. Without a token, a request that came in on a non-loopback local address (an app run by hand
with `uvicorn --host 0.0.0.0`, its settings still saying loopback) is refused, health checks aside: 403
`not_loopback`. Websocket refusals close the handshake before it is accepted (uvicorn answers 403; with the
`websocket.http.response` extension, the uniform body).
"""

from __future__ import annotations

import hmac
import ipaddress
import logging
import math
import secrets
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import NamedTuple
from urllib.parse import parse_qs, urlsplit

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.errors import error_response
from app.settings import Settings

log = logging.getLogger(__name__)

API = "/api/v1"
HEALTH_PATH = f"{API}/health"
SESSIONS_PATH = f"{API}/workbench/sessions"  # every tab's state: loopback clients or the token only
WORKBENCH = "/workbench"
READ_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
LOOPBACK_NAMES = frozenset({"localhost"})
REFUSED_FETCH_SITES = frozenset({b"cross-site", b"same-site"})
WRITE_PATHS = (f"{API}/hands", f"{API}/objects")  # uploads (POST) and deletes (DELETE .../{id})
MEMO_SIZE = 4096  # remembered answers per kind (peers, Host headers, Origins)
DEFAULT_PORTS = {"http": 80, "https": 443, "ws": 80, "wss": 443}


def is_loopback_host(host: str) -> bool:
    """True when a bind address (or Host name) is this machine only: `localhost` or a loopback IP."""
    name = host.strip("[]").lower().rstrip(".")
    if name in LOOPBACK_NAMES:
        return True
    try:
        address = ipaddress.ip_address(name)
    except ValueError:
        return False
    mapped = getattr(address, "ipv4_mapped", None)
    return bool(address.is_loopback or (mapped is not None and mapped.is_loopback))


def is_network_peer(client: tuple[str, int] | list | None) -> bool:
    """True when the peer is an IP address, i.e. came over the network (loopback included)."""
    if not client:
        return False
    try:
        ipaddress.ip_address(str(client[0]).strip("[]"))
    except ValueError:
        return False
    return True


def is_local_peer(client: tuple[str, int] | list | None) -> bool:
    """True for a loopback peer, and for one that is no IP address (in-process client, Unix socket)."""
    return not is_network_peer(client) or is_loopback_host(str(client[0]))  # type: ignore[index]


def token_needed(settings: Settings) -> bool:
    """Token mode: an explicit token, or a bind address other than loopback."""
    return bool(settings.token) or not is_loopback_host(settings.host)


def generate_token() -> str:
    """A fresh random token (as Jupyter's: 32 bytes of `secrets`, URL-safe)."""
    return secrets.token_urlsafe(32)


def cookie_name(port: int) -> str:
    """The token cookie's name; per port, since browsers share cookies between the ports of one host."""
    return f"handbench_token_{port}"


@dataclass(frozen=True)
class SecurityPolicy:
    """What `SecurityMiddleware` enforces, resolved once from the settings."""

    token: str | None  # the required token; None: no token mode
    any_host: bool  # the Host check is off (`*` in allowed_hosts, or its default on a non-loopback bind)
    allowed_hosts: frozenset[str]  # lower-case host names (no port) served besides the loopback ones
    allowed_origins: frozenset[str]  # normalised `scheme://host:port` accepted besides the request's own
    public_reads: bool  # token mode: library reads and computing POSTs open
    cookie: str  # name of the token cookie
    rate_limit: float  # requests/s per client; 0 = off
    rate_burst: int  # bucket size of `rate_limit`
    write_rate_limit: float  # uploads and deletes/s per client; 0 = off
    write_rate_burst: int  # bucket size of `write_rate_limit`
    rate_limit_loopback: bool  # limit local peers too
    rate_limit_clients: int  # client addresses remembered (LRU)

    @classmethod
    def from_settings(cls, settings: Settings) -> SecurityPolicy:
        """The policy for `settings` (`create_app` fills in a generated token in token mode)."""
        hosts = {h.strip().lower().rstrip(".").strip("[]") for h in settings.allowed_hosts if h.strip()}
        explicit = bool(settings.allowed_hosts)
        any_host = "*" in hosts or (not explicit and not is_loopback_host(settings.host))
        return cls(
            token=settings.token or None,
            any_host=any_host,
            allowed_hosts=frozenset(hosts - {"*"}),
            allowed_origins=frozenset(o for o in (normalise_origin(x) for x in settings.allowed_origins) if o),
            public_reads=settings.public_reads,
            cookie=cookie_name(settings.port),
            rate_limit=settings.rate_limit,
            rate_burst=settings.rate_burst,
            write_rate_limit=settings.write_rate_limit,
            write_rate_burst=settings.write_rate_burst,
            rate_limit_loopback=settings.rate_limit_loopback,
            rate_limit_clients=settings.rate_limit_clients,
        )

    def host_allowed(self, host_header: str) -> bool:
        """Whether the Host header (`name[:port]`, `[v6][:port]`) names a host this server answers to."""
        if self.any_host:
            return True
        name = host_name(host_header)
        return is_loopback_host(name) or name in self.allowed_hosts

    def token_matches(self, given: str | None) -> bool:
        """Constant-time comparison with the token (False when no token is given or none is set)."""
        if not given or not self.token:
            return False
        return hmac.compare_digest(given.encode(), self.token.encode())

    def needs_token(self, method: str, path: str, websocket: bool) -> bool:
        """Whether this request must carry the token (only asked in token mode)."""
        if path == HEALTH_PATH:
            return False
        if websocket:
            return True
        read = method in READ_METHODS
        in_api = path.startswith(API + "/")
        if not read:
            return not (self.public_reads and method == "POST" and is_computing_post(path))
        if in_api:
            return not (self.public_reads and is_library_read(path))
        return path == WORKBENCH or path.startswith(WORKBENCH + "/")


def host_name(host_header: str) -> str:
    """The name part of a Host header, lower-case, without port, brackets or a trailing dot."""
    value = host_header.strip().lower()
    if value.startswith("["):
        return value[1 : value.find("]")] if "]" in value else value[1:]
    if value.count(":") == 1:
        value = value.split(":", 1)[0]
    return value.rstrip(".")


def normalise_origin(origin: str) -> str | None:
    """`scheme://host:port` with the scheme's default port filled in; None for an opaque origin (`null`)."""
    try:
        parts = urlsplit(origin.strip().lower())
        port = parts.port
    except ValueError:
        return None
    if not parts.scheme or not parts.hostname:
        return None
    scheme = {"ws": "http", "wss": "https"}.get(parts.scheme, parts.scheme)
    port = port or DEFAULT_PORTS.get(parts.scheme)
    host = f"[{parts.hostname}]" if ":" in parts.hostname else parts.hostname
    return f"{scheme}://{host}:{port}"


def is_computing_post(path: str) -> bool:
    """`POST /grasp-plans` and `POST /hands/{id}/<analysis>`: they compute and change nothing."""
    if path == f"{API}/grasp-plans":
        return True
    rest = path.removeprefix(f"{API}/hands/")
    return rest != path and rest.count("/") == 1 and all(rest.split("/"))


def is_library_read(path: str) -> bool:
    """GETs of the hand and object library (not the workbench sessions view)."""
    return any(path == p or path.startswith(p + "/") for p in WRITE_PATHS)


def is_write(method: str, path: str) -> bool:
    """An upload (`POST /hands`, `POST /objects`) or a delete (`DELETE /hands/{id}`, `/objects/{id}`)."""
    if method == "POST":
        return path.rstrip("/") in WRITE_PATHS
    return method == "DELETE" and any(path.startswith(p + "/") for p in WRITE_PATHS)


class TokenBuckets:
    """Per-key token buckets, `rate` tokens/s up to `burst`, the least recently seen keys forgotten past `size`."""

    def __init__(self, rate: float, burst: int, size: int):
        self.rate = rate
        self.burst = float(burst)
        self.size = size
        self._buckets: OrderedDict[str, list[float]] = OrderedDict()  # key -> [tokens, monotonic s]

    def take(self, key: str, now: float) -> float:
        """Take one token for `key`: 0.0 if allowed, else the seconds until one is available."""
        bucket = self._buckets.get(key)
        if bucket is None:
            if len(self._buckets) >= self.size:
                self._buckets.popitem(last=False)
            bucket = self._buckets[key] = [self.burst, now]
        else:
            self._buckets.move_to_end(key)
            bucket[0] = min(self.burst, bucket[0] + (now - bucket[1]) * self.rate)
            bucket[1] = now
        if bucket[0] >= 1.0:
            bucket[0] -= 1.0
            return 0.0
        return (1.0 - bucket[0]) / self.rate

    def __len__(self) -> int:
        return len(self._buckets)


class _Headers(NamedTuple):
    """The request headers the checks read (raw bytes, None when absent)."""

    host: bytes | None
    origin: bytes | None
    fetch_site: bytes | None
    authorization: bytes | None
    cookie: bytes | None


def _read_headers(scope: Scope) -> _Headers:
    host = origin = fetch_site = authorization = cookie = None
    for key, value in scope.get("headers", ()):
        if key == b"host":
            host = value
        elif key == b"origin":
            origin = value
        elif key == b"sec-fetch-site":
            fetch_site = value
        elif key == b"authorization":
            authorization = value
        elif key == b"cookie":
            cookie = value
    return _Headers(host, origin, fetch_site, authorization, cookie)


class _Memo(dict):
    """A dict of answers that is emptied when it passes `MEMO_SIZE` entries (bounded, whatever clients send)."""

    def remember(self, key: object, value: object) -> None:
        if len(self) >= MEMO_SIZE:
            self.clear()
        self[key] = value


class SecurityMiddleware:
    """Pure ASGI middleware: Host, Origin / Sec-Fetch-Site, rate limits and token (see the module docstring).

    The per-request answers that depend only on header values (the peer's kind, the Host, the Origin) are
    memoised, so a request of a known client costs a few dict lookups."""

    def __init__(self, app: ASGIApp, *, policy: SecurityPolicy):
        self.app = app
        self.policy = policy
        self.requests = TokenBuckets(policy.rate_limit, policy.rate_burst, policy.rate_limit_clients)
        self.writes = TokenBuckets(policy.write_rate_limit, policy.write_rate_burst, policy.rate_limit_clients)
        self.limited = policy.rate_limit > 0 or policy.write_rate_limit > 0
        self._peers = _Memo()  # client host -> (is a network peer, is local)
        self._hosts = _Memo()  # Host header -> allowed
        self._origins = _Memo()  # (Origin, Sec-Fetch-Site, Host, scheme) -> refusal message or None
        self._servers = _Memo()  # local address a connection came in on -> is loopback (or no IP)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind != "http" and kind != "websocket":
            await self.app(scope, receive, send)
            return
        websocket = kind == "websocket"
        policy = self.policy
        headers = _read_headers(scope)
        client = scope.get("client")
        peer = client[0] if client else None
        network, local = self._peers.get(peer) or self._classify(peer)
        method = "GET" if websocket else scope["method"]
        path = scope["path"]

        if network and not self._host_allowed(headers.host):
            host = (headers.host or b"").decode("latin-1")
            await self._refuse(scope, receive, send, 403, "host_not_allowed", _host_message(host), "Host")
            return
        if websocket or method not in READ_METHODS:
            key = (headers.origin, headers.fetch_site, headers.host, scope.get("scheme", "http"))
            if key in self._origins:
                refusal = self._origins[key]
            else:
                refusal = _cross_origin(headers, key[3], (headers.host or b"").decode("latin-1"), policy)
                self._origins.remember(key, refusal)
            if refusal:
                await self._refuse(scope, receive, send, 403, "cross_origin", refusal, "Origin")
                return
        if self.limited and (not local or policy.rate_limit_loopback):
            wait = self._rate_wait(str(peer), method, path)
            if wait:
                message = (
                    f"too many requests from this address; retry in {wait} s (settings rate_limit, write_rate_limit)"
                )
                await self._refuse(scope, receive, send, 429, "rate_limited", message, None, {"Retry-After": str(wait)})
                return
        if policy.token is None:
            if not self._reached_on_loopback(scope.get("server")) and path != HEALTH_PATH:
                await self._refuse(scope, receive, send, 403, "not_loopback", _bind_message(scope["server"]), "host")
                return
            if path == SESSIONS_PATH and not local:  # a remote client through a proxy: no token to show
                message = (
                    "the sessions view is for loopback clients or with the token "
                    "('Authorization: Bearer <token>'; HANDBENCH_TOKEN sets one)"
                )
                await self._refuse(scope, receive, send, 403, "forbidden", message, "token")
                return
            await self.app(scope, receive, send)
            return
        query_token = _query_token(scope)
        if policy.needs_token(method, path, websocket) and not (
            policy.token_matches(query_token) or policy.token_matches(_header_token(headers, policy.cookie))
        ):
            await self._refuse(scope, receive, send, 401, "unauthorized", _token_message(query_token), "token")
            return
        if websocket or not policy.token_matches(query_token):
            await self.app(scope, receive, send)
            return
        await self.app(scope, receive, self._setting_cookie(send))

    def _classify(self, peer: str | None) -> tuple[bool, bool]:
        """(is a network peer, is local) for the peer's host, memoised."""
        client = (str(peer), 0) if peer is not None else None
        answer = (is_network_peer(client), is_local_peer(client))
        self._peers.remember(peer, answer)
        return answer

    def _reached_on_loopback(self, server: tuple[str, int] | list | None) -> bool:
        """Whether the connection came in on a loopback address (or on no IP address at all).

        Without a token the app is configured for a loopback bind (`Settings.host`); an app started some other
        way on another address (`uvicorn --host 0.0.0.0` without HANDBENCH_HOST) would be open to the network,
        so its requests that arrive on a non-loopback address are refused instead."""
        address = server[0] if server else None
        answer = self._servers.get(address)
        if answer is None:
            answer = not is_network_peer(server) or is_loopback_host(str(address))
            self._servers.remember(address, answer)
        return answer

    def _host_allowed(self, host: bytes | None) -> bool:
        allowed = self._hosts.get(host)
        if allowed is None:
            allowed = self.policy.host_allowed((host or b"").decode("latin-1"))
            self._hosts.remember(host, allowed)
        return allowed

    def _rate_wait(self, key: str, method: str, path: str) -> int:
        """0 when the request may go on, else the whole seconds to wait (for Retry-After)."""
        if path == HEALTH_PATH:
            return 0
        now = time.monotonic()
        for buckets in (self.requests, self.writes) if is_write(method, path) else (self.requests,):
            if buckets.rate > 0:
                wait = buckets.take(key, now)
                if wait:
                    return max(1, math.ceil(wait))
        return 0

    def _setting_cookie(self, send: Send) -> Send:
        """`send`, adding the token cookie to the response start (a page opened with `?token=`)."""
        cookie = f"{self.policy.cookie}={self.policy.token}; Path=/; HttpOnly; SameSite=Strict".encode()

        async def sending(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", ()), (b"set-cookie", cookie)]}
            await send(message)

        return sending

    @staticmethod
    async def _refuse(
        scope: Scope,
        receive: Receive,
        send: Send,
        status: int,
        code: str,
        message: str,
        field: str | None,
        headers: dict[str, str] | None = None,
    ) -> None:
        """Answer with the uniform error body; a websocket handshake is closed before it is accepted."""
        response = error_response(status, code, message, field, headers=headers)
        if scope["type"] == "http":
            await response(scope, receive, send)
            return
        if "websocket.http.response" in scope.get("extensions", {}):
            await send({"type": "websocket.http.response.start", "status": status, "headers": response.raw_headers})
            await send({"type": "websocket.http.response.body", "body": response.body})
            return
        await send({"type": "websocket.close", "code": 1008, "reason": code})


def _cross_origin(headers: _Headers, scheme: str, host: str, policy: SecurityPolicy) -> str | None:
    """Why a state-changing request or websocket is refused as cross-origin, or None.

    An Origin listed in `allowed_origins` passes whatever its Sec-Fetch-Site (a listed foreign site sends
    `cross-site`); otherwise `Sec-Fetch-Site: cross-site | same-site` and an Origin other than the request's own
    (its scheme and Host header) are refused."""
    origin = headers.origin.decode("latin-1") if headers.origin is not None else None
    given = normalise_origin(origin) if origin is not None else None
    if given is not None and given in policy.allowed_origins:
        return None
    if headers.fetch_site is not None and headers.fetch_site.strip().lower() in REFUSED_FETCH_SITES:
        site = headers.fetch_site.decode("latin-1")
        return (
            f"cross-origin request refused (Sec-Fetch-Site: {site}); "
            "the setting allowed_origins (HANDBENCH_ALLOWED_ORIGINS) lists origins to accept"
        )
    if origin is None:
        return None
    scheme = {"ws": "http", "wss": "https"}.get(scheme, scheme)
    own = normalise_origin(f"{scheme}://{host}") if host else None
    if given is not None and given == own:
        return None
    return (
        f"cross-origin request refused: Origin {origin!r} is not this server's ({own or 'unknown'}); "
        "add it to the setting allowed_origins (HANDBENCH_ALLOWED_ORIGINS) to accept it"
    )


def _bind_message(server: object) -> str:
    return (
        f"this server is configured for a loopback bind without a token, but was reached on {server}; "
        "start it with `handbench serve --host <address>` or set HANDBENCH_HOST (token mode) or HANDBENCH_TOKEN"
    )


def _host_message(host: str) -> str:
    return (
        f"Host {host!r} is not an allowed host (localhost, 127.0.0.1, [::1]); add it to the setting allowed_hosts "
        "(HANDBENCH_ALLOWED_HOSTS, '*' for any) to serve it"
    )


def _token_message(query_token: str | None) -> str:
    problem = "the token is wrong" if query_token else "this needs the server's token"
    return (
        f"{problem}: open the URL printed at start (…/workbench/?token=<token>, which sets a cookie), or send "
        "'Authorization: Bearer <token>' (HANDBENCH_TOKEN, when set, is the token)"
    )


def _query_token(scope: Scope) -> str | None:
    query = scope.get("query_string", b"")
    if b"token=" not in query:
        return None
    values = parse_qs(query.decode("latin-1")).get("token")
    return values[0] if values else None


def _header_token(headers: _Headers, cookie: str) -> str | None:
    """The token of `Authorization: Bearer|token <t>`, else of the token cookie."""
    if headers.authorization is not None:
        scheme, _, value = headers.authorization.decode("latin-1").strip().partition(" ")
        if scheme.lower() in ("bearer", "token") and value.strip():
            return value.strip()
    if headers.cookie is not None:
        prefix = cookie + "="
        for part in headers.cookie.decode("latin-1").split(";"):
            part = part.strip()
            if part.startswith(prefix):
                return part[len(prefix) :]
    return None
