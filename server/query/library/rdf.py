"""Semweb (``library(semweb/rdf_db)`` / ``rdfs``) built-ins over the KnowledgeBase.

Every enumeration iterates a snapshot list taken from the knowledge base at call time,
so writes made while a query is open (by this query or another thread) never break it
and never make it repeat a solution; they are seen by the *next* call.

Resources are atoms holding full IRIs, literals are ``literal(...)`` terms (see
:mod:`artprof_server.query.rdf_terms`). A non-IRI atom in a pattern simply matches
nothing; asserting one raises InvalidTerm.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, cast

from rdflib import XSD, BNode, Literal, URIRef
from rdflib.term import Node

from artprof_server.errors import InstantiationError, InvalidTerm
from artprof_server.kb import Batch
from artprof_server.kb.store import graph_iri, graph_reference
from artprof_server.namespaces import is_valid_iri
from artprof_server.query import iso
from artprof_server.query.builtins import CallContext, Enumeration
from artprof_server.query.library.registry import (
    define,
    deterministic,
    enumerator,
    nondeterministic,
)
from artprof_server.query.rdf_terms import (
    LITERAL,
    from_node,
    is_literal_term,
    literal_value_term,
    to_node,
)
from artprof_server.query.terms import NIL, Atom, Struct, Term, Var, deref, list_to_python
from artprof_server.query.writer import term_to_text

if TYPE_CHECKING:
    from artprof_server.kb.knowledge_base import KnowledgeBase

__all__: list[str] = []

Gen = Iterator[None]


def _pattern_node(term: Term) -> tuple[Node | None, bool]:
    """(node for lookup or None for a wildcard, whether the result must be unified)."""
    if type(term) is Var:
        return None, True
    if type(term) is Atom:
        name = term.name
        return (BNode(name[2:]) if name.startswith("_:") else URIRef(name)), False
    if type(term) is Struct and term.name == LITERAL and len(term.args) == 1:
        # literals match by value (typed numbers) or as plain/xsd:string: scan and unify
        return None, True
    try:
        return to_node(term, strict=False), False
    except InvalidTerm:
        return _NO_MATCH, False


_NO_MATCH = BNode("artprof-query-no-match")  # a pattern node no stored triple uses


def normalize_literal(term: Term) -> Term:
    """A query's literal pattern with Prolog strings as atoms (``literal("a")`` and
    ``literal(a)`` mean the same plain literal); other terms unchanged."""
    if type(term) is not Struct or term.name != LITERAL or len(term.args) != 1:
        return term
    inner = deref(term.args[0])
    if type(inner) is str:
        return Struct(LITERAL, (Atom(inner),))
    if type(inner) is Struct and len(inner.args) == 2 and inner.name in ("lang", "type"):
        value = deref(inner.args[1])
        if type(value) is str:
            return Struct(LITERAL, (Struct(inner.name, (inner.args[0], Atom(value))),))
    return term


def _rdf(ctx: CallContext, s: Term, p: Term, o: Term, graphs: list[str] | None = None) -> Gen:
    """rdf/3 over every graph, or over ``graphs`` only (rdf/4)."""
    o = normalize_literal(o)
    sn, s_open = _pattern_node(s)
    pn, p_open = _pattern_node(p)
    on, o_open = _pattern_node(o)
    kb = ctx.kb
    if _NO_MATCH in (sn, pn, on):
        return
    if type(o) is Struct and sn is None and pn is None:
        # a literal object with subject and predicate open: exact candidates only
        triples = []
        for candidate in _literal_candidates(o):
            if graphs is None:
                triples.extend(kb.triples(None, None, candidate))
            else:
                triples.extend(kb.triples_in(graphs, None, None, candidate))
    elif graphs is None:
        triples = kb.triples(sn, pn, on)
    else:
        triples = kb.triples_in(graphs, sn, pn, on)
    unify = ctx.unify_unguarded
    for ts, tp, to in triples:
        if s_open and not unify(s, from_node(ts)):
            ctx.undo()
            continue
        if p_open and not unify(p, from_node(tp)):
            ctx.undo()
            continue
        if o_open and not unify(o, from_node(to)):
            ctx.undo()
            continue
        yield


def _literal_candidates(term: Term) -> list[Node]:
    try:
        node = to_node(term, strict=False)
    except (InstantiationError, InvalidTerm):
        return []
    if isinstance(node, Literal) and node.datatype is None and not node.language:
        return [node, Literal(str(node), datatype=XSD.string)]
    return [node]


def _rdf_has(ctx: CallContext, s: Term, p: Term, o: Term) -> Gen:
    if type(p) is Var:
        yield from _rdf(ctx, s, p, o)
        return
    seen: set[tuple[object, object]] = set()
    for _ in _cloud_triples(ctx, s, p, o, None):
        key = (_key(deref(s)), _key(deref(o)))
        if key in seen:
            continue
        seen.add(key)
        yield


def _cloud_triples(ctx: CallContext, s: Term, p: Term, o: Term, real: Term | None) -> Gen:
    """The triples of ``p`` and its subproperties matching ``s`` and ``o``, in the order
    they were added (as semweb's rdf_db, which indexes a subproperty cloud as one
    predicate); ``real`` (rdf_has/4) unifies with each triple's own predicate."""
    if type(p) is not Atom:
        raise InvalidTerm(f"rdf_has/3: predicate must be an IRI, found {term_to_text(p, True)}")
    props = ctx.kb.ordered_closure(URIRef(p.name), "subproperties")
    if len(props) == 1:
        # a property without subproperties: rdf/3's own order, no sort
        if real is None:
            yield from _rdf(ctx, s, p, o)
        else:
            for _ in _rdf(ctx, s, p, o):
                if ctx.unify(real, p):
                    yield
        return
    o = normalize_literal(o)
    sn, s_open = _pattern_node(s)
    on, o_open = _pattern_node(o)
    if _NO_MATCH in (sn, on):
        return
    unify = ctx.unify_unguarded
    for ts, tp, to in ctx.kb.triples_of_properties(sn, props, on):
        if (
            (not s_open or unify(s, from_node(ts)))
            and (not o_open or unify(o, from_node(to)))
            and (real is None or unify(real, from_node(tp)))
        ):
            yield
        else:
            ctx.undo()


def _key(term: Term) -> object:
    if type(term) is Struct:
        return term_to_text(term, quoted=True)
    return term


def _resource(term: Term, what: str) -> URIRef | BNode:
    if type(term) is Var:
        raise InstantiationError(f"Arguments are not sufficiently instantiated ({what})")
    if type(term) is not Atom:
        raise InvalidTerm(f"{what} must be an IRI, found {term_to_text(term, True, 5)}")
    if term.name.startswith("_:"):
        return BNode(term.name[2:])
    if not is_valid_iri(term.name):
        raise InvalidTerm(f"invalid IRI {term.name!r} as {what}", iri=term.name)
    return URIRef(term.name)


def _sorted_nodes(nodes: frozenset[Node], first: Node | None = None) -> list[Node]:
    # closures are sets; a stable order keeps solution order reproducible
    return sorted(nodes, key=lambda n: (n != first, str(n)))


define("rdf", 3, _rdf, nondeterministic=True)


@nondeterministic("rdf", 4)
def _rdf4(ctx: CallContext, s: Term, p: Term, o: Term, g: Term) -> Gen:
    """semweb's rdf(S, P, O, Graph): ``Graph`` is the graph's IRI (a built-in graph also
    answers to tbox, abox, plans and user); unbound, it enumerates the graphs."""
    g = deref(g)
    if type(g) is Var:
        names = ctx.kb.graph_names()
    else:
        name = _graph(g)
        names = [name] if ctx.kb.has_graph(name) else []
    for name in names:
        iri = Atom(str(graph_iri(name)))
        for _ in _rdf(ctx, s, p, o, [name]):
            if type(g) is not Var or ctx.unify(g, iri):
                yield


define("rdf_has", 3, _rdf_has, nondeterministic=True)


@nondeterministic("rdf_has", 4)
def _rdf_has4(ctx: CallContext, s: Term, p: Term, o: Term, real: Term) -> Gen:
    if type(p) is Var:
        for _ in _rdf(ctx, s, p, o):
            if ctx.unify(real, p):
                yield
        return
    yield from _cloud_triples(ctx, s, p, o, real)


def _hierarchy(ctx: CallContext, sub: Term, sup: Term, down: str, up: str) -> Gen:
    """``sub`` is ``sup`` or below it (reflexive, transitive), walked breadth-first in
    insertion order as semweb does; with both unbound an instantiation error (SWI)."""
    kb = ctx.kb
    unify = ctx.unify_unguarded
    if type(sub) is Atom:
        node = URIRef(sub.name)
        if type(sup) is Atom:
            if URIRef(sup.name) in kb.ordered_closure(node, up):
                yield
            return
        for found in kb.ordered_closure(node, up):
            if unify(sup, from_node(found)):
                yield
            ctx.undo()
        return
    if type(sup) is Atom:
        node = URIRef(sup.name)
        for found in kb.ordered_closure(node, down):
            if unify(sub, from_node(found)):
                yield
            ctx.undo()
        return
    raise iso.instantiation_error()


@nondeterministic("rdfs_subclass_of", 2)
def _subclass_of(ctx: CallContext, sub: Term, sup: Term) -> Gen:
    yield from _hierarchy(ctx, sub, sup, "subclasses", "superclasses")


@nondeterministic("rdfs_subproperty_of", 2)
def _subproperty_of(ctx: CallContext, sub: Term, sup: Term) -> Gen:
    yield from _hierarchy(ctx, sub, sup, "subproperties", "superproperties")


def types_in_order(kb: KnowledgeBase, node: Node) -> list[Node]:
    """The classes of an individual as semweb walks them: each direct type (insertion
    order) and then its superclasses breadth-first, each class once."""
    seen: dict[Node, None] = {}
    for direct in kb.direct_types(node):
        for cls in kb.ordered_closure(direct, "superclasses"):
            seen.setdefault(cls, None)
    return list(seen)


@nondeterministic("rdfs_individual_of", 2)
def _individual_of(ctx: CallContext, ind: Term, cls: Term) -> Gen:
    kb = ctx.kb
    if type(cls) is Atom:
        cnode = URIRef(cls.name)
        if type(ind) is Atom:
            if kb.is_individual_of(_lookup_node(ind), cnode):
                yield
            return
        if type(ind) is not Var:
            return
        bind = ctx.bind
        for node in kb.individuals_of(cnode):
            # ind is an unbound variable: bind it directly, the engine undoes it
            bind(ind, from_node(node))
            yield
        return
    if type(ind) is Atom:
        ind_node = _lookup_node(ind)
        for type_node in types_in_order(kb, ind_node):
            if ctx.unify(cls, from_node(type_node)):
                yield
        return
    if type(ind) is Var and type(cls) is Var:
        raise iso.instantiation_error()


@enumerator("rdfs_individual_of", 2)
def _individual_of_all(ctx: CallContext, ind: Term, cls: Term) -> Enumeration | None:
    if type(ind) is Var and type(cls) is Atom:
        return 0, ctx.kb.individuals_of(URIRef(cls.name)), from_node
    return None


@deterministic("rdf_assert", 3)
def _rdf_assert(ctx: CallContext, s: Term, p: Term, o: Term) -> bool:
    ctx.kb.add([_triple(s, p, o)], graph="abox")
    return True


@deterministic("rdf_assert", 4)
def _rdf_assert4(ctx: CallContext, s: Term, p: Term, o: Term, g: Term) -> bool:
    """``rdf_assert(S, P, O, Graph)`` into a named graph, created by this write when new
    (as semweb does); or with options instead of a graph: ``lifespan(Seconds)``,
    ``graph(G)``, or a list of them (the triple expires)."""
    name, lifespan = _assert_options(g)
    create = [] if ctx.kb.has_graph(name) else [name]
    ctx.kb.apply(
        Batch(graph=name, additions=[_triple(s, p, o)], create_graphs=create, lifespan=lifespan)
    )
    return True


def _assert_options(options: Term) -> tuple[str, float | None]:
    options = deref(options)
    if type(options) is Var:
        raise InstantiationError("Arguments are not sufficiently instantiated (graph)")
    if type(options) is Atom and options is not NIL:
        return _graph(options), None
    items = list_to_python(options)
    if items is None:
        items = [options]
    graph, lifespan = "abox", None
    for item in items:
        item = deref(item)
        if type(item) is Struct and len(item.args) == 1 and item.name == "graph":
            graph = _graph(item.args[0])
        elif type(item) is Struct and len(item.args) == 1 and item.name == "lifespan":
            seconds = deref(item.args[0])
            if type(seconds) is Var:
                raise InstantiationError("Arguments are not sufficiently instantiated (lifespan)")
            if isinstance(seconds, bool) or not isinstance(seconds, int | float) or seconds <= 0:
                raise InvalidTerm(
                    f"lifespan({term_to_text(seconds)}): the seconds must be a positive number"
                )
            lifespan = float(seconds)
        else:
            raise InvalidTerm(
                f"rdf_assert/4: {term_to_text(item)} is neither a graph nor an option "
                "graph(G) / lifespan(Seconds)"
            )
    if lifespan is not None and graph == "tbox":
        # as POST /triples refuses a ttl there: the knowledge base never expires the TBox
        raise InvalidTerm("rdf_assert/4: lifespan(Seconds) applies outside the TBox only")
    return graph, lifespan


@deterministic("rdf_retract", 3)
def _rdf_retract(ctx: CallContext, s: Term, p: Term, o: Term) -> bool:
    doomed = _matching(ctx, s, p, o)
    if doomed:
        ctx.kb.remove(doomed)
    return True


@deterministic("rdf_retract", 4)
def _rdf_retract4(ctx: CallContext, s: Term, p: Term, o: Term, g: Term) -> bool:
    name = _graph(g)
    doomed = _matching(ctx, s, p, o)
    if doomed and ctx.kb.has_graph(name):
        ctx.kb.remove(doomed, graph=name)
    return True


@deterministic("rdf_equal", 2)
def _rdf_equal(ctx: CallContext, a: Term, c: Term) -> bool:
    return ctx.unify(a, c)


@deterministic("rdf_register_prefix", 2)
def _register_prefix(ctx: CallContext, prefix: Term, iri: Term) -> bool:
    ctx.kb.prefixes.register(_text(prefix), _text(iri))
    return True


@deterministic("rdf_register_prefix", 3)
def _register_prefix3(ctx: CallContext, prefix: Term, iri: Term, options: Term) -> bool:
    ctx.kb.prefixes.register(_text(prefix), _text(iri))
    return True


@nondeterministic("rdf_current_prefix", 2)
def _current_prefix(ctx: CallContext, prefix: Term, iri: Term) -> Gen:
    for name, base in ctx.kb.prefixes.items():
        if ctx.unify(prefix, Atom(name)) and ctx.unify(iri, Atom(base)):
            yield
        ctx.undo()


@deterministic("rdf_global_id", 2)
def _global_id(ctx: CallContext, short: Term, full: Term) -> bool:
    if type(short) is Struct and short.name == ":" and len(short.args) == 2:
        prefix, local = deref(short.args[0]), deref(short.args[1])
        if type(prefix) is Atom and type(local) is Atom:
            return ctx.unify(full, Atom(ctx.kb.prefixes.expand(prefix.name, local.name)))
    if type(short) is Atom:
        return ctx.unify(full, short)
    if type(full) is Atom:
        best = None
        for name, base in ctx.kb.prefixes.items():
            if full.name.startswith(base) and (best is None or len(base) > len(best[1])):
                best = (name, base)
        if best is None:
            return ctx.unify(short, full)
        local = full.name[len(best[1]) :]
        return ctx.unify(short, Struct(":", (Atom(best[0]), Atom(local))))
    raise InstantiationError("Arguments are not sufficiently instantiated (rdf_global_id/2)")


@deterministic("rdf_is_resource", 1)
def _is_resource(ctx: CallContext, t: Term) -> bool:
    return type(t) is Atom


@deterministic("rdf_is_bnode", 1)
def _is_bnode(ctx: CallContext, t: Term) -> bool:
    return type(t) is Atom and t.name.startswith("_:")


@deterministic("rdf_is_literal", 1)
def _is_literal(ctx: CallContext, t: Term) -> bool:
    return is_literal_term(t)


@deterministic("rdf_literal_value", 2)
def _literal_value(ctx: CallContext, lit: Term, value: Term) -> bool:
    inner = literal_value_term(lit)
    return inner is not None and ctx.unify(value, inner)


@nondeterministic("rdf_subject", 1)
def _rdf_subject(ctx: CallContext, s: Term) -> Gen:
    if type(s) is Atom:
        if ctx.kb.triples(_lookup_node(s), None, None):
            yield
        return
    for node in dict.fromkeys(t[0] for t in ctx.kb.triples(None, None, None)):
        if ctx.unify(s, from_node(node)):
            yield


@nondeterministic("rdf_resource", 1)
def _rdf_resource(ctx: CallContext, r: Term) -> Gen:
    yield from _rdf_subject(ctx, r)


def _lookup_node(term: Atom) -> Node:
    name = term.name
    return BNode(name[2:]) if name.startswith("_:") else URIRef(name)


def _text(term: Term) -> str:
    if type(term) is Atom:
        return term.name
    if type(term) is str:
        return term
    if type(term) is Var:
        raise InstantiationError("Arguments are not sufficiently instantiated")
    raise InvalidTerm(f"expected an atom, found {term_to_text(term, True)}")


def _triple(s: Term, p: Term, o: Term) -> tuple[Node, Node, Node]:
    subject = _resource(s, "subject")
    predicate = _resource(p, "predicate")
    if isinstance(predicate, BNode):
        raise InvalidTerm("a predicate cannot be a blank node")
    if type(o) is Var:
        raise InstantiationError("Arguments are not sufficiently instantiated (object)")
    obj = to_node(o, strict=True)
    return (subject, predicate, obj)


def _graph(g: Term) -> str:
    """A graph named in a goal: tbox, abox (or semweb's user), plans, or a graph IRI."""
    name = _text(g)
    if name == "user":
        return "abox"
    return graph_reference(name)


def _matching(ctx: CallContext, s: Term, p: Term, o: Term) -> list[tuple[Node, Node, Node]]:
    """Every triple matching the pattern (variables are wildcards; nothing is bound)."""
    found: list[tuple[Node, Node, Node]] = []
    o = normalize_literal(o)
    sn, _s_open = _pattern_node(s)
    pn, _p_open = _pattern_node(p)
    on, o_open = _pattern_node(o)
    if _NO_MATCH in (sn, pn, on):
        return found
    for triple in ctx.kb.triples(sn, pn, on):
        if o_open and type(o) is Struct and not ctx.can_unify(o, from_node(triple[2])):
            continue
        found.append(triple)
    return found


def _rdf_enumerator(ctx: CallContext, s: Term, p: Term, o: Term) -> Enumeration | None:
    """Bulk path of rdf/3: exactly one argument an unbound variable, the others plain
    resources (no literal patterns, which match by value)."""
    args = (s, p, o)
    open_positions = [i for i, a in enumerate(args) if type(a) is Var]
    if len(open_positions) != 1 or any(
        type(a) is not Atom for i, a in enumerate(args) if i != open_positions[0]
    ):
        return None
    position = open_positions[0]
    if position != 2 and len({id(a) for a in args}) < 3:
        return None
    # every argument but the open one is an atom (checked above)
    nodes = [None if i == position else _lookup_node(cast(Atom, a)) for i, a in enumerate(args)]
    triples = ctx.kb.triples(*nodes)
    return position, [t[position] for t in triples], from_node


enumerator("rdf", 3)(_rdf_enumerator)
