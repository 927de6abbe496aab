"""Synchronous perception (the paper's ``comp_object_detect``): ask detectors now.

A perception service is an HTTP endpoint that answers with a Detection3DArray JSON — by
default to ``GET url``; registered with ``method="POST"`` it is sent ``POST url`` with the
JSON body ``{}``. :meth:`PerceptionServices.detect` calls every registered service at once
and waits at most ``perception_timeout`` seconds in all; each answer is validated and
ingested (one atomic write per answer). If any service cannot be reached, times out,
answers with an HTTP error or with an invalid message, :class:`PerceptionUnavailable` is
raised naming each failure — the answers that did arrive are still ingested, since they
are true observations.
"""

from __future__ import annotations

import re
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import httpx

from artprof_server.errors import InvalidInput, NotFound, PerceptionUnavailable
from artprof_server.namespaces import is_valid_iri
from artprof_server.perception.messages import InvalidDetectionMessage, parse_message

if TYPE_CHECKING:
    from artprof_server.perception.ingest import IngestResult, Perception

Method = Literal["GET", "POST"]
_NAME = re.compile(r"^[A-Za-z0-9_.:-]{1,100}$")
MAX_RESPONSE_BYTES = 50_000_000


@dataclass(frozen=True, slots=True)
class PerceptionService:
    name: str
    url: str
    method: Method = "GET"


class PerceptionServices:
    """The registry of perception services of one :class:`Perception` (thread-safe)."""

    def __init__(self, perception: Perception, timeout: float) -> None:
        self._perception = perception
        self.timeout = timeout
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
        service = PerceptionService(name, url, method)
        with self._lock:
            self._services[name] = service
        return service

    def list(self) -> list[PerceptionService]:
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
        services = self.list()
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
                failures.append(f"{service.name} ({service.url}): bad payload: {exc.message}")
        if failures:
            raise PerceptionUnavailable(
                "perception unavailable: " + "; ".join(failures),
                services=[s.name for s in services],
                failures=failures,
            )
        return results

    def _fetch(self, service: PerceptionService) -> bytes:
        where = f"{service.name} ({service.url})"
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
