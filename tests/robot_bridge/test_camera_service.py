"""The bridge's camera as a synchronous perception service: where it listens and what
URL it gives the server."""

from __future__ import annotations

import httpx
import pytest

from artprof_bridge.camera_service import CameraService
from artprof_bridge.main import _camera_address


def _frame() -> dict:
    return {"header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "map"}, "detections": []}


def test_listening_address_is_the_url_by_default() -> None:
    service = CameraService(_frame).start()
    try:
        assert service.url.startswith("http://127.0.0.1:")
        assert httpx.get(service.url, timeout=5).json() == _frame()
    finally:
        service.close()


def test_advertised_url_is_what_the_server_is_told() -> None:
    service = CameraService(_frame, "127.0.0.1", 0, "http://bridge:8090/").start()
    try:
        assert service.url == "http://bridge:8090/detections"
    finally:
        service.close()


def test_camera_listen_option() -> None:
    assert _camera_address("0.0.0.0:8090", "http://bridge:8090") == (
        "0.0.0.0",
        8090,
        "http://bridge:8090",
    )
    assert _camera_address("127.0.0.1:0", None) == ("127.0.0.1", 0, None)
    with pytest.raises(SystemExit):
        _camera_address("nowhere", None)
