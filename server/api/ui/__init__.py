"""The web console at ``/ui`` and the offline API docs, served by the server itself.

Everything the page needs ships in this package (``static/``): no CDN, nothing fetched
at run time, so the console and ``/docs`` / ``/redoc`` work on a closed robot network.
The page and its assets need no token; the API calls it makes carry the one the user
types in (kept in the browser's local storage) when the server asks for one.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from artprof_server.api.ui.docs import install_offline_docs
from artprof_server.api.ui.feed import DetectionFeed, install_detection_feed

STATIC = Path(__file__).parent / "static"
UI_PATH = "/ui"

__all__ = ["STATIC", "UI_PATH", "DetectionFeed", "install_ui"]


def install_ui(app: FastAPI) -> None:
    """Mount the console (``/ui``, ``GET /`` redirects there), its detection feed and
    the offline docs on ``app`` (created with ``docs_url=None, redoc_url=None``)."""

    @app.get("/", include_in_schema=False)
    async def root() -> RedirectResponse:
        return RedirectResponse(f"{UI_PATH}/", status_code=307)

    @app.get(UI_PATH, include_in_schema=False)
    async def console_without_slash() -> RedirectResponse:
        return RedirectResponse(f"{UI_PATH}/", status_code=307)

    @app.get(f"{UI_PATH}/", include_in_schema=False)
    async def console() -> FileResponse:
        # no-cache: a new server version's page is never mixed with an old script.
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    app.mount(f"{UI_PATH}/static", StaticFiles(directory=STATIC), name="ui-static")
    install_detection_feed(app, f"{UI_PATH}/feed/detections")
    install_offline_docs(app)
