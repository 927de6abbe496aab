"""Dependencies as ``Annotated`` types, so routes say what they need in their signature,
and the role each route needs (see ``docs/contracts.md``, "Roles")."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Annotated, Any

from fastapi import Depends, Request
from fastapi.routing import APIRoute
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.routing import BaseRoute

from artprof_server.access import ANONYMOUS, Principal, Role, require
from artprof_server.services import Services

_bearer = HTTPBearer(auto_error=False)

# The OpenAPI extension naming the role an operation needs ("read", "write", "admin"),
# or PUBLIC for one that needs no token.
ROLE_EXTENSION = "x-artprof-role"
PUBLIC = "public"


async def get_services(request: Request) -> Services:
    services: Services = request.app.state.services  # set once by create_app
    return services


ServicesDep = Annotated[Services, Depends(get_services)]


def role(needed: Role | None) -> dict[str, Any]:
    """``openapi_extra=`` of a route needing ``needed`` (None: no token at all); join it
    to the route's other OpenAPI additions with ``|``: ``role(Role.WRITE) | body_example(...)``."""
    return {ROLE_EXTENSION: needed.value if needed else PUBLIC}


def app_routes(routes: Iterable[BaseRoute]) -> Iterator[BaseRoute]:
    """Every route of an app, the included routers' ones too (FastAPI keeps an included
    router as one entry holding ``original_router``; none of ours has a prefix)."""
    for route in routes:
        included = getattr(route, "original_router", None)
        if included is not None:
            yield from app_routes(included.routes)
        else:
            yield route


def route_role(route: APIRoute) -> Role | None:
    """The role ``route`` declared with :func:`role`; RuntimeError when it declared none,
    so that a new route without a role stops the server from starting."""
    declared = (route.openapi_extra or {}).get(ROLE_EXTENSION)
    if declared is None:
        raise RuntimeError(
            f"route {route.methods} {route.path} declares no role: add "
            "openapi_extra=role(Role.READ | Role.WRITE | Role.ADMIN | None) (docs/contracts.md)"
        )
    return None if declared == PUBLIC else Role(declared)


async def check_access(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Every protected route's guard, when tokens are configured: 401 without a known
    bearer token, 403 ``forbidden`` when its role is below the route's."""
    services: Services = request.app.state.services
    principal = services.tokens.authenticate(
        credentials.credentials if credentials is not None else None
    )
    needed = route_role(request.scope["route"])
    if needed is not None:
        require(principal, needed, f"{request.method} {request.url.path}")
    request.state.principal = principal


def get_caller(request: Request) -> Principal:
    """Who sent the request (ANONYMOUS, with every right, when no token is configured)."""
    return getattr(request.state, "principal", ANONYMOUS)


CallerDep = Annotated[Principal, Depends(get_caller)]
