"""The units of change of the knowledge base: a :class:`Batch` of changes applied
together, the :class:`ChangeSummary` of what one changed, and the :class:`AtomicWrite`
collecting the batches of one atomic section, and the check that a batch names only graphs
that exist."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from rdflib.term import Node

from artprof_server.errors import Conflict, InvalidInput, NotFound
from artprof_server.kb.index import TripleIndex
from artprof_server.kb.store import GRAPH_NAMES, GraphName

Triple = tuple[Node, Node, Node]


@dataclass
class Batch:
    """Changes applied together by :meth:`KnowledgeBase.apply`: all of them or none.

    ``additions`` go into ``graph``; ``removals`` are exact triples taken from
    ``remove_from``, or from every graph holding them when that is None. A change that
    names its own graph (an update touching several graphs) goes in ``graph_additions``
    / ``graph_removals``. ``create_graphs`` are made before anything else, and
    ``drop_graphs`` (client graphs) are emptied and forgotten after everything else.
    ``lifespan`` (seconds) makes the additions expire; None leaves it to the defaults
    the ontology declares (see :mod:`artprof_server.kb.lifespans`).
    """

    graph: GraphName = "abox"
    additions: list[Triple] = field(default_factory=list)
    removals: list[Triple] = field(default_factory=list)
    remove_from: GraphName | None = None
    graph_additions: list[tuple[GraphName, Triple]] = field(default_factory=list)
    graph_removals: list[tuple[GraphName, Triple]] = field(default_factory=list)
    create_graphs: list[GraphName] = field(default_factory=list)
    drop_graphs: list[GraphName] = field(default_factory=list)
    lifespan: float | None = None

    def add(self, s: Node, p: Node, o: Node) -> None:
        self.additions.append((s, p, o))

    def remove(self, s: Node, p: Node, o: Node) -> None:
        self.removals.append((s, p, o))


@dataclass(frozen=True)
class ChangeSummary:
    """What one applied batch changed. ``additions`` / ``removals`` list the triples that
    really were added / removed (filled only while a listener is registered, or the
    store is persistent); ``schema`` says whether the write moved
    :attr:`KnowledgeBase.schema_generation`."""

    added: int
    removed: int
    graph: GraphName = "abox"
    additions: tuple[Triple, ...] = ()
    removals: tuple[Triple, ...] = ()
    schema: bool = False


ChangeListener = Callable[[ChangeSummary], None]
# Called with a batch, the (graph, triples) it really removed and, by graph, the nodes
# its removals left no triple of that graph mentioning (some may be added back by its
# additions), after the change and before the store commits it; returns what the store
# commits with the batch.
RecordHook = Callable[
    ["Batch", list[tuple[GraphName, list[Triple]]], dict[GraphName, list[Node]]],
    list[list[object]],
]


@dataclass
class AtomicWrite:
    """The batches applied inside one :meth:`KnowledgeBase.atomic` block."""

    thread: int
    applied: list[tuple[Batch, list[tuple[GraphName, Triple]], list[tuple[GraphName, Triple]]]] = (
        field(default_factory=list)
    )
    summaries: list[ChangeSummary] = field(default_factory=list)
    hooks: list[Batch] = field(default_factory=list)
    expiries: list[list[object]] = field(default_factory=list)
    # each applied batch's own schedule changes (a group commit writes one row per batch)
    expiries_each: list[list[list[object]]] = field(default_factory=list)

    def net_changes(
        self,
    ) -> tuple[list[tuple[GraphName, Triple]], list[tuple[GraphName, Triple]]]:
        """(added, removed) of all batches together: a triple added then removed again
        is in neither, one removed then added again likewise."""
        state: dict[tuple[GraphName, Triple], bool] = {}  # True: added, False: removed
        for _, added, removed in self.applied:
            for change in removed:
                if state.pop(change, None) is None:
                    state[change] = False
            for change in added:
                if state.pop(change, None) is None:
                    state[change] = True
        return (
            [change for change, new in state.items() if new],
            [change for change, new in state.items() if not new],
        )


def check_graphs(batch: Batch, existing: Mapping[GraphName, object]) -> None:
    """Refuse a batch naming a graph that does not exist (or that it creates twice,
    or drops though built in) before anything changes."""
    for name in batch.create_graphs:
        if name in existing:
            raise Conflict(f"the graph <{name}> exists already", graph=name)
        if not name or name in GRAPH_NAMES:
            raise InvalidInput(f"cannot create a graph named {name!r}", graph=name)
    created = set(batch.create_graphs)
    for name in batch.drop_graphs:
        if name in GRAPH_NAMES:
            raise InvalidInput(
                f"the built-in graph {name!r} cannot be dropped (clear it instead)",
                graph=name,
            )
        if name not in existing:
            raise NotFound(f"no graph named <{name}>", graph=name)
    named = [batch.graph] if batch.additions else []
    if batch.remove_from is not None:
        named.append(batch.remove_from)
    named += [name for name, _ in batch.graph_additions]
    named += [name for name, _ in batch.graph_removals]
    for name in named:
        if name not in existing and name not in created:
            raise NotFound(f"no graph named <{name}>", graph=name)


def touches_tbox(batch: Batch, tbox: TripleIndex) -> bool:
    """Whether ``batch`` would add to or remove from the TBox, whose index is ``tbox``
    (a removal from every graph: whether the TBox holds one of its triples)."""
    if batch.graph == "tbox" and batch.additions:
        return True
    if any(name == "tbox" for name, _ in (*batch.graph_additions, *batch.graph_removals)):
        return True
    if "tbox" in batch.drop_graphs:
        return True
    if batch.removals and batch.remove_from == "tbox":
        return True
    if batch.removals and batch.remove_from is None:
        return any(tbox.has(*triple) for triple in batch.removals)
    return False
