"""ISO error terms in the HTTP error body (issue 12), against a real server."""

from __future__ import annotations

import httpx
from live_server import LiveServer


def test_prolog_errors_carry_their_iso_term_over_http(live_server: LiveServer) -> None:
    # a real server on 127.0.0.1: the error body names the ISO error term (issue 12)
    with httpx.Client(base_url=live_server.url, timeout=30) as http:
        reply = http.post("/query", json={"query": "X is 1 / 0"})
        assert reply.status_code == 400
        assert reply.json()["details"]["error"] == {
            "term": ["error", {"term": ["evaluation_error", "zero_divisor"]}, "_"]
        }
        reply = http.post("/query", json={"query": "atom_length(X, Y)"})
        assert reply.json()["details"]["error"]["term"][1] == "instantiation_error"
        # caught inside the query, the same term is a plain solution
        reply = http.post("/query", json={"query": "catch(atom_length(1, a), error(E, _), true)"})
        assert reply.status_code == 200
        assert reply.json()["solutions"][0]["E"] == {"term": ["type_error", "integer", "a"]}
