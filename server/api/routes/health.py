from __future__ import annotations

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response
from prometheus_client import CollectorRegistry, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from prometheus_client.registry import Collector
from pydantic import BaseModel, ConfigDict

from artprof_server import __version__
from artprof_server.api.deps import ServicesDep, role
from artprof_server.errors import StoreError
from artprof_server.kb.log import LogStore
from artprof_server.services import Services

router = APIRouter(tags=["health"])

PROMETHEUS_TEXT = "text/plain; version=0.0.4; charset=utf-8"


class LogHealth(BaseModel):
    """Where this replica stands in the knowledge log (durable stores only)."""

    model_config = ConfigDict(extra="forbid")

    replica: str
    position: int
    head: int
    lag: int
    batches_per_second: float


class Health(BaseModel):
    status: str
    version: str
    triples: int
    open_queries: int
    store: str
    log: LogHealth | None = None


def health_payload(services: Services) -> Health:
    """The body of ``GET /health`` (the hot path answers with the same): nothing here
    waits for the database; the log's head is the one this replica last saw."""
    log: LogHealth | None = None
    store = services.kb.store
    if isinstance(store, LogStore):
        head = max(store.head_seen, store.position)
        log = LogHealth(
            replica=store.replica,
            position=store.position,
            head=head,
            lag=head - store.position,
            batches_per_second=store.batches_per_second(),
        )
    return Health(
        status="ok",
        version=__version__,
        triples=len(services.kb),
        open_queries=len(services.queries),
        store=store.name,
        log=log,
    )


@router.get("/health", operation_id="health", response_model=Health, openapi_extra=role(None))
async def health(services: ServicesDep) -> Health:
    """Liveness and a few counters; needs no token. On a durable store, ``log`` tells
    how far this replica is behind the log's head (live figures for every replica:
    ``/metrics``)."""
    return health_payload(services)


class _ServerCollector(Collector):
    """Reads the figures at scrape time (nothing is counted twice)."""

    def __init__(self, services: Services) -> None:
        self.services = services

    def collect(self):  # type: ignore[no-untyped-def]
        services = self.services
        yield GaugeMetricFamily(
            "artprof_triples", "Triples in the knowledge base.", len(services.kb)
        )
        yield GaugeMetricFamily(
            "artprof_open_queries", "Open incremental queries.", len(services.queries)
        )
        store = services.kb.store
        if not isinstance(store, LogStore):
            return
        try:
            status = store.status()
        except StoreError:
            yield GaugeMetricFamily("artprof_log_up", "1 when the knowledge log is readable.", 0)
            return
        yield GaugeMetricFamily("artprof_log_up", "1 when the knowledge log is readable.", 1)
        yield GaugeMetricFamily("artprof_log_head", "The log's last position.", status.head)
        yield GaugeMetricFamily(
            "artprof_log_position", "The last log position this replica applied.", status.position
        )
        yield GaugeMetricFamily(
            "artprof_log_snapshot_position",
            "The log position of the newest snapshot this replica knows.",
            status.snapshot_position,
        )
        batches = CounterMetricFamily(
            "artprof_log_batches",
            "Batches applied by this replica: written here, or replicated from the log.",
            labels=["origin"],
        )
        batches.add_metric(["written"], status.batches_written)
        batches.add_metric(["replicated"], status.batches_replicated)
        yield batches
        yield GaugeMetricFamily(
            "artprof_log_batches_per_second",
            "Batches applied per second over the last 10 s (rate() of artprof_log_batches_total "
            "says the same over any window).",
            status.batches_per_second,
        )
        lag = GaugeMetricFamily(
            "artprof_log_lag_batches",
            "Log positions each replica is behind the head (as last reported by it).",
            labels=["replica"],
        )
        seen = GaugeMetricFamily(
            "artprof_log_replica_seen_seconds",
            "Seconds since each replica last reported its position.",
            labels=["replica"],
        )
        for replica in status.replicas:
            lag.add_metric([replica.name], max(0, status.head - replica.position))
            seen.add_metric([replica.name], replica.seen_seconds_ago)
        yield lag
        yield seen


@router.get(
    "/metrics",
    operation_id="metrics",
    response_class=Response,
    responses={200: {"content": {PROMETHEUS_TEXT: {"schema": {"type": "string"}}}}},
    openapi_extra=role(None),
)
async def metrics(services: ServicesDep) -> Response:
    """Prometheus text exposition: triples, open queries and, on a durable store, the
    knowledge log (head, this replica's position, lag of every replica, batches per
    second); needs no token."""
    registry = CollectorRegistry(auto_describe=False)
    registry.register(_ServerCollector(services))
    body = await run_in_threadpool(generate_latest, registry)
    return Response(content=body, media_type=PROMETHEUS_TEXT)
