"""Foreground: the count of requests being answered, which background work makes way for."""

from __future__ import annotations

import threading

import pytest

from artprof_server.foreground import Foreground


def test_waiting_while_any_request_is_in_flight() -> None:
    foreground = Foreground()
    assert not foreground.waiting and foreground.in_flight == 0
    foreground.begin()
    foreground.begin()
    assert foreground.waiting and foreground.in_flight == 2
    foreground.end()
    assert foreground.waiting
    foreground.end()
    assert not foreground.waiting


def test_an_end_without_a_begin_is_refused() -> None:
    foreground = Foreground()
    with pytest.raises(RuntimeError, match="without a matching begin"):
        foreground.end()
    assert foreground.in_flight == 0


def test_threads_counting_at_once_lose_no_count() -> None:
    foreground = Foreground()

    def requests() -> None:
        for _ in range(20_000):
            foreground.begin()
            foreground.end()
        foreground.begin()

    threads = [threading.Thread(target=requests) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert foreground.in_flight == 4
