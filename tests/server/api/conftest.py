from __future__ import annotations

from collections.abc import AsyncIterator

import httpx
import pytest

from artprof_server.api.app import create_app
from artprof_server.config import Settings


@pytest.fixture
def app(settings: Settings):
    return create_app(settings)


@pytest.fixture
async def client(app) -> AsyncIterator[httpx.AsyncClient]:
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as c:
        yield c
