"""Detections from a ROS topic to the server: a bounded queue, one sender thread, batches.

The topic callback only converts the message and calls :meth:`DetectionForwarder.submit`;
a sender thread talks to the server:

* one message waiting → ``POST /detections`` (through the ``artprof`` client);
* several waiting (they arrive faster than the server answers) → one **batch**: all of
  them (up to ``max_batch``) written at once to the server's ``/detections/stream``
  WebSocket and then the replies read, one per message, in order. Messages are never
  merged into one Detection3DArray: the server treats one message as one frame (its
  detections are distinct objects), so merging two frames would double the objects.
* the queue is bounded (``queue_size``): when it is full the **oldest** message is
  dropped — counted in ``dropped`` and logged as a warning — so memory stays bounded and
  the newest view of the world wins. Messages the server refuses (4xx, or ``ok: false``
  on the stream) are counted in ``rejected`` and logged; none disappears silently.
* a server that cannot be reached keeps its batch at the head of the queue and is
  retried with a growing pause (at most ``max_backoff`` seconds).
"""

from __future__ import annotations

import contextlib
import json
import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from websockets.exceptions import WebSocketException
from websockets.sync.client import ClientConnection, connect

from artprof import Prolog, PrologException, TransportError

logger = logging.getLogger("artprof_ros.detections")

WARN_INTERVAL = 5.0
"""Seconds between two warnings of the same kind (each warning says how many since)."""


@dataclass
class ForwarderStats:
    received: int = 0
    forwarded: int = 0
    dropped: int = 0
    rejected: int = 0
    unknown_class_ids: int = 0
    batches: int = 0
    queued: int = 0


class _Throttled:
    """A warning logged at most every WARN_INTERVAL seconds, with the count since."""

    def __init__(self, log: Callable[[str], None]) -> None:
        self._log = log
        self._last = -float("inf")
        self._pending = 0

    def __call__(self, text: str) -> None:
        self._pending += 1
        now = time.monotonic()
        if now - self._last >= WARN_INTERVAL:
            extra = f" ({self._pending} since the last warning)" if self._pending > 1 else ""
            self._log(text + extra)
            self._last = now
            self._pending = 0


def stream_url(base_url: str) -> str:
    """The server's detection stream (``ws(s)://.../detections/stream``)."""
    scheme, _, rest = base_url.partition("://")
    return ("wss" if scheme == "https" else "ws") + "://" + rest.rstrip("/") + "/detections/stream"


class DetectionForwarder:
    """Forward Detection3DArray JSON messages to the server (see the module docstring)."""

    def __init__(
        self,
        prolog: Prolog,
        *,
        token: str | None = None,
        queue_size: int = 1000,
        max_batch: int = 100,
        max_backoff: float = 5.0,
        stream_timeout: float = 30.0,
    ) -> None:
        if queue_size < 1 or max_batch < 1:
            raise ValueError("queue_size and max_batch must be at least 1")
        self._prolog = prolog
        self._token = token
        self.queue_size = queue_size
        self.max_batch = max_batch
        self._max_backoff = max_backoff
        self._stream_timeout = stream_timeout
        self._queue: deque[dict[str, Any]] = deque()
        self._cond = threading.Condition()
        self._stats = ForwarderStats()
        self._stopping = False
        self._busy = False
        self._thread: threading.Thread | None = None
        self._stream: ClientConnection | None = None
        self._stream_exit = contextlib.ExitStack()
        self._warn_drop = _Throttled(logger.warning)
        self._warn_reject = _Throttled(logger.warning)
        self._warn_unknown = _Throttled(logger.warning)
        self._warn_unreachable = _Throttled(logger.warning)

    # --- the topic side ----------------------------------------------------------

    def submit(self, message: dict[str, Any], unknown_class_ids: list[int] | None = None) -> None:
        """Queue one message (dropping the oldest when the queue is full)."""
        with self._cond:
            self._stats.received += 1
            if unknown_class_ids:
                self._stats.unknown_class_ids += len(unknown_class_ids)
                self._warn_unknown(
                    f"class ids without a label in --labels: {sorted(set(unknown_class_ids))}; "
                    f"those hypotheses were left out ({self._stats.unknown_class_ids} so far)"
                )
            if len(self._queue) >= self.queue_size:
                self._queue.popleft()
                self._stats.dropped += 1
                self._warn_drop(
                    f"detection queue full ({self.queue_size} messages): dropped the oldest "
                    f"({self._stats.dropped} dropped so far)"
                )
            self._queue.append(message)
            self._cond.notify()

    def stats(self) -> ForwarderStats:
        with self._cond:
            return ForwarderStats(**{**asdict(self._stats), "queued": len(self._queue)})

    # --- the sender ----------------------------------------------------------------

    def start(self) -> DetectionForwarder:
        self._thread = threading.Thread(target=self._run, name="detections", daemon=True)
        self._thread.start()
        return self

    def flush(self, timeout: float) -> bool:
        """Wait until every queued message has been sent (or refused); False on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._queue or self._busy:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(min(remaining, 0.1))
        return True

    def stop(self, timeout: float = 5.0) -> None:
        """Send what is queued (for up to ``timeout`` seconds), then stop."""
        self.flush(timeout)
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout)
        self._close_stream()

    def _take_batch(self) -> list[dict[str, Any]] | None:
        with self._cond:
            while not self._queue and not self._stopping:
                self._cond.wait()
            if self._stopping:
                return None
            batch = [self._queue.popleft() for _ in range(min(self.max_batch, len(self._queue)))]
            self._busy = True
            return batch

    def _put_back(self, batch: list[dict[str, Any]]) -> None:
        """Return an unsent batch to the head of the queue, dropping (and counting) what
        no longer fits."""
        with self._cond:
            room = self.queue_size - len(self._queue)
            keep = batch[-room:] if room > 0 else []
            lost = len(batch) - len(keep)
            if lost:
                self._stats.dropped += lost
                self._warn_drop(
                    f"detection queue full while the server was unreachable: dropped the "
                    f"oldest {lost} ({self._stats.dropped} dropped so far)"
                )
            self._queue.extendleft(reversed(keep))

    def _run(self) -> None:
        backoff = 0.1
        while True:
            batch = self._take_batch()
            if batch is None:
                return
            try:
                if len(batch) == 1:
                    self._post(batch[0])
                else:
                    self._send_stream(batch)
                backoff = 0.1
            except (TransportError, OSError, WebSocketException, TimeoutError) as exc:
                self._close_stream()
                self._put_back(batch)
                self._warn_unreachable(f"cannot reach the server ({exc}); retrying")
                time.sleep(backoff)
                backoff = min(backoff * 2, self._max_backoff)
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()

    def _count(self, *, forwarded: int = 0, rejected: int = 0) -> None:
        with self._cond:
            self._stats.forwarded += forwarded
            self._stats.rejected += rejected
            self._stats.batches += 1

    def _reject(self, text: str) -> None:
        self._warn_reject(f"the server refused a detection message: {text}")

    def _post(self, message: dict[str, Any]) -> None:
        try:
            self._prolog.post_detections(message)
        except TransportError:
            raise
        except PrologException as exc:
            self._count(rejected=1)
            self._reject(f"{exc.code}: {exc.message} {exc.details or ''}".strip())
            return
        self._count(forwarded=1)

    def _open_stream(self) -> ClientConnection:
        if self._stream is None:
            headers = {"Authorization": f"Bearer {self._token}"} if self._token else None
            # Kept open across batches; entered as a context manager (what websockets
            # asks for) and left in _close_stream.
            self._stream_exit = contextlib.ExitStack()
            self._stream = self._stream_exit.enter_context(
                connect(
                    stream_url(self._prolog.base_url),
                    additional_headers=headers,
                    open_timeout=self._stream_timeout,
                    max_size=None,
                )
            )
        return self._stream

    def _close_stream(self) -> None:
        if self._stream is not None:
            self._stream = None
            try:
                self._stream_exit.close()
            except (OSError, WebSocketException):
                logger.debug("closing the detection stream failed", exc_info=True)

    def _send_stream(self, batch: list[dict[str, Any]]) -> None:
        stream = self._open_stream()
        for message in batch:
            stream.send(json.dumps(message))
        forwarded = rejected = 0
        for _ in batch:
            reply = json.loads(stream.recv(timeout=self._stream_timeout))
            if reply.get("ok"):
                forwarded += 1
            else:
                rejected += 1
                self._reject(f"{reply.get('error')}: {reply.get('message')} {reply.get('details')}")
        self._count(forwarded=forwarded, rejected=rejected)
