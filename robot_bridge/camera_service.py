"""The robot's camera as a synchronous perception service (the paper's
``comp_object_detect``): a small threaded HTTP server on 127.0.0.1.

``GET /`` (any path; ``POST`` with ``{}`` too) answers one fresh camera frame as a
Detection3DArray JSON. pybullet is not thread-safe, so every frame is taken under the
bridge's simulation lock — a request that arrives while a primitive runs waits for it.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


class CameraService:
    """Serves ``perceive()`` over HTTP until :meth:`close`."""

    def __init__(
        self,
        perceive: Callable[[], dict[str, Any]],
        host: str = "127.0.0.1",
        port: int = 0,
        advertise: str | None = None,
    ) -> None:
        """Listen on ``host:port`` (0: any free port). ``advertise`` is the base URL the
        server should call when that differs from the listening address (a container
        listening on 0.0.0.0 is reached as ``http://bridge:8090``)."""
        self._advertise = advertise.rstrip("/") if advertise else None
        handler = _handler(perceive)
        self._server = ThreadingHTTPServer((host, port), handler)
        self._server.daemon_threads = True
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="camera-service", daemon=True
        )
        self.frames = 0

    @property
    def url(self) -> str:
        if self._advertise is not None:
            return f"{self._advertise}/detections"
        host, port = self._server.server_address[:2]
        if isinstance(host, bytes):  # typeshed allows it (other address families); not ours
            host = host.decode()
        return f"http://{host}:{port}/detections"

    def start(self) -> CameraService:
        self._thread.start()
        return self

    def close(self) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)

    def __enter__(self) -> CameraService:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()


def _handler(perceive: Callable[[], dict[str, Any]]) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def do_GET(self) -> None:
            self._answer()

        def do_POST(self) -> None:
            length = int(self.headers.get("Content-Length") or 0)
            if length:
                self.rfile.read(length)  # the body ({}) carries nothing we need
            self._answer()

        def _answer(self) -> None:
            try:
                body = json.dumps(perceive()).encode()
                status = 200
            except Exception as exc:  # a failed frame is the caller's error, not a crash
                body = json.dumps({"error": "camera_failed", "message": str(exc)}).encode()
                status = 500
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format: str, *args: Any) -> None:
            return  # the server logs its perception calls; keep the bridge's output clean

    return Handler
