"""Every route the client calls is in the live server's OpenAPI document."""

from __future__ import annotations

import re

import httpx

CLIENT_ROUTES = {
    ("get", "/health"),
    ("post", "/query"),
    ("post", "/queries"),
    ("delete", "/queries"),
    ("post", "/queries/{}/next"),
    ("delete", "/queries/{}"),
    ("post", "/triples"),
    ("delete", "/triples"),
    ("post", "/rules"),
    ("post", "/ontologies"),
    ("get", "/prefixes"),
    ("post", "/prefixes"),
    ("post", "/sparql"),
}


def test_client_routes_exist(server_url: str) -> None:
    document = httpx.get(server_url + "/openapi.json", timeout=10).json()
    served = {
        (method, re.sub(r"\{[^}]*\}", "{}", path))
        for path, operations in document["paths"].items()
        for method in operations
    }
    assert CLIENT_ROUTES - served == set()
