"""The OpenAPI document as the committed contract (``client/openapi.json``).

One serialisation (pretty-printed, sorted keys, trailing newline), shared with the
AsyncAPI document (:mod:`artprof_server.api.asyncapi`), so that a committed file and a
fresh export compare byte for byte, and a diff of it reads as an API change.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from artprof_server.config import Settings

# The contract documents the bearer-token scheme: a server started without
# tokens simply does not ask for it (and its live /openapi.json omits it).
CONTRACT_SETTINGS: dict[str, Any] = {"tokens": {"contract": "admin"}}


def openapi_document(settings: Settings | None = None) -> dict[str, Any]:
    """The app's OpenAPI document, by default as the contract has it: with a token set,
    so that the security scheme is documented; nothing else depends on settings."""
    # Imported here so that importing this module stays cheap (no FastAPI app at import).
    from artprof_server.api.app import create_app

    app = create_app(settings if settings is not None else Settings(**CONTRACT_SETTINGS))
    try:
        return app.openapi()
    finally:
        app.state.services.close()


def render_document(document: dict[str, Any]) -> str:
    """The committed text of a contract ``document`` (OpenAPI or AsyncAPI): indent 2,
    sorted keys, UTF-8, final newline."""
    return json.dumps(document, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def write_openapi(path: str | Path) -> None:
    """Write the current OpenAPI document to ``path`` (the contract's one serialisation)."""
    Path(path).write_text(render_document(openapi_document()), encoding="utf-8")
