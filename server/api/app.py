"""The FastAPI application: routers, error handlers, and the services they share."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from typing import Any

from fastapi import Depends, FastAPI, Response
from fastapi.routing import APIRoute
from starlette.types import Receive, Scope, Send

from artprof_server import __version__
from artprof_server.access import ANONYMOUS
from artprof_server.api.consistency import ReadYourWrites
from artprof_server.api.deps import app_routes, check_access, route_role
from artprof_server.api.errors import install_error_handlers
from artprof_server.api.fastpath import HotPaths, bearer_caller
from artprof_server.api.limits import RequestLimits
from artprof_server.api.openapi import render_document
from artprof_server.api.routes import (
    events,
    health,
    knowledge,
    operators,
    perception,
    plans,
    queries,
    sparql,
    store,
)
from artprof_server.api.ui import install_ui
from artprof_server.config import Settings
from artprof_server.kb.log import LogStore
from artprof_server.services import Services, build_services

DESCRIPTION = """
ARTProF knowledge server: an OWL knowledge base (TBox from ontology files, ABox from
perception and the robot) answering Prolog-syntax queries in the manner of ROS
json_prolog (`/queries`: query, next_solution, finish; `/query`: once / all solutions),
SPARQL 1.1 query and update (`/sparql`) and the Graph Store Protocol (`/store`), with
triples, rules and ontologies writable over HTTP.
Every error has the body `{"error", "message", "details"}`.
"""

# Routers whose routes need a token of their declared role when tokens are configured;
# /health never does (and /docs, /openapi.json, /asyncapi.json stay open: they hold no
# knowledge).
PROTECTED_ROUTERS = (
    queries.router,
    knowledge.router,
    sparql.router,
    store.router,
    operators.router,
    perception.router,
    plans.router,
    events.router,
)


class ArtprofApp(FastAPI):
    """The FastAPI application with the hot paths (:mod:`artprof_server.api.fastpath`) in
    front of its whole middleware stack: a hot request costs neither Starlette's error
    and telemetry layers nor a second read of its body."""

    hot_paths: HotPaths | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self.hot_paths is not None:
            await self.hot_paths(scope, receive, send)
        else:
            await super().__call__(scope, receive, send)

    async def _without_hot_paths(self, scope: Scope, receive: Receive, send: Send) -> None:
        await super().__call__(scope, receive, send)


async def _expire_idle_queries(services: Services) -> None:
    period = max(1.0, min(30.0, services.settings.query_idle_timeout / 4))
    while True:
        await asyncio.sleep(period)
        services.queries.expire_idle()
        services.events.expire_detached(services.settings.query_idle_timeout)


def create_app(settings: Settings, services: Services | None = None) -> ArtprofApp:
    """Build the app. Services are built from ``settings`` now (the entry points read
    them), so a broken ontology or rule file fails here, loudly, before the server
    listens."""
    services = services if services is not None else build_services(settings)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        reaper = asyncio.create_task(_expire_idle_queries(services))
        try:
            yield
        finally:
            reaper.cancel()
            services.close()

    app = ArtprofApp(
        title="ARTProF knowledge server",
        version=__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        # /docs and /redoc are served with local assets by install_ui (no CDN).
        docs_url=None,
        redoc_url=None,
    )
    app.state.services = services
    install_error_handlers(app)
    app.include_router(health.router)
    # The WebSocket checks the token itself: HTTP dependencies cannot run on a socket.
    app.include_router(perception.stream_router)
    app.include_router(events.socket_router)
    # Without a token configured there is nothing to check: no dependency per request.
    guard = [Depends(check_access)] if services.tokens else []
    for router in PROTECTED_ROUTERS:
        app.include_router(router, dependencies=guard)
    # The console and the docs need no token: the page asks for one for its API calls.
    install_ui(app)
    for route in app_routes(app.router.routes):
        if isinstance(route, APIRoute) and route.include_in_schema:
            route_role(route)  # every API route declares its role, or the server does not start
    log_store = services.kb.store if isinstance(services.kb.store, LogStore) else None
    if log_store is not None:
        app.add_middleware(
            ReadYourWrites, store=log_store, timeout=settings.store_read_after_timeout
        )
    # Outermost: a body past the limit or a repeated JSON key never reaches a route.
    app.add_middleware(RequestLimits, max_body_bytes=settings.max_body_bytes)
    if settings.hot_paths:
        app.hot_paths = HotPaths(
            app._without_hot_paths,
            services=services,
            caller_of=(lambda _scope: ANONYMOUS)
            if not services.tokens
            else bearer_caller(services.tokens),
            max_body_bytes=settings.max_body_bytes,
            log_store=log_store,
            read_after_timeout=settings.store_read_after_timeout,
            bounded_query_budget=settings.bounded_query_budget,
        )

    def openapi_with_socket_messages() -> dict[str, Any]:
        if app.openapi_schema is None:
            document = FastAPI.openapi(app)
            events.document_events(document)
            perception.document_stream(document)
            app.openapi_schema = document
        return app.openapi_schema

    app.openapi = openapi_with_socket_messages  # type: ignore[method-assign]
    asyncapi_text: list[bytes] = []  # built on first request, from app.openapi()'s schemas

    async def asyncapi_json() -> Response:
        """The AsyncAPI 3.0 document of the WebSocket and Server-Sent Events channels."""
        if not asyncapi_text:
            from artprof_server.api.asyncapi import asyncapi_document

            # The same bytes as the committed client/asyncapi.json: the document does
            # not depend on settings, and its schemas are the OpenAPI document's.
            asyncapi_text.append(render_document(asyncapi_document(app.openapi())).encode())
        return Response(asyncapi_text[0], media_type="application/json")

    # Like /openapi.json: open, and not an operation of the OpenAPI document itself.
    app.add_api_route("/asyncapi.json", asyncapi_json, methods=["GET"], include_in_schema=False)
    return app
