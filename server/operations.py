"""``artprof-server backup | restore | check``: operating a durable store.

The store is the one the settings name (``ARTPROF_STORE``, ``ARTPROF_STORE_PATH``,
``ARTPROF_STORE_URL``, or the ``--store*`` flags). A backup is always an SQLite store
file, whatever the engine: it opens with ``ARTPROF_STORE=sqlite`` as it is and restores
into either engine.

* ``backup OUT``: a consistent copy while servers run (SQLite's online backup; for
  PostgreSQL one repeatable-read transaction reading the newest snapshot and the rows
  after it).
* ``restore IN``: checks ``IN`` whole, then makes it the store's content (the log goes on
  from the backup's position). The target must be empty unless ``--force``; no server
  may be running on it (PostgreSQL: replicas seen in the last 10 s refuse the restore).
* ``check``: loads the store the way a server does (every snapshot triple and every log
  row decoded, counts and gaps checked; SQLite: ``PRAGMA integrity_check``) and prints
  what it holds; exit status 1 naming the problem.
"""

from __future__ import annotations

import argparse
import os
import sqlite3
import sys
from pathlib import Path

from artprof_server.config import Settings
from artprof_server.errors import StoreError
from artprof_server.kb.log import FORMAT_VERSION, LIVE_REPLICA_SECONDS, LogStore
from artprof_server.kb.postgres_log import PostgresEngine, redact
from artprof_server.kb.sqlite_log import (
    SQLiteEngine,
    connect,
    folder_database,
    initialise,
    migrate_journal,
    verify,
)

RUNNING_REPLICA_SECONDS = 10.0
assert RUNNING_REPLICA_SECONDS < LIVE_REPLICA_SECONDS


def sqlite_file(settings: Settings) -> Path:
    """The SQLite file of a ``sqlite`` store, or of a ``disk`` store's folder."""
    assert settings.store_path is not None
    if settings.store == "disk":
        return folder_database(settings.store_path)
    return settings.store_path


def open_for_reading(settings: Settings) -> LogStore:
    """The configured store loaded as a server would, without taking it over (no lock,
    no follower, nothing written)."""
    if settings.store == "postgres":
        assert settings.store_url is not None
        return LogStore(PostgresEngine(settings.store_url.get_secret_value()), upgrade=False)
    if settings.store in ("sqlite", "disk"):
        path = sqlite_file(settings)
        if not path.exists():
            raise StoreError(f"{path}: no such store file")
        return LogStore(SQLiteEngine(path, readonly=True))
    raise StoreError(f"the {settings.store} store keeps nothing to back up or check")


def check(settings: Settings) -> str:
    store = open_for_reading(settings)
    try:
        if isinstance(store.engine, SQLiteEngine):
            verify(store.engine.connection, store.engine.path, full=True)
        counts = ", ".join(f"{g} {len(store.index(g))}" for g in store.graph_names())
        rows = store.engine.head() - store._snapshot_position
        version = store.engine.format_version
        rewrite = "" if version == FORMAT_VERSION else " (rewritten at the next server start)"
        return (
            f"{store.engine.description}: ok — position {store.position}, snapshot at "
            f"{store._snapshot_position}, {rows} log rows after it; triples: {counts}; "
            f"store format {version}{rewrite}"
        )
    finally:
        store.engine.close()


def backup(settings: Settings, out: Path) -> str:
    if out.exists():
        raise StoreError(f"{out} exists; a backup never overwrites a file")
    if settings.store in ("sqlite", "disk"):
        source_path = sqlite_file(settings)
        if not source_path.exists():
            raise StoreError(f"{source_path}: no such store file")
        source = connect(source_path, readonly=True)
        target = sqlite3.connect(out)
        try:
            source.backup(target)
        finally:
            target.close()
            source.close()
    elif settings.store == "postgres":
        assert settings.store_url is not None
        _postgres_to_sqlite(settings.store_url.get_secret_value(), out)
    else:
        raise StoreError(f"the {settings.store} store keeps nothing to back up")
    target = connect(out)
    try:
        verify(target, out, full=True)
        position = target.execute("SELECT position FROM head").fetchone()[0]
    finally:
        target.close()
    return f"backed up {settings.store} store at position {position} into {out}"


def _postgres_to_sqlite(url: str, out: Path) -> None:
    """The copy is built beside ``out`` and renamed into place: a backup that fails
    leaves no file that looks like one."""
    building = out.with_name(out.name + ".partial")
    companions = [Path(f"{building}{suffix}") for suffix in ("", "-wal", "-shm")]
    for leftover in companions:
        leftover.unlink(missing_ok=True)
    try:
        _copy_postgres(url, building)
        os.replace(building, out)
    finally:
        for leftover in companions:
            leftover.unlink(missing_ok=True)


def _copy_postgres(url: str, out: Path) -> None:
    import psycopg

    target = connect(out)
    try:
        initialise(target)
        with psycopg.connect(url) as source:
            source.execute("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ, READ ONLY")
            head = source.execute("SELECT position FROM artprof_head").fetchone()
            if head is None:
                raise StoreError(f"{redact(url)}: not an ARTProF store (no head row)")
            version = source.execute(
                "SELECT value FROM artprof_meta WHERE key = 'version'"
            ).fetchone()
            if version is None or version[0] != FORMAT_VERSION:
                raise StoreError(
                    f"{redact(url)}: store format version {version and version[0]!r}; start a "
                    f"server of this version on it once (it rewrites the store as version "
                    f"{FORMAT_VERSION}), then back it up"
                )
            snapshot = source.execute(
                "SELECT position, triples FROM artprof_snapshots ORDER BY position DESC LIMIT 1"
            ).fetchone()
            since = 0
            target.execute("BEGIN")
            if snapshot is not None:
                since = snapshot[0]
                target.execute("INSERT INTO snapshots VALUES (?, ?)", snapshot)
                cursor = source.cursor(name="artprof_backup")
                cursor.execute(
                    "SELECT seq, graph, terms, triples FROM artprof_snapshot_chunks "
                    "WHERE position = %s ORDER BY seq",
                    (since,),
                )
                while rows := cursor.fetchmany(8):
                    target.executemany(
                        "INSERT INTO snapshot_chunks VALUES (?, ?, ?, ?, ?)",
                        (
                            (since, seq, graph, terms, bytes(triples))
                            for seq, graph, terms, triples in rows
                        ),
                    )
            rows = source.execute(
                "SELECT position, record FROM artprof_log WHERE position > %s ORDER BY position",
                (since,),
            ).fetchall()
            target.executemany("INSERT INTO log VALUES (?, ?)", rows)
            target.execute("UPDATE head SET position = ?", (head[0],))
            target.execute("COMMIT")
    finally:
        target.close()


def restore(settings: Settings, source_path: Path, *, force: bool) -> str:
    if not source_path.exists():
        raise StoreError(f"{source_path}: no such backup file")
    source = LogStore(SQLiteEngine(source_path, readonly=True))
    try:
        verify(source.engine.connection, source_path, full=True)  # type: ignore[attr-defined]
        if settings.store in ("sqlite", "disk"):
            target_path = sqlite_file(settings)
            engine = SQLiteEngine(target_path)  # takes the lock: no server may hold it
            try:
                if engine.head() > 0 and not force:
                    raise StoreError(
                        f"{target_path} already holds knowledge (position {engine.head()}); "
                        "restore --force replaces it"
                    )
                with connect(source_path, readonly=True) as reader:
                    reader.backup(engine.connection)
            finally:
                engine.close()
        elif settings.store == "postgres":
            assert settings.store_url is not None
            postgres = PostgresEngine(settings.store_url.get_secret_value())
            try:
                _restore_postgres(postgres, source, force=force)
            finally:
                postgres.close()
        else:
            raise StoreError(f"the {settings.store} store cannot be restored into")
        return (
            f"restored {source_path} (position {source.position}, "
            f"{sum(len(source.index(g)) for g in source.graph_names())} triples) into the "
            f"{settings.store} store"
        )
    finally:
        source.engine.close()


def _restore_postgres(engine: PostgresEngine, source: LogStore, *, force: bool) -> None:
    running = [
        r.name for r in engine.replica_positions() if r.seen_seconds_ago < RUNNING_REPLICA_SECONDS
    ]
    if running:
        raise StoreError(
            f"replicas are running on {engine.description} ({', '.join(running)}); stop them "
            "before a restore"
        )
    head = engine.begin()
    try:
        if head > 0 and not force:
            raise StoreError(
                f"{engine.description} already holds knowledge (position {head}); "
                "restore --force replaces it"
            )
        assert engine._writer is not None
        for table in ("artprof_log", "artprof_snapshot_chunks", "artprof_snapshots"):
            engine._writer.execute(f"DELETE FROM {table}")
        engine._writer.execute("DELETE FROM artprof_replicas")
        count = sum(len(source.index(g)) for g in source.graph_names()) + len(source.expiries)
        engine.write_snapshot(source.position, source.snapshot_chunks(), count)
        engine._writer.execute(
            "UPDATE artprof_head SET position = %s WHERE id = 1", (source.position,)
        )
        engine.commit()
    except BaseException:
        engine.rollback()
        raise


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="artprof-server",
        description="Operate a durable knowledge store (the one ARTPROF_STORE* names).",
    )
    parser.add_argument("--store", choices=["sqlite", "disk", "postgres"])
    parser.add_argument(
        "--store-path", type=Path, help="the sqlite store's file (disk: its folder)"
    )
    parser.add_argument("--store-url", help="postgresql://user:password@host:port/db")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("check", help="verify the store and print what it holds")
    backup_parser = commands.add_parser("backup", help="a consistent copy into an SQLite file")
    backup_parser.add_argument("out", type=Path)
    restore_parser = commands.add_parser("restore", help="replace the store by a backup")
    restore_parser.add_argument("backup", type=Path)
    restore_parser.add_argument("--force", action="store_true", help="replace a non-empty store")
    migrate_parser = commands.add_parser(
        "migrate", help="copy a JSON-lines disk store folder into a new sqlite store file"
    )
    migrate_parser.add_argument("folder", type=Path)
    args = parser.parse_args(argv)
    from pydantic import ValidationError

    from artprof_server.config import load_settings

    try:
        settings = load_settings(
            store=args.store, store_path=args.store_path, store_url=args.store_url
        )
    except ValidationError as exc:
        print(f"artprof-server {args.command}: invalid settings:\n{exc}", file=sys.stderr)
        return 2
    try:
        if args.command == "check":
            print(check(settings))
        elif args.command == "backup":
            print(backup(settings, args.out))
        elif args.command == "migrate":
            if settings.store != "sqlite" or settings.store_path is None:
                raise StoreError("migrate writes a sqlite store: give --store sqlite --store-path")
            if settings.store_path.exists():
                raise StoreError(f"{settings.store_path} exists; migrate makes a new store")
            count = migrate_journal(args.folder, settings.store_path)
            print(f"migrated {count} triples from {args.folder} into {settings.store_path}")
        else:
            print(restore(settings, args.backup, force=args.force))
    except StoreError as exc:
        print(f"artprof-server {args.command}: {exc}", file=sys.stderr)
        return 1
    return 0
