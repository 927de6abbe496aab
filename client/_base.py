"""The request/response logic shared by :class:`Prolog` and :class:`AsyncProlog`.

Nothing here does I/O. Each API operation is described once as a :class:`Call`
(method, path, body, and how to read the reply); the sync and async clients only
differ in how they *send* a call (:meth:`Prolog._run` / :meth:`AsyncProlog._run`).
The incremental-query state machine (:class:`QueryCursor`) is shared the same way.
"""

from __future__ import annotations

import json as jsonlib
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Generic, Literal, TypeAlias, TypeVar
from urllib.parse import quote, urlencode

import httpx

from ._exceptions import (
    ConnectionFailed,
    NotFoundError,
    PrologException,
    QueryError,
    QueryFinishedError,
    RequestTimeout,
    TransportError,
    UnexpectedResponseError,
    error_from_response,
)
from ._version import __version__

T = TypeVar("T")

Solution: TypeAlias = dict[str, Any]
"""One solution: variable name → value in json_prolog's encoding."""

TripleObject: TypeAlias = "str | bool | int | float | Mapping[str, Any]"
"""A triple's object: an IRI (or ``prefix:local``) string, a Python number or bool
(sent as an ``xsd:`` typed literal), or a literal ``{"value", "datatype"?, "lang"?}``."""

TripleLike: TypeAlias = "tuple[str, str, TripleObject] | Mapping[str, Any]"
"""``(subject, predicate, object)`` or ``{"subject", "predicate", "object"}``."""

QueryMode: TypeAlias = Literal["incremental", "all"]

DEFAULT_BASE_URL = "http://127.0.0.1:8000"
DEFAULT_TIMEOUT = 30.0
DEFAULT_CHUNK_SIZE = 50

XSD = "http://www.w3.org/2001/XMLSchema#"

RDF_CONTENT_TYPES: dict[str, str] = {
    ".ttl": "text/turtle",
    ".turtle": "text/turtle",
    ".owl": "application/rdf+xml",
    ".rdf": "application/rdf+xml",
    ".xml": "application/rdf+xml",
    ".nt": "application/n-triples",
}
"""File suffix → Content-Type for ``POST /ontologies``."""


@dataclass(frozen=True, slots=True)
class Call(Generic[T]):
    """One HTTP exchange: what to send and how to read a successful reply.

    ``on_error``, when set, receives the mapped exception of an error reply and
    either returns a value (the error is expected, e.g. finishing a finished query)
    or re-raises.
    """

    method: str
    path: str
    parse: Callable[[httpx.Response], T]
    params: Mapping[str, str | int] | None = None
    json: Any = None
    content: str | bytes | None = None
    headers: Mapping[str, str] = field(default_factory=dict)
    on_error: Callable[[PrologException], T] | None = None


# --- reading replies -------------------------------------------------------------


def decode_body(response: httpx.Response) -> Any:
    """The reply's JSON, ``None`` for an empty body, else its text."""
    if not response.content:
        return None
    try:
        return response.json()
    except (ValueError, UnicodeDecodeError):
        return response.text


def parse_json(response: httpx.Response) -> Any:
    """The reply's JSON; :class:`UnexpectedResponseError` when it is not JSON."""
    try:
        return response.json()
    except (ValueError, UnicodeDecodeError) as exc:
        raise UnexpectedResponseError(
            f"expected JSON from {response.request.method} {response.request.url.path}, "
            f"got {response.headers.get('content-type', 'no content type')}",
            status_code=response.status_code,
        ) from exc


def parse_object(response: httpx.Response) -> dict[str, Any]:
    """The reply's JSON, which must be an object."""
    body = parse_json(response)
    if not isinstance(body, dict):
        raise _unexpected(response, "a JSON object", body)
    return body


def parse_nothing(response: httpx.Response) -> None:
    """Ignore the reply's body."""
    return None


def _unexpected(response: httpx.Response, wanted: str, body: Any) -> UnexpectedResponseError:
    text = jsonlib.dumps(body)[:200] if not isinstance(body, str) else body[:200]
    return UnexpectedResponseError(
        f"expected {wanted} from {response.request.method} {response.request.url.path}, got {text}",
        status_code=response.status_code,
    )


def handle_response(call: Call[T], response: httpx.Response) -> T:
    """Map an error reply to its exception, or parse a successful one."""
    if response.is_error:
        error = error_from_response(response.status_code, decode_body(response))
        if call.on_error is not None:
            return call.on_error(error)
        raise error
    return call.parse(response)


def map_transport_error(exc: httpx.TransportError, base_url: str) -> TransportError:
    """Wrap an httpx transport error in the client's tree (chain it with ``from``)."""
    if isinstance(exc, httpx.TimeoutException):
        return RequestTimeout(f"no answer from {base_url} in time: {exc}")
    if isinstance(exc, httpx.ConnectError):
        return ConnectionFailed(f"cannot connect to {base_url}: {exc}")
    return TransportError(f"request to {base_url} failed: {exc}")


# --- configuration shared by both clients ----------------------------------------

LOG_POSITION_HEADER = "ARTProF-Log-Position"
READ_AFTER_HEADER = "ARTProF-Read-After"


class ClientConfig:
    """Base URL, credentials and defaults; turns a :class:`Call` into request arguments."""

    def __init__(self, base_url: str, token: str | None, chunk_size: int) -> None:
        if chunk_size < 1:
            raise ValueError("chunk_size must be at least 1")
        self.base_url = base_url.rstrip("/")
        self.chunk_size = chunk_size
        self.headers: dict[str, str] = {
            "Accept": "application/json",
            "User-Agent": f"artprof-client/{__version__}",
        }
        if token:
            self.headers["Authorization"] = f"Bearer {token}"
        # The newest knowledge-log position any answer reported: sent back on every
        # request, so a replica behind a load balancer answers after this client's own
        # writes (read-your-writes; servers on the memory store send no position).
        self.log_position = 0

    def saw(self, response: httpx.Response) -> None:
        """Remember the log position a response reports (``ARTProF-Log-Position``)."""
        reported = response.headers.get(LOG_POSITION_HEADER)
        if reported is not None and reported.isdigit():
            self.log_position = max(self.log_position, int(reported))

    def request_args(self, call: Call[Any]) -> dict[str, Any]:
        """Keyword arguments for ``httpx.Client.request`` / ``AsyncClient.request``."""
        path = call.path if call.path.startswith("/") else "/" + call.path
        args: dict[str, Any] = {
            "method": call.method,
            "url": self.base_url + path,
            "headers": {**self.headers, **call.headers},
        }
        if self.log_position:
            args["headers"][READ_AFTER_HEADER] = str(self.log_position)
        if call.params:
            args["params"] = dict(call.params)
        if call.json is not None:
            args["json"] = call.json
        if call.content is not None:
            args["content"] = call.content
        return args


# --- the API, one Call builder per operation -------------------------------------


def health() -> Call[dict[str, Any]]:
    """``GET /health``."""
    return Call("GET", "/health", parse_object)


def run_query(goal: str, limit: int | None) -> Call[dict[str, Any]]:
    """``POST /query``: all solutions up to ``limit``, as ``{"solutions", "more"}``."""
    body: dict[str, Any] = {"query": goal}
    if limit is not None:
        if limit < 1:
            raise ValueError("limit must be at least 1")
        body["limit"] = limit
    return Call("POST", "/query", _parse_query_result, json=body)


def _parse_query_result(response: httpx.Response) -> dict[str, Any]:
    body = parse_object(response)
    solutions = body.get("solutions")
    if not isinstance(solutions, list):
        raise _unexpected(response, '{"solutions": [...]}', body)
    return {"solutions": solutions, "more": bool(body.get("more", False))}


def open_query(goal: str, query_id: str | None, mode: QueryMode) -> Call[str]:
    """``POST /queries``: open a server-side query; the call's result is its id."""
    body: dict[str, Any] = {"query": goal, "mode": mode}
    if query_id is not None:
        body["id"] = query_id

    def parse(response: httpx.Response) -> str:
        reply = parse_object(response)
        if reply.get("ok") is False:
            raise QueryError(
                str(reply.get("message") or "the server refused the query"),
                status_code=response.status_code,
            )
        new_id = reply.get("id", query_id)
        if not isinstance(new_id, str) or not new_id:
            raise _unexpected(response, 'a query "id"', reply)
        return new_id

    return Call("POST", "/queries", parse, json=body)


def finish_all() -> Call[None]:
    """``DELETE /queries``: finish every open query."""
    return Call("DELETE", "/queries", parse_nothing)


def triples(method: Literal["POST", "DELETE"], items: Iterable[TripleLike]) -> Call[Any]:
    """``POST /triples`` (assert) or ``DELETE /triples`` (retract)."""
    body = {"triples": [triple_json(item) for item in items]}
    return Call(method, "/triples", decode_body, json=body)


def triple_json(item: TripleLike) -> dict[str, Any]:
    """One triple in the API's JSON form."""
    if isinstance(item, Mapping):
        try:
            subject, predicate, obj = item["subject"], item["predicate"], item["object"]
        except KeyError as exc:
            raise ValueError(f"a triple mapping needs {exc.args[0]!r}: {item!r}") from None
    else:
        try:
            subject, predicate, obj = item
        except (TypeError, ValueError):
            raise ValueError(f"a triple is (subject, predicate, object), not {item!r}") from None
    return {"subject": str(subject), "predicate": str(predicate), "object": object_json(obj)}


def object_json(obj: Any) -> str | dict[str, Any]:
    """A triple's object in the API's JSON form (see :data:`TripleObject`)."""
    if isinstance(obj, str):
        return obj
    if isinstance(obj, bool):
        return {"value": "true" if obj else "false", "datatype": XSD + "boolean"}
    if isinstance(obj, int):
        return {"value": str(obj), "datatype": XSD + "integer"}
    if isinstance(obj, float):
        return {"value": repr(obj), "datatype": XSD + "double"}
    if isinstance(obj, Mapping):
        if "value" not in obj:
            raise ValueError(f"a literal needs a 'value': {obj!r}")
        unknown = set(obj) - {"value", "datatype", "lang"}
        if unknown:
            raise ValueError(f"unknown literal keys {sorted(unknown)}: {obj!r}")
        if obj.get("datatype") and obj.get("lang"):
            raise ValueError("a literal has a datatype or a language tag, not both")
        return {k: v for k, v in obj.items() if v is not None}
    raise TypeError(f"a triple's object is an IRI string or a literal, not {obj!r}")


def load_rules(text: str, source: str | None) -> Call[Any]:
    """``POST /rules``: Prolog clauses as text/plain."""
    params = {"source": source} if source else None
    return Call(
        "POST",
        "/rules",
        decode_body,
        params=params,
        content=text.encode("utf-8"),
        headers={"Content-Type": "text/plain; charset=utf-8"},
    )


def load_ontology(data: str | bytes, content_type: str) -> Call[Any]:
    """``POST /ontologies``: an RDF document."""
    content = data.encode("utf-8") if isinstance(data, str) else data
    return Call(
        "POST", "/ontologies", decode_body, content=content, headers={"Content-Type": content_type}
    )


def prefixes() -> Call[dict[str, str]]:
    """``GET /prefixes``, normalised to ``{prefix: namespace IRI}``."""

    def parse(response: httpx.Response) -> dict[str, str]:
        return normalize_prefixes(parse_json(response))

    return Call("GET", "/prefixes", parse)


def normalize_prefixes(body: Any) -> dict[str, str]:
    """Accept ``{p: iri}``, ``{"prefixes": ...}`` or ``[{"prefix", "iri"}]`` / pairs."""
    if isinstance(body, dict) and "prefixes" in body:
        body = body["prefixes"]
    result: dict[str, str] = {}
    if isinstance(body, dict):
        result = {str(k): str(v) for k, v in body.items() if isinstance(v, str)}
    elif isinstance(body, list):
        for entry in body:
            if isinstance(entry, dict) and "prefix" in entry:
                iri = entry.get("iri", entry.get("namespace"))
                if isinstance(iri, str):
                    result[str(entry["prefix"])] = iri
            elif isinstance(entry, list | tuple) and len(entry) == 2:
                result[str(entry[0])] = str(entry[1])
    return result


def register_prefix(prefix: str, iri: str) -> Call[Any]:
    """``POST /prefixes``."""
    return Call("POST", "/prefixes", decode_body, json={"prefix": prefix, "iri": iri})


def sparql(query: str, accept: str) -> Call[Any]:
    """``POST /sparql`` (form-encoded, as the SPARQL 1.1 protocol allows)."""
    return Call(
        "POST",
        "/sparql",
        decode_body,
        content=urlencode({"query": query}).encode("ascii"),
        headers={"Content-Type": "application/x-www-form-urlencoded", "Accept": accept},
    )


def raw(
    method: str,
    path: str,
    *,
    params: Mapping[str, str | int] | None = None,
    json: Any = None,
    content: str | bytes | None = None,
    headers: Mapping[str, str] | None = None,
) -> Call[Any]:
    """Any route: the escape hatch behind ``request()``."""
    return Call(
        method.upper(),
        path,
        decode_body,
        params=params,
        json=json,
        content=content,
        headers=dict(headers or {}),
    )


# --- perception, plans, operators ------------------------------------------------

PlanStatus: TypeAlias = Literal["succeeded", "failed"]
"""An executed step's outcome, as ``report_result`` sends it."""

GraphName: TypeAlias = Literal["abox", "tbox"]


def _segment(value: str, what: str) -> str:
    """One URL path segment (a plan id, a graph name), percent-encoded."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"{what} must be a non-empty string, not {value!r}")
    return quote(value, safe="")


def _step_number(step: int) -> int:
    if isinstance(step, bool) or not isinstance(step, int) or step < 1:
        raise ValueError(f"a step number is a positive int, not {step!r}")
    return step


def post_detections(message: Mapping[str, Any]) -> Call[dict[str, Any]]:
    """``POST /detections``: one Detection3DArray; the reply names each detection's
    object IRI (``{"objects": [{"index", "object", "class", "status", ...}], ...}``)."""
    return Call("POST", "/detections", parse_object, json=dict(message))


def register_perception_service(name: str, url: str, method: str = "GET") -> Call[dict[str, Any]]:
    """``POST /perception/services``: a synchronous detector the server calls."""
    return Call(
        "POST",
        "/perception/services",
        parse_object,
        json={"name": name, "url": url, "method": method.upper()},
    )


def create_plan(
    task: str,
    *,
    obj: str | None = None,
    location: str | None = None,
    maxlen: int | None = None,
    retries: int | None = None,
) -> Call[dict[str, Any]]:
    """``POST /plans``: instantiate ``task``; the reply is ``{id, task_instance, actions, ...}``."""
    body: dict[str, Any] = {"task": task}
    for key, value in (("object", obj), ("location", location)):
        if value is not None:
            body[key] = value
    for key, number in (("maxlen", maxlen), ("retries", retries)):
        if number is not None:
            if isinstance(number, bool) or not isinstance(number, int) or number < 0:
                raise ValueError(f"{key} must be a non-negative int, not {number!r}")
            body[key] = number
    return Call("POST", "/plans", parse_object, json=body)


def list_plans() -> Call[list[dict[str, Any]]]:
    """``GET /plans``: the summaries of every plan."""

    def parse(response: httpx.Response) -> list[dict[str, Any]]:
        body = parse_object(response)
        plans = body.get("plans")
        if not isinstance(plans, list):
            raise _unexpected(response, '{"plans": [...]}', body)
        return plans

    return Call("GET", "/plans", parse)


def get_plan(plan_id: str) -> Call[dict[str, Any]]:
    """``GET /plans/{id}``: the plan with its history."""
    return Call("GET", "/plans/" + _segment(plan_id, "plan_id"), parse_object)


def next_action(plan_id: str) -> Call[dict[str, Any]]:
    """``GET /plans/{id}/next``: ``{step, action, operator, reason, depth, ...}`` or
    ``{done: true, status, reason}``."""
    return Call("GET", f"/plans/{_segment(plan_id, 'plan_id')}/next", parse_object)


def report_result(
    plan_id: str,
    step: int,
    status: PlanStatus,
    *,
    detections: Mapping[str, Any] | None = None,
    facts: Iterable[TripleLike] | None = None,
    reason: str | None = None,
) -> Call[dict[str, Any]]:
    """``POST /plans/{id}/actions/{n}/result``; the reply is the next step (as ``next``)."""
    if status not in ("succeeded", "failed"):
        raise ValueError(f"status is 'succeeded' or 'failed', not {status!r}")
    body: dict[str, Any] = {"status": status}
    if reason is not None:
        body["reason"] = reason
    if detections is not None:
        body["detections"] = dict(detections)
    if facts is not None:
        body["facts"] = [triple_json(item) for item in facts]
    path = f"/plans/{_segment(plan_id, 'plan_id')}/actions/{_step_number(step)}/result"
    return Call("POST", path, parse_object, json=body)


def delete_plan(plan_id: str) -> Call[dict[str, Any]]:
    """``DELETE /plans/{id}``: forget the plan and its temporary knowledge."""
    return Call("DELETE", "/plans/" + _segment(plan_id, "plan_id"), parse_object)


def operators(action: str, obj: str) -> Call[dict[str, Any]]:
    """``GET /operators``: the operators of ``action`` ranked for ``obj``, best first."""
    return Call("GET", "/operators", parse_object, params={"action": action, "object": obj})


def similarity(a: str, b: str) -> Call[dict[str, Any]]:
    """``GET /similarity``: SIM(a, b) of Eq. 1 with the per-feature scores."""
    return Call("GET", "/similarity", parse_object, params={"a": a, "b": b})


def clear_graph(name: GraphName) -> Call[dict[str, Any]]:
    """``DELETE /graphs/{abox|tbox}``: remove every triple of the graph."""
    return Call("DELETE", "/graphs/" + _segment(name, "graph name"), parse_object)


# --- incremental queries ---------------------------------------------------------


class QueryCursor:
    """Client-side state of one open server query (shared by both query classes).

    The owner loops: pop solutions from :attr:`buffer`; when it is empty and the
    query is not :attr:`exhausted`, send :meth:`next_call` and :meth:`feed` its
    result; at the end send :meth:`finish_call` (``None`` once already finished).
    """

    def __init__(self, query_id: str, goal: str, chunk_size: int) -> None:
        if chunk_size < 1:
            raise ValueError("chunk_size must be at least 1")
        self.query_id = query_id
        self.goal = goal
        self.chunk_size = chunk_size
        self.buffer: deque[Solution] = deque()
        self.exhausted = False
        self.finished = False
        self.started = False

    @property
    def path(self) -> str:
        return "/queries/" + quote(self.query_id, safe="")

    def start(self) -> None:
        """Mark the single pass as begun; a second pass raises QueryFinishedError."""
        if self.finished or self.started:
            state = "finished" if self.finished else "already being iterated"
            raise QueryFinishedError(
                f"query {self.query_id!r} is {state}; a query's solutions can be "
                "iterated once (open a new query to run the goal again)",
                details={"id": self.query_id},
            )
        self.started = True

    def next_call(self) -> Call[list[Solution | None] | None]:
        """``POST /queries/{id}/next[?n=K]``; the result is ``None`` at the end."""
        if self.finished:
            raise QueryFinishedError(
                f"query {self.query_id!r} is finished", details={"id": self.query_id}
            )
        params = {"n": self.chunk_size} if self.chunk_size > 1 else None
        return Call("POST", self.path + "/next", self._parse_next, params=params)

    def _parse_next(self, response: httpx.Response) -> list[Solution | None] | None:
        body = parse_object(response)
        status = body.get("status")
        if status == "NO_SOLUTION":
            return None
        if status == "OK":
            if "solutions" in body:
                solutions = body["solutions"]
                if not isinstance(solutions, list):
                    raise _unexpected(response, '"solutions": [...]', body)
            elif "solution" in body:
                solutions = [body["solution"]]
            else:
                raise _unexpected(response, 'a "solution"', body)
            chunk: list[Solution | None] = list(solutions)
            if body.get("more") is False:
                chunk.append(None)  # marks the end without another round trip
            return chunk
        # json_prolog's QUERY_FAILED (or anything else): an error in a 200 reply.
        raise error_from_response(
            response.status_code if response.status_code >= 400 else 500,
            {
                "error": body.get("error", "query_failed"),
                "message": body.get("message", f"query {self.query_id!r}: status {status!r}"),
                "details": body.get("details"),
            },
        )

    def feed(self, result: list[Solution | None] | None) -> None:
        """Take a ``next`` result into the buffer; ``None`` (or an empty chunk) ends it."""
        if not result:
            self.exhausted = True
            return
        for solution in result:
            if solution is None:
                self.exhausted = True
                break
            self.buffer.append(solution)

    def finish_call(self) -> Call[None] | None:
        """``DELETE /queries/{id}``, once; 404 is fine (the server already dropped it)."""
        if self.finished:
            return None
        self.finished = True
        self.buffer.clear()
        return Call("DELETE", self.path, parse_nothing, on_error=_ignore_not_found)


def _ignore_not_found(error: PrologException) -> None:
    if isinstance(error, NotFoundError):
        return None
    raise error


def mode_for(incremental: bool) -> QueryMode:
    """json_prolog's ``incremental`` flag as the API's ``mode``."""
    return "incremental" if incremental else "all"


# --- live subscriptions (the /events WebSocket) -----------------------------------

Trigger: TypeAlias = Literal["change", "true", "false", "toggle"]
"""When a subscription reports: every change of the solution set, or when the goal
starts (``true``) / stops (``false``) / starts or stops (``toggle``) having solutions."""

Event: TypeAlias = dict[str, Any]
"""One event as the server sends it: ``{"subscription", "added", "removed"}``,
``{"subscription", "holds"}``, ``{"subscription", "lost": True, "holds", "solutions"}``
(``"ended": True`` on the last one)."""

RECONNECT_DELAYS = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0)
"""Seconds between reconnection attempts (the last one repeats)."""


def _solution_key(solution: Solution) -> str:
    return jsonlib.dumps(solution, sort_keys=True, separators=(",", ":"))


class SubscriptionState:
    """Client-side state of one live subscription (shared by both subscription classes).

    The owner connects to :meth:`socket_url` with :attr:`ClientConfig.headers`, sends
    :meth:`subscribe_message`, and :meth:`feed`\\ s every message it receives, yielding
    the events ``feed`` returns; it stops after an event with ``"ended"``
    (:attr:`ended`). When the connection drops it connects again and resubscribes: the
    server's fresh reply is then reported as a ``lost`` event with the current
    solutions (changes while disconnected are not replayed one by one).
    :attr:`solutions` is always the state the events so far add up to.
    """

    def __init__(self, goal: str, on: Trigger, once: bool) -> None:
        if on not in ("change", "true", "false", "toggle"):
            raise ValueError(f"on must be change, true, false or toggle, not {on!r}")
        self.goal = goal
        self.on: Trigger = on
        self.once = once
        self.subscription_id: str | None = None
        self.subscribed = False
        self.ended = False
        self.reconnects = 0
        self._solutions: dict[str, Solution] = {}
        self._holds = False

    @property
    def solutions(self) -> list[Solution]:
        """The goal's solutions as the events so far report them (for ``on: change``)."""
        return list(self._solutions.values())

    @property
    def holds(self) -> bool:
        """Whether the goal has solutions, as the events so far report it."""
        return self._holds

    @staticmethod
    def socket_url(config: ClientConfig) -> str:
        base = config.base_url
        scheme, _, rest = base.partition("://")
        return {"http": "ws", "https": "wss"}.get(scheme, scheme) + "://" + rest + "/events"

    def subscribe_message(self) -> str:
        self.subscribed = False
        return jsonlib.dumps({"subscribe": {"query": self.goal, "on": self.on, "once": self.once}})

    def unsubscribe_message(self) -> str | None:
        """The message ending the subscription (None when there is nothing to end)."""
        if self.subscription_id is None or self.ended:
            return None
        self.ended = True
        return jsonlib.dumps({"unsubscribe": self.subscription_id})

    def feed(self, text: str | bytes) -> list[Event]:
        """The events one message from the server carries (raises the server's error
        for a refused subscription)."""
        try:
            message = jsonlib.loads(text)
        except ValueError as exc:
            raise UnexpectedResponseError(
                f"the /events socket sent no JSON: {text!r:.200}"
            ) from exc
        if not isinstance(message, dict):
            raise UnexpectedResponseError(f"the /events socket sent {message!r:.200}")
        if "subscribed" in message:
            return self._on_subscribed(message)
        if "error" in message and "subscription" not in message:
            raise error_from_response(400, message)
        if message.get("subscription") != self.subscription_id or "unsubscribed" in message:
            return []
        self._apply(message)
        if message.get("ended"):
            self.ended = True
        return [message]

    def _on_subscribed(self, message: dict[str, Any]) -> list[Event]:
        again = self.subscription_id is not None
        self.subscription_id = str(message["subscribed"])
        self.subscribed = True
        solutions = message.get("solutions", [])
        holds = bool(message.get("holds"))
        if not again:
            self._solutions = {_solution_key(s): s for s in solutions}
            self._holds = holds
            return []
        # after a reconnection: the state now, in the shape of a lost event
        event: Event = {
            "subscription": self.subscription_id,
            "lost": True,
            "holds": holds,
            "solutions": solutions,
        }
        self._apply(event)
        return [event]

    def _apply(self, event: Event) -> None:
        if "solutions" in event:
            self._solutions = {_solution_key(s): s for s in event["solutions"]}
        for solution in event.get("removed", ()):
            self._solutions.pop(_solution_key(solution), None)
        for solution in event.get("added", ()):
            self._solutions[_solution_key(solution)] = solution
        if "holds" in event:
            self._holds = bool(event["holds"])
        elif "added" in event or "removed" in event:
            self._holds = bool(self._solutions)

    def reconnect_delay(self, attempt: int) -> float:
        return RECONNECT_DELAYS[min(attempt, len(RECONNECT_DELAYS) - 1)]


ClientT = TypeVar("ClientT")
SocketT = TypeVar("SocketT")


class SubscriptionView(Generic[ClientT, SocketT]):
    """What both subscription classes hold and show: the client that made it, its
    :class:`SubscriptionState`, how it reconnects, its socket and the events received
    but not yet handed out. The classes differ only in their I/O (blocking or asyncio)."""

    def __init__(
        self,
        prolog: ClientT,
        state: SubscriptionState,
        reconnect: bool,
        reconnect_timeout: float,
    ) -> None:
        self._prolog = prolog
        self._state = state
        self._reconnect = reconnect
        self._reconnect_timeout = reconnect_timeout
        self._socket: SocketT | None = None
        self._pending: list[Event] = []

    @property
    def id(self) -> str | None:
        """The server's id of the subscription (a new one after a reconnection)."""
        return self._state.subscription_id

    @property
    def goal(self) -> str:
        return self._state.goal

    @property
    def solutions(self) -> list[Solution]:
        return self._state.solutions

    @property
    def holds(self) -> bool:
        return self._state.holds

    @property
    def ended(self) -> bool:
        return self._state.ended

    @property
    def reconnects(self) -> int:
        """How many times the connection was made again."""
        return self._state.reconnects
