from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel

from artprof_server import __version__
from artprof_server.api.deps import ServicesDep, role

router = APIRouter(tags=["health"])


class Health(BaseModel):
    status: str
    version: str
    triples: int
    open_queries: int


@router.get(
    "/health",
    operation_id="health",
    response_model=Health,
    openapi_extra=role(None),
)
async def health(services: ServicesDep) -> Health:
    """Liveness and a few counters; needs no token."""
    return Health(
        status="ok",
        version=__version__,
        triples=len(services.kb),
        open_queries=len(services.queries),
    )
