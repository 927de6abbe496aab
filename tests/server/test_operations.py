"""``artprof-server backup | restore | check`` as a user runs them (subprocesses), on
SQLite files and on a throwaway PostgreSQL cluster, while servers run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import httpx
import psycopg
from live_server import running_server
from rdflib import Literal, URIRef
from store_support import assert_sqlite_sound, version_1_file

from artprof_server.config import Settings
from artprof_server.kb import GRAPH_NAMES, KnowledgeBase
from artprof_server.kb.log import FORMAT_VERSION
from artprof_server.kb.postgres_log import PostgresStore
from artprof_server.kb.sqlite_log import SQLiteStore

SERVER = str(Path(sys.executable).with_name("artprof-server"))
X = "http://example.org/ops#"


def run(*args: str, **env: str) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("ARTPROF_")}
    return subprocess.run(
        [SERVER, *args], capture_output=True, text=True, timeout=120, env={**clean, **env}
    )


def triples_of(store) -> dict[str, set]:
    return {g: set(store.index(g).match(None, None, None)) for g in GRAPH_NAMES}


def test_backup_of_a_running_sqlite_server_restores_and_checks(tmp_path: Path) -> None:
    live = tmp_path / "live.sqlite3"
    settings = Settings(store="sqlite", store_path=live, ontology=[])
    with running_server(settings) as server:
        for n in range(20):
            triple = {"subject": f"{X}s{n}", "predicate": f"{X}p", "object": {"value": n}}
            assert (
                httpx.post(f"{server.url}/triples", json={"triples": [triple]}).status_code == 200
            )
        backup = tmp_path / "backup.sqlite3"
        done = run("--store", "sqlite", "--store-path", str(live), "backup", str(backup))
        assert done.returncode == 0, done.stderr
        assert "at position 20" in done.stdout
        expected = triples_of(server.services.kb.store)
    assert_sqlite_sound(backup)
    checked = run("--store", "sqlite", "--store-path", str(backup), "check")
    assert checked.returncode == 0, checked.stderr
    assert "ok — position 20" in checked.stdout and "abox 20" in checked.stdout
    assert checked.stdout.rstrip().endswith(f"store format {FORMAT_VERSION}")

    target = tmp_path / "restored" / "artprof.sqlite3"
    restored = run("restore", str(backup), ARTPROF_STORE="sqlite", ARTPROF_STORE_PATH=str(target))
    assert restored.returncode == 0, restored.stderr
    store = SQLiteStore(target)
    assert triples_of(store) == expected and store.position == 20
    store.close()
    assert_sqlite_sound(target)
    again = run("restore", str(backup), ARTPROF_STORE="sqlite", ARTPROF_STORE_PATH=str(target))
    assert again.returncode == 1 and "already holds knowledge (position 20)" in again.stderr
    forced = run(
        "restore",
        "--force",
        str(backup),
        ARTPROF_STORE="sqlite",
        ARTPROF_STORE_PATH=str(target),
    )
    assert forced.returncode == 0, forced.stderr
    refused = run("--store", "sqlite", "--store-path", str(live), "backup", str(backup))
    assert refused.returncode == 1 and "exists; a backup never overwrites" in refused.stderr


def test_check_names_what_is_wrong(tmp_path: Path) -> None:
    path = tmp_path / "kb.sqlite3"
    kb = KnowledgeBase(SQLiteStore(path))
    kb.add([(URIRef(f"{X}s{n}"), URIRef(f"{X}p"), Literal(n)) for n in range(10)])
    kb.add([(URIRef(f"{X}t"), URIRef(f"{X}p"), Literal("t"))])
    kb.store.engine.close()
    import sqlite3

    with sqlite3.connect(path) as connection:
        connection.execute("DELETE FROM log WHERE position = 1")
    done = run("--store", "sqlite", "--store-path", str(path), "check")
    assert done.returncode == 1
    assert "log row 1 is missing (the next row is 2)" in done.stderr
    missing = run("--store", "sqlite", "--store-path", str(tmp_path / "none.sqlite3"), "check")
    assert missing.returncode == 1 and "no such store file" in missing.stderr


def test_postgres_backup_restores_into_a_new_database(postgres_cluster, tmp_path: Path) -> None:
    source_url = postgres_cluster.create_database()
    kb = KnowledgeBase(PostgresStore(source_url, replica="ops", compact_batches=4))
    for n in range(10):
        kb.add([(URIRef(f"{X}s{n}"), URIRef(f"{X}p"), Literal(n))])
    kb.remove([(URIRef(f"{X}s0"), URIRef(f"{X}p"), Literal(0))])
    expected = triples_of(kb.store)
    backup = tmp_path / "pg.sqlite3"
    done = run("backup", str(backup), ARTPROF_STORE="postgres", ARTPROF_STORE_URL=source_url)
    assert done.returncode == 0, done.stderr
    assert "at position 11" in done.stdout
    assert_sqlite_sound(backup)

    target_url = postgres_cluster.create_database()
    running = KnowledgeBase(PostgresStore(target_url, replica="busy"))
    running.store.engine.report_position("busy", 0)
    refused = run("restore", str(backup), ARTPROF_STORE="postgres", ARTPROF_STORE_URL=target_url)
    assert refused.returncode == 1 and "replicas are running" in refused.stderr
    running.store.close()
    with psycopg.connect(target_url, autocommit=True) as connection:  # it stopped long ago
        connection.execute("UPDATE artprof_replicas SET seen = now() - interval '1 hour'")
    restored = run("restore", str(backup), ARTPROF_STORE="postgres", ARTPROF_STORE_URL=target_url)
    assert restored.returncode == 0, restored.stderr
    replica = PostgresStore(target_url, replica="after")
    assert triples_of(replica) == expected and replica.position == 11
    checked = run("check", ARTPROF_STORE="postgres", ARTPROF_STORE_URL=target_url)
    assert checked.returncode == 0 and "ok — position 11" in checked.stdout
    replica.close()
    kb.store.close()


def test_the_server_refuses_to_start_on_a_damaged_file_naming_the_reason(tmp_path: Path) -> None:
    path = tmp_path / "kb.sqlite3"
    kb = KnowledgeBase(SQLiteStore(path))
    kb.add([(URIRef(f"{X}s{n}"), URIRef(f"{X}p"), Literal(n)) for n in range(50)])
    kb.store.close()
    import sqlite3

    with sqlite3.connect(path) as connection:
        connection.execute(  # the snapshot's triple list cut after 40 of its 50 triples
            "UPDATE snapshot_chunks SET triples = substr(triples, 1, 12 * 40) "
            "WHERE length(triples) > 0"
        )
    done = run(
        "--port", "0", ARTPROF_STORE="sqlite", ARTPROF_STORE_PATH=str(path), ARTPROF_ONTOLOGY="[]"
    )
    assert done.returncode == 2
    assert "cannot start" in done.stderr
    assert "snapshot 1 is damaged: it holds 40 of the 50 triples it recorded" in done.stderr


def test_check_names_a_store_of_the_former_format_and_leaves_it_as_it_is(tmp_path: Path) -> None:
    path, expected = version_1_file(tmp_path)
    before = path.read_bytes()
    checked = run("--store", "sqlite", "--store-path", str(path), "check")
    assert checked.returncode == 0, checked.stderr
    assert f"abox {len(expected['abox'])}" in checked.stdout
    assert checked.stdout.rstrip().endswith("store format 1 (rewritten at the next server start)")
    assert path.read_bytes() == before


def test_a_postgres_store_of_the_former_format_is_not_backed_up(
    postgres_cluster, tmp_path: Path
) -> None:
    url = postgres_cluster.create_database()
    KnowledgeBase(PostgresStore(url, replica="new")).store.close()
    with psycopg.connect(url, autocommit=True) as connection:  # as a version 1 store says
        connection.execute("UPDATE artprof_meta SET value = '1' WHERE key = 'version'")
    done = run(
        "backup", str(tmp_path / "b.sqlite3"), ARTPROF_STORE="postgres", ARTPROF_STORE_URL=url
    )
    assert done.returncode == 1
    assert "store format version '1'; start a server of this version on it once" in done.stderr
    assert not (tmp_path / "b.sqlite3").exists()


def test_a_failed_postgres_backup_names_the_store_without_its_password(
    postgres_cluster, tmp_path: Path
) -> None:
    url = postgres_cluster.create_database()
    KnowledgeBase(PostgresStore(url, replica="new")).store.close()
    with psycopg.connect(url, autocommit=True) as connection:
        connection.execute("DELETE FROM artprof_head")
    secret = url.replace("postgres@", "postgres:s3cret@")  # trust auth: any password works
    done = run(
        "backup", str(tmp_path / "b.sqlite3"), ARTPROF_STORE="postgres", ARTPROF_STORE_URL=secret
    )
    assert done.returncode == 1 and "not an ARTProF store (no head row)" in done.stderr
    assert "s3cret" not in done.stderr and "postgres:***@" in done.stderr
    assert list(tmp_path.iterdir()) == []
