"""Algorithm 1 of the paper (dynamic task planning, §5.3) as a small pure planning core.

No HTTP, no rdflib: the core knows actions only through a :class:`Domain`, and talks to
the executor (the robot) through a resumable generator::

    run = plan(domain, task_actions, max_depth=2, retries=3)
    step = next(run)                      # the first Step to execute
    while True:
        outcome = robot.execute(step)     # SUCCEEDED or FAILED
        try:
            step = run.send(outcome)      # the next Step ...
        except StopIteration as stop:
            result = stop.value           # ... or the PlanResult
            break

The paper's pseudo-code, ``fun(T, T', len)``::

    if len >= MAXLEN: return
    for a in T:
      if a not in T':
        if a cannot execute:
          PS = getPreActionsList(a)
          for P in PS: S = P + [a]; T'.append(a); fun(S, T', len+1); if a achieved: break
        else: actionExe(a)
      else:
        if a can execute: actionExe(a)

Semantics, as implemented here:

* **Can execute** means ``domain.unmet(a) is None``; otherwise ``unmet`` names the first
  failing precondition. **Achieved** is ``domain.achieved(a)`` (an action the executor
  reported as succeeded).
* **Depth.** The task's own action list is depth 0. A pre-action sequence inserted for an
  action at depth ``d`` is at depth ``d + 1``; the action it was inserted for keeps its
  own depth ``d`` (it is re-tried at the end of the sequence, ``S = P + [a]``). A sequence
  at a depth greater than ``max_depth`` (MAXLEN) is not explored: with MAXLEN = 2 the
  depth-2 pre-actions still run (the paper's Fig. 11 text), depth 3 is cut. The paper's
  entry guard ``len >= MAXLEN`` is this rule with ``len`` counted from 1 for the task.
* **T'** (``visited``) is shared by the whole plan: an action whose pre-actions have been
  expanded once is never expanded again, only executed when it has become executable.
  This is what makes the recursion terminate on cyclic knowledge.
* **actionExe(a)** issues a :class:`Step`; when the executor reports a failure and the
  action still meets its preconditions it is issued again, at most ``retries`` more
  times (the paper re-executes "by default"; we bound it).
* **Success / failure.** A plan succeeds when every depth-0 action is achieved. When a
  depth-0 action is not achieved after all its candidates the plan fails at once with
  a reason naming the unmet condition, every candidate tried (with why each did not
  work) and every candidate cut by MAXLEN.

Refinements of the pseudo-code (documented deviations):

* Inside an inserted sequence, an action that is not achieved abandons the rest of
  that sequence (the candidate failed; the caller tries its next candidate). The paper
  loops on, which could execute later pre-actions whose purpose is already lost.
* An executable action that fails and *no longer* meets its preconditions (the apple
  rolled out of reach) falls through to the pre-action branch if it has not been
  expanded yet, instead of being given up.
* An action already achieved is skipped.
* Before a candidate is explored ``domain.enter(candidate, depth)`` lets the domain
  materialise its actions (candidates cut by MAXLEN are never entered).

A world that changes during execution (beyond the paper):

* getPreActionsList is asked again before each candidate, for the condition unmet
  *now* (it may have changed: the apple is seen, but out of reach); the first proposal
  not yet tried for this action is taken. Proposals are told apart by their reason and
  the description of their actions.
* When the candidate tried last fully succeeded, its condition is unmet again and it is
  proposed again, the world undid it (the apple was moved away): it is re-tried, at
  most ``retries`` times per action, its reason saying so.
* Before a pre-action runs, the conditions it serves (``purposes``: its own action's
  and those further up) are checked; if one holds now, it is dropped
  (``domain.drop(action, why)``) instead of executed.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Generator, Hashable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Generic, Protocol, TypeVar

__all__ = [
    "Candidate",
    "Condition",
    "Domain",
    "Failure",
    "Outcome",
    "PlanResult",
    "PlanRun",
    "Step",
    "plan",
]

A = TypeVar("A", bound=Hashable)


@dataclass(frozen=True)
class Condition:
    """An unmet precondition: ``text`` for people (``within_reach(plate_1)``), ``term``
    for the domain (whatever it needs to find pre-actions for it)."""

    text: str
    term: object = None
    evidence: str = ""
    """What the knowledge says about why it is unmet (``absent(plate_1, ...)``), shown
    after the text; not part of the condition's identity."""

    def __str__(self) -> str:
        return f"{self.text} [{self.evidence}]" if self.evidence else self.text


@dataclass(frozen=True)
class Candidate(Generic[A]):
    """One pre-action sequence proposed for an unmet condition (getPreActionsList), with
    the reason it was proposed (which rule or prior)."""

    actions: tuple[A, ...]
    reason: str


class Outcome(enum.Enum):
    SUCCEEDED = "succeeded"
    FAILED = "failed"


@dataclass(frozen=True)
class Step(Generic[A]):
    """Execute ``action`` now. ``reason`` says why it is in the plan; ``attempt`` is 1
    for the first execution, 2 for the first retry, ..."""

    action: A
    reason: str
    depth: int
    attempt: int = 1


@dataclass
class Failure(Generic[A]):
    """Why an action was not achieved (a tree: tried candidates carry their own)."""

    action: A
    description: str
    condition: Condition | None = None
    tried: list[tuple[Candidate[A], Failure[A] | None]] = field(default_factory=list)
    cut: list[Candidate[A]] = field(default_factory=list)
    attempts: int = 0
    note: str = ""
    expanded: bool = False  # its pre-action candidates were looked up

    def explain(self, describe: Callable[[A], str], indent: int = 0) -> str:
        """A readable multi-line explanation."""
        pad = "  " * indent
        lines = [f"{pad}{self.description}"]
        if self.expanded and not self.tried and not self.cut and self.condition is not None:
            lines.append(f"{pad}  no pre-action candidate for {self.condition}")
        for candidate, sub in self.tried:
            seq = ", ".join(describe(a) for a in candidate.actions)
            lines.append(f"{pad}  tried [{seq}] ({candidate.reason})")
            if sub is not None:
                lines.append(sub.explain(describe, indent + 2))
        for candidate in self.cut:
            seq = ", ".join(describe(a) for a in candidate.actions)
            lines.append(f"{pad}  not explored, deeper than MAXLEN: [{seq}] ({candidate.reason})")
        if self.note:
            lines.append(f"{pad}  {self.note}")
        return "\n".join(lines)


@dataclass(frozen=True)
class PlanResult(Generic[A]):
    succeeded: bool
    reason: str
    failure: Failure[A] | None = None


class Domain(Protocol[A]):
    """What Algorithm 1 needs to know about actions."""

    def unmet(self, action: A) -> Condition | None:
        """The first precondition of ``action`` that does not hold now; None when the
        action can execute."""

    def pre_actions(self, action: A, unmet: Condition) -> Iterable[Candidate[A]]:
        """getPreActionsList: candidate sequences that may make ``unmet`` hold, in the
        order they are to be tried."""

    def achieved(self, action: A) -> bool:
        """True once ``action`` has been executed successfully."""

    def enter(self, candidate: Candidate[A], depth: int, parent: A) -> None:
        """Called before the actions of ``candidate`` (at ``depth``, inserted for
        ``parent``) are explored; a domain may materialise them here."""

    def describe(self, action: A) -> str:
        """A short human-readable name (``NavigatingTo_001(plate_1)``)."""

    def drop(self, action: A, reason: str) -> None:
        """``action`` (an entered pre-action) will not be executed: the condition it
        was inserted for holds already (``reason`` says so)."""


PlanRun = Generator[Step[A], Outcome, PlanResult[A]]
_Run = Generator[Step[A], Outcome, "Failure[A] | None"]


class _Planner(Generic[A]):
    def __init__(self, domain: Domain[A], max_depth: int, retries: int) -> None:
        self.domain = domain
        self.max_depth = max_depth
        self.retries = retries
        self.visited: set[A] = set()  # the paper's T'
        # (action, its unmet condition) for every pre-action sequence being run, outermost
        # first: what the pre-actions now running are for.
        self.purposes: list[tuple[A, Condition]] = []
        self.dropped: set[A] = set()

    # Each generator below returns None when everything it was given was achieved, or
    # the Failure of the first action that was not.

    def sequence(self, items: Sequence[tuple[A, int, str]]) -> _Run[A]:
        """Run ``(action, depth, reason)`` items in order (the body of ``fun``)."""
        for action, depth, reason in items:
            failure = yield from self.achieve(action, depth, reason)
            if failure is not None:
                return failure
        return None

    def obsolete(self) -> str | None:
        """Why a pre-action about to run is no longer needed: the condition it was
        inserted for (or one it serves further up) holds now — the world changed
        (someone put the apple in view). None while every purpose is still unmet."""
        for owner, condition in reversed(self.purposes):
            now = self.domain.unmet(owner)
            if now is None or now.text != condition.text:
                after = f"; {now} is unmet now" if now is not None else ""
                return (
                    f"dropped before it was executed: {condition} (for "
                    f"{self.domain.describe(owner)}) holds now{after}"
                )
        return None

    def achieve(self, action: A, depth: int, reason: str) -> _Run[A]:
        domain = self.domain
        if domain.achieved(action):
            return None
        if self.purposes:
            why_not = self.obsolete()
            if why_not is not None:
                domain.drop(action, why_not)
                self.dropped.add(action)
                return None
        attempts = 0
        if action in self.visited:
            # Re-tried at the end of its own pre-action sequence (S = P + [a]).
            condition = domain.unmet(action)
            if condition is None:
                attempts, ok = yield from self.execute(action, depth, reason)
                if ok:
                    return None
                condition = domain.unmet(action)
            failure = self._failure(action, condition, attempts, still=True)
            if (
                condition is not None
                and next(iter(domain.pre_actions(action, condition)), None) is None
            ):
                failure.note = f"no pre-action candidate for {condition}"
            return failure
        condition = domain.unmet(action)
        if condition is None:
            attempts, ok = yield from self.execute(action, depth, reason)
            if ok:
                return None
            condition = domain.unmet(action)
            if condition is None:  # still executable, but out of retries
                return self._failure(action, None, attempts)
        # a cannot execute: try each pre-action sequence in turn.
        self.visited.add(action)
        failure = self._failure(action, condition, attempts)
        failure.expanded = True
        tried: set[tuple[str, ...]] = set()
        cut: set[tuple[str, ...]] = set()
        repeats = 0
        note = ""
        last_key: tuple[str, ...] | None = None  # the candidate tried last, if it all succeeded
        while True:
            candidate = None
            # getPreActionsList is asked again before every candidate: the knowledge is
            # the latest perception (the world may have changed while the last one ran).
            for proposed in domain.pre_actions(action, condition):
                key = self._key(proposed)
                if depth + 1 > self.max_depth:
                    if key not in cut:
                        cut.add(key)
                        failure.cut.append(proposed)
                    continue
                if key not in tried:
                    candidate, note = proposed, ""
                    break
                if (
                    candidate is None
                    and repeats < self.retries
                    and key == last_key
                    and not all(domain.achieved(a) for a in proposed.actions)
                ):
                    # The last candidate fully succeeded, yet its condition is unmet
                    # again and the rules propose it again: the world changed after it
                    # (the apple was moved while the robot drove to it). Do it again.
                    candidate = proposed
                    note = (
                        f"the world changed: {condition} is unmet again after "
                        f"[{', '.join(domain.describe(a) for a in failure.tried[-1][0].actions)}]"
                        " succeeded; re-planned from the latest knowledge; "
                    )
            if candidate is None:
                break
            if note:
                repeats += 1
            key = self._key(candidate)
            tried.add(key)
            domain.enter(candidate, depth + 1, action)
            why = (
                f"pre-action for {domain.describe(action)}: {note}{condition} unmet; "
                f"{candidate.reason}"
            )
            self.purposes.append((action, condition))
            try:
                sub = yield from self.sequence([(a, depth + 1, why) for a in candidate.actions])
            finally:
                self.purposes.pop()
            if sub is None:
                sub = yield from self.achieve(action, depth, reason)
            if domain.achieved(action) or action in self.dropped:
                return None
            failure.tried.append((candidate, sub))
            last_key = key if self._all_done((candidate, sub)) else None
            now = domain.unmet(action)
            if now is not None:
                condition = now
                continue
            if sub is not None and sub.action != action:
                # The sequence stopped at a pre-action, yet the action has become
                # executable (a side effect, or the world changed): execute it.
                attempts, ok = yield from self.execute(action, depth, reason)
                if ok:
                    return None
                now = domain.unmet(action)
                if now is not None:
                    condition = now
                    continue
            # Executable but it failed through its retries: nothing else will help.
            failure.note = f"{domain.describe(action)} then failed through its retries"
            break
        return failure

    def _key(self, candidate: Candidate[A]) -> tuple[str, ...]:
        """What makes two proposed candidates the same (fresh askings give new action
        objects for the same proposal)."""
        return (candidate.reason, *(self.domain.describe(a) for a in candidate.actions))

    @staticmethod
    def _all_done(tried: tuple[Candidate[A], Failure[A] | None]) -> bool:
        """Every pre-action of a tried candidate was achieved (what stopped it was the
        action it was for, not one of its own)."""
        candidate, sub = tried
        return sub is None or sub.action not in candidate.actions

    def execute(
        self, action: A, depth: int, reason: str
    ) -> Generator[Step[A], Outcome, tuple[int, bool]]:
        """actionExe: issue the action; re-issue it while it fails but still meets its
        preconditions, at most ``retries`` more times. Returns (attempts, succeeded)."""
        attempt = 1
        why = reason
        while True:
            outcome = yield Step(action, reason, depth, attempt)
            if outcome is Outcome.SUCCEEDED or self.domain.achieved(action):
                return attempt, True
            if attempt > self.retries or self.domain.unmet(action) is not None:
                return attempt, False
            attempt += 1
            reason = (
                f"retry {attempt - 1} of {self.retries} (the last attempt failed and the "
                f"preconditions still hold); {why}"
            )

    def _failure(
        self, action: A, condition: Condition | None, attempts: int, still: bool = False
    ) -> Failure[A]:
        name = self.domain.describe(action)
        if condition is None:
            text = f"{name} failed {attempts} time(s) (retry bound {self.retries})"
        else:
            text = f"{name} {'still ' if still else ''}cannot execute: {condition} is unmet"
            if attempts:
                text += f" (after {attempts} failed attempt(s))"
        return Failure(action, text, condition, attempts=attempts)


def plan(
    domain: Domain[A],
    actions: Sequence[A],
    *,
    max_depth: int = 2,
    retries: int = 3,
    reason: str = "task step",
) -> PlanRun[A]:
    """Algorithm 1 over ``actions`` (the task's depth-0 list): a generator yielding the
    :class:`Step` to execute next, receiving its :class:`Outcome` by ``send()``, and
    returning the :class:`PlanResult` (see the module docstring for the semantics)."""
    if max_depth < 0 or retries < 0:
        raise ValueError("max_depth and retries must be >= 0")
    planner = _Planner(domain, max_depth, retries)
    failure = yield from planner.sequence([(a, 0, reason) for a in actions])
    if failure is None:
        return PlanResult(True, "every task step was achieved")
    text = failure.explain(domain.describe)
    return PlanResult(False, text, failure)
