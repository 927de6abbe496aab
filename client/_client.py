"""The synchronous client: :class:`Prolog` and its :class:`PrologQuery`."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterable, Iterator, Mapping
from types import TracebackType
from typing import Any, TypeVar

import httpx
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus
from websockets.sync.client import ClientConnection, connect

from . import _base
from ._base import (
    DEFAULT_BASE_URL,
    DEFAULT_CHUNK_SIZE,
    DEFAULT_TIMEOUT,
    Call,
    ClientConfig,
    Event,
    GraphName,
    PlanStatus,
    QueryCursor,
    Solution,
    SubscriptionState,
    SubscriptionView,
    Trigger,
    TripleLike,
)
from ._exceptions import (
    ConnectionFailed,
    PrologException,
    RequestTimeout,
    TransportError,
    error_from_response,
)

T = TypeVar("T")


class Prolog:
    """A client for an ARTProF server, shaped like rosprolog's Python client.

    One :class:`httpx.Client` is kept for the client's lifetime, so connections are
    reused (keep-alive). Use it as a context manager, or call :meth:`close`::

        with Prolog("http://127.0.0.1:8000") as prolog:
            print(prolog.once("member(X, [a, b])"))          # {'X': 'a'}
            with prolog.query("member(X, [1, 2, 3])") as q:
                for solution in q.solutions():
                    print(solution["X"])

    Args:
        base_url: the server's root URL.
        timeout: seconds to wait for the server (connect, read, write, pool); this is
            the client's patience, not the server's query time limit.
        token: bearer token, sent as ``Authorization: Bearer <token>``.
        transport: an httpx transport for the client's own ``httpx.Client`` (for
            example ``httpx.WSGITransport`` or a custom retrying transport).
        client: an ``httpx.Client`` to use instead of creating one; it is not closed
            by :meth:`close` (its owner closes it) and its own timeout applies.
        chunk_size: how many solutions an incremental query fetches per round trip.

    Errors are raised as the classes of :mod:`artprof._exceptions`.
    """

    def __init__(
        self,
        base_url: str = DEFAULT_BASE_URL,
        *,
        timeout: float | None = DEFAULT_TIMEOUT,
        token: str | None = None,
        transport: httpx.BaseTransport | None = None,
        client: httpx.Client | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
    ) -> None:
        self._config = ClientConfig(base_url, token, chunk_size)
        self._timeout = timeout
        self._owns_client = client is None
        self._client = (
            client if client is not None else httpx.Client(timeout=timeout, transport=transport)
        )

    @property
    def base_url(self) -> str:
        """The server's root URL (without a trailing slash)."""
        return self._config.base_url

    # --- plumbing ----------------------------------------------------------------

    def _run(self, call: Call[T]) -> T:
        try:
            response = self._client.request(**self._config.request_args(call))
        except httpx.TransportError as exc:
            raise _base.map_transport_error(exc, self._config.base_url) from exc
        self._config.saw(response)
        return _base.handle_response(call, response)

    def close(self) -> None:
        """Close the connection pool (unless the ``httpx.Client`` was passed in)."""
        if self._owns_client:
            self._client.close()

    def __enter__(self) -> Prolog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Prolog({self._config.base_url!r})"

    # --- live subscriptions ------------------------------------------------------

    def subscribe(
        self,
        goal: str,
        *,
        on: Trigger = "change",
        once: bool = False,
        reconnect: bool = True,
        reconnect_timeout: float = 30.0,
    ) -> PrologSubscription:
        """Subscribe to a goal over the ``/events`` WebSocket; iterate the result for its
        events (see :class:`PrologSubscription`). The goal is checked at once: a syntax
        error or an unknown predicate is raised here.

        Args:
            goal: Prolog goal text, e.g. ``"rdfs_individual_of(X, artprof:'Apple')"``.
            on: ``"change"`` (solutions added / removed), ``"true"``, ``"false"`` or
                ``"toggle"`` (``{"holds": bool}`` when the goal starts / stops holding).
            once: end after the first event.
            reconnect: when the connection drops (a server restart), connect again and
                resubscribe, reporting the fresh state as a ``lost`` event.
            reconnect_timeout: give up reconnecting after this many seconds
                (:class:`ConnectionFailed`).

        The WebSocket does not go through the httpx client (``transport`` / ``client``
        arguments); it uses the base URL, the token and the timeout.
        """
        subscription = PrologSubscription(
            self, SubscriptionState(goal, on, once), reconnect, reconnect_timeout
        )
        subscription._open()
        return subscription

    # --- queries -----------------------------------------------------------------

    def query(
        self,
        goal: str,
        *,
        incremental: bool = True,
        query_id: str | None = None,
        chunk_size: int | None = None,
    ) -> PrologQuery:
        """Open a server-side query and return it (nothing is solved client-side).

        Syntax errors are raised here; errors while solving are raised while
        iterating :meth:`PrologQuery.solutions`.

        Args:
            goal: Prolog goal text, e.g. ``"triple(S, rdf:type, artprof:Cup)"``.
            incremental: ``True`` (json_prolog's incremental mode) computes
                solutions as they are asked for; ``False`` computes all of them at
                once on the server.
            query_id: the id to open the query under (the server picks one when
                ``None``); :class:`QueryIdInUseError` if an open query has it.
            chunk_size: solutions per round trip, default the client's ``chunk_size``.
        """
        call = _base.open_query(goal, query_id, _base.mode_for(incremental))
        new_id = self._run(call)
        cursor = QueryCursor(new_id, goal, chunk_size or self._config.chunk_size)
        return PrologQuery(self, cursor)

    def once(self, goal: str) -> Solution:
        """The first solution of ``goal``, or ``{}`` when it has none.

        As in json_prolog, ``{}`` is also the solution of a goal that succeeds without
        binding variables: use :meth:`all_solutions` to tell the two apart.
        """
        result = self._run(_base.run_query(goal, 1))
        return dict(result["solutions"][0]) if result["solutions"] else {}

    def all_solutions(self, goal: str, limit: int | None = None) -> list[Solution]:
        """All solutions of ``goal`` (at most ``limit``), in one request.

        The server caps one reply at its ``max_solutions_per_request``; to read more
        than that, iterate :meth:`query`'s solutions instead.
        """
        return list(self._run(_base.run_query(goal, limit))["solutions"])

    def finish_all(self) -> None:
        """Finish every open query on the server (``DELETE /queries``)."""
        self._run(_base.finish_all())

    # --- knowledge -----------------------------------------------------------------

    def assert_triples(self, triples: Iterable[TripleLike]) -> Any:
        """Add triples: ``(subject, predicate, object)`` tuples or mappings.

        The object is an IRI (or ``prefix:local``) string, a Python ``bool``, ``int``
        or ``float`` (sent as an ``xsd:`` typed literal), or a literal mapping
        ``{"value": ..., "datatype": iri}`` / ``{"value": ..., "lang": "en"}``.
        Returns the server's reply.
        """
        return self._run(_base.triples("POST", triples))

    def retract_triples(self, triples: Iterable[TripleLike]) -> Any:
        """Remove triples (same forms as :meth:`assert_triples`)."""
        return self._run(_base.triples("DELETE", triples))

    def load_rules(self, text: str, *, source: str | None = None) -> Any:
        """Add Prolog clauses; ``source`` names them (e.g. the file) in errors."""
        return self._run(_base.load_rules(text, source))

    def load_ontology(self, data: str | bytes, content_type: str = "text/turtle") -> Any:
        """Load an RDF document (``text/turtle``, ``application/rdf+xml``,
        ``application/n-triples``)."""
        return self._run(_base.load_ontology(data, content_type))

    def prefixes(self) -> dict[str, str]:
        """The server's prefix table, ``{prefix: namespace IRI}``."""
        return self._run(_base.prefixes())

    def register_prefix(self, prefix: str, iri: str) -> Any:
        """Register ``prefix`` for the namespace ``iri`` (``rdf_register_prefix/2``)."""
        return self._run(_base.register_prefix(prefix, iri))

    def sparql(self, query: str, *, accept: str = "application/sparql-results+json") -> Any:
        """Run a SPARQL 1.1 query; JSON replies are decoded, others returned as text."""
        return self._run(_base.sparql(query, accept))

    def health(self) -> dict[str, Any]:
        """``GET /health``: ``{"status": "ok", ...}``."""
        return self._run(_base.health())

    def request(
        self,
        method: str,
        path: str,
        *,
        params: Mapping[str, str | int] | None = None,
        json: Any = None,
        content: str | bytes | None = None,
        headers: Mapping[str, str] | None = None,
    ) -> Any:
        """Call any route; returns the decoded JSON (text if not JSON, ``None`` if
        empty). Error replies raise the mapped exception, as everywhere else."""
        return self._run(
            _base.raw(method, path, params=params, json=json, content=content, headers=headers)
        )

    # --- perception, plans, operators ---------------------------------------------

    def post_detections(self, message: Mapping[str, Any]) -> dict[str, Any]:
        """Ingest one ``vision_msgs/Detection3DArray`` (a dict as JSON).

        Returns ``{"objects": [{"index", "object", "class", "status", "label",
        "unknown_label"}], "perceptions": n}``: ``objects[i]["object"]`` is the IRI of the
        individual detection ``index`` became (a new or a known object)."""
        return self._run(_base.post_detections(message))

    def register_perception_service(
        self, name: str, url: str, *, method: str = "GET"
    ) -> dict[str, Any]:
        """Register a synchronous perception service behind ``comp_object_detect/2``: the
        server calls ``url`` (``GET``, or ``POST {}``) for a Detection3DArray. Registering a
        name again replaces it."""
        return self._run(_base.register_perception_service(name, url, method))

    def create_plan(
        self,
        task: str,
        *,
        object: str | None = None,
        location: str | None = None,
        maxlen: int | None = None,
        retries: int | None = None,
    ) -> dict[str, Any]:
        """Instantiate the task class ``task`` (IRI or ``prefix:local``) as a plan.

        ``object`` / ``location`` override the task's objectActedOn / toLocation;
        ``maxlen`` is Algorithm 1's MAXLEN and ``retries`` the retries of a failed,
        still executable action (server defaults when ``None``). Returns ``{"id",
        "task", "task_instance", "maxlen", "retries", "actions"}``; :class:`NotFoundError`
        for an unknown task class."""
        return self._run(
            _base.create_plan(task, obj=object, location=location, maxlen=maxlen, retries=retries)
        )

    def next_action(self, plan_id: str) -> dict[str, Any]:
        """The step to execute now: ``{"done": False, "step", "action": {"iri", "type",
        "objectActedOn", "toLocation", ...}, "operator": {"operator", "serviceName", ...},
        "reason", "depth", "attempt"}``, or ``{"done": True, "status", "reason"}`` at the
        end. The same step until its result is reported; :class:`NotFoundError` for an
        unknown plan."""
        return self._run(_base.next_action(plan_id))

    def report_result(
        self,
        plan_id: str,
        step: int,
        status: PlanStatus,
        *,
        detections: Mapping[str, Any] | None = None,
        facts: Iterable[TripleLike] | None = None,
        reason: str | None = None,
    ) -> dict[str, Any]:
        """Report step ``step``'s outcome (``"succeeded"`` / ``"failed"``), why
        (``reason``, kept in the plan's history), what the robot sees now (a
        Detection3DArray) and what it knows of itself (triples as in
        :meth:`assert_triples`; each reported subject-predicate pair replaces its old
        values). Returns the next step, as :meth:`next_action`; :class:`ConflictError`
        when ``step`` is not the current step."""
        return self._run(
            _base.report_result(
                plan_id, step, status, detections=detections, facts=facts, reason=reason
            )
        )

    def get_plan(self, plan_id: str) -> dict[str, Any]:
        """The plan with its status and history (every executed step with its outcome)."""
        return self._run(_base.get_plan(plan_id))

    def list_plans(self) -> list[dict[str, Any]]:
        """Summaries of every plan on the server."""
        return self._run(_base.list_plans())

    def delete_plan(self, plan_id: str) -> dict[str, Any]:
        """Forget a plan and remove its temporary knowledge (``{"id", "removed"}``)."""
        return self._run(_base.delete_plan(plan_id))

    def operators(self, action: str, obj: str) -> dict[str, Any]:
        """The operators of the action class ``action`` ranked for ``obj`` (a class or a
        detected individual), best first: ``{"action", "object", "operators": [{"operator",
        "objectActedOn", "similarity", "exact", "serviceName", ...}]}``."""
        return self._run(_base.operators(action, obj))

    def similarity(self, a: str, b: str) -> dict[str, Any]:
        """SIM(a, b) of Eq. 1 with each feature's values, deviation and score:
        ``{"a", "b", "similarity", "features": [{"feature", "a", "b", "deviation",
        "score"}], "sum", "k"}``."""
        return self._run(_base.similarity(a, b))

    def clear_graph(self, name: GraphName) -> dict[str, Any]:
        """Remove every triple of the graph ``"abox"`` (what was learnt at run time) or
        ``"tbox"``; returns ``{"added": 0, "removed": n}``."""
        return self._run(_base.clear_graph(name))


class PrologQuery:
    """An open server-side query, as returned by :meth:`Prolog.query`.

    A query is **single-pass**: :meth:`solutions` can be called once. The query is
    finished on the server when that iterator ends (all solutions read, an error,
    ``break`` or the iterator being dropped: it is a generator, closed then), when
    the ``with`` block ends, or by :meth:`finish`; calling :meth:`solutions` again
    raises :class:`QueryFinishedError`. To take solutions one at a time, keep the
    iterator: ``it = q.solutions(); first = next(it); second = next(it)``.
    """

    def __init__(self, prolog: Prolog, cursor: QueryCursor) -> None:
        self._prolog = prolog
        self._cursor = cursor

    @property
    def id(self) -> str:
        """The server's id of the query."""
        return self._cursor.query_id

    @property
    def goal(self) -> str:
        """The goal text."""
        return self._cursor.goal

    @property
    def finished(self) -> bool:
        """Whether :meth:`finish` has run."""
        return self._cursor.finished

    def solutions(self) -> Iterator[Solution]:
        """Iterate the solutions, fetching ``chunk_size`` of them per round trip.

        Raises :class:`QueryFinishedError` at once when called a second time.
        """
        self._cursor.start()
        return self._iterate()

    def _iterate(self) -> Iterator[Solution]:
        cursor = self._cursor
        try:
            while True:
                while cursor.buffer:
                    yield cursor.buffer.popleft()
                if cursor.exhausted:
                    break
                cursor.feed(self._prolog._run(cursor.next_call()))
        except BaseException:  # an error, or GeneratorExit on break: finish, keep it
            self._finish_quietly()
            raise
        self.finish()

    def _finish_quietly(self) -> None:
        with contextlib.suppress(PrologException, RuntimeError):
            self.finish()

    def finish(self) -> None:
        """Finish the query on the server; later calls do nothing."""
        call = self._cursor.finish_call()
        if call is not None:
            self._prolog._run(call)

    def __enter__(self) -> PrologQuery:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is None:
            self.finish()
        else:
            self._finish_quietly()

    def __repr__(self) -> str:
        state = "finished" if self.finished else "open"
        return f"<PrologQuery {self.id!r} {state}: {self.goal!r}>"


class PrologSubscription(SubscriptionView["Prolog", ClientConnection]):
    """A live subscription (from :meth:`Prolog.subscribe`): iterate it for events::

        with prolog.subscribe("rdfs_individual_of(X, artprof:'Apple')") as apples:
            print(apples.solutions)          # the state when it was made
            for event in apples:             # blocks until the next event
                print(event["added"], event["removed"])

    The iteration ends after the last event of a ``once`` subscription (or one ending
    it with an error); :meth:`close` (or leaving the ``with`` block) unsubscribes.
    :attr:`solutions` and :attr:`holds` follow the events. After a dropped connection
    the subscription reconnects and resubscribes by itself, and reports the state then
    as ``{"subscription", "lost": True, "holds", "solutions"}``: changes made while it
    was disconnected are summed up, not replayed.
    """

    def _open(self) -> None:
        config = self._prolog._config
        url = SubscriptionState.socket_url(config)
        try:
            # entered as a context manager (websockets wants that); closed by close()
            socket = connect(
                url,
                additional_headers=config.headers,
                open_timeout=self._prolog._timeout,
                user_agent_header=None,
            ).__enter__()
        except InvalidStatus as exc:
            raise error_from_response(exc.response.status_code, None) from exc
        except TimeoutError as exc:
            raise RequestTimeout(f"no answer from {url} in time: {exc}") from exc
        except (OSError, InvalidHandshake) as exc:
            raise ConnectionFailed(f"cannot connect to {url}: {exc}") from exc
        self._socket = socket
        try:
            socket.send(self._state.subscribe_message())
            while not self._state.subscribed:
                self._pending += self._state.feed(socket.recv(timeout=self._prolog._timeout))
        except BaseException:
            socket.close()
            self._socket = None
            raise

    def _reopen(self) -> None:
        deadline = time.monotonic() + self._reconnect_timeout
        attempt = 0
        while True:
            try:
                self._open()
            except TransportError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(self._state.reconnect_delay(attempt))
                attempt += 1
                continue
            self._state.reconnects += 1
            return

    def next_event(self, timeout: float | None = None) -> Event | None:
        """The next event, waiting at most ``timeout`` seconds (None: as long as it
        takes); None on timeout or once the subscription has ended."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._pending:
            if self._state.ended or self._socket is None:
                return None
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                text = self._socket.recv(timeout=left)
            except TimeoutError:
                return None
            except ConnectionClosed as exc:
                self._socket = None
                if not self._reconnect:
                    raise TransportError(f"the /events socket closed: {exc}") from exc
                self._reopen()
                continue
            self._pending += self._state.feed(text)
        return self._pending.pop(0)

    def __iter__(self) -> Iterator[Event]:
        while True:
            event = self.next_event()
            if event is None:
                return
            yield event

    def close(self) -> None:
        """Unsubscribe and close the socket; later calls do nothing."""
        socket, self._socket = self._socket, None
        if socket is None:
            return
        message = self._state.unsubscribe_message()
        with contextlib.suppress(ConnectionClosed, OSError):
            if message is not None:
                socket.send(message)
        socket.close()

    def __enter__(self) -> PrologSubscription:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "ended" if self.ended else "live"
        return f"<PrologSubscription {self.id!r} {state}: {self._state.goal!r}>"
