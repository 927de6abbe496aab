"""Live knowledge: subscriptions to goals whose solutions are pushed on change.

No HTTP here (the routes are :mod:`artprof_server.api.routes.events`)::

    hub = EventHub(kb, engine, queue_size=100)
    sub = hub.subscribe("rdfs_individual_of(X, artprof:'Apple')", on="change")
    sub.solutions            # the initial solutions (canonical JSON -> solution)
    sub.attach(wake)         # wake() is called (from the dispatcher thread) on news
    sub.drain()              # [{"subscription", "added", "removed"}, ...]
    hub.unsubscribe(sub.id)
"""

from artprof_server.events.dependencies import ANY, change_keys, pattern_key, read_keys
from artprof_server.events.hub import TRIGGERS, Event, EventHub, Outbox, Subscription, Trigger

__all__ = [
    "ANY",
    "TRIGGERS",
    "Event",
    "EventHub",
    "Outbox",
    "Subscription",
    "Trigger",
    "change_keys",
    "pattern_key",
    "read_keys",
]
