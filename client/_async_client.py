"""The asynchronous twin: :class:`AsyncProlog` and its :class:`AsyncPrologQuery`.

Same operations, arguments and errors as :mod:`artprof._client`; the request and
reply logic is shared through :mod:`artprof._base`, only the sending differs.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator, Coroutine, Generator, Iterable, Mapping
from types import TracebackType
from typing import Any, TypeVar

import httpx
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus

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


class AsyncProlog:
    """The asyncio client; every method of :class:`~artprof.Prolog` as a coroutine::

        async with AsyncProlog("http://127.0.0.1:8000") as prolog:
            print(await prolog.once("member(X, [a, b])"))
            async with prolog.query("member(X, [1, 2, 3])") as q:
                async for solution in q.solutions():
                    print(solution["X"])

    ``query()`` can be awaited (``q = await prolog.query(goal)``) or used directly
    in ``async with``; either way the query is opened on the server at once.

    Arguments are those of :class:`~artprof.Prolog`, with ``httpx.AsyncClient`` and
    an async transport (e.g. ``httpx.ASGITransport(app)`` for an in-process server).
    """

    def __init__(
        self,
        base_url: str = DEFAULT_BASE_URL,
        *,
        timeout: float | None = DEFAULT_TIMEOUT,
        token: str | None = None,
        transport: httpx.AsyncBaseTransport | None = None,
        client: httpx.AsyncClient | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
    ) -> None:
        self._config = ClientConfig(base_url, token, chunk_size)
        self._timeout = timeout
        self._owns_client = client is None
        self._client = (
            client
            if client is not None
            else httpx.AsyncClient(timeout=timeout, transport=transport)
        )

    @property
    def base_url(self) -> str:
        """The server's root URL (without a trailing slash)."""
        return self._config.base_url

    # --- plumbing ----------------------------------------------------------------

    async def _run(self, call: Call[T]) -> T:
        try:
            response = await self._client.request(**self._config.request_args(call))
        except httpx.TransportError as exc:
            raise _base.map_transport_error(exc, self._config.base_url) from exc
        self._config.saw(response)
        return _base.handle_response(call, response)

    async def aclose(self) -> None:
        """Close the connection pool (unless the ``httpx.AsyncClient`` was passed in)."""
        if self._owns_client:
            await self._client.aclose()

    async def __aenter__(self) -> AsyncProlog:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.aclose()

    def __repr__(self) -> str:
        return f"AsyncProlog({self._config.base_url!r})"

    # --- queries -----------------------------------------------------------------

    async def subscribe(
        self,
        goal: str,
        *,
        on: Trigger = "change",
        once: bool = False,
        reconnect: bool = True,
        reconnect_timeout: float = 30.0,
    ) -> AsyncPrologSubscription:
        """:meth:`Prolog.subscribe <artprof.Prolog.subscribe>` for asyncio::

        async with await prolog.subscribe(goal) as apples:
            async for event in apples:
                ...
        """
        subscription = AsyncPrologSubscription(
            self, SubscriptionState(goal, on, once), reconnect, reconnect_timeout
        )
        await subscription._open()
        return subscription

    def query(
        self,
        goal: str,
        *,
        incremental: bool = True,
        query_id: str | None = None,
        chunk_size: int | None = None,
    ) -> _QueryOpener:
        """Open a server-side query: ``await`` it, or use it in ``async with``.

        See :meth:`artprof.Prolog.query` for the arguments.
        """
        return _QueryOpener(self._open(goal, incremental, query_id, chunk_size))

    async def _open(
        self, goal: str, incremental: bool, query_id: str | None, chunk_size: int | None
    ) -> AsyncPrologQuery:
        new_id = await self._run(_base.open_query(goal, query_id, _base.mode_for(incremental)))
        cursor = QueryCursor(new_id, goal, chunk_size or self._config.chunk_size)
        return AsyncPrologQuery(self, cursor)

    async def once(self, goal: str) -> Solution:
        """The first solution of ``goal``, or ``{}`` when it has none."""
        result = await self._run(_base.run_query(goal, 1))
        return dict(result["solutions"][0]) if result["solutions"] else {}

    async def all_solutions(self, goal: str, limit: int | None = None) -> list[Solution]:
        """All solutions of ``goal`` (at most ``limit``), in one request."""
        return list((await self._run(_base.run_query(goal, limit)))["solutions"])

    async def finish_all(self) -> None:
        """Finish every open query on the server (``DELETE /queries``)."""
        await self._run(_base.finish_all())

    # --- knowledge -----------------------------------------------------------------

    async def assert_triples(self, triples: Iterable[TripleLike]) -> Any:
        """Add triples (see :meth:`artprof.Prolog.assert_triples`)."""
        return await self._run(_base.triples("POST", triples))

    async def retract_triples(self, triples: Iterable[TripleLike]) -> Any:
        """Remove triples (see :meth:`artprof.Prolog.assert_triples`)."""
        return await self._run(_base.triples("DELETE", triples))

    async def load_rules(self, text: str, *, source: str | None = None) -> Any:
        """Add Prolog clauses; ``source`` names them in errors."""
        return await self._run(_base.load_rules(text, source))

    async def load_ontology(self, data: str | bytes, content_type: str = "text/turtle") -> Any:
        """Load an RDF document."""
        return await self._run(_base.load_ontology(data, content_type))

    async def prefixes(self) -> dict[str, str]:
        """The server's prefix table, ``{prefix: namespace IRI}``."""
        return await self._run(_base.prefixes())

    async def register_prefix(self, prefix: str, iri: str) -> Any:
        """Register ``prefix`` for the namespace ``iri``."""
        return await self._run(_base.register_prefix(prefix, iri))

    async def sparql(self, query: str, *, accept: str = "application/sparql-results+json") -> Any:
        """Run a SPARQL 1.1 query; JSON replies are decoded, others returned as text."""
        return await self._run(_base.sparql(query, accept))

    async def health(self) -> dict[str, Any]:
        """``GET /health``: ``{"status": "ok", ...}``."""
        return await self._run(_base.health())

    async def request(
        self,
        method: str,
        path: str,
        *,
        params: Mapping[str, str | int] | None = None,
        json: Any = None,
        content: str | bytes | None = None,
        headers: Mapping[str, str] | None = None,
    ) -> Any:
        """Call any route; see :meth:`artprof.Prolog.request`."""
        return await self._run(
            _base.raw(method, path, params=params, json=json, content=content, headers=headers)
        )

    # --- perception, plans, operators ---------------------------------------------

    async def post_detections(self, message: Mapping[str, Any]) -> dict[str, Any]:
        """Ingest one ``vision_msgs/Detection3DArray`` (a dict as JSON).

        Returns ``{"objects": [{"index", "object", "class", "status", "label",
        "unknown_label"}], "perceptions": n}``: ``objects[i]["object"]`` is the IRI of the
        individual detection ``index`` became (a new or a known object)."""
        return await self._run(_base.post_detections(message))

    async def register_perception_service(
        self, name: str, url: str, *, method: str = "GET"
    ) -> dict[str, Any]:
        """Register a synchronous perception service behind ``comp_object_detect/2``: the
        server calls ``url`` (``GET``, or ``POST {}``) for a Detection3DArray. Registering a
        name again replaces it."""
        return await self._run(_base.register_perception_service(name, url, method))

    async def create_plan(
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
        return await self._run(
            _base.create_plan(task, obj=object, location=location, maxlen=maxlen, retries=retries)
        )

    async def next_action(self, plan_id: str) -> dict[str, Any]:
        """The step to execute now: ``{"done": False, "step", "action": {"iri", "type",
        "objectActedOn", "toLocation", ...}, "operator": {"operator", "serviceName", ...},
        "reason", "depth", "attempt"}``, or ``{"done": True, "status", "reason"}`` at the
        end. The same step until its result is reported; :class:`NotFoundError` for an
        unknown plan."""
        return await self._run(_base.next_action(plan_id))

    async def report_result(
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
        return await self._run(
            _base.report_result(
                plan_id, step, status, detections=detections, facts=facts, reason=reason
            )
        )

    async def get_plan(self, plan_id: str) -> dict[str, Any]:
        """The plan with its status and history (every executed step with its outcome)."""
        return await self._run(_base.get_plan(plan_id))

    async def list_plans(self) -> list[dict[str, Any]]:
        """Summaries of every plan on the server."""
        return await self._run(_base.list_plans())

    async def delete_plan(self, plan_id: str) -> dict[str, Any]:
        """Forget a plan and remove its temporary knowledge (``{"id", "removed"}``)."""
        return await self._run(_base.delete_plan(plan_id))

    async def operators(self, action: str, obj: str) -> dict[str, Any]:
        """The operators of the action class ``action`` ranked for ``obj`` (a class or a
        detected individual), best first: ``{"action", "object", "operators": [{"operator",
        "objectActedOn", "similarity", "exact", "serviceName", ...}]}``."""
        return await self._run(_base.operators(action, obj))

    async def similarity(self, a: str, b: str) -> dict[str, Any]:
        """SIM(a, b) of Eq. 1 with each feature's values, deviation and score:
        ``{"a", "b", "similarity", "features": [{"feature", "a", "b", "deviation",
        "score"}], "sum", "k"}``."""
        return await self._run(_base.similarity(a, b))

    async def clear_graph(self, name: GraphName) -> dict[str, Any]:
        """Remove every triple of the graph ``"abox"`` (what was learnt at run time) or
        ``"tbox"``; returns ``{"added": 0, "removed": n}``."""
        return await self._run(_base.clear_graph(name))


class AsyncPrologQuery:
    """An open server-side query, as returned by :meth:`AsyncProlog.query`.

    Single-pass like :class:`~artprof.PrologQuery`. The query is finished when
    ``async for`` reads the last solution or the iteration raises, at the end of the
    ``async with`` block, or by :meth:`finish`. After a ``break`` the async generator
    is only closed when it is garbage-collected, so prefer ``async with`` (or call
    :meth:`finish`) to free the server-side query promptly.
    """

    def __init__(self, prolog: AsyncProlog, cursor: QueryCursor) -> None:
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

    def solutions(self) -> AsyncIterator[Solution]:
        """Iterate the solutions with ``async for``, ``chunk_size`` per round trip.

        Raises :class:`QueryFinishedError` at once when called a second time.
        """
        self._cursor.start()
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[Solution]:
        cursor = self._cursor
        try:
            while True:
                while cursor.buffer:
                    yield cursor.buffer.popleft()
                if cursor.exhausted:
                    break
                cursor.feed(await self._prolog._run(cursor.next_call()))
        except BaseException:  # an error, or GeneratorExit on aclose(): finish, keep it
            await self._finish_quietly()
            raise
        await self.finish()

    async def _finish_quietly(self) -> None:
        with contextlib.suppress(PrologException, RuntimeError):
            await self.finish()

    async def finish(self) -> None:
        """Finish the query on the server; later calls do nothing."""
        call = self._cursor.finish_call()
        if call is not None:
            await self._prolog._run(call)

    async def __aenter__(self) -> AsyncPrologQuery:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is None:
            await self.finish()
        else:
            await self._finish_quietly()

    def __repr__(self) -> str:
        state = "finished" if self.finished else "open"
        return f"<AsyncPrologQuery {self.id!r} {state}: {self.goal!r}>"


class _QueryOpener:
    """What :meth:`AsyncProlog.query` returns: awaitable, and an async context manager.

    ``await opener`` gives the :class:`AsyncPrologQuery`; ``async with opener as q``
    also finishes it at the end of the block.
    """

    def __init__(self, opening: Coroutine[Any, Any, AsyncPrologQuery]) -> None:
        self._opening = opening
        self._query: AsyncPrologQuery | None = None

    def __await__(self) -> Generator[Any, None, AsyncPrologQuery]:
        return self._opening.__await__()

    async def __aenter__(self) -> AsyncPrologQuery:
        self._query = await self._opening
        return self._query

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._query is not None:
            await self._query.__aexit__(exc_type, exc, tb)


class AsyncPrologSubscription(SubscriptionView["AsyncProlog", ClientConnection]):
    """The asyncio twin of :class:`~artprof.PrologSubscription` (same events, same
    reconnection); iterate it with ``async for``, end it with ``await close()`` or
    ``async with``."""

    async def _open(self) -> None:
        config = self._prolog._config
        url = SubscriptionState.socket_url(config)
        try:
            socket = await connect(
                url,
                additional_headers=config.headers,
                open_timeout=self._prolog._timeout,
                user_agent_header=None,
            )
        except InvalidStatus as exc:
            raise error_from_response(exc.response.status_code, None) from exc
        except TimeoutError as exc:
            raise RequestTimeout(f"no answer from {url} in time: {exc}") from exc
        except (OSError, InvalidHandshake) as exc:
            raise ConnectionFailed(f"cannot connect to {url}: {exc}") from exc
        self._socket = socket
        try:
            await socket.send(self._state.subscribe_message())
            while not self._state.subscribed:
                text = await asyncio.wait_for(socket.recv(), self._prolog._timeout)
                self._pending += self._state.feed(text)
        except BaseException:
            await socket.close()
            self._socket = None
            raise

    async def _reopen(self) -> None:
        deadline = time.monotonic() + self._reconnect_timeout
        attempt = 0
        while True:
            try:
                await self._open()
            except TransportError:
                if time.monotonic() > deadline:
                    raise
                await asyncio.sleep(self._state.reconnect_delay(attempt))
                attempt += 1
                continue
            self._state.reconnects += 1
            return

    async def next_event(self, timeout: float | None = None) -> Event | None:
        """The next event, waiting at most ``timeout`` seconds; None on timeout or once
        the subscription has ended."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._pending:
            if self._state.ended or self._socket is None:
                return None
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                text = await asyncio.wait_for(self._socket.recv(), left)
            except TimeoutError:
                return None
            except ConnectionClosed as exc:
                self._socket = None
                if not self._reconnect:
                    raise TransportError(f"the /events socket closed: {exc}") from exc
                await self._reopen()
                continue
            self._pending += self._state.feed(text)
        return self._pending.pop(0)

    def __aiter__(self) -> AsyncIterator[Event]:
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[Event]:
        while True:
            event = await self.next_event()
            if event is None:
                return
            yield event

    async def close(self) -> None:
        """Unsubscribe and close the socket; later calls do nothing."""
        socket, self._socket = self._socket, None
        if socket is None:
            return
        message = self._state.unsubscribe_message()
        with contextlib.suppress(ConnectionClosed, OSError):
            if message is not None:
                await socket.send(message)
        await socket.close()

    async def __aenter__(self) -> AsyncPrologSubscription:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.close()

    def __repr__(self) -> str:
        state = "ended" if self.ended else "live"
        return f"<AsyncPrologSubscription {self.id!r} {state}: {self._state.goal!r}>"
