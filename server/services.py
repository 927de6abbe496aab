"""The server's domain objects, wired together once at start (no HTTP here).

:func:`build_services` opens the store, loads the ontology files and rule files named
by the settings, builds the query engine and lets every extension package register
its query built-ins. The HTTP layer holds one :class:`Services` and nothing else.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

from artprof_server.access import TokenTable
from artprof_server.config import Settings
from artprof_server.events import EventHub
from artprof_server.kb import KnowledgeBase, open_store
from artprof_server.kb.documents import RDF_FORMATS_BY_SUFFIX
from artprof_server.kb.knowledge_base import RDF_TYPE
from artprof_server.kb.lifespans import Lifespans
from artprof_server.namespaces import ARTPROF
from artprof_server.operators import builtins as operator_builtins
from artprof_server.perception import Perception
from artprof_server.perception import builtins as perception_builtins
from artprof_server.planning import Planner
from artprof_server.planning.pictures import StepPictures
from artprof_server.query import Engine, arith
from artprof_server.query.library.common import text_limit
from artprof_server.sessions import QueryManager
from artprof_server.sparql import SparqlEngine

log = logging.getLogger("artprof.server")


@dataclass
class Services:
    settings: Settings
    kb: KnowledgeBase
    engine: Engine
    queries: QueryManager
    perception: Perception
    planner: Planner
    pictures: StepPictures
    sparql: SparqlEngine
    events: EventHub
    lifespans: Lifespans
    tokens: TokenTable = field(default_factory=lambda: TokenTable({}))

    def consult(self, text: str, source: str) -> list[str]:
        """Load rule text (``Engine.consult``) and re-evaluate the live subscriptions: a
        rule is knowledge too, but not a triple the subscriptions' index sees."""
        predicates = self.engine.consult(text, source)
        self.events.invalidate_all()
        return predicates

    def close(self) -> None:
        self.lifespans.close()
        self.events.close()
        self.queries.finish_all()
        self.perception.services.close()
        self.planner.close()
        self.kb.store.close()


def ontology_files(path: Path) -> tuple[list[Path], list[Path]]:
    """RDF files and rule files named by one ``ARTPROF_ONTOLOGY`` entry: a file, or a
    folder whose RDF files and ``rules/*.pl`` files are taken in name order."""
    if path.is_file():
        return ([], [path]) if path.suffix == ".pl" else ([path], [])
    rdf = sorted(p for p in path.iterdir() if p.suffix.lower() in RDF_FORMATS_BY_SUFFIX)
    rules = sorted((path / "rules").glob("*.pl")) if (path / "rules").is_dir() else []
    return rdf, rules


def build_services(settings: Settings) -> Services:
    arith.limits.set_max_bytes(settings.max_integer_size)
    text_limit.max_chars = settings.max_atom_length
    kb = KnowledgeBase(open_store(settings.store, settings))
    engine = Engine(
        kb,
        time_limit=settings.query_time_limit,
        max_trail=settings.max_trail,
        max_query_cells=settings.max_query_cells,
        max_total_query_cells=settings.max_total_query_cells,
    )
    # The packages that add query built-ins (docs/contracts.md), each given what it uses.
    operator_builtins.register(engine.builtins)
    rule_files: list[Path] = []
    for entry in settings.ontology:
        rdf, rules = ontology_files(entry)
        for file in rdf:
            summary = kb.load_file(file)
            log.info("loaded %s (%d triples)", file, summary.added)
        rule_files.extend(rules)
    rule_files.extend(settings.rules)
    kb.mark_volatile(kb.subjects(RDF_TYPE, ARTPROF.ObservedProperty))
    # Before the rules: their clauses call the perception built-ins.
    perception = Perception(kb, settings)
    perception_builtins.register(engine.builtins, perception)
    for file in rule_files:
        engine.consult(file.read_text(encoding="utf-8"), source=file.name)
        log.info("consulted %s", file)
    queries = QueryManager(
        engine,
        idle_timeout=settings.query_idle_timeout,
        max_open=settings.max_open_queries,
        max_open_per_caller=settings.max_open_queries_per_token,
        max_text=settings.max_query_text,
        max_solutions=settings.max_solutions_per_request,
    )
    planner = Planner(
        kb,
        engine,
        perception,
        max_depth=settings.plan_max_depth,
        retries=settings.plan_retries,
        keep_ended=settings.plans_kept,
    )
    lifespans = Lifespans(kb)
    events = EventHub(
        kb,
        engine,
        max_subscriptions=settings.max_subscriptions,
        max_per_owner=settings.max_subscriptions_per_connection,
        queue_size=settings.event_queue_size,
        max_solutions=settings.max_solutions_per_request,
    )
    return Services(
        settings=settings,
        kb=kb,
        engine=engine,
        queries=queries,
        perception=perception,
        planner=planner,
        pictures=StepPictures(planner, settings.step_pictures_bytes),
        tokens=TokenTable(settings.token_roles()),
        sparql=SparqlEngine(
            kb,
            time_limit=settings.query_time_limit,
            max_rows=settings.max_solutions_per_request,
            service_endpoints=settings.sparql_service_endpoints,
            load_sources=settings.sparql_load_sources,
        ),
        events=events,
        lifespans=lifespans,
    )
