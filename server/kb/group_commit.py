"""Group commit: writers waiting at once share one store transaction and one disk sync.

On a durable store every acknowledged write is committed first (one sync of the
SQLite WAL, one PostgreSQL commit), and the knowledge base's write lock is held until
then, so readers never see a batch that is not durable yet. One writer at a time is
therefore bound by the sync: about 70 writes/s measured (``bench/README.md``). Here a
writer puts its batch in a queue and takes the write lock; whoever gets the lock
applies *every* batch queued by then, in queue order, each as its own log row, and
commits them in one transaction. The others find their batch done when they get the
lock in turn, and return its answer. So:

* each batch is acknowledged only after the transaction holding it committed;
* the log's order is the order of application (rows ``n, n + 1, ...`` of one group);
* a batch refused on its own (a graph that does not exist, a non-finite number) gets
  its error and changes nothing; the other batches of the group go on — the batch was
  checked against the state the batches before it in the group left, as it would have
  been alone;
* when the commit fails, every batch of the group is undone in memory and each writer
  gets :class:`StoreError` (503), as one writer alone would.

Listeners and batch hooks see the batches after the commit, in order, still under the
write lock. A batch that drops a graph is committed alone (dropping cannot be undone
inside a group). The role check of a write runs in the writer's own thread before it
queues (the thread applying the group may run with another role).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from threading import get_ident
from typing import TYPE_CHECKING

from artprof_server.errors import StoreError
from artprof_server.kb.batches import AtomicWrite, Batch, ChangeSummary

if TYPE_CHECKING:
    from artprof_server.kb.knowledge_base import KnowledgeBase


@dataclass
class _Ticket:
    """One writer's batch in the queue, and its answer once its group is done."""

    batch: Batch
    done: bool = False
    summary: ChangeSummary | None = None
    error: BaseException | None = None


class GroupCommit:
    """The queue of batches waiting for the write lock of one knowledge base."""

    def __init__(self, kb: KnowledgeBase) -> None:
        self._kb = kb
        self._queue: list[_Ticket] = []
        self._changed = threading.Condition(threading.Lock())  # guards the queue
        self._leading = False  # a writer is applying a group (or waits for the lock)
        # how many groups committed, and how many batches they held (metrics, bench)
        self.groups = 0
        self.grouped_batches = 0

    def submit(self, batch: Batch) -> ChangeSummary:
        """Apply ``batch`` with whatever else is queued; return once it is committed.

        One writer at a time leads: it takes the write lock and applies the queue.
        The others wait on a condition (not on the write lock, so that a writer whose
        batch is done returns without queueing for the lock again, and the next
        leader finds every batch queued meanwhile); when the leader is done, a writer
        whose batch is still queued leads the next group."""
        ticket = _Ticket(batch)
        if _holds(self._kb.lock):
            # Inside a block holding the write lock (``load``): waiting for another
            # leader would wait for this thread, and the block computed its batch for
            # this moment: it commits alone, here.
            self._apply_group([ticket])
        else:
            with self._changed:
                self._queue.append(ticket)
            while True:
                with self._changed:
                    while not ticket.done and self._leading:
                        self._changed.wait()
                    if ticket.done:
                        break
                    self._leading = True
                try:
                    with self._kb.lock:
                        with self._changed:
                            tickets, self._queue = self._queue, []
                        self._apply_group(tickets)
                finally:
                    with self._changed:
                        self._leading = False
                        self._changed.notify_all()
        if ticket.error is not None:
            raise ticket.error
        assert ticket.summary is not None
        return ticket.summary

    def _apply_group(self, tickets: list[_Ticket]) -> None:
        """Apply the batches in order and commit them as one group (under the write
        lock); each ticket gets its answer."""
        kb = self._kb
        store = kb.store
        section = AtomicWrite(get_ident())
        committed = False
        try:
            store.begin_write()
            kb._atomic = section
            try:
                for ticket in tickets:
                    try:
                        ticket.summary = kb._apply(ticket.batch, record=True, checked=True)
                    except Exception as exc:  # this batch alone is refused
                        ticket.error = exc
            finally:
                kb._atomic = None
            rows = 0
            for (batch, added, removed), expiries in zip(
                section.applied, section.expiries_each, strict=True
            ):
                if added or removed or expiries or batch.create_graphs:
                    store.append(added, removed, expiries, created=batch.create_graphs)
                    rows += 1
            if rows:
                store.commit_appended()
            committed = True
            self.groups += 1
            self.grouped_batches += len(tickets)
        except Exception as exc:
            kb._undo(section)
            for ticket in tickets:
                if ticket.error is None:
                    ticket.summary = None
                    ticket.error = _store_failure(exc)
        finally:
            store.abort_write()  # a no-op once committed
            for ticket in tickets:
                if ticket.error is None and ticket.summary is None:  # BaseException
                    ticket.error = StoreError("the write was interrupted, nothing was applied")
            try:  # listeners see the batches before their writers return, as alone
                if committed:
                    kb._notify(section)
            finally:
                with self._changed:
                    for ticket in tickets:
                        ticket.done = True
                    self._changed.notify_all()


def _store_failure(cause: Exception) -> StoreError:
    """The error each writer of a failed group gets (one instance per writer: the same
    exception raised in several threads would share its traceback)."""
    error = StoreError(f"the store could not record the change, nothing was applied: {cause}")
    error.__cause__ = cause
    return error


def _holds(lock: object) -> bool:
    """Whether the calling thread holds ``lock`` (a ``threading.RLock``)."""
    is_owned = getattr(lock, "_is_owned", None)
    return bool(is_owned()) if is_owned is not None else False
