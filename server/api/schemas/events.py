"""Schemas of live subscriptions: the WebSocket ``/events`` messages and the
Server-Sent Events of ``/subscriptions``.

Requests are strict models; the messages the server sends are documented models (the
hub builds them as plain JSON on the hot path, in exactly these shapes).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, RootModel

from artprof_server.api.schemas.common import StrictModel

Solution = dict[str, Any]

_GOAL = "rdfs_individual_of(X, artprof:'Apple')"
_SOLUTIONS = (
    "Solutions in the encoding of runQuery (json_prolog): atoms and IRIs as strings, "
    'numbers as numbers, lists as arrays, compounds as {"term": [functor, args...]}.'
)


class SubscribeSpec(StrictModel):
    """What to watch: a goal, and when to be told."""

    query: str = Field(min_length=1, description="A Prolog goal, e.g. " + _GOAL)
    on: Literal["change", "true", "false", "toggle"] = Field(
        default="change",
        description="change: every change of the solution set (added/removed solutions); "
        "true / false: when the goal starts / stops having solutions; toggle: both.",
    )
    once: bool = Field(default=False, description="End the subscription after its first event.")

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        json_schema_extra={"examples": [{"query": _GOAL, "on": "change", "once": False}]},
    )


class SubscribeMessage(StrictModel):
    """WebSocket, client to server: open a subscription (answered by ``Subscribed``)."""

    subscribe: SubscribeSpec

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        json_schema_extra={"examples": [{"subscribe": {"query": _GOAL, "on": "true"}}]},
    )


class UnsubscribeMessage(StrictModel):
    """WebSocket, client to server: end one subscription (answered by ``Unsubscribed``)."""

    unsubscribe: str = Field(description="The id a Subscribed message gave.")


class ClientMessage(RootModel[SubscribeMessage | UnsubscribeMessage]):
    """Every message a client may send on the ``/events`` WebSocket."""


class Subscribed(BaseModel):
    """A subscription is open. Its current state comes with it; events report changes
    from that state on."""

    subscribed: str = Field(description="The subscription's id (events carry it).")
    query: str
    on: Literal["change", "true", "false", "toggle"]
    once: bool
    holds: bool = Field(description="Whether the goal has solutions now.")
    solutions: list[Solution] = Field(description="Its solutions now. " + _SOLUTIONS)


class Unsubscribed(BaseModel):
    unsubscribed: str = Field(description="The id of the subscription that ended.")


class SolutionsChanged(BaseModel):
    """``on: change``: a write changed the solution set."""

    subscription: str
    added: list[Solution] = Field(description="Solutions that appeared. " + _SOLUTIONS)
    removed: list[Solution] = Field(description="Solutions that are gone.")
    ended: bool | None = Field(
        default=None, description="True on the last event of a once subscription."
    )


class HoldsChanged(BaseModel):
    """``on: true / false / toggle``: the goal started or stopped having solutions."""

    subscription: str
    holds: bool
    ended: bool | None = Field(
        default=None, description="True on the last event of a once subscription."
    )


class EventsLost(BaseModel):
    """The subscriber did not keep up: its queue overflowed and the events in it were
    dropped. This carries the whole current state instead; later events report changes
    from it."""

    subscription: str
    lost: Literal[True]
    holds: bool
    solutions: list[Solution] = Field(description="The current solutions. " + _SOLUTIONS)
    ended: bool | None = None


class SubscriptionEnded(BaseModel):
    """The subscription ended because its goal failed with an error when re-evaluated
    (e.g. the time limit); the error body's code and message are carried."""

    subscription: str
    ended: Literal[True]
    error: str
    message: str


class SubscriptionEvent(
    RootModel[SolutionsChanged | HoldsChanged | EventsLost | SubscriptionEnded]
):
    """One event of a subscription (a WebSocket message, or one Server-Sent Event's
    ``data``)."""


class SocketError(BaseModel):
    """WebSocket, server to client: a message that could not be carried out (the
    socket stays open); the body of an HTTP error."""

    error: str
    message: str
    details: dict[str, Any] = Field(default_factory=dict)


class ServerMessage(RootModel[Subscribed | Unsubscribed | SubscriptionEvent | SocketError]):
    """Every message the server sends on the ``/events`` WebSocket."""
