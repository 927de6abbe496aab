"""Read-your-writes across replicas of a shared knowledge log (HTTP side).

On a log store (sqlite, disk, postgres) every response carries
``ARTProF-Log-Position: N``, the last log position this replica had applied when it
answered (after a write: at least that write's position). A client that sends
``ARTProF-Read-After: N`` on a later request, to any replica, is answered only after
that replica has applied position ``N`` (it catches up from the log at once instead of
waiting for the notification); past ``ARTPROF_STORE_READ_AFTER_TIMEOUT`` the answer is
503. The Python client does both by itself. On the memory store neither header is used.
"""

from __future__ import annotations

from starlette.concurrency import run_in_threadpool
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from artprof_server.api.errors import error_response
from artprof_server.errors import StoreError
from artprof_server.kb.log import LogStore

LOG_POSITION_HEADER = "ARTProF-Log-Position"
READ_AFTER_HEADER = "ARTProF-Read-After"
_READ_AFTER = READ_AFTER_HEADER.lower().encode()


class ReadYourWrites:
    """ASGI middleware: wait for ``ARTProF-Read-After``, report ``ARTProF-Log-Position``."""

    def __init__(self, app: ASGIApp, store: LogStore, timeout: float) -> None:
        self.app = app
        self.store = store
        self.timeout = timeout

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        wanted = next((v for k, v in scope["headers"] if k == _READ_AFTER), None)
        if wanted is not None:
            text = wanted.decode("latin-1").strip()
            if not text.isdigit():
                response = error_response(
                    400,
                    "invalid_input",
                    f"header {READ_AFTER_HEADER} must be a log position (a whole number "
                    f"from {LOG_POSITION_HEADER}), got {text!r}",
                    {"header": READ_AFTER_HEADER},
                )
                await response(scope, receive, send)
                return
            position = int(text)
            problem = None
            if position > self.store.position:
                try:
                    reached = await run_in_threadpool(self.store.wait_for, position, self.timeout)
                except StoreError as exc:
                    problem = f"cannot read the knowledge log to reach position {position}: {exc}"
                else:
                    if not reached:
                        problem = (
                            f"this replica reached log position {self.store.position}, not "
                            f"{position}, within {self.timeout} s; try again or another replica"
                        )
            if problem is not None:
                response = error_response(
                    503,
                    "store_unavailable",
                    problem,
                    {"position": self.store.position, "wanted": position},
                )
                await response(scope, receive, send)
                return

        async def send_with_position(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                headers.append(
                    (LOG_POSITION_HEADER.lower().encode(), str(self.store.position).encode())
                )
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, send_with_position)
