"""SPARQL 1.1 query and update over the knowledge base, safe to call from many threads.

* **Parsing** goes through one lock: rdflib's pyparsing grammar keeps state in the
  grammar objects and breaks when two threads parse at once.
* **Prepared queries are cached by text** (and the prefixes they were parsed with).
  rdflib's evaluator writes into the parsed expression objects while it evaluates
  (``Expr.ctx``), so one parsed query must not be evaluated by two threads at once: the
  cache keeps a few idle parsed copies per text and lends each to one evaluation at a
  time; a repeated query is not parsed again unless all its copies are busy.
* **Evaluation** is bounded by :mod:`artprof_server.sparql.limits` (a deadline checked at
  every lookup and every operator row, rows capped) and never reaches outside: ``FROM``
  / ``FROM NAMED`` / ``USING`` select among the knowledge base's own graphs,
  ``SERVICE`` and ``LOAD`` run only for endpoints and sources in their allow-lists (and
  then with timeouts within the time limit), and ``REGEX`` runs on RE2.
* **Update** requests are evaluated under the knowledge base's write lock against
  :class:`~artprof_server.sparql.dataset.PendingChanges` and applied as one batch: all
  of a request's operations or none of them.
"""

from __future__ import annotations

import collections
import re
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import httpx
from rdflib import BNode, Graph, URIRef, Variable
from rdflib.graph import DATASET_DEFAULT_GRAPH_ID
from rdflib.plugins.sparql import evaluate as rdflib_evaluate
from rdflib.plugins.sparql import parser as sparql_parser
from rdflib.plugins.sparql import update as rdflib_update
from rdflib.plugins.sparql.algebra import translateQuery, translateUpdate
from rdflib.plugins.sparql.evaluate import (
    _buildQueryStringForServiceCall,
    _yieldBindingsFromServiceCallResult,
    evalBGP,
    evalPart,
)
from rdflib.plugins.sparql.processor import SPARQLResult
from rdflib.plugins.sparql.sparql import Prologue, Query, QueryContext, Update
from rdflib.query import Result

from artprof_server.errors import (
    ArtprofError,
    Conflict,
    InvalidInput,
    NotFound,
    QuerySyntaxError,
    ResourceLimitExceeded,
)
from artprof_server.kb import ChangeSummary
from artprof_server.kb.store import GraphName, graph_iri, graph_name
from artprof_server.sparql import limits
from artprof_server.sparql.dataset import WRITE_DEFAULT, DatasetView, PendingChanges, dataset_of
from artprof_server.sparql.functions import use_re2

if TYPE_CHECKING:
    from artprof_server.kb import KnowledgeBase

# rdflib's pyparsing grammar is not thread-safe: every parse (queries, updates and the
# query text of a SERVICE call) holds this lock.
PARSE_LOCK = threading.Lock()


def _syntax_error(exc: Exception, what: str) -> InvalidInput:
    line = getattr(exc, "lineno", None)
    if line is not None:
        return QuerySyntaxError(
            f"SPARQL {what}: {getattr(exc, 'msg', exc)}",
            line=line,
            column=getattr(exc, "col", None),
        )
    return InvalidInput(f"SPARQL {what} is not valid: {exc}")


@dataclass
class _Prepared:
    kind: str  # "query" or "update"
    parsed: Any  # rdflib Query or Update


class PreparedCache:
    """Parsed queries and updates by (kind, text, prefixes), each copy lent to one
    evaluation at a time (see the module docstring)."""

    def __init__(self, texts: int = 256, copies: int = 4) -> None:
        self.texts = texts
        self.copies = copies
        self._idle: collections.OrderedDict[tuple[Any, ...], list[_Prepared]] = (
            collections.OrderedDict()
        )
        self._lock = threading.Lock()
        self.parses = 0  # how many times a text was actually parsed (for tests, metrics)

    @contextmanager
    def borrow(self, kind: str, text: str, prefixes: tuple[tuple[str, str], ...]) -> Iterator[Any]:
        key = (kind, text, prefixes)
        with self._lock:
            idle = self._idle.get(key)
            prepared = idle.pop() if idle else None
            if idle is not None:
                self._idle.move_to_end(key)
        if prepared is None:
            prepared = _Prepared(kind, self._parse(kind, text, dict(prefixes)))
        try:
            yield prepared.parsed
        finally:
            with self._lock:
                idle = self._idle.setdefault(key, [])
                self._idle.move_to_end(key)
                if len(idle) < self.copies:
                    idle.append(prepared)
                while len(self._idle) > self.texts:
                    self._idle.popitem(last=False)

    def _parse(self, kind: str, text: str, prefixes: dict[str, str]) -> Any:
        with PARSE_LOCK:
            self.parses += 1
            parsed: Query | Update | list[Any]
            try:
                if kind == "query":
                    parsed = translateQuery(sparql_parser.parseQuery(text), initNs=prefixes)
                else:
                    parsed = translateUpdate(sparql_parser.parseUpdate(text), initNs=prefixes)
            except ArtprofError:
                raise
            except Exception as exc:  # pyparsing and rdflib's translators raise many types
                raise _syntax_error(exc, kind) from None
        if isinstance(parsed, list):  # an update of no operations (empty, or prefixes only)
            parsed = Update(Prologue(), parsed)
        use_re2(parsed.algebra)
        return parsed


def _allowed(url: str, allowed: Sequence[str]) -> bool:
    """Whether a URL is one of the allow-listed ones (an entry ending in ``/`` allows
    everything under it)."""
    return any(url == entry or (entry.endswith("/") and url.startswith(entry)) for entry in allowed)


class SparqlEngine:
    """SPARQL over one knowledge base (see the module docstring)."""

    def __init__(
        self,
        kb: KnowledgeBase,
        *,
        time_limit: float | None = 5.0,
        max_rows: int | None = 10000,
        service_endpoints: Sequence[str] = (),
        load_sources: Sequence[str] = (),
        max_load_bytes: int = 16 << 20,
    ) -> None:
        self.kb = kb
        self.time_limit = time_limit
        self.max_rows = max_rows
        self.service_endpoints = list(service_endpoints)
        self.load_sources = list(load_sources)
        self.max_load_bytes = max_load_bytes
        self.cache = PreparedCache()

    def _prefixes(self) -> tuple[tuple[str, str], ...]:
        return tuple(self.kb.prefixes.items())

    def _graph_names(self, iris: Sequence[str] | None) -> list[GraphName] | None:
        return None if iris is None else [graph_name(iri) for iri in iris]

    # ------------------------------------------------------------------ query

    def query(
        self,
        text: str,
        *,
        default_graph_uris: Sequence[str] | None = None,
        named_graph_uris: Sequence[str] | None = None,
    ) -> Result:
        """Evaluate a query and materialise its result within the limits.

        The dataset is the protocol's ``default-graph-uri`` / ``named-graph-uri`` when
        given, else the query's ``FROM`` / ``FROM NAMED``, else every graph (the default
        graph being their union). Naming only default graphs leaves no named graphs,
        and the other way round, as SPARQL 1.1 specifies.
        """
        # The time limit covers parsing too (a new text's parse is most of a small
        # query's time, and cannot be interrupted: the text's size bounds it).
        with (
            limits.bounded(self.time_limit, self._service),
            self.cache.borrow("query", text, self._prefixes()) as parsed,
        ):
            algebra = parsed.algebra
            default, named = default_graph_uris, named_graph_uris
            if default is None and named is None and algebra.datasetClause:
                default = [str(d.default) for d in algebra.datasetClause if d.default]
                named = [str(d.named) for d in algebra.datasetClause if d.named]
            if default is not None or named is not None:
                default, named = default or [], named or []
            view = DatasetView(
                self.kb,
                default_graphs=self._graph_names(default),
                named_graphs=self._graph_names(named),
            )
            ctx = self._context(view)
            ctx.prologue = parsed.prologue
            return self._materialise(evalPart(ctx, algebra))

    def _context(self, view: DatasetView) -> QueryContext:
        dataset = dataset_of(view)
        ctx = QueryContext(dataset, initBindings={})
        ctx.graph = Graph(store=view, identifier=DATASET_DEFAULT_GRAPH_ID)
        return ctx

    def _materialise(self, res: dict[str, Any]) -> Result:
        result = SPARQLResult(res)
        if result.type == "SELECT":
            rows: list[Any] = []
            for row in res["bindings"]:
                if self.max_rows is not None and len(rows) >= self.max_rows:
                    raise ResourceLimitExceeded(
                        f"SPARQL query stopped after {self.max_rows} rows; add a LIMIT",
                        limit=self.max_rows,
                    )
                rows.append(row)
            result.bindings = rows
        elif result.type in ("CONSTRUCT", "DESCRIBE"):
            graph = Graph()
            for prefix, namespace in self.kb.prefixes.items():
                graph.bind(prefix, namespace)
            for n, triple in enumerate(res["graph"] or (), 1):
                if self.max_rows is not None and n > self.max_rows:
                    raise ResourceLimitExceeded(
                        f"SPARQL query stopped after {self.max_rows} triples; add a LIMIT",
                        limit=self.max_rows,
                    )
                graph.add(triple)
            result.graph = graph
        return result

    # ---------------------------------------------------------------- SERVICE

    def _service(self, ctx: QueryContext, part: Any) -> Iterator[Any]:
        match = re.match(
            r"^service\s+(silent\s+)?<(.*?)>\s*\{(.*)\}\s*$",
            str(part.get("service_string", "")),
            re.DOTALL | re.IGNORECASE,
        )
        if match is None:
            raise InvalidInput("SERVICE needs an endpoint IRI (a variable is not allowed)")
        endpoint = match.group(2)
        if not _allowed(endpoint, self.service_endpoints):
            raise InvalidInput(
                f"SERVICE <{endpoint}> is not an allowed endpoint "
                "(ARTPROF_SPARQL_SERVICE_ENDPOINTS lists those the server may call)",
                endpoint=endpoint,
            )
        with PARSE_LOCK:
            service_query = _buildQueryStringForServiceCall(ctx, match.group(3))
        timeout = limits.remaining() or self.time_limit or 5.0
        try:
            response = httpx.post(
                endpoint,
                data={"query": service_query},
                headers={"accept": "application/sparql-results+json"},
                timeout=httpx.Timeout(timeout),
                follow_redirects=False,
            )
            response.raise_for_status()
            answer = response.json()
            variables = answer["head"]["vars"]
            bindings = answer["results"]["bindings"]
        except (httpx.HTTPError, ValueError, KeyError, TypeError) as exc:
            if match.group(1):  # SERVICE SILENT: a failing endpoint gives one empty row
                yield ctx.solution()
                return
            raise InvalidInput(
                f"SERVICE <{endpoint}> did not answer with SPARQL JSON results "
                f"({type(exc).__name__})",
                endpoint=endpoint,
            ) from None
        for binding in bindings:
            yield from _yieldBindingsFromServiceCallResult(ctx, binding, variables)

    # ----------------------------------------------------------------- update

    def update_operations(self, text: str) -> frozenset[str]:
        """The kinds of operation an update request holds (``insertdata``, ``drop``,
        ``modify`` ...), from its parse (cached): what a caller may check before it runs."""
        with self.cache.borrow("update", text, self._prefixes()) as parsed:
            return frozenset(operation.name.lower() for operation in parsed.algebra)

    def update(
        self,
        text: str,
        *,
        using_graph_uris: Sequence[str] | None = None,
        using_named_graph_uris: Sequence[str] | None = None,
    ) -> ChangeSummary:
        """Run an update request as one atomic batch and return what it changed.

        In an update the default graph that operations write to (and that ``DEFAULT``
        names in ``CLEAR``/``DROP``/``ADD``/``MOVE``/``COPY``) is ``abox``; a ``WHERE``
        clause reads the union of all graphs, unless ``USING`` / ``WITH`` / the
        protocol's ``using-graph-uri`` / ``using-named-graph-uri`` say otherwise.
        """
        protocol_dataset = using_graph_uris is not None or using_named_graph_uris is not None
        with self.cache.borrow("update", text, self._prefixes()) as parsed, self.kb.lock:
            pending = PendingChanges(self.kb)
            with limits.bounded(self.time_limit, self._service):
                for operation in parsed.algebra:
                    if protocol_dataset and (operation.using or operation.withClause):
                        raise InvalidInput(
                            "an update with USING, USING NAMED or WITH cannot also take "
                            "using-graph-uri / using-named-graph-uri"
                        )
                    self._operation(
                        operation,
                        parsed.prologue if operation.prologue is None else operation.prologue,
                        pending,
                        using_graph_uris,
                        using_named_graph_uris,
                    )
            return self.kb.apply(pending.to_batch())

    def _operation(
        self,
        u: Any,
        prologue: Any,
        pending: PendingChanges,
        using_default: Sequence[str] | None,
        using_named: Sequence[str] | None,
    ) -> None:
        view = DatasetView(self.kb, default_graphs=[WRITE_DEFAULT], pending=pending)
        ctx = self._context(view)
        ctx.prologue = prologue
        handler = _OPERATIONS.get(u.name)
        if handler is None:
            raise InvalidInput(f"unsupported update operation {u.name}")
        try:
            handler(self, ctx, u, pending, using_default, using_named)
        except ArtprofError as exc:
            # SILENT hides a missing or existing graph and a refused LOAD (nothing was
            # fetched either way); a refused SERVICE stays an error.
            if u.silent and (isinstance(exc, NotFound | Conflict) or u.name == "Load"):
                return
            raise
        except Exception as exc:  # rdflib's evaluator raises plain exceptions
            if u.silent:
                return
            raise InvalidInput(f"SPARQL update failed in {u.name}: {exc}") from None

    def _where_context(
        self,
        u: Any,
        pending: PendingChanges,
        prologue: Any,
        using_default: Sequence[str] | None,
        using_named: Sequence[str] | None,
    ) -> QueryContext:
        """The dataset a WHERE clause reads (see :meth:`update`)."""
        default: list[str] | None = None
        named: list[str] | None = None
        if u.using:  # USING / USING NAMED replace the dataset (and WITH's default graph)
            default = [str(d.default) for d in u.using if d.default]
            named = [str(d.named) for d in u.using if d.named]
        elif using_default is not None or using_named is not None:
            default, named = list(using_default or []), list(using_named or [])
        elif u.withClause:  # WITH sets the default graph only
            default = [str(u.withClause)]
        view = DatasetView(
            self.kb,
            default_graphs=self._graph_names(default),
            named_graphs=self._graph_names(named),
            pending=pending,
        )
        ctx = self._context(view)
        ctx.prologue = prologue
        return ctx

    def _load(self, ctx: QueryContext, u: Any, pending: PendingChanges, *_: Any) -> None:
        source = str(u.iri)
        if not _allowed(source, self.load_sources):
            raise InvalidInput(
                f"LOAD <{source}> is not allowed (ARTPROF_SPARQL_LOAD_SOURCES lists the "
                "sources the server may fetch)",
                source=source,
            )
        timeout = limits.remaining() or self.time_limit or 5.0
        try:
            with httpx.stream(
                "GET",
                source,
                timeout=httpx.Timeout(timeout),
                follow_redirects=False,
                headers={"accept": "text/turtle, application/n-triples, application/rdf+xml"},
            ) as response:
                response.raise_for_status()
                media = response.headers.get("content-type", "").split(";")[0].strip()
                body = bytearray()
                for chunk in response.iter_bytes():
                    body += chunk
                    if len(body) > self.max_load_bytes:
                        raise ValueError("document too large")
        except (httpx.HTTPError, ValueError) as exc:
            raise InvalidInput(
                f"LOAD <{source}> failed ({type(exc).__name__})", source=source
            ) from None
        rdf_format = {
            "application/n-triples": "nt",
            "application/rdf+xml": "xml",
            "application/ld+json": "json-ld",
        }.get(media, "turtle")
        document = self.kb.parse(bytes(body), rdf_format, source=source)
        target = graph_name(str(u.graphiri)) if u.graphiri else WRITE_DEFAULT
        fresh: dict[BNode, BNode] = collections.defaultdict(BNode)
        for triple in document:
            pending.add(target, _fresh_bnodes(triple, fresh))

    def _create(self, ctx: QueryContext, u: Any, pending: PendingChanges, *_: Any) -> None:
        name = graph_name(str(u.graphiri))
        if pending.exists(name):
            raise Conflict(f"the graph <{u.graphiri}> exists already", graph=str(u.graphiri))
        pending.create(name)

    def _require_graph(self, pending: PendingChanges, target: Any) -> None:
        if target in ("DEFAULT", "NAMED", "ALL"):
            return
        if not pending.exists(graph_name(str(target))):
            raise NotFound(f"no graph named <{target}>", graph=str(target))

    def _clear(self, ctx: QueryContext, u: Any, pending: PendingChanges, *_: Any) -> None:
        self._require_graph(pending, u.graphiri)
        for name in _targets(u.graphiri, pending):
            for triple in pending.match(name, (None, None, None)):
                pending.remove(name, triple)

    def _drop(self, ctx: QueryContext, u: Any, pending: PendingChanges, *_: Any) -> None:
        self._require_graph(pending, u.graphiri)
        for name in _targets(u.graphiri, pending):
            pending.drop(name)

    def _transfer(self, ctx: QueryContext, u: Any, pending: PendingChanges, *_: Any) -> None:
        """ADD, COPY and MOVE."""
        source, target = u.graph
        self._require_graph(pending, source)
        src = WRITE_DEFAULT if source == "DEFAULT" else graph_name(str(source))
        dst = WRITE_DEFAULT if target == "DEFAULT" else graph_name(str(target))
        if src == dst:
            return
        triples = pending.match(src, (None, None, None))
        if u.name in ("Copy", "Move"):
            pending.drop(dst)
            pending.create(dst)
        pending.create(dst)
        for triple in triples:
            pending.add(dst, triple)
        if u.name == "Move":
            pending.drop(src)

    def _insert_data(self, ctx: QueryContext, u: Any, pending: PendingChanges, *_: Any) -> None:
        fresh: dict[BNode, BNode] = collections.defaultdict(BNode)
        for name, triple in _data(u):
            pending.add(name, _fresh_bnodes(triple, fresh))

    def _delete_data(self, ctx: QueryContext, u: Any, pending: PendingChanges, *_: Any) -> None:
        for name, triple in _data(u):
            pending.remove(name, triple)

    def _delete_where(
        self,
        ctx: QueryContext,
        u: Any,
        pending: PendingChanges,
        using_default: Sequence[str] | None,
        using_named: Sequence[str] | None,
    ) -> None:
        where = self._where_context(u, pending, ctx.prologue, using_default, using_named)
        solutions: Any = evalBGP(where, list(u.triples or ()))
        for graph, triples in (u.quads or {}).items():
            if isinstance(graph, Variable):
                found = []
                for named in where.dataset.contexts():
                    inner = where.pushGraph(named)
                    inner = inner.push()
                    inner[graph] = named.identifier
                    found += list(evalBGP(inner, list(triples)))
            else:
                found = list(
                    evalBGP(where.pushGraph(where.dataset.get_context(graph)), list(triples))
                )
            # rdflib's own join of solutions (private: no public name)
            solutions = rdflib_evaluate._join(solutions, found)  # type: ignore[attr-defined]
        deletions = [d for solution in solutions for d in _filled(u, solution, WRITE_DEFAULT)]
        for name, triple in deletions:
            pending.remove(name, triple)

    def _modify(
        self,
        ctx: QueryContext,
        u: Any,
        pending: PendingChanges,
        using_default: Sequence[str] | None,
        using_named: Sequence[str] | None,
    ) -> None:
        where = self._where_context(u, pending, ctx.prologue, using_default, using_named)
        solutions = list(evalPart(where, u.where))
        target = graph_name(str(u.withClause)) if u.withClause else WRITE_DEFAULT
        deletions: list[tuple[GraphName, Any]] = []
        insertions: list[tuple[GraphName, Any]] = []
        for solution in solutions:
            limits.check()
            if u.delete:
                deletions += _filled(u.delete, solution, target)
            if u.insert:
                insertions += _filled(u.insert, solution, target)
        # SPARQL 1.1 Update: every deletion of the operation before any insertion.
        for name, triple in deletions:
            pending.remove(name, triple)
        for name, triple in insertions:
            pending.add(name, triple)


def _targets(target: Any, pending: PendingChanges) -> list[GraphName]:
    """The graphs CLEAR / DROP act on: DEFAULT is abox (the update's default graph),
    NAMED every other graph, ALL every graph."""
    if target == "DEFAULT":
        return [WRITE_DEFAULT]
    if target == "NAMED":
        return [name for name in pending.graph_names() if name != WRITE_DEFAULT]
    if target == "ALL":
        return pending.graph_names()
    return [graph_name(str(target))]


def _data(u: Any) -> Iterator[tuple[GraphName, Any]]:
    """The triples of INSERT DATA / DELETE DATA with the graph each goes to."""
    for triple in u.triples or ():
        yield WRITE_DEFAULT, triple
    for graph, triples in (u.quads or {}).items():
        for triple in triples:
            yield graph_name(str(graph)), triple


def _fresh_bnodes(triple: Any, fresh: dict[BNode, BNode]) -> Any:
    """The triple with the request's blank nodes replaced by new ones (a blank node of
    INSERT DATA is a new node, never one from an earlier request)."""
    return tuple(fresh[t] if isinstance(t, BNode) else t for t in triple)


def _filled(template: Any, solution: Any, target: GraphName) -> list[tuple[GraphName, Any]]:
    """The ground triples of a DELETE/INSERT template for one solution."""
    out: list[tuple[GraphName, Any]] = []
    # rdflib's own template filling (private: no public name), as its DELETE/INSERT does
    for triple in rdflib_update._fillTemplate(template.triples or (), solution):  # type: ignore[attr-defined]
        out.append((target, triple))
    for graph, triples in (template.quads or {}).items():
        name = solution.get(graph) if not isinstance(graph, URIRef) else graph
        if name is None or not isinstance(name, URIRef):
            continue  # an unbound or non-IRI graph variable: the template instance is skipped
        for triple in rdflib_update._fillTemplate(triples, solution):  # type: ignore[attr-defined]
            out.append((graph_name(str(name)), triple))
    return out


_Handler = Callable[..., None]
_OPERATIONS: dict[str, _Handler] = {
    "Load": SparqlEngine._load,
    "Create": SparqlEngine._create,
    "Clear": SparqlEngine._clear,
    "Drop": SparqlEngine._drop,
    "Add": SparqlEngine._transfer,
    "Copy": SparqlEngine._transfer,
    "Move": SparqlEngine._transfer,
    "InsertData": SparqlEngine._insert_data,
    "DeleteData": SparqlEngine._delete_data,
    "DeleteWhere": SparqlEngine._delete_where,
    "Modify": SparqlEngine._modify,
}

__all__ = ["PARSE_LOCK", "PreparedCache", "SparqlEngine", "graph_iri"]
