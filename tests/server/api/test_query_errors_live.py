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


def test_every_prolog_error_has_one_shape_of_details_error(live_server: LiveServer) -> None:
    # issue 12: details.error is the error term in json_prolog's encoding for every
    # Prolog error, whichever built-in or path raised it (no text forms beside it)
    goals = {
        "assertz(append(a, b, c))": [
            "permission_error",
            "modify",
            "static_procedure",
            {"term": ["/", "append", 3]},
        ],
        "X is 2 ** (2 ** 40)": ["resource_error", "max_integer_size"],
        "nothere_at_all(1)": ["existence_error", "procedure", {"term": ["/", "nothere_at_all", 1]}],
        "atom_length(f(x), N)": ["type_error", "text", {"term": ["f", "x"]}],
        "sub_atom(abc, -1, _, _, _)": ["domain_error", "not_less_than_zero", -1],
    }
    with httpx.Client(base_url=live_server.url, timeout=30) as http:
        for goal, formal in goals.items():
            reply = http.post("/query", json={"query": goal})
            assert reply.status_code == 400, (goal, reply.text)
            error = reply.json()["details"]["error"]
            assert error == {"term": ["error", {"term": formal}, "_"]}, goal
        # a consult (POST /rules) that would redefine a built-in: the same encoding
        reply = http.post(
            "/rules", content="atom_length(a, 1).\n", headers={"Content-Type": "text/plain"}
        )
        assert reply.status_code == 400, reply.text
        error = reply.json()["details"]["error"]
        assert isinstance(error, dict) and error["term"][0] == "error", error
        assert error["term"][1]["term"][0] == "permission_error", error


def test_cyclic_terms_over_http(live_server: LiveServer) -> None:
    """Regression: an uncaught error about a cyclic term (its ball could not be copied)
    escaped the machine as an internal error, and ``assertz/1`` of a cyclic clause walked
    it forever in a worker no limit stopped. Now both answer at once, as SWI-Prolog."""
    with httpx.Client(base_url=live_server.url, timeout=30) as http:
        reply = http.post("/query", json={"query": "_X = f(_X), catch(assertz(p(_X)), E, true)"})
        assert reply.status_code == 200, reply.text
        assert reply.json()["solutions"][0]["E"]["term"][1] == {
            "term": ["representation_error", "cyclic_term"]
        }
        reply = http.post("/query", json={"query": "L = [a|L], length(L, N)"})
        assert reply.status_code == 400, reply.text
        # the error term holds the cyclic list: written as SWI-Prolog writes it,
        # @(error(type_error(list, _S1), _), ['_S1' = [a|'_S1']])
        assert reply.json()["details"]["error"] == {
            "term": [
                "@",
                {"term": ["error", {"term": ["type_error", "list", "_S1"]}, "_"]},
                [{"term": ["=", "_S1", {"term": [".", "a", "_S1"]}]}],
            ]
        }
        reply = http.post(
            "/query", json={"query": "_X = f(_X), _Y = f(_Y), (_X == _Y -> R = y ; R = n)"}
        )
        assert reply.json()["solutions"] == [{"R": "y"}]
        # an answer holding a cyclic term: refused with a reason, JSON has no cycles
        reply = http.post("/query", json={"query": "X = f(X)"})
        assert 400 <= reply.status_code < 500, reply.text
        assert "cyclic" in reply.json()["message"]
