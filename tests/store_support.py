"""Knowledge shared by the store tests: awkward terms, a filled knowledge base, and
the SQLite integrity check every test ends with (``tests/conftest.py`` runs it on every
SQLite file a test left in its temporary folders, except those it :func:`damaged`);
stores of the former format versions 1 and 2 (:func:`version_1_file`,
:func:`version_2_file`)."""

from __future__ import annotations

import json
import logging
import sqlite3
from pathlib import Path
from typing import Any

from rdflib import RDF, RDFS, BNode, Literal, URIRef
from rdflib import namespace as rdfns

from artprof_server.kb import GRAPH_NAMES, KnowledgeBase
from artprof_server.kb.records import encode_batch, term_to_nt

X = "http://example.org/x#"
P = URIRef(X + "p")


def _ill_typed(lexical: str, datatype: URIRef) -> Literal:
    """A literal whose text does not fit its datatype, made without rdflib's logged
    traceback (it logs one for each such literal it makes; the benchmarks that import
    this module through conftest printed it at every start): a store keeps it as written."""
    term_log = logging.getLogger("rdflib.term")
    level = term_log.level
    term_log.setLevel(logging.CRITICAL)
    try:
        return Literal(lexical, datatype=datatype)
    finally:
        term_log.setLevel(level)


NASTY = [
    Literal("plain"),
    Literal(""),
    Literal("two\nlines\r\nand a tab\t"),
    Literal('quotes " and """ and \\ backslash \\n'),
    Literal('a\n"""b'),
    Literal("héllo ☃ \u2028 sep", lang="de-AT"),
    Literal("5", datatype=rdfns.XSD.integer),
    # not in canonical form: kept as written, distinct from "5" (a log replay that
    # normalised them merged the two)
    Literal("05", datatype=rdfns.XSD.integer, normalize=False),
    Literal("1e0", datatype=rdfns.XSD.double, normalize=False),
    Literal(2.5),
    Literal(True),
    Literal("2020-01-01T10:00:00+00:00", datatype=rdfns.XSD.dateTime),
    Literal("odd", datatype=URIRef(X + "myType")),
    _ill_typed("not a number", rdfns.XSD.integer),
]


def u(local: str) -> URIRef:
    return URIRef(X + local)


def state(kb: KnowledgeBase) -> dict[str, set]:
    return {g: set(kb.graph_triples(g)) for g in GRAPH_NAMES}


def fill(kb: KnowledgeBase) -> BNode:
    shared = BNode()
    kb.add([(u("Apple"), RDFS.subClassOf, u("Fruit")), (u("Apple"), RDFS.label, NASTY[5])], "tbox")
    kb.add([(u("a1"), RDF.type, u("Apple"))] + [(u("a1"), P, lit) for lit in NASTY])
    kb.add([(shared, P, u("a1")), (u("a1"), u("q"), shared)])
    kb.add([(u("plan1"), u("step"), shared)], "plans")
    kb.remove([(u("a1"), P, Literal("plain"))])
    with kb.transaction() as batch:  # removal and re-addition in one batch
        batch.remove(u("a1"), P, Literal(""))
        batch.add(u("a1"), P, Literal(""))
        batch.add(u("a2"), RDF.type, u("Apple"))
    return shared


# SQLite files a test damaged on purpose: the integrity check leaves them alone.
DAMAGED: set[Path] = set()
SQLITE_HEADER = b"SQLite format 3\x00"


def damaged(path: Path) -> Path:
    """Mark ``path`` as damaged on purpose (a test of the refusal), so the integrity
    check after the test does not fail on it."""
    DAMAGED.add(path.resolve())
    return path


def sqlite_files(folder: Path) -> list[Path]:
    """Every SQLite database file under ``folder``, found by its header (whatever its
    name), not counting its ``-wal`` / ``-shm`` companions."""
    found = []
    for path in sorted(folder.rglob("*")):
        try:
            if path.is_file() and not path.is_symlink():
                with path.open("rb") as file:
                    if file.read(len(SQLITE_HEADER)) == SQLITE_HEADER:
                        found.append(path)
        except OSError:  # removed meanwhile, or not readable: nothing to check
            continue
    return found


def assert_sqlite_sound(path: Path) -> None:
    """``PRAGMA integrity_check`` finds nothing wrong in the SQLite file ``path``."""
    connection = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        found = connection.execute("PRAGMA integrity_check").fetchall()
    except sqlite3.DatabaseError as exc:  # too damaged for the check to run
        raise AssertionError(f"{path}: integrity_check cannot run: {exc}") from exc
    finally:
        connection.close()
    assert found == [("ok",)], f"{path}: integrity_check: {found[:5]}"


def assert_sqlite_files_sound(folder: Path, skip: set[Path] | None = None) -> list[Path]:
    """``PRAGMA integrity_check`` on every SQLite file under ``folder`` that no test
    damaged on purpose (and that is not in ``skip``); returns the files checked."""
    checked = []
    for path in sqlite_files(folder):
        resolved = path.resolve()
        if resolved in DAMAGED or (skip is not None and resolved in skip):
            continue
        assert_sqlite_sound(path)
        checked.append(resolved)
    return checked


# The schema of format version 1 (before snapshots were stored by ids), as it shipped.
VERSION_1_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE head (id INTEGER PRIMARY KEY CHECK (id = 1), position INTEGER NOT NULL);
CREATE TABLE log (position INTEGER PRIMARY KEY, record TEXT NOT NULL);
CREATE TABLE snapshots (position INTEGER PRIMARY KEY, triples INTEGER NOT NULL);
CREATE TABLE snapshot_triples (position INTEGER NOT NULL, graph TEXT NOT NULL,
                               s TEXT NOT NULL, p TEXT NOT NULL, o TEXT NOT NULL);
CREATE INDEX snapshot_triples_position ON snapshot_triples (position);
"""
EXPIRY_KEY = '["triple","abox","<http://example.org/x#a1>"]'


def version_1_file(folder: Path) -> tuple[Path, dict[str, set]]:
    """A store written in format version 1: the graphs of ``fill`` as text triples in a
    snapshot at position 3, an expiry in it, and two log rows after it; and the state it
    holds."""
    source = KnowledgeBase()
    fill(source)
    in_snapshot = state(source)
    after = [("abox", (u("late"), P, Literal("row 4"))), ("plans", (u("late"), P, u("row5")))]
    expected = {graph: set(triples) for graph, triples in in_snapshot.items()}
    for graph, triple in after:
        expected[graph].add(triple)
    path = folder / "kb.sqlite3"
    connection = sqlite3.connect(path, isolation_level=None)
    try:
        connection.executescript(VERSION_1_SCHEMA)
        connection.execute("INSERT INTO meta VALUES ('format', 'artprof-log'), ('version', '1')")
        connection.execute("INSERT INTO head VALUES (1, 5)")
        snapshot = [
            (3, graph, term_to_nt(s), term_to_nt(p), term_to_nt(o))
            for graph, triples in in_snapshot.items()
            for s, p, o in triples
        ]
        snapshot.append((3, "#expiries", EXPIRY_KEY, "1900000000.5", ""))
        connection.executemany("INSERT INTO snapshot_triples VALUES (?, ?, ?, ?, ?)", snapshot)
        connection.execute("INSERT INTO snapshots VALUES (3, ?)", (len(snapshot),))
        connection.executemany(
            "INSERT INTO log VALUES (?, ?)",
            [(4 + n, encode_batch([row], [])) for n, row in enumerate(after)],
        )
    finally:
        connection.close()
    return path, expected


def version_2_entries(groups: list[list[Any]]) -> list[list[Any]]:
    """A format 3 term table (``records.term_groups``) as format 2 wrote it: one entry
    per term, ``[number, "u"|"b", text]`` or ``[number, "l", lexical form, datatype or
    null, language tag or null]``."""
    entries: list[list[Any]] = []
    for kind, tag, numbers, texts in groups:
        for number, text in zip(numbers, texts, strict=True):
            if kind in ("u", "b"):
                entries.append([number, kind, text])
            elif kind == "l":
                entries.append([number, "l", text, tag, None])
            else:
                entries.append([number, "l", text, None, tag])
    return entries


def version_2_file(folder: Path) -> tuple[Path, dict[str, set]]:
    """A store written in format version 2: the graphs of ``fill`` in a snapshot by ids
    whose term tables are one JSON entry per term, an expiry in it, and a log row after
    it; and the state it holds."""
    from artprof_server.kb.sqlite_log import SQLiteStore

    path = folder / "kb.sqlite3"
    kb = KnowledgeBase(SQLiteStore(path))
    kb.store.expiries[EXPIRY_KEY] = 1900000000.5
    fill(kb)
    kb.store.compact()
    late = (u("late"), P, Literal("after the snapshot"))
    kb.add([late])
    expected = state(kb)
    kb.store.close()
    connection = sqlite3.connect(path, isolation_level=None)
    try:
        chunks = connection.execute(
            "SELECT position, seq, terms FROM snapshot_chunks WHERE graph != '#expiries'"
        ).fetchall()
        for position, seq, terms in chunks:
            entries = json.dumps(version_2_entries(json.loads(terms)))
            connection.execute(
                "UPDATE snapshot_chunks SET terms = ? WHERE position = ? AND seq = ?",
                (entries, position, seq),
            )
        connection.execute("UPDATE meta SET value = '2' WHERE key = 'version'")
    finally:
        connection.close()
    return path, expected
