"""Dynamic task planning (§5 of the paper). See README.md beside this file.

* :mod:`.algorithm` — Algorithm 1 as a pure, resumable core (no HTTP, no rdflib).
* :mod:`.tasks` — task instantiation: roles and steps of a task class (§5.2).
* :mod:`.knowledge` — the Domain over the knowledge base and ``rules/planning.pl``.
* :mod:`.planner` — :class:`Planner`: independent plans, results, effects.
"""

from artprof_server.planning.algorithm import (
    Candidate,
    Condition,
    Domain,
    Outcome,
    PlanResult,
    Step,
    plan,
)
from artprof_server.planning.planner import Planner

__all__ = [
    "Candidate",
    "Condition",
    "Domain",
    "Outcome",
    "PlanResult",
    "Planner",
    "Step",
    "plan",
]
