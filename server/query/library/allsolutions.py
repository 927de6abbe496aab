"""bagof/3, setof/3 (grouped by the free variables of the goal, ``^`` for existential
variables) and ``^/2`` as a goal; findall/3, forall/2 and aggregate_all/3 are control
constructs of the machine."""

from __future__ import annotations

from collections.abc import Iterator
from functools import cmp_to_key

from artprof_server.query import iso
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.registry import nondeterministic
from artprof_server.query.order import compare, is_variant, sort_unique
from artprof_server.query.terms import (
    Atom,
    Struct,
    Term,
    Var,
    deref,
    make_list,
    resolve,
    term_variables,
)

__all__ = ["free_variable_set"]

Gen = Iterator[None]


def free_variable_set(template: Term, goal: Term) -> tuple[Term, list[Var]]:
    """The goal without its ``V^`` prefixes and the variables of the goal that occur
    neither in the template nor in a ``^`` prefix (ISO 7.1.1.4), in order."""
    bound = set(term_variables(template))
    goal = deref(goal)
    while type(goal) is Struct and goal.name == "^" and len(goal.args) == 2:
        bound.update(term_variables(goal.args[0]))
        goal = deref(goal.args[1])
    return goal, [v for v in term_variables(goal) if v not in bound]


def _check_goal(goal: Term) -> None:
    if type(goal) is Var:
        raise iso.instantiation_error()
    if type(goal) is not Atom and type(goal) is not Struct:
        raise iso.type_error("callable", goal)


def _bags(ctx: CallContext, template: Term, goal: Term, result: Term, as_set: bool) -> Gen:
    inner, free = free_variable_set(template, goal)
    _check_goal(inner)
    if not free:
        items = [resolve(template) for _ in ctx.solve(inner)]
        if items and ctx.unify(result, make_list(sort_unique(items) if as_set else items)):
            yield
        return
    witness = Struct("v", tuple(free))
    pair = Struct("-", (witness, template))
    answers: list[Struct] = [resolve(pair) for _ in ctx.solve(inner)]
    # group by witness in standard order (a stable sort keeps each group's order); the
    # answers' fresh variables are ordered by age, as SWI's keysort sees them
    ages: dict[Var, int] = {}
    for answer in answers:
        for var in term_variables(answer.args[0]):
            ages.setdefault(var, len(ages))
    answers.sort(key=cmp_to_key(lambda p, q: compare(p.args[0], q.args[0], ages)))
    while answers:
        key = answers[0].args[0]
        group = [p for p in answers if is_variant(p.args[0], key)]
        answers = [p for p in answers if not is_variant(p.args[0], key)]
        items = []
        bound = True
        for p in group:
            # variant witnesses are unified, so the bag shares their variables
            if not ctx.unify(witness, p.args[0]):
                bound = False
                break
            items.append(p.args[1])
        if bound and ctx.unify(result, make_list(sort_unique(items) if as_set else items)):
            yield
        ctx.undo()


@nondeterministic("bagof", 3)
def bagof(ctx: CallContext, template: Term, goal: Term, bag: Term) -> Gen:
    """The solutions of ``goal`` for each binding of its free variables, in order."""
    yield from _bags(ctx, template, goal, bag, as_set=False)


@nondeterministic("setof", 3)
def setof(ctx: CallContext, template: Term, goal: Term, bag: Term) -> Gen:
    """As bagof/3, each bag sorted and without duplicates."""
    yield from _bags(ctx, template, goal, bag, as_set=True)


@nondeterministic("^", 2)
def caret(ctx: CallContext, variables: Term, goal: Term) -> Gen:
    """``V^Goal`` outside bagof/setof: runs ``Goal`` (as SWI-Prolog does)."""
    _check_goal(goal)
    yield from ctx.solutions(goal)
