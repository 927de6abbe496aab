"""The query front: :class:`Engine` (parse, check, consult, the clause database
over one knowledge base) and :class:`Query` (solutions on demand)."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterable, Iterator
from itertools import count as _count
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rdflib import URIRef

from artprof_server.errors import (
    ArtprofError,
    InvalidInput,
    QueryError,
    QuerySyntaxError,
    ResourceLimitExceeded,
    UnknownPredicate,
)
from artprof_server.query import hints, iso, library
from artprof_server.query import parser as _parser
from artprof_server.query.builtins import Builtins
from artprof_server.query.compile import Clause, clause_parts, compile_clause, head_key
from artprof_server.query.cost import CostBound
from artprof_server.query.cycles import written_form
from artprof_server.query.database import Database, Pred, indicator
from artprof_server.query.encoding import encode_term
from artprof_server.query.flags import PrologFlags
from artprof_server.query.machine import (
    CONTROL_TABLE,
    CP_GEN,
    Machine,
    check_callable_body,
)
from artprof_server.query.memory import MemoryPool
from artprof_server.query.rdf_terms import from_node
from artprof_server.query.terms import (
    Atom,
    CyclicTermError,
    Struct,
    Term,
    Var,
    deref,
    resolve,
)
from artprof_server.query.writer import term_to_text

if TYPE_CHECKING:
    from artprof_server.kb.knowledge_base import KnowledgeBase

__all__ = ["Engine", "Query", "Solution"]

Solution = dict[str, Term]

# goal arguments that are themselves goals, for the static unknown-predicate check:
# key -> (indices of goal arguments, extra arity added to the goal)
_META_ARGS: dict[tuple[str, int], tuple[tuple[int, ...], int]] = {
    (",", 2): ((0, 1), 0), (";", 2): ((0, 1), 0), ("|", 2): ((0, 1), 0),
    ("->", 2): ((0, 1), 0), ("*->", 2): ((0, 1), 0), ("\\+", 1): ((0,), 0),
    ("not", 1): ((0,), 0), ("findall", 3): ((1,), 0), ("findall", 4): ((1,), 0),
    ("forall", 2): ((0, 1), 0), ("aggregate_all", 3): ((1,), 0), ("once", 1): ((0,), 0),
    ("ignore", 1): ((0,), 0), ("catch", 3): ((2,), 0), ("call", 1): ((0,), 0),
    ("limit", 2): ((1,), 0), ("offset", 2): ((1,), 0), ("call_nth", 2): ((0,), 0),
    ("distinct", 1): ((0,), 0), ("distinct", 2): ((1,), 0), ("order_by", 2): ((1,), 0),
}  # fmt: skip
# catch/3's goal is not checked: the existence error it raises may be the one it catches
# (SWI raises it when the call is reached); the recovery is checked

_gensym = _count()


def _unbound_as_underscore(term: Term) -> Term:
    """The term with its unbound variables written ``_`` (an error body must read the
    same on every run: a fresh variable's name would not)."""
    term = deref(term)
    if type(term) is Var:
        return Atom("_")
    if type(term) is Struct:
        return Struct(term.name, tuple(_unbound_as_underscore(a) for a in term.args))
    return term


def with_error(exc: ArtprofError) -> ArtprofError:
    """``exc`` with its Prolog error term in ``details["error"]`` in json_prolog's term
    encoding: the one form the HTTP error body reports for every Prolog error (issue 12;
    the API's error mapping applies it to a query error that did not pass here)."""
    if "error" not in exc.details:
        with contextlib.suppress(TypeError, RecursionError):
            ball = written_form(iso.error_term(exc), as_atoms=True)  # a cyclic culprit too
            exc.details["error"] = encode_term(_unbound_as_underscore(ball))
    return exc


# ------------------------------------------------------------------- query


class Query:
    """An open query: solutions on demand. One thread at a time; close() is idempotent.

    ``next_solution`` returns a dict from variable names (except those starting with
    ``_``) to resolved terms (bindings substituted, remaining variables fresh), or None
    when there are no more solutions. An error closes the query and propagates.
    """

    def __init__(
        self,
        engine: Engine,
        goal: Term,
        variables: dict[str, Var],
        time_limit: float | None,
        text: str | None = None,
    ) -> None:
        self.engine = engine
        self.text = text
        self.goal = goal
        self.variables = {n: v for n, v in variables.items() if not n.startswith("_")}
        self.time_limit = time_limit
        trail: list[Var] = []
        self._account = engine.memory.open(trail)
        self._machine: Machine | None = Machine(
            engine.kb,
            engine.builtins,
            engine.database,
            engine.flags,
            goal,
            time_limit=time_limit,
            max_trail=engine.max_trail,
            trail=trail,
            account=self._account,
        )
        self._exhausted = False
        self._cancelled = False
        self.solutions_returned = 0

    @property
    def closed(self) -> bool:
        return self._machine is None

    @property
    def cancelled(self) -> bool:
        return self._cancelled

    def cancel(self) -> None:
        """Ask a step running in another thread to stop: it raises at the machine's next
        limit check (as when its time limit passes; a nested machine, findall/3's, at
        its own) and the query closes. The one method another thread may call; the
        owner's thread still closes the query."""
        self._cancelled = True
        machine = self._machine
        if machine is not None:
            machine.deadline = -math.inf

    @property
    def output(self) -> list[str]:
        """Text written by ``format/1,2`` / ``write/1`` so far."""
        return self._machine.output if self._machine is not None else []

    def next_solution(self, time_limit: float | None = None) -> Solution | None:
        """The next solution, or None. ``time_limit`` (seconds) overrides the query's
        limit for this call; the limit counts from the start of this call."""
        machine = self._machine
        if machine is None or self._exhausted:
            return None
        limit = time_limit if time_limit is not None else self.time_limit
        machine.time_limit = limit
        machine.deadline = time.monotonic() + limit if limit is not None else None
        if self._cancelled:  # cancelled before this step set its deadline
            machine.deadline = -math.inf
        try:
            found = machine.next()
        except iso.Thrown as exc:
            self.close()
            ball = exc.details["ball"]
            uncaught = QueryError(exc.message, ball=term_to_text(ball, True))
            uncaught.ball = ball
            raise with_error(uncaught) from None
        except ArtprofError as exc:
            self.close()
            if isinstance(exc, UnknownPredicate):  # a call the static check could not see
                self.engine.suggest(exc)
            raise with_error(exc) from None
        except BaseException:
            self.close()
            raise
        if not found:
            self._exhausted = True
            self.close()
            return None
        fresh: dict[Var, Var] = {}
        ground = machine.ground or None
        try:
            solution = {
                name: resolve(var, fresh, ground, cyclic=False)
                for name, var in self.variables.items()
            }
        except (CyclicTermError, RecursionError):
            self.close()
            raise ResourceLimitExceeded(
                "a solution holds a cyclic or too deeply nested term"
            ) from None
        for var in fresh.values():
            if not var.name.startswith("_G"):
                var.name = f"_G{next(_gensym)}"
        self.solutions_returned += 1
        if not machine.cps:
            # nothing left to try: report exhaustion without another call
            self._exhausted = True
        return solution

    def bulk_solutions(self, cap: int) -> tuple[list[dict[str, Any]], bool] | None:
        """Every solution at once, already encoded (json_prolog's all-solutions mode),
        when the goal is one call to a built-in with a bulk enumerator (``@enumerator``,
        e.g. ``rdfs_individual_of(X, artprof:'Fruit')`` walks the class index into a
        list) and the enumerated argument is the goal's only variable: no machine step
        and no Python call per solution. Returns up to ``cap`` solutions and whether
        there are more, or None when the goal is not of that shape (then step it with
        :meth:`next_solution`). Only before the first solution is taken."""
        if self._machine is None or self._machine.started or self._exhausted:
            return None
        goal = deref(self.goal)
        if type(goal) is not Struct:
            return None
        enumerate_all = self.engine.builtins.enumerator_for((goal.name, len(goal.args)))
        if enumerate_all is None:
            return None
        args = tuple(deref(a) for a in goal.args)
        found = enumerate_all(self._machine.ctx, *args)
        if found is None:
            return None
        position, items, convert = found
        variable = args[position]
        if sum(type(a) is Var for a in args) != 1 or type(variable) is not Var:
            return None
        names = [name for name, var in self.variables.items() if var is variable]
        shown = items[:cap]
        if not names:
            solutions: list[dict[str, Any]] = [{} for _ in shown]
        else:
            name = names[0]
            if convert is from_node and all(type(item) is URIRef for item in shown):
                # an IRI's JSON is its text: no term in between (from_node, encode_term)
                solutions = [{name: str.__str__(item)} for item in shown]
            else:
                values = shown if convert is None else map(convert, shown)
                solutions = [{name: encode_term(value)} for value in values]
        self.solutions_returned += len(solutions)
        self.close()
        return solutions, len(items) > cap

    def has_more(self) -> bool:
        """False when the query is known to have no further solutions."""
        return not self._exhausted and self._machine is not None

    def __iter__(self) -> Iterator[Solution]:
        while True:
            solution = self.next_solution()
            if solution is None:
                return
            yield solution

    def keep(self, solution: object) -> None:
        """Count an encoded solution the caller keeps against the query's memory bounds
        (``ResourceLimitExceeded`` when it passes one; the query is closed then)."""
        try:
            self._account.keep(solution)
        except ResourceLimitExceeded:
            self.close()
            raise

    def close(self, keep_solutions: bool = False) -> None:
        """End the query. ``keep_solutions``: the solutions counted by :meth:`keep` stay
        on the books (an all-solutions session holding them) until ``close()`` again."""
        machine = self._machine
        self._machine = None
        if keep_solutions:
            account = self._account
            account.built = account.fixed = 0
            account.marks.clear()
            account.trail = []
        else:
            self._account.close()
        if machine is not None:
            for cp in machine.cps:
                if cp[0] == CP_GEN:
                    with contextlib.suppress(Exception):
                        cp[2].close()
            machine.cps.clear()

    def __enter__(self) -> Query:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------ engine


class Engine:
    """The query engine over one knowledge base.

    ``Engine(kb, time_limit=5.0, max_trail=5_000_000)``; ``engine.builtins`` accepts
    registrations at any time; ``engine.query(text)`` parses and checks at once.
    """

    def __init__(
        self,
        kb: KnowledgeBase,
        *,
        time_limit: float = 5.0,
        max_trail: int = 5_000_000,
        max_query_cells: int = 1_000_000,
        max_total_query_cells: int = 4_000_000,
    ) -> None:
        self.kb = kb
        self.time_limit = time_limit
        self.max_trail = max_trail
        # what each query, and all open queries together, may hold (query/memory.py)
        self.memory = MemoryPool(max_query_cells, max_total_query_cells)
        self.builtins = Builtins()
        for name, arity, opcode in CONTROL_TABLE:
            self.builtins.add_control(name, arity, opcode)
        # the current clause database (consults publish into it)
        self.database = Database({}, self.builtins)
        self.flags = PrologFlags()
        library.register_all(self.builtins)
        self._load_library(library.PRELUDE)
        self._cost = CostBound(self.builtins.table.__contains__, self.clause_terms)

    # ------------------------------------------------------------ queries

    def parse(self, text: str, source: str | None = None) -> tuple[Term, dict[str, Var]]:
        """Parse a query text against the knowledge base's prefixes."""
        return _parser.parse_query(text, self.kb.prefixes, source, self.flags.double_quotes)

    def query(self, text: str | Term, time_limit: float | None = None) -> Query:
        """Open a query. Raises QuerySyntaxError / UnknownPrefix / UnknownPredicate now."""
        if isinstance(text, str):
            try:
                goal, variables = self.parse(text)
            except QuerySyntaxError as exc:
                raise with_error(exc) from None
        else:
            goal, variables = text, {}
        if type(deref(goal)) is not Var:
            try:
                check_callable_body(goal)
            except ArtprofError as exc:
                raise with_error(exc) from None
        self.check(goal)
        limit = time_limit if time_limit is not None else self.time_limit
        return Query(self, goal, variables, limit, text if isinstance(text, str) else None)

    def solutions(
        self, text: str, limit: int | None = None, time_limit: float | None = None
    ) -> list[dict[str, Any]]:
        """All (or the first ``limit``) solutions, JSON-encoded (json_prolog shape)."""
        from artprof_server.query.encoding import encode_solution

        found: list[dict[str, Any]] = []
        with self.query(text, time_limit=time_limit) as q:
            while limit is None or len(found) < limit:
                solution = q.next_solution()
                if solution is None:
                    break
                found.append(encode_solution(solution))
        return found

    def run(self, text: str, time_limit: float | None = None) -> list[Solution]:
        """All solutions as term dictionaries (a convenience for tests and tools)."""
        with self.query(text, time_limit=time_limit) as q:
            return list(q)

    def once(self, text: str) -> Solution | None:
        with self.query(text) as q:
            return q.next_solution()

    # -------------------------------------------------------------- check

    def is_defined(self, name: str, arity: int) -> bool:
        key = (name, arity)
        return key in self.builtins or key in self.database.preds

    def suggest(
        self, exc: UnknownPredicate, known: Iterable[tuple[str, int]] | None = None
    ) -> UnknownPredicate:
        """``exc`` naming the defined predicates nearest to its unknown one (built-ins,
        the library and user predicates; ``known`` instead of the database's)."""
        name, _, arity = exc.indicator.rpartition("/")
        defined = [*self.builtins.table, *(known if known is not None else self.database.preds)]
        exc.suggest(hints.predicate_suggestions(name, int(arity), defined))
        return exc

    def check(self, goal: Term, preds: dict[tuple[str, int], Pred] | None = None) -> None:
        """Raise UnknownPredicate for a goal (looking through control constructs and
        meta-calls with a known goal argument) that is neither built-in nor defined."""
        table = self.builtins
        known: Any = preds if preds is not None else self.database.preds
        asserted = _asserted_keys(goal)
        if asserted:
            # a query may assert clauses and then call them
            known = {**known, **dict.fromkeys(asserted)}
        stack: list[tuple[Term, int]] = [(goal, 0)]
        while stack:
            g, extra = stack.pop()
            g = deref(g)
            args: tuple[Term, ...]
            if type(g) is Atom:
                name, args = g.name, ()
            elif type(g) is Struct:
                name, args = g.name, g.args
            else:
                continue
            key = (name, len(args) + extra)
            if key[0] == "call" and not extra and len(args) > 1:
                stack.append((args[0], len(args) - 1))
                continue
            if key == (":", 2):
                stack.append((args[1], 0))
                continue
            if key not in table and key not in known:
                if self.flags.unknown == "fail" or _sets_flags(goal):
                    continue
                raise with_error(self.suggest(iso.unknown_procedure(name, key[1]), known))
            if extra:
                continue
            meta = _META_ARGS.get(key)
            if meta is not None:
                for i in meta[0]:
                    if key == ("call", 1) and not _callable_body(args[i]):
                        continue  # call/1 raises type_error(callable, Goal) first
                    stack.append((args[i], 0))
            elif key in _LIST_META:
                stack.append((args[0], _LIST_META[key]))

    # ----------------------------------------------------------- database

    def is_bounded(self, goal: Term) -> bool:
        """Whether ``goal``'s cost is bounded: see :mod:`artprof_server.query.cost`."""
        return self._cost.is_bounded(goal)

    def clause_terms(self, key: tuple[str, int]) -> list[Term]:
        """The clauses of user predicate ``key`` as terms (``Head :- Body`` or a fact);
        empty for a built-in or an unknown predicate."""
        pred = self.database.preds.get(key)
        return [clause.term for clause in pred.clauses] if pred is not None else []

    def predicates(self) -> list[dict[str, Any]]:
        """User predicates: indicator, sources, number of clauses, dynamic flag."""
        out = []
        for key, pred in sorted(self.database.preds.items()):
            if pred.library:
                continue
            out.append(
                {
                    "indicator": indicator(key),
                    "name": key[0],
                    "arity": key[1],
                    "sources": sorted(pred.sources),
                    "clauses": len(pred.clauses),
                    "dynamic": pred.dynamic,
                }
            )
        return out

    def _load_library(self, text: str) -> None:
        preds: dict[tuple[str, int], list[Clause]] = {}
        for parsed in _parser.parse_program(text, None, "<library>"):
            clause = compile_clause(parsed.term, "<library>", parsed.line)
            key = head_key(clause_parts(parsed.term)[0])
            preds.setdefault(key, []).append(clause)
        new = dict(self.database.preds)
        for key, clauses in preds.items():
            new[key] = Pred(key, tuple(clauses), library=True)
        self.database.preds = new

    def consult(self, text: str, source: str) -> list[str]:
        """Load a clause text as ``source``, atomically; returns the predicate indicators
        it defines (in order of first definition).

        The whole text is syntax-checked first. Then clauses are read one by one (so a
        directive such as ``:- rdf_register_prefix(...)`` affects the clauses after it)
        into a private copy of the database; directives run against that copy. Only when
        everything succeeded is the copy published. Consulting the same ``source`` again
        replaces what it defined; clauses of one predicate from different sources
        accumulate. Side effects of directives on the knowledge base (prefixes, triples)
        are not rolled back when a later part fails.
        """
        trees = _parser.parse_program_tree(text, source)
        with self.database.lock:
            new = self.database.without_source(source)
            private = self.database.fork(new)
            defined: list[str] = []
            for tree in trees:
                parsed = _parser.build_clause(tree, self.kb.prefixes, source)
                term = deref(parsed.term)
                if type(term) is Struct and term.name == ":-" and len(term.args) == 1:
                    self._run_directive(term.args[0], private, source, parsed.line)
                    continue
                try:
                    clause = compile_clause(term, source, parsed.line)
                except ArtprofError as exc:
                    raise _keeping_ball(
                        InvalidInput(
                            f"{exc.message} in {source} at line {parsed.line}",
                            source=source,
                            line=parsed.line,
                        ),
                        exc,
                    ) from None
                key = head_key(clause_parts(term)[0])
                try:
                    private.check_definable(key, source, parsed.line)
                except ArtprofError as exc:
                    # a rule text that redefines a built-in is bad input (400, with line)
                    raise _keeping_ball(InvalidInput(exc.message, **exc.details), exc) from None
                pred = new.get(key)
                if pred is None:
                    new[key] = Pred(key, (clause,), sources=frozenset({source}))
                else:
                    new[key] = pred.with_clauses((*pred.clauses, clause))
                ind = indicator(key)
                if ind not in defined:
                    defined.append(ind)
            self.database.preds = new
        return defined

    def consult_file(self, path: str | Path) -> list[str]:
        """Consult a ``.pl`` file; the source name is the file's path."""
        p = Path(path)
        return self.consult(p.read_text(encoding="utf-8"), str(p))

    def unload(self, source: str) -> None:
        """Remove everything ``source`` defined."""
        with self.database.lock:
            self.database.preds = self.database.without_source(source)

    def _run_directive(self, goal: Term, database: Database, source: str, line: int) -> None:
        try:
            self.check(goal, database.preds)
            machine = Machine(
                self.kb,
                self.builtins,
                database,
                self.flags,
                goal,
                time_limit=self.time_limit,
                max_trail=self.max_trail,
            )
            machine.source = source
            machine.deadline = time.monotonic() + self.time_limit
            ok = machine.next()
        except (QuerySyntaxError, UnknownPredicate):
            raise
        except iso.Thrown as exc:
            raise QueryError(
                f"directive at line {line} of {source}: {exc.message}", source=source, line=line
            ) from None
        except ArtprofError as exc:
            raise _keeping_ball(
                type(exc)(
                    f"directive at line {line} of {source}: {exc.message}",
                    source=source,
                    line=line,
                ),
                exc,
            ) from None
        if not ok:
            raise InvalidInput(
                f"directive at line {line} of {source} failed: {term_to_text(goal, True)}",
                source=source,
                line=line,
            )


# maplist/N etc.: key -> arguments added to the goal (argument 0) when it is called
_LIST_META: dict[tuple[str, int], int] = {
    ("maplist", 2): 1, ("maplist", 3): 2, ("maplist", 4): 3, ("maplist", 5): 4,
    ("include", 3): 1, ("exclude", 3): 1, ("partition", 4): 1,
    ("foldl", 4): 3, ("foldl", 5): 4, ("foldl", 6): 5,
}  # fmt: skip


_ASSERTS = frozenset(
    {("assert", 1), ("asserta", 1), ("assertz", 1), ("retract", 1), ("retractall", 1)}
)


def _asserted_keys(goal: Term) -> set[tuple[str, int]]:
    """Predicates whose clauses ``goal`` asserts (anywhere inside it)."""
    found: set[tuple[str, int]] = set()
    stack = [goal]
    while stack:
        g = deref(stack.pop())
        if type(g) is not Struct:
            continue
        if (g.name, len(g.args)) in _ASSERTS:
            head, _ = clause_parts(g.args[0])
            key = goal_key(head)
            if key is not None:
                found.add(key)
            continue
        if g.name == "dynamic" and len(g.args) == 1:
            found.update(_declared_keys(g.args[0]))
            continue
        stack.extend(g.args)
    return found


def _keeping_ball(wrapped: ArtprofError, original: ArtprofError) -> ArtprofError:
    """``wrapped`` (a consult's 400 naming source and line) with the Prolog error term of
    the error it reports, so that its ``details.error`` is that term's encoding."""
    wrapped.ball = original.ball
    return wrapped


def _callable_body(goal: Term) -> bool:
    try:
        check_callable_body(goal)
    except QueryError:
        return False
    return True


def _sets_flags(goal: Term) -> bool:
    """Whether the goal calls set_prolog_flag/2 (it may set ``unknown`` to fail)."""
    stack = [goal]
    while stack:
        g = deref(stack.pop())
        if type(g) is Struct:
            if g.name == "set_prolog_flag" and len(g.args) == 2:
                return True
            stack.extend(g.args)
    return False


def _declared_keys(spec: Term) -> list[tuple[str, int]]:
    """``Name/Arity`` indicators in a dynamic/1 argument (list or conjunction)."""
    spec = deref(spec)
    if type(spec) is Struct and len(spec.args) == 2 and spec.name in (",", "."):
        return _declared_keys(spec.args[0]) + _declared_keys(spec.args[1])
    if type(spec) is Struct and spec.name == "/" and len(spec.args) == 2:
        name, arity = deref(spec.args[0]), deref(spec.args[1])
        if type(name) is Atom and type(arity) is int:
            return [(name.name, arity)]
    return []


def goal_key(goal: Term) -> tuple[str, int] | None:
    goal = deref(goal)
    if type(goal) is Atom:
        return (goal.name, 0)
    if type(goal) is Struct:
        return (goal.name, len(goal.args))
    return None
