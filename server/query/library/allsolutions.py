"""bagof/3, setof/3 (grouped by the free variables of the goal, ``^`` for existential
variables), aggregate/3 over bagof/3 and ``^/2`` as a goal; findall/3, forall/2 and
aggregate_all/3 are control constructs of the machine."""

from __future__ import annotations

from collections.abc import Iterator
from functools import cmp_to_key

from artprof_server.query import iso
from artprof_server.query.arith import evaluate
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import need_callable
from artprof_server.query.library.registry import nondeterministic
from artprof_server.query.order import compare, is_variant, sort_unique, variable_ages
from artprof_server.query.terms import (
    Atom,
    Struct,
    Term,
    Var,
    deref,
    list_to_python,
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


def _bags(ctx: CallContext, template: Term, goal: Term, result: Term, as_set: bool) -> Gen:
    inner, free = free_variable_set(template, goal)
    need_callable(inner)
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
    ages = variable_ages(answer.args[0] for answer in answers)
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
    need_callable(goal)
    yield from ctx.solutions(goal)


# aggregate/3's specifications: name/arity -> how many expressions the bag item holds
_AGGREGATES = {
    ("count", 0): 0,
    ("sum", 1): 1,
    ("max", 1): 1,
    ("min", 1): 1,
    ("max", 2): 2,
    ("min", 2): 2,
    ("bag", 1): 1,
    ("set", 1): 1,
}


@nondeterministic("aggregate", 3)
def aggregate(ctx: CallContext, template: Term, goal: Term, result: Term) -> Gen:
    """SWI-Prolog's ``aggregate/3``: bagof/3 of ``goal`` (so one answer per binding of
    its free variables, and none when it has no solutions), reduced by ``template``:
    ``count``, ``sum(E)``, ``max(E)``, ``min(E)`` (``E`` evaluated; the first of equal
    extremes), ``max(E, W)``, ``min(E, W)`` (``max(E, W)`` with the witness of the first
    extreme), ``bag(X)``, ``set(X)``, or a compound of those (``r(count, sum(X))``: each
    argument reduced, in a term of the same name)."""
    specs, shape = _aggregate_specs(template)
    expressions = tuple(arg for spec in specs for arg in spec.args)
    item: Term = Struct("v", expressions) if expressions else Atom("v")
    bag = Var()
    for _ in ctx.solutions(Struct("bagof", (item, goal, bag))):
        rows = [_row(row) for row in list_to_python(bag) or ()]
        values: list[Term] = []
        column = 0
        for spec in specs:
            width = _AGGREGATES[(spec.name, len(spec.args))]
            values.append(_reduce(spec.name, [row[column : column + width] for row in rows]))
            column += width
        reduced = values[0] if shape is None else Struct(shape, tuple(values))
        if ctx.unify(result, reduced):
            yield


def _aggregate_specs(template: Term) -> tuple[list[Struct], str | None]:
    """The template's specifications, and the name of the compound holding them (None
    for a single one)."""

    def spec_of(term: Term) -> Struct | None:
        term = deref(term)
        if type(term) is Var:
            raise iso.instantiation_error()
        key = (term.name, len(term.args)) if type(term) is Struct else None
        if type(term) is Atom:
            key = (term.name, 0)
        if key not in _AGGREGATES:
            return None
        return term if type(term) is Struct else Struct(term.name, ())  # type: ignore[union-attr]

    single = spec_of(template)
    if single is not None:
        return [single], None
    template = deref(template)
    if type(template) is Struct:
        parts = [spec_of(arg) for arg in template.args]
        if all(part is not None for part in parts):
            return [part for part in parts if part is not None], template.name
    raise iso.domain_error("aggregate_template", template)


def _row(item: Term) -> tuple[Term, ...]:
    item = deref(item)
    return item.args if type(item) is Struct else ()


def _reduce(name: str, columns: list[tuple[Term, ...]]) -> Term:
    """One specification's result over a group's rows (each row: its expressions)."""
    if name == "count":
        return len(columns)
    if name == "bag":
        return make_list([row[0] for row in columns])
    if name == "set":
        return make_list(sort_unique([row[0] for row in columns]))
    values = [evaluate(row[0]) for row in columns]
    if name == "sum":
        total: int | float = 0
        for value in values:
            total += value
        return total
    best = 0
    for index, value in enumerate(values):
        if (value > values[best]) if name == "max" else (value < values[best]):
            best = index
    if len(columns[best]) == 1:
        return values[best]
    return Struct(name, (values[best], columns[best][1]))
