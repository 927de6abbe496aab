"""Synchronous perception (the paper's ``comp_object_detect``): ask detectors now.

A perception service is an HTTP endpoint that answers with a Detection3DArray JSON — by
default to ``GET url``; registered with ``method="POST"`` it is sent ``POST url`` with the
JSON body ``{}``. :meth:`PerceptionServices.detect` calls every registered service at once
and waits at most ``perception_timeout`` seconds in all; each answer is validated and
ingested (one atomic write per answer). If any service cannot be reached, times out,
answers with an HTTP error or with an invalid message, :class:`PerceptionUnavailable` is
raised naming each failure — the answers that did arrive are still ingested, since they
are true observations.

Outbound calls go only where the ``perception_hosts`` setting allows: a URL's host must
be one of its names or inside one of its networks, checked when a service is registered
and again, on the addresses the name resolves to, before each call. Link-local
addresses (169.254.0.0/16 with the cloud metadata service 169.254.169.254, fe80::/10)
are refused whatever the list says. An answer that is not a valid Detection3DArray is
reported by the fields that failed and why, never by what it held.
"""

from __future__ import annotations

import ipaddress
import re
import socket
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal
from urllib.parse import urlsplit

import httpx

from artprof_server.errors import InvalidInput, NotFound, PerceptionUnavailable
from artprof_server.namespaces import is_valid_iri
from artprof_server.perception.messages import InvalidDetectionMessage, parse_message

if TYPE_CHECKING:
    from artprof_server.perception.ingest import IngestResult, Perception

Method = Literal["GET", "POST"]
_NAME = re.compile(r"^[A-Za-z0-9_.:-]{1,100}$")
MAX_RESPONSE_BYTES = 50_000_000


IPNetwork = ipaddress.IPv4Network | ipaddress.IPv6Network
IPAddress = ipaddress.IPv4Address | ipaddress.IPv6Address


class HostAllowList:
    """Where perception services may be: host names (exact, case-insensitive) and
    networks (``127.0.0.0/8``, ``::1``). Link-local addresses never match."""

    def __init__(self, entries: list[str]) -> None:
        self.names: set[str] = set()
        self.networks: list[IPNetwork] = []
        for entry in entries:
            try:
                self.networks.append(ipaddress.ip_network(entry.strip("[]"), strict=False))
            except ValueError:
                self.names.add(entry.lower())

    @staticmethod
    def never(address: IPAddress) -> bool:
        """Addresses no setting opens: link-local, where cloud metadata services live."""
        mapped = getattr(address, "ipv4_mapped", None)
        return address.is_link_local or (mapped is not None and mapped.is_link_local)

    def allows_address(self, address: IPAddress) -> bool:
        return not self.never(address) and any(address in net for net in self.networks)

    def check_url(self, url: str) -> str:
        """The URL's host when the list allows it; InvalidInput (400) otherwise."""
        host = (urlsplit(url).hostname or "").lower()
        try:
            address: IPAddress | None = ipaddress.ip_address(host)
        except ValueError:
            address = None
        allowed = self.allows_address(address) if address is not None else host in self.names
        if not allowed:
            raise InvalidInput(
                f"perception service host {host!r} is not allowed: list it in "
                "ARTPROF_PERCEPTION_HOSTS (link-local addresses are never allowed)",
                field="url",
                host=host,
            )
        return host

    def check_resolved(self, host: str, port: int) -> None:
        """Before a call: every address ``host`` resolves to must be allowed, or be a
        listed name's address that is not link-local (names are trusted to resolve
        where their owner says; a rebinding to link-local is still refused)."""
        try:
            infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
        except OSError:
            return  # the call itself reports the host as unreachable
        listed_name = host in self.names
        for info in infos:
            address = ipaddress.ip_address(info[4][0])
            if self.never(address) or not (listed_name or self.allows_address(address)):
                raise PerceptionUnavailable(
                    f"perception service host {host!r} resolves to {address}, which is "
                    "not an allowed address"
                )


@dataclass(frozen=True, slots=True)
class PerceptionService:
    name: str
    url: str
    method: Method = "GET"


class PerceptionServices:
    """The registry of perception services of one :class:`Perception` (thread-safe)."""

    def __init__(
        self, perception: Perception, timeout: float, allowed_hosts: HostAllowList
    ) -> None:
        self._perception = perception
        self.timeout = timeout
        self.allowed_hosts = allowed_hosts
        self._services: dict[str, PerceptionService] = {}
        self._lock = threading.Lock()
        # Calls run in these threads so one overall deadline bounds detect(); httpx's own
        # timeout ends a stuck call soon after, so a worker is never held for long.
        self._pool = ThreadPoolExecutor(max_workers=8, thread_name_prefix="perception")

    def register(self, name: str, url: str, method: Method = "GET") -> PerceptionService:
        """Add a service; registering a name again replaces its URL and method."""
        if not _NAME.match(name):
            raise InvalidInput(
                f"invalid perception service name {name!r} (letters, digits, _ . : -)",
                field="name",
            )
        if not (url.startswith(("http://", "https://")) and is_valid_iri(url)):
            raise InvalidInput(f"not an http(s) URL: {url!r}", field="url")
        if method not in ("GET", "POST"):
            raise InvalidInput(f"method must be GET or POST, not {method!r}", field="method")
        self.allowed_hosts.check_url(url)
        service = PerceptionService(name, url, method)
        with self._lock:
            self._services[name] = service
        return service

    def registered(self) -> list[PerceptionService]:
        """The registered services, by name."""
        with self._lock:
            return sorted(self._services.values(), key=lambda s: s.name)

    def remove(self, name: str) -> PerceptionService:
        """Remove a service; NotFound when no service has that name."""
        with self._lock:
            service = self._services.pop(name, None)
        if service is None:
            raise NotFound(f"no perception service named {name!r}", name=name)
        return service

    def detect(self) -> list[IngestResult]:
        """Call every service, ingest each answer; the results in service-name order.

        Raises :class:`PerceptionUnavailable` when no service is registered or any
        service fails (after ingesting the answers that were good)."""
        services = self.registered()
        if not services:
            raise PerceptionUnavailable(
                "no perception service is registered (POST /perception/services)"
            )
        futures = [(s, self._pool.submit(self._fetch, s)) for s in services]
        results: list[IngestResult] = []
        failures: list[str] = []
        # One deadline for all: the calls run at once, so together they take one timeout.
        deadline = self.timeout + 0.5
        start = time.monotonic()
        for service, future in futures:
            remaining = max(0.0, deadline - (time.monotonic() - start))
            try:
                payload = future.result(timeout=remaining)
            except FutureTimeout:
                failures.append(
                    f"{service.name} ({service.url}): no answer within {self.timeout} s"
                )
                continue
            except PerceptionUnavailable as exc:
                failures.append(exc.message)
                continue
            try:
                results.append(self._perception.ingest(parse_message(payload)))
            except InvalidDetectionMessage as exc:
                failures.append(f"{service.name} ({service.url}): {_what_failed(exc)}")
        if failures:
            raise PerceptionUnavailable(
                "perception unavailable: " + "; ".join(failures),
                services=[s.name for s in services],
                failures=failures,
            )
        return results

    def _fetch(self, service: PerceptionService) -> bytes:
        where = f"{service.name} ({service.url})"
        parts = urlsplit(service.url)
        try:
            self.allowed_hosts.check_url(service.url)
            self.allowed_hosts.check_resolved(
                parts.hostname or "", parts.port or (443 if parts.scheme == "https" else 80)
            )
        except (InvalidInput, PerceptionUnavailable) as exc:
            raise PerceptionUnavailable(f"{where}: {exc.message}") from None
        try:
            with httpx.Client(timeout=self.timeout, follow_redirects=False) as client:
                if service.method == "POST":
                    response = client.post(service.url, json={})
                else:
                    response = client.get(service.url)
        except httpx.TimeoutException:
            raise PerceptionUnavailable(f"{where}: no answer within {self.timeout} s") from None
        except httpx.HTTPError as exc:
            raise PerceptionUnavailable(
                f"{where}: unreachable: {type(exc).__name__}: {exc}"
            ) from None
        if response.status_code != 200:
            raise PerceptionUnavailable(f"{where}: answered HTTP {response.status_code}")
        if len(response.content) > MAX_RESPONSE_BYTES:
            raise PerceptionUnavailable(f"{where}: answer larger than {MAX_RESPONSE_BYTES} bytes")
        return response.content

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


def _what_failed(exc: InvalidDetectionMessage) -> str:
    """An invalid answer, described by where and how it failed: the field paths and
    pydantic's error types, none of the answer's own text (it may be anything)."""
    errors = exc.details.get("errors") or []

    def where(error: dict[str, Any]) -> str:
        loc = list(error.get("loc", ()))
        if error.get("type") == "extra_forbidden" and loc:
            loc[-1] = "<a field it should not have>"  # the key is the answer's own text
        return ".".join(str(part) for part in loc) or "(answer)"

    shown = "; ".join(f"{where(e)} ({e.get('type', 'invalid')})" for e in errors[:5])
    more = f"; and {len(errors) - 5} more" if len(errors) > 5 else ""
    return f"answer is not a valid Detection3DArray: {shown or 'unreadable'}{more}"
