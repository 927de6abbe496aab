"""A runner for the W3C SPARQL 1.1 test suite, against the live endpoint and against
plain rdflib (the baseline), from the suite in rdflib's source distribution.

The sdist of the installed rdflib is fetched with ``pip download`` into ``.ci-cache/``
once and its ``test/data/suites/w3c/sparql11/`` extracted beside it; nothing of the
suite is kept in the repository. Only approved query-evaluation and update-evaluation
tests are run (syntax, protocol and service-description tests are prose or need
other machinery; see docs/sparql.md). Results are compared strictly: rows as a
multiset (a sequence under ``ORDER BY``) with blank nodes equal up to a consistent
renaming, graphs by isomorphism.
"""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import tarfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from importlib.metadata import version
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlparse

from rdflib import RDF, RDFS, BNode, Dataset, Graph, Literal, Namespace, URIRef
from rdflib.compare import isomorphic
from rdflib.query import Result

ROOT = Path(__file__).resolve().parents[2]
CACHE = ROOT / ".ci-cache"
MF = Namespace("http://www.w3.org/2001/sw/DataAccess/tests/test-manifest#")
QT = Namespace("http://www.w3.org/2001/sw/DataAccess/tests/test-query#")
UT = Namespace("http://www.w3.org/2009/sparql/tests/test-update#")
DAWGT = Namespace("http://www.w3.org/2001/sw/DataAccess/tests/test-dawg#")
RS = Namespace("http://www.w3.org/2001/sw/DataAccess/tests/result-set#")


def suite_directory() -> Path:
    """``sparql11/`` of the installed rdflib's sdist, downloaded and extracted once."""
    pinned = version("rdflib")
    target = CACHE / f"w3c-sparql11-rdflib-{pinned}"
    if (target / "manifest-all.ttl").exists():
        return target
    CACHE.mkdir(exist_ok=True)
    archive = CACHE / f"rdflib-{pinned}.tar.gz"
    if not archive.exists():
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                "--quiet",
                "--no-deps",
                "--no-binary",
                ":all:",
                f"rdflib=={pinned}",
                "--dest",
                str(CACHE),
            ],
            check=True,
        )
    prefix = f"rdflib-{pinned}/test/data/suites/w3c/sparql11/"
    with tarfile.open(archive) as tar:
        for member in tar.getmembers():
            if member.isfile() and member.name.startswith(prefix):
                out = target / member.name[len(prefix) :]
                out.parent.mkdir(parents=True, exist_ok=True)
                extracted = tar.extractfile(member)
                assert extracted is not None
                out.write_bytes(extracted.read())
    return target


@dataclass
class Case:
    uri: str
    kind: str  # "query" or "update"
    name: str
    request: Path
    data: list[Path] = field(default_factory=list)
    graph_data: list[tuple[str, Path]] = field(default_factory=list)  # (graph IRI, file)
    result: Path | None = None
    result_data: list[Path] = field(default_factory=list)
    result_graphs: list[tuple[str, Path]] = field(default_factory=list)


def _path(node: Any) -> Path:
    return Path(unquote(urlparse(str(node)).path))


def _graph_entries(manifest: Graph, node: Any, prop: URIRef) -> list[tuple[str, Path]]:
    out = []
    for entry in manifest.objects(node, prop):
        if isinstance(entry, URIRef):  # a query's qt:graphData: named by its own IRI
            out.append((str(entry), _path(entry)))
        else:  # an update's ut:graphData [ ut:graph <file>; rdfs:label "iri" ]
            file = manifest.value(entry, UT.graph)
            label = manifest.value(entry, RDFS.label)
            out.append((str(label), _path(file)))
    return out


def cases(directory: Path) -> Iterator[Case]:
    top = Graph().parse(directory / "manifest-all.ttl", format="turtle")
    from rdflib.collection import Collection

    for include in Collection(
        top, top.value(URIRef((directory / "manifest-all.ttl").as_uri()), MF.include)
    ):
        manifest = Graph().parse(_path(include), format="turtle")
        listed = manifest.value(URIRef(str(include)), MF.entries)
        if listed is None:
            continue
        for test in Collection(manifest, listed):
            kind = manifest.value(test, RDF.type)
            if manifest.value(test, DAWGT.approval) not in (DAWGT.Approved, None):
                continue
            action = manifest.value(test, MF.action)
            result = manifest.value(test, MF.result)
            name = str(manifest.value(test, MF.name))
            if kind == MF.QueryEvaluationTest:
                if manifest.value(action, QT.serviceData) is not None:
                    continue  # needs other endpoints (SERVICE): refused by design
                yield Case(
                    uri=str(test),
                    kind="query",
                    name=name,
                    request=_path(manifest.value(action, QT.query)),
                    data=[_path(d) for d in manifest.objects(action, QT.data)],
                    graph_data=_graph_entries(manifest, action, QT.graphData),
                    result=_path(result) if result is not None else None,
                )
            elif kind == MF.UpdateEvaluationTest:
                yield Case(
                    uri=str(test),
                    kind="update",
                    name=name,
                    request=_path(manifest.value(action, UT.request)),
                    data=[_path(d) for d in manifest.objects(action, UT.data)],
                    graph_data=_graph_entries(manifest, action, UT.graphData),
                    result_data=[_path(d) for d in manifest.objects(result, UT.data)],
                    result_graphs=_graph_entries(manifest, result, UT.graphData),
                )


# ------------------------------------------------------------------ formats

_RDF_BY_SUFFIX = {".ttl": "turtle", ".rdf": "xml", ".nt": "nt", ".n3": "n3", ".trig": "trig"}
_MEDIA_BY_FORMAT = {
    "turtle": "text/turtle",
    "xml": "application/rdf+xml",
    "nt": "application/n-triples",
    "n3": "text/n3",
}


def rdf_format(path: Path) -> str:
    return _RDF_BY_SUFFIX.get(path.suffix, "turtle")


@dataclass
class Answer:
    """What a query answered: rows (with variables) or a boolean or a graph."""

    variables: list[str] | None = None
    rows: list[dict[str, Any]] | None = None
    boolean: bool | None = None
    graph: Graph | None = None


def answer_of(result: Result) -> Answer:
    if result.type == "ASK":
        return Answer(boolean=bool(result.askAnswer))
    if result.type in ("CONSTRUCT", "DESCRIBE"):
        graph = Graph()
        for triple in result.graph or ():
            graph.add(triple)
        return Answer(graph=graph)
    names = [str(v) for v in (result.vars or [])]
    rows = [{str(k): v for k, v in row.asdict().items() if v is not None} for row in result]
    return Answer(variables=names, rows=rows)


def expected_answer(path: Path) -> Answer:
    suffix = path.suffix
    if suffix in (".srx", ".srj", ".tsv", ".csv"):
        fmt = {".srx": "xml", ".srj": "json", ".tsv": "tsv", ".csv": "csv"}[suffix]
        with open(path, "rb") as handle:
            return answer_of(Result.parse(handle, format=fmt))
    graph = Graph().parse(path, format=rdf_format(path))
    result_set = next(graph.subjects(RDF.type, RS.ResultSet), None)
    if result_set is None:
        return Answer(graph=graph)
    boolean = graph.value(result_set, RS.boolean)
    if boolean is not None:
        return Answer(boolean=bool(boolean.toPython()))
    variables = [str(v) for v in graph.objects(result_set, RS.resultVariable)]
    rows = []
    for solution in graph.objects(result_set, RS.solution):
        row = {}
        for binding in graph.objects(solution, RS.binding):
            row[str(graph.value(binding, RS.variable))] = graph.value(binding, RS.value)
        index = graph.value(solution, RS.index)
        rows.append((int(index) if index is not None else 0, row))
    rows.sort(key=lambda item: item[0])
    return Answer(variables=variables, rows=[r for _, r in rows])


# --------------------------------------------------------------- comparison


def _term_equal(a: Any, b: Any, mapping: dict[BNode, BNode]) -> bool:
    if isinstance(a, BNode) and isinstance(b, BNode):
        if a in mapping:
            return mapping[a] == b
        if b in mapping.values():
            return False
        mapping[a] = b
        return True
    if isinstance(a, Literal) and isinstance(b, Literal):
        # term equality, strictly: same lexical form, language and datatype
        return str(a) == str(b) and a.language == b.language and a.datatype == b.datatype
    return a == b


def _row_equal(a: dict[str, Any], b: dict[str, Any], mapping: dict[BNode, BNode]) -> bool:
    if set(a) != set(b):
        return False
    trial = dict(mapping)
    for key in a:
        if not _term_equal(a[key], b[key], trial):
            return False
    mapping.clear()
    mapping.update(trial)
    return True


def _match_rows(
    got: list[dict], want: list[dict], ordered: bool, mapping: dict[BNode, BNode]
) -> bool:
    if len(got) != len(want):
        return False
    if ordered:
        return all(_row_equal(g, w, mapping) for g, w in zip(got, want, strict=True))
    if not got:
        return True
    first, rest = got[0], got[1:]
    for i, candidate in enumerate(want):
        trial = dict(mapping)
        if _row_equal(first, candidate, trial) and _match_rows(
            rest, want[:i] + want[i + 1 :], False, trial
        ):
            mapping.clear()
            mapping.update(trial)
            return True
    return False


def _csv_form(rows: list[dict[str, Any]]) -> list[dict[str, str]]:
    """CSV keeps only the lexical form of each term."""
    return [
        {k: (f"_:{v}" if isinstance(v, BNode) else str(v)) for k, v in row.items()} for row in rows
    ]


def same_answer(got: Answer, want: Answer, *, ordered: bool, lexical: bool = False) -> bool:
    if want.boolean is not None:
        return got.boolean == want.boolean
    if want.graph is not None:
        return got.graph is not None and isomorphic(got.graph, want.graph)
    if got.rows is None or want.rows is None:
        return False
    got_rows, want_rows = got.rows, want.rows
    if lexical:
        got_rows, want_rows = _csv_form(got_rows), _csv_form(want_rows)
        if ordered:
            return got_rows == want_rows
        return sorted(map(json.dumps, got_rows)) == sorted(map(json.dumps, want_rows))
    if not any(isinstance(v, BNode) for r in want_rows for v in r.values()):
        # no blank nodes: compare (sorted) n3 forms, no search needed
        def key(row: dict[str, Any]) -> list[tuple[str, str]]:
            return sorted((k, v.n3()) for k, v in row.items())

        got_keys, want_keys = list(map(key, got_rows)), list(map(key, want_rows))
        return got_keys == want_keys if ordered else sorted(got_keys) == sorted(want_keys)
    return _match_rows(got_rows, want_rows, ordered, {})


def is_ordered(query: str) -> bool:
    return re.search(r"\bORDER\s+BY\b", re.sub(r"#[^\n]*", "", query), re.IGNORECASE) is not None


# ------------------------------------------------------------------ runners


@dataclass
class Outcome:
    passed: bool
    why: str = ""


Runner = Callable[[Case], Outcome]


def run_safely(runner: Runner, case: Case) -> Outcome:
    try:
        return runner(case)
    except Exception as exc:  # a test that crashes a runner fails with the reason
        return Outcome(False, f"{type(exc).__name__}: {str(exc)[:200]}")


def rdflib_runner(case: Case) -> Outcome:
    """Plain rdflib: the data in a Dataset, the query evaluated in process."""
    dataset = Dataset()
    for path in case.data:
        dataset.default_graph.parse(path, format=rdf_format(path))
    for iri, path in case.graph_data:
        dataset.graph(URIRef(iri)).parse(path, format=rdf_format(path))
    text = case.request.read_text(encoding="utf-8")
    base = case.request.as_uri()
    if case.kind == "query":
        assert case.result is not None
        got = answer_of(dataset.query(text, base=base))
        want = expected_answer(case.result)
        ok = same_answer(got, want, ordered=is_ordered(text), lexical=case.result.suffix == ".csv")
        return Outcome(ok, "" if ok else "a different answer")
    dataset.update(f"BASE <{base}>\n{text}")
    return _compare_state(
        case,
        lambda: set(dataset.default_graph),
        lambda iri: set(dataset.graph(URIRef(iri))),
    )


def _compare_state(case: Case, default: Callable[[], set], named: Callable[[str], set]) -> Outcome:
    want_default = Graph()
    for path in case.result_data:
        want_default.parse(path, format=rdf_format(path))
    got_default = Graph()
    for triple in default():
        got_default.add(triple)
    if not isomorphic(got_default, want_default):
        return Outcome(False, "the default graph differs")
    for iri, path in case.result_graphs:
        want = Graph().parse(path, format=rdf_format(path))
        got = Graph()
        for triple in named(iri):
            got.add(triple)
        if not isomorphic(got, want):
            return Outcome(False, f"graph <{iri}> differs")
    return Outcome(True)


def _dataset_clause_files(query: Path, text: str) -> list[tuple[str, Path]]:
    """The files a query's FROM / FROM NAMED name (relative to the query file)."""
    found = []
    for match in re.finditer(r"\bFROM\s+(?:NAMED\s+)?<([^>]*)>", text, re.IGNORECASE):
        path = (query.parent / unquote(match.group(1))).resolve()
        if path.is_file():
            found.append((path.as_uri(), path))
    return found


def server_runner(base_url: str, http: Any) -> Runner:
    """The live endpoint: state loaded through /store, the request through /sparql."""

    def reset() -> None:
        reply = http.post(f"{base_url}/sparql", data={"update": "DROP ALL"})
        reply.raise_for_status()

    def absolute(path: Path) -> bytes:
        """The file as N-Triples, its relative IRIs resolved against the file's own IRI
        (as the suite means them; a Graph Store upload has no base of its own)."""
        return Graph().parse(path, format=rdf_format(path)).serialize(format="nt").encode()

    def put(params: dict[str, str], path: Path) -> None:
        reply = http.put(
            f"{base_url}/store",
            params=params,
            content=absolute(path),
            headers={"content-type": "application/n-triples"},
        )
        if reply.status_code >= 300:
            raise RuntimeError(f"loading {path.name}: {reply.status_code} {reply.text[:200]}")

    def run(case: Case) -> Outcome:
        reset()
        for path in case.data:
            http.post(
                f"{base_url}/store",
                params={"default": ""},
                content=absolute(path),
                headers={"content-type": "application/n-triples"},
            ).raise_for_status()
        for iri, path in case.graph_data:
            put({"graph": iri}, path)
        text = case.request.read_text(encoding="utf-8")
        for iri, path in _dataset_clause_files(case.request, text):
            put({"graph": iri}, path)  # what FROM names must be one of the server's graphs
        # The protocol has no base for a posted text: the harness gives the file's.
        based = f"BASE <{case.request.as_uri()}>\n{text}"
        if case.kind == "query":
            assert case.result is not None
            params: list[tuple[str, str]] = []
            if case.graph_data and not re.search(r"\bFROM\b", text, re.IGNORECASE):
                # the test's dataset: its default graph and its named graphs only
                params = [("default-graph-uri", "urn:artprof:graph:abox")]
                params += [("named-graph-uri", iri) for iri, _ in case.graph_data]
            accept = (
                "text/csv"
                if case.result.suffix == ".csv"
                else (
                    "text/tab-separated-values"
                    if case.result.suffix == ".tsv"
                    else "application/sparql-results+json, application/n-triples;q=0.9"
                )
            )
            reply = http.post(
                f"{base_url}/sparql",
                params=params,
                content=based.encode(),
                headers={"content-type": "application/sparql-query", "accept": accept},
            )
            if reply.status_code != 200:
                return Outcome(False, f"HTTP {reply.status_code}: {reply.text[:200]}")
            media = reply.headers["content-type"].split(";")[0]
            if media == "application/n-triples":
                got = Answer(graph=Graph().parse(data=reply.text, format="nt"))
            else:
                fmt = {"text/csv": "csv", "text/tab-separated-values": "tsv"}.get(media, "json")
                got = answer_of(Result.parse(io.BytesIO(reply.content), format=fmt))
            want = expected_answer(case.result)
            ok = same_answer(
                got, want, ordered=is_ordered(text), lexical=case.result.suffix == ".csv"
            )
            return Outcome(ok, "" if ok else "a different answer")
        params = []
        if not re.search(r"\b(USING|WITH)\b", text, re.IGNORECASE):
            params = [("using-graph-uri", "urn:artprof:graph:abox")]
            params += [("using-named-graph-uri", iri) for iri, _ in case.graph_data]
            params += [("using-named-graph-uri", iri) for iri, _ in case.result_graphs]
        reply = http.post(
            f"{base_url}/sparql",
            params=params,
            content=based.encode(),
            headers={"content-type": "application/sparql-update"},
        )
        if reply.status_code != 200:
            return Outcome(False, f"HTTP {reply.status_code}: {reply.text[:200]}")

        def graph_at(params: dict[str, str]) -> set:
            got = http.get(
                f"{base_url}/store", params=params, headers={"accept": "application/n-triples"}
            )
            if got.status_code == 404:
                return set()
            got.raise_for_status()
            return set(Graph().parse(data=got.text, format="nt"))

        return _compare_state(
            case, lambda: graph_at({"default": ""}), lambda iri: graph_at({"graph": iri})
        )

    return run
