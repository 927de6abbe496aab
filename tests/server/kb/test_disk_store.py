"""DiskStore: journal, recovery, compaction, locking and failed commits, on real files."""

from __future__ import annotations

import json
import logging
import resource
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from pydantic import ValidationError
from rdflib import RDF, RDFS, BNode, Literal
from store_support import NASTY, P, X, fill, state, u

from artprof_server.config import Settings
from artprof_server.errors import StoreError
from artprof_server.kb import Batch, KnowledgeBase
from artprof_server.kb.disk import DiskStore, term_from_nt, term_to_nt
from artprof_server.services import build_services


def open_kb(path: Path, **kwargs: object) -> KnowledgeBase:
    return KnowledgeBase(DiskStore(path, **kwargs))  # type: ignore[arg-type]


def journal_lines(path: Path) -> list[str]:
    return (path / "journal.log").read_text(encoding="utf-8").splitlines()


def test_terms_round_trip_through_n_triples() -> None:
    for term in [*NASTY, u("a"), BNode("abc"), BNode()]:
        text = term_to_nt(term)
        assert "\n" not in text
        back = term_from_nt(text)
        assert back == term and type(back) is type(term)
        if isinstance(term, Literal):
            assert (str(back), back.language, back.datatype) == (
                str(term),
                term.language,
                term.datatype,
            )


@pytest.mark.parametrize("close_first", [True, False], ids=["closed", "journal-only"])
def test_reopen_gives_back_every_graph(tmp_path: Path, close_first: bool) -> None:
    kb = open_kb(tmp_path)
    shared = fill(kb)
    before = state(kb)
    assert all(before.values())
    if close_first:
        kb.store.close()
        assert journal_lines(tmp_path) == []  # close compacts
    else:
        kb.store._release_lock()  # a "crash": nothing flushed or compacted at exit
    again = open_kb(tmp_path)
    assert state(again) == before
    assert again.individuals_of(u("Fruit")) == [u("a1"), u("a2")]  # type index rebuilt
    assert (shared, P, u("a1")) in again.graph_triples("abox")
    assert (u("plan1"), u("step"), shared) in again.graph_triples("plans")
    assert (u("a1"), P, Literal("plain")) not in again.graph_triples("abox")
    assert (u("a1"), P, Literal("")) in again.graph_triples("abox")
    again.store.close()


def test_journal_line_format(tmp_path: Path) -> None:
    kb = open_kb(tmp_path)
    kb.add([(u("s"), P, Literal("v", lang="en"))])
    kb.remove([(u("s"), P, Literal("v", lang="en"))])
    kb.add([(u("s"), P, u("o"))])  # already there: nothing journaled
    kb.add([(u("s"), P, u("o"))])
    first, second, third = (json.loads(line) for line in journal_lines(tmp_path))
    assert first == {"g": "abox", "add": [[f"<{X}s>", f"<{X}p>", '"v"@en']], "del": []}
    assert second == {"g": "abox", "add": [], "del": [["abox", f"<{X}s>", f"<{X}p>", '"v"@en']]}
    assert third["add"] == [[f"<{X}s>", f"<{X}p>", f"<{X}o>"]]
    assert len(journal_lines(tmp_path)) == 3
    kb.store.close()


def test_killed_writer_loses_no_committed_batch(tmp_path: Path) -> None:
    script = textwrap.dedent(
        f"""
        import os, signal, sys
        from rdflib import Literal, URIRef
        from artprof_server.kb import KnowledgeBase
        from artprof_server.kb.disk import DiskStore
        kb = KnowledgeBase(DiskStore(sys.argv[1], fsync={True}))
        for i in range(50):
            kb.add([(URIRef("{X}s%d" % i), URIRef("{X}p"), Literal(i))])
            print(i, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == -signal.SIGKILL, done.stderr
    acknowledged = [int(n) for n in done.stdout.split()]
    assert acknowledged == list(range(50))
    kb = open_kb(tmp_path)  # the dead process's lock went with it
    for i in acknowledged:
        assert kb.contains(u(f"s{i}"), P, Literal(i))
    assert len(kb) == 50
    kb.store.close()


def test_torn_last_line_is_ignored_and_cut_off(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    kb = open_kb(tmp_path)
    kb.add([(u("s"), P, u("o1"))])
    kb.add([(u("s"), P, u("o2"))])
    kb.store._release_lock()
    journal = tmp_path / "journal.log"
    intact = journal.read_bytes()
    with journal.open("ab") as out:
        out.write(b'{"g":"abox","add":[["<http://exa')  # crash mid-write
    with caplog.at_level(logging.WARNING, logger="artprof.store.disk"):
        again = open_kb(tmp_path)
    assert "torn last line 3" in caplog.text
    assert journal.read_bytes() == intact  # truncated away
    assert set(again.objects(u("s"), P)) == {u("o1"), u("o2")}
    again.add([(u("s"), P, u("o3"))])  # appends after the intact lines
    again.store._release_lock()
    assert len(journal_lines(tmp_path)) == 3
    third = open_kb(tmp_path)
    assert set(third.objects(u("s"), P)) == {u("o1"), u("o2"), u("o3")}
    third.store.close()


def test_torn_last_line_ending_in_newline_is_ignored(tmp_path: Path) -> None:
    kb = open_kb(tmp_path)
    kb.add([(u("s"), P, u("o1"))])
    kb.store._release_lock()
    with (tmp_path / "journal.log").open("ab") as out:
        out.write(b'{"g":"abox","ad\n')
    again = open_kb(tmp_path)
    assert again.objects(u("s"), P) == [u("o1")]
    assert len(journal_lines(tmp_path)) == 1
    again.store.close()


@pytest.mark.parametrize(
    "garbage",
    [
        b"this is not json",
        b'{"g":"nope","add":[],"del":[]}',
        b'{"g":"abox","add":[["x"]],"del":[]}',
    ],
    ids=["not-json", "bad-graph", "bad-triple"],
)
def test_corrupt_middle_line_fails_loudly(tmp_path: Path, garbage: bytes) -> None:
    kb = open_kb(tmp_path)
    for i in range(4):
        kb.add([(u("s"), P, Literal(i))])
    kb.store._release_lock()
    journal = tmp_path / "journal.log"
    lines = journal.read_bytes().split(b"\n")
    lines[1] = garbage
    journal.write_bytes(b"\n".join(lines))
    with pytest.raises(StoreError, match=r"journal\.log: line 2 is corrupt") as caught:
        open_kb(tmp_path)
    assert caught.value.details["line"] == 2
    assert journal.read_bytes() == b"\n".join(lines)  # nothing was cut
    with pytest.raises(StoreError, match="line 2"):
        DiskStore(tmp_path)  # the failed open released the lock: same error, not "in use"


def test_corrupt_snapshot_fails_loudly(tmp_path: Path) -> None:
    kb = open_kb(tmp_path)
    kb.add([(u("s"), P, u("o")), (u("s"), P, u("o2"))])
    kb.store.close()
    snapshot = tmp_path / "snapshot" / "abox.nt"
    snapshot.write_text(snapshot.read_text().replace(f"<{X}o2>", "<oops"))
    with pytest.raises(StoreError, match=r"abox\.nt: line 2 is corrupt"):
        DiskStore(tmp_path)


def test_compaction_keeps_the_data_and_empties_the_journal(tmp_path: Path) -> None:
    kb = open_kb(tmp_path)
    shared = fill(kb)
    before = state(kb)
    kb.store.compact()  # type: ignore[attr-defined]
    assert (tmp_path / "journal.log").read_bytes() == b""
    assert sorted(p.name for p in (tmp_path / "snapshot").iterdir()) == [
        "abox.nt",
        "plans.nt",
        "tbox.nt",
    ]
    kb.add([(u("after"), P, shared)])  # journaled on top of the snapshot
    kb.store._release_lock()
    again = open_kb(tmp_path)
    assert state(again) == {**before, "abox": before["abox"] | {(u("after"), P, shared)}}
    again.store.close()


def test_compaction_starts_by_itself_past_the_journal_limit(tmp_path: Path) -> None:
    kb = open_kb(tmp_path, compact_bytes=2000)
    for i in range(100):
        kb.add([(u(f"s{i}"), P, Literal(f"value number {i}"))])
        assert kb.store.journal_bytes <= 2000 + 200  # type: ignore[attr-defined]
    assert (tmp_path / "snapshot" / "abox.nt").stat().st_size > 2000
    before = state(kb)
    kb.store._release_lock()
    again = open_kb(tmp_path)
    assert state(again) == before
    again.store.close()


def test_a_second_open_of_a_locked_folder_is_refused(tmp_path: Path) -> None:
    first = DiskStore(tmp_path)
    with pytest.raises(StoreError, match=r"already open by process \d+ .*two servers cannot share"):
        DiskStore(tmp_path)
    first.close()
    DiskStore(tmp_path).close()  # free again after close


def test_a_failed_write_rolls_the_batch_back(tmp_path: Path) -> None:
    kb = open_kb(tmp_path)
    kb.add([(u("s"), P, u("o"))])
    kb.add([(u("t"), RDF.type, u("Apple"))])
    before, count = state(kb), len(kb)
    size = (tmp_path / "journal.log").stat().st_size
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (size + 40, hard))  # a full disk
    try:
        with pytest.raises(StoreError, match="nothing was applied"):
            kb.add([(u(f"n{i}"), RDF.type, u("Apple")) for i in range(100)])
        with pytest.raises(StoreError):
            kb.remove([(u("s"), P, u("o"))])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old_handler)
    assert len(kb) == count and state(kb) == before
    assert kb.individuals_of(u("Apple")) == [u("t")]
    assert (tmp_path / "journal.log").stat().st_size == size  # the half line was cut off
    kb.add([(u("later"), P, u("o"))])  # the store works again
    kb.store._release_lock()
    again = open_kb(tmp_path)
    assert state(again) == {**before, "abox": before["abox"] | {(u("later"), P, u("o"))}}
    again.store.close()


def test_a_closed_store_refuses_writes(tmp_path: Path) -> None:
    kb = open_kb(tmp_path)
    kb.store.close()
    kb.store.close()  # idempotent
    with pytest.raises(StoreError, match="closed"):
        kb.add([(u("s"), P, u("o"))])
    assert len(kb) == 0


def test_settings_require_a_path_for_the_disk_store(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="ARTPROF_STORE_PATH"):
        Settings(store="disk")
    settings = Settings(store="disk", store_path=tmp_path, store_fsync=False)
    assert settings.store_path == tmp_path and not settings.store_fsync
    assert Settings().store == "memory"


def test_services_on_a_disk_store_survive_a_restart(tmp_path: Path) -> None:
    """ARTPROF_STORE=disk is the SQLite store in the folder (artprof.sqlite3), not this
    journal: a write survives restarts and loading the ontology again logs nothing."""
    from artprof_server.kb.sqlite_log import SQLiteStore

    ontology = tmp_path / "onto.ttl"
    ontology.write_text(
        f"@prefix x: <{X}> . @prefix rdfs: <{RDFS}> .\n"
        'x:Apple rdfs:subClassOf x:Fruit .\nx:Fruit rdfs:label "Fruit"@en .\n'
    )
    settings = Settings(store="disk", store_path=tmp_path / "kb", ontology=[ontology])
    services = build_services(settings)
    assert isinstance(services.kb.store, SQLiteStore)
    assert services.kb.store.engine.path == tmp_path / "kb" / "artprof.sqlite3"
    services.kb.add([(u("a1"), RDF.type, u("Apple"))])
    assert services.kb.individuals_of(u("Fruit")) == [u("a1")]
    head = services.kb.store.engine.head()
    assert head == 2  # the ontology load, then the write
    services.close()
    assert not (tmp_path / "kb" / "journal.log").exists()
    for _ in range(2):  # restarting twice: the ontology load logs nothing
        services = build_services(settings)
        assert services.kb.individuals_of(u("Fruit")) == [u("a1")]
        assert services.kb.contains(u("Fruit"), RDFS.label, Literal("Fruit", lang="en"))
        assert services.kb.store.engine.head() == head
        services.close()


def test_client_graphs_survive_restarts_and_compaction(tmp_path: Path) -> None:
    graph = "http://example.org/robot-map"
    kb = open_kb(tmp_path)
    kb.apply(Batch(create_graphs=[graph], graph_additions=[(graph, (u("a"), u("p"), u("b")))]))
    kb.apply(
        Batch(
            graph_additions=[(graph, (u("c"), u("p"), u("d"))), ("abox", (u("e"), u("p"), u("f")))]
        )
    )
    kb.store.close()
    reopened = open_kb(tmp_path)
    assert set(reopened.graph_triples(graph)) == {
        (u("a"), u("p"), u("b")),
        (u("c"), u("p"), u("d")),
    }
    assert (u("e"), u("p"), u("f")) in reopened.graph_triples("abox")
    reopened.store.compact()  # now from the snapshot under snapshot/named/
    reopened.store.close()
    again = open_kb(tmp_path)
    assert len(again.graph_triples(graph)) == 2
    again.drop_graph(graph)
    again.store.close()
    last = open_kb(tmp_path)
    assert graph not in last.graph_names()
    last.store.compact()
    assert list((tmp_path / "snapshot" / "named").glob("*.nt")) == []
    last.store.close()
