"""Algorithm 1 on a toy domain (no knowledge base): Fig. 11, depth, retries, failures."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import pytest

from artprof_server.planning.algorithm import (
    Candidate,
    Condition,
    Outcome,
    PlanResult,
    Step,
    plan,
)


class Toy:
    """Actions are strings. ``needs[a]`` is the list of actions that must be achieved
    before ``a`` can execute (the first missing one is the unmet condition);
    ``candidates[a]`` are a's pre-action sequences; ``faults[a]`` how many times
    executing a fails before it succeeds (a large number: it always fails)."""

    def __init__(
        self,
        needs: dict[str, list[str]],
        candidates: dict[str, list[list[str]]],
        faults: dict[str, int] | None = None,
        alternatives: dict[str, list[list[str]]] | None = None,
    ) -> None:
        self.needs = needs
        self.candidates = candidates
        self.faults = dict(faults or {})
        # a is executable when ONE of these groups is fully achieved (default: needs[a])
        self.alternatives = alternatives or {}
        self.done: set[str] = set()
        self.entered: list[tuple[tuple[str, ...], int, str]] = []
        self.dropped: list[tuple[str, str]] = []

    def unmet(self, action: str) -> Condition | None:
        groups = self.alternatives.get(action) or [self.needs.get(action, [])]
        for group in groups:
            if all(x in self.done for x in group):
                return None
        missing = next(x for x in groups[0] if x not in self.done)
        return Condition(f"done({missing})", missing)

    def pre_actions(self, action: str, unmet: Condition) -> Iterable[Candidate[str]]:
        for i, seq in enumerate(self.candidates.get(action, [])):
            yield Candidate(tuple(seq), f"rule {action}#{i + 1}")

    def achieved(self, action: str) -> bool:
        return action in self.done

    def enter(self, candidate: Candidate[str], depth: int, parent: str) -> None:
        self.entered.append((candidate.actions, depth, parent))

    def describe(self, action: str) -> str:
        return action

    def drop(self, action: str, reason: str) -> None:
        self.dropped.append((action, reason))

    def execute(self, step: Step[str]) -> Outcome:
        if self.faults.get(step.action, 0) > 0:
            self.faults[step.action] -= 1
            return Outcome.FAILED
        self.done.add(step.action)
        return Outcome.SUCCEEDED


def drive(
    domain: Toy,
    actions: list[str],
    execute: Callable[[Step[str]], Outcome] | None = None,
    **kw: int,
) -> tuple[list[Step[str]], PlanResult[str]]:
    run = plan(domain, actions, **kw)
    steps: list[Step[str]] = []
    execute = execute or domain.execute
    try:
        step = next(run)
        while True:
            steps.append(step)
            step = run.send(execute(step))
    except StopIteration as stop:
        return steps, stop.value


def fig11() -> Toy:
    """Fig. 11: a2 has the candidates [b1, b2] and [c1]; b1 needs d1, whose own
    pre-action h1 lies beyond MAXLEN = 2; c1 needs [e1, e2]."""
    return Toy(
        needs={"b1": ["d1"], "d1": ["h1"], "b2": ["b1"], "c1": ["e1", "e2"]},
        alternatives={"a2": [["b2"], ["c1"]]},
        candidates={
            "a2": [["b1", "b2"], ["c1"]],
            "b1": [["d1"]],
            "d1": [["h1"]],
            "c1": [["e1", "e2"]],
        },
    )


def names(steps: list[Step[str]]) -> list[str]:
    return [s.action for s in steps]


def test_fig11_takes_the_second_candidate_when_the_first_is_cut_by_maxlen() -> None:
    domain = fig11()
    steps, result = drive(domain, ["a1", "a2", "a3"], max_depth=2)
    assert result.succeeded, result.reason
    assert names(steps) == ["a1", "e1", "e2", "c1", "a2", "a3"]
    depths = {s.action: s.depth for s in steps}
    assert depths == {"a1": 0, "e1": 2, "c1": 1, "e2": 2, "a2": 0, "a3": 0}
    # The first candidate was explored (entered) but nothing of it executed: d1 at
    # depth 2 needed h1 at depth 3.
    assert (("b1", "b2"), 1, "a2") in domain.entered
    assert (("h1",), 3, "d1") not in domain.entered
    reasons = {s.action: s.reason for s in steps}
    assert "pre-action for c1: done(e1) unmet; rule c1#1" in reasons["e1"]
    assert "pre-action for a2: done(b2) unmet; rule a2#2" in reasons["c1"]
    assert reasons["a2"] == "task step"


def test_fig11_with_a_deeper_maxlen_takes_the_first_candidate() -> None:
    steps, result = drive(fig11(), ["a1", "a2", "a3"], max_depth=3)
    assert result.succeeded
    assert names(steps) == ["a1", "h1", "d1", "b1", "b2", "a2", "a3"]
    assert [s.depth for s in steps] == [0, 3, 2, 1, 1, 0, 0]


def test_fig11_with_maxlen_1_fails_naming_everything_tried_and_cut() -> None:
    steps, result = drive(fig11(), ["a1", "a2", "a3"], max_depth=1)
    assert not result.succeeded
    assert names(steps) == ["a1"]  # a3 is never reached: a depth-0 action failed
    reason = result.reason
    assert reason.startswith("a2 cannot execute: done(b2) is unmet")
    assert "tried [b1, b2] (rule a2#1)" in reason
    assert "not explored, deeper than MAXLEN: [d1] (rule b1#1)" in reason
    assert "tried [c1] (rule a2#2)" in reason
    assert "not explored, deeper than MAXLEN: [e1, e2] (rule c1#1)" in reason


def test_maxlen_0_executes_only_what_is_executable() -> None:
    steps, result = drive(fig11(), ["a1", "a3"], max_depth=0)
    assert result.succeeded and names(steps) == ["a1", "a3"]
    steps, result = drive(fig11(), ["a2"], max_depth=0)
    assert not result.succeeded and steps == []
    assert "not explored, deeper than MAXLEN: [b1, b2]" in result.reason


def test_a_failed_action_that_still_meets_its_conditions_is_retried() -> None:
    domain = Toy(needs={}, candidates={}, faults={"pick": 1})
    steps, result = drive(domain, ["pick", "put"], retries=3)
    assert result.succeeded
    assert names(steps) == ["pick", "pick", "put"]
    assert [s.attempt for s in steps] == [1, 2, 1]
    assert steps[1].reason.startswith("retry 1 of 3")


def test_retries_are_bounded() -> None:
    domain = Toy(needs={}, candidates={}, faults={"pick": 100})
    steps, result = drive(domain, ["pick", "put"], retries=2)
    assert names(steps) == ["pick"] * 3
    assert not result.succeeded
    assert result.reason.startswith("pick failed 3 time(s) (retry bound 2)")


def test_a_failure_that_breaks_a_precondition_falls_through_to_pre_actions() -> None:
    domain = Toy(needs={}, candidates={"pick": [["approach"]]})

    def execute(step: Step[str]) -> Outcome:
        if step.action == "pick" and step.attempt == 1 and "approach" not in domain.done:
            domain.needs["pick"] = ["approach"]  # the object rolled out of reach
            return Outcome.FAILED
        return domain.execute(step)

    steps, result = drive(domain, ["pick"], execute=execute)
    assert result.succeeded
    assert names(steps) == ["pick", "approach", "pick"]


def test_no_candidate_fails_with_the_condition() -> None:
    steps, result = drive(Toy(needs={"pick": ["see"]}, candidates={}), ["pick"])
    assert not result.succeeded and steps == []
    assert (
        result.reason
        == "pick cannot execute: done(see) is unmet\n  no pre-action candidate for done(see)"
    )
    assert result.failure is not None and result.failure.condition == Condition("done(see)", "see")


def test_cyclic_knowledge_terminates() -> None:
    domain = Toy(needs={"a": ["b"], "b": ["a"]}, candidates={"a": [["b"]], "b": [["a"]]})
    steps, result = drive(domain, ["a"], max_depth=10)
    assert not result.succeeded and steps == []


def test_a_sequence_stops_at_its_first_unachieved_pre_action() -> None:
    # [x, y] for a: x can never be achieved, so y (executable) must not run.
    domain = Toy(needs={"a": ["y"], "x": ["never"]}, candidates={"a": [["x", "y"]]})
    steps, result = drive(domain, ["a"])
    assert steps == [] and not result.succeeded
    assert "x cannot execute: done(never) is unmet" in result.reason


def test_the_generator_waits_for_each_outcome() -> None:
    run = plan(Toy(needs={}, candidates={}), ["a", "b"])
    assert next(run).action == "a"
    # Sending FAILED with the default retries re-issues a (attempt 2).
    again = run.send(Outcome.FAILED)
    assert (again.action, again.attempt) == ("a", 2)


@pytest.mark.parametrize("kw", [{"max_depth": -1}, {"retries": -1}])
def test_negative_bounds_are_rejected(kw: dict[str, int]) -> None:
    with pytest.raises(ValueError):
        next(plan(Toy({}, {}), ["a"], **kw))


# ------------------------------------------------- a world that changes (issue 19)


def test_pre_actions_whose_purpose_came_to_hold_are_dropped_with_the_reason() -> None:
    """pick needs seen; the candidate [open] needs near first. While the robot drives
    (near), someone puts the object in view: open is dropped, pick runs."""
    domain = Toy(
        needs={"pick": ["seen"], "open": ["near"]},
        candidates={
            "pick": [["open"]],
            "open": [["near"]],
        },
    )

    def execute(step: Step[str]) -> Outcome:
        outcome = domain.execute(step)
        if step.action == "near":
            domain.done.add("seen")  # the world changed during the drive
        return outcome

    steps, result = drive(domain, ["pick"], execute=execute)
    assert result.succeeded, result.reason
    assert names(steps) == ["near", "pick"]
    assert [a for a, _ in domain.dropped] == ["open"]
    assert "dropped before it was executed: done(seen) (for pick) holds now" in domain.dropped[0][1]


def test_a_candidate_undone_by_the_world_is_asked_for_again_and_redone() -> None:
    """go is what pick needs; someone undoes it before pick runs: the rules propose go again,
    which is re-tried (the reason says the world changed), at most ``retries`` times."""
    domain = Toy(needs={"pick": ["go"]}, candidates={"pick": [["go"]]})
    undo = {"left": 1}

    def execute(step: Step[str]) -> Outcome:
        outcome = domain.execute(step)
        if step.action == "go" and undo["left"] > 0:
            undo["left"] -= 1
            domain.done.discard("go")  # the apple was moved away meanwhile
        return outcome

    steps, result = drive(domain, ["pick"], execute=execute)
    assert result.succeeded, result.reason
    assert names(steps) == ["go", "go", "pick"]
    assert "the world changed: done(go) is unmet again after [go] succeeded" in steps[1].reason


def test_a_world_that_keeps_undoing_a_candidate_ends_after_the_retry_bound() -> None:
    domain = Toy(needs={"pick": ["go"]}, candidates={"pick": [["go"]]})

    def execute(step: Step[str]) -> Outcome:
        outcome = domain.execute(step)
        domain.done.discard("go")  # always undone
        return outcome

    steps, result = drive(domain, ["pick"], execute=execute, retries=2)
    assert not result.succeeded
    assert names(steps) == ["go", "go", "go"]  # once, then 2 repeats
    assert "pick cannot execute: done(go) is unmet" in result.reason
