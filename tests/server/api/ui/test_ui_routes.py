"""The console's routes in-process: the page, its assets, the offline docs, the token."""

from __future__ import annotations

import re

import httpx
import pytest
from pydantic import SecretStr

from artprof_server.api.app import create_app
from artprof_server.api.ui import STATIC
from artprof_server.api.ui.feed import latest_detections
from artprof_server.config import Settings

EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["'](?:https?:)?//""", re.I)


async def test_root_redirects_to_the_console(client: httpx.AsyncClient) -> None:
    reply = await client.get("/")
    assert reply.status_code == 307
    assert reply.headers["location"] == "/ui/"
    page = await client.get("/ui/")
    assert page.status_code == 200
    assert "<title>ARTProF console</title>" in page.text


async def test_every_asset_the_page_names_is_served_locally(client: httpx.AsyncClient) -> None:
    page = (await client.get("/ui/")).text
    assets = re.findall(r"""(?:src|href)="(static/[^"]+)\"""", page)
    assert {"static/console.js", "static/console.css"} <= set(assets)
    for asset in assets:
        reply = await client.get(f"/ui/{asset}")
        assert reply.status_code == 200, asset
    for text in [page, *(p.read_text() for p in STATIC.iterdir())]:
        assert not EXTERNAL.search(text), "the console must not load anything from elsewhere"


@pytest.mark.parametrize(
    ("path", "assets"),
    [
        ("/docs", ["/docs-assets/swagger-ui-bundle.js", "/docs-assets/swagger-ui.css"]),
        ("/redoc", ["/docs-assets/redoc.standalone.js"]),
    ],
)
async def test_docs_load_their_assets_from_this_server(
    client: httpx.AsyncClient, path: str, assets: list[str]
) -> None:
    page = await client.get(path)
    assert page.status_code == 200
    assert "cdn" not in page.text.lower()
    assert "fonts.googleapis" not in page.text
    for asset in assets:
        assert asset in page.text
        reply = await client.get(asset)
        assert reply.status_code == 200
        assert len(reply.content) > 10_000  # the real bundle, not a placeholder


async def test_console_needs_no_token_but_the_api_does() -> None:
    app = create_app(Settings(api_token=SecretStr("s3cret")))
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as c:
        assert (await c.get("/ui/")).status_code == 200
        assert (await c.get("/ui/static/console.js")).status_code == 200
        assert (await c.get("/docs")).status_code == 200
        assert (await c.post("/query", json={"query": "true"})).status_code == 401
        authorised = await c.post(
            "/query", json={"query": "true"}, headers={"Authorization": "Bearer s3cret"}
        )
        assert authorised.status_code == 200


async def test_latest_detections_lists_each_object_once_newest_first(app) -> None:
    services = app.state.services
    for second, (x, label) in enumerate([(0.1, "apple"), (0.9, "cup"), (0.12, "apple")]):
        services.perception.ingest(
            {
                "header": {"stamp": {"sec": 100 + second, "nanosec": 0}, "frame_id": "map"},
                "detections": [
                    {
                        "results": [{"hypothesis": {"class_id": label, "score": 0.9}}],
                        "bbox": {
                            "center": {"position": {"x": x, "y": 0.0, "z": 0.8}},
                            "size": {"x": 0.08, "y": 0.08, "z": 0.08},
                        },
                    }
                ],
            }
        )
    rows = latest_detections(services.kb)
    assert [r["label"] for r in rows] == ["apple", "cup"]
    assert rows[0]["timestamp"] == 102.0
    assert rows[0]["position"][0] == pytest.approx(0.12)
    assert any(c.endswith("#Apple") for c in rows[0]["classes"])


def test_the_detection_feed_needs_the_token_when_the_server_has_one() -> None:
    import json

    from live_server import running_server
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    with running_server(Settings(api_token=SecretStr("s3cret"))) as live:
        url = live.url.replace("http://", "ws://") + "/ui/feed/detections"
        with connect(url) as socket, pytest.raises(ConnectionClosed) as closed:
            socket.recv(timeout=10)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 4401
        with connect(url + "?token=s3cret") as socket:
            assert json.loads(socket.recv(timeout=10)) == {"objects": []}
            httpx.post(
                live.url + "/detections",
                headers={"Authorization": "Bearer s3cret"},
                json={
                    "header": {"stamp": {"sec": 5, "nanosec": 0}, "frame_id": "map"},
                    "detections": [
                        {
                            "results": [{"hypothesis": {"class_id": "orange", "score": 0.8}}],
                            "bbox": {
                                "center": {"position": {"x": 1.0, "y": 0.0, "z": 0.7}},
                                "size": {"x": 0.07, "y": 0.07, "z": 0.07},
                            },
                        }
                    ],
                },
            ).raise_for_status()
            pushed = json.loads(socket.recv(timeout=10))
            assert [o["label"] for o in pushed["objects"]] == ["orange"]
