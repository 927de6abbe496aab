"""Goals whose cost the engine can bound before they run.

A goal is *bounded* when every predicate it can reach is either defined by clauses
(user or library predicates: each clause the machine tries is a step, and steps are
where the time limit is checked) or a built-in in :data:`BOUNDED_BUILTINS`: one whose
single call does work proportional to its arguments, which come from the goal text or
from one slice of a knowledge-base index, never to a count it is given (``numlist/3``,
``length/2``), a whole-index walk (``findall/3`` over the bulk enumerators) or a goal
built at run time (``call/N``, a variable in a goal position). Such a goal, run with a
short time limit, stops within about that limit plus one such call; the HTTP fast path
runs bounded queries that way on the event loop instead of handing them to a thread
(:mod:`artprof_server.api.fastpath`). The classification is conservative: a goal that is
not bounded is only slower, never wrong.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

from artprof_server.query.terms import Atom, Struct, Term, Var, deref

Key = tuple[str, int]

# Control constructs whose arguments are goals: a variable there is a goal built at run
# time, whose cost nothing here can know.
_GOAL_ARGUMENTS: dict[Key, tuple[int, ...]] = {
    (":-", 2): (1,),  # a clause's body
    (",", 2): (0, 1),
    (";", 2): (0, 1),
    ("->", 2): (0, 1),
    ("*->", 2): (0, 1),
    ("\\+", 1): (0,),
    ("not", 1): (0,),
    ("once", 1): (0,),
    ("ignore", 1): (0,),
}

# Built-ins that enumerate an index slice chosen by their bound arguments: with every
# argument unbound they would walk the whole knowledge base in one call.
_NEED_A_BOUND_ARGUMENT: frozenset[Key] = frozenset(
    {
        ("rdf", 3),
        ("rdf", 4),
        ("rdf_has", 3),
        ("rdf_has", 4),
        ("rdfs_individual_of", 2),
        ("rdfs_subclass_of", 2),
        ("rdfs_subproperty_of", 2),
        ("rdf_resource", 1),
        ("rdf_subject", 1),
    }
)

BOUNDED_BUILTINS: frozenset[Key] = frozenset(
    {
        *(key for key in _GOAL_ARGUMENTS if key != (":-", 2)),
        *_NEED_A_BOUND_ARGUMENT,
        ("true", 0),
        ("fail", 0),
        ("false", 0),
        ("otherwise", 0),
        ("!", 0),
        # unification, comparison, types
        ("=", 2),
        ("\\=", 2),
        ("==", 2),
        ("\\==", 2),
        ("@<", 2),
        ("@=<", 2),
        ("@>", 2),
        ("@>=", 2),
        ("compare", 3),
        ("var", 1),
        ("nonvar", 1),
        ("atom", 1),
        ("number", 1),
        ("integer", 1),
        ("float", 1),
        ("atomic", 1),
        ("compound", 1),
        ("callable", 1),
        ("ground", 1),
        ("string", 1),
        ("is_list", 1),
        ("copy_term", 2),
        ("term_variables", 2),
        # arithmetic: operand sizes are bounded before the big operation runs
        # (artprof_server.query.arith, max_integer_size)
        ("is", 2),
        ("=:=", 2),
        ("=\\=", 2),
        ("<", 2),
        (">", 2),
        ("=<", 2),
        (">=", 2),
        ("succ", 2),
        ("plus", 3),
        ("between", 3),  # a generator: one step per solution
        # text: linear in the atoms' lengths
        ("atom_length", 2),
        ("atom_concat", 3),
        ("sub_atom", 5),
        ("atom_string", 2),
        ("string_concat", 3),
        ("string_length", 2),
        ("string_lower", 2),
        ("string_upper", 2),
        ("string_to_atom", 2),
        ("upcase_atom", 2),
        ("downcase_atom", 2),
        ("char_code", 2),
        # lists: linear (or n log n) in a list that steps built
        ("memberchk", 2),
        ("$reverse", 2),  # reverse/2 of a proper list (reverse/2 itself is clauses)
        ("$skip_list", 3),
        ("$must_be_list", 1),
        ("msort", 2),
        ("sort", 2),
        ("sort", 4),
        ("keysort", 2),
        ("list_to_set", 2),
        ("sum_list", 2),
        ("sumlist", 2),
        ("max_list", 2),
        ("min_list", 2),
        ("max_member", 2),
        ("min_member", 2),
        # knowledge base: one triple or one index slice
        ("rdf_equal", 2),
        ("rdf_global_id", 2),
        ("rdf_is_bnode", 1),
        ("rdf_is_literal", 1),
        ("rdf_is_resource", 1),
        ("rdf_literal_value", 2),
        ("rdf_current_prefix", 2),
        ("current_prolog_flag", 2),
        ("get_time", 1),
    }
)


def _key(term: Term) -> Key | None:
    if type(term) is Struct:
        return (term.name, len(term.args))
    if type(term) is Atom:
        return (term.name, 0)
    return None


def possible_calls(
    goal: Term, clauses_of: Callable[[Key], Iterable[Term]]
) -> Iterator[tuple[Key, Term]]:
    """Every atom and compound that running ``goal`` might call, with its key: each one
    anywhere in the goal (a term used as plain data counts too: it can be called later),
    then the same in the clauses of every predicate reached that way (``clauses_of``,
    each predicate once; empty for a built-in). A compound met twice is given once."""
    seen_predicates: set[Key] = set()
    seen_terms: set[int] = set()
    stack: list[Term] = [goal]
    while stack:
        term = deref(stack.pop())
        key = _key(term)
        if key is None:
            continue
        if type(term) is Struct:
            if id(term) in seen_terms:
                continue
            seen_terms.add(id(term))
            stack.extend(term.args)
        yield key, term
        if key not in seen_predicates:
            seen_predicates.add(key)
            stack.extend(clauses_of(key))


class CostBound:
    """Decides whether a goal is bounded (module docstring).

    ``is_builtin(key)`` tells a registered built-in; ``clauses_of(key)`` gives a
    predicate's clauses as terms (empty for a built-in or an unknown key). Every possible
    call counts (:func:`possible_calls`): a built-in used as plain data makes a goal
    unbounded, which costs speed, not correctness.
    """

    def __init__(
        self,
        is_builtin: Callable[[Key], bool],
        clauses_of: Callable[[Key], Iterable[Term]],
        bounded: frozenset[Key] = BOUNDED_BUILTINS,
    ) -> None:
        self._is_builtin = is_builtin
        self._clauses_of = clauses_of
        self._bounded = bounded

    def is_bounded(self, goal: Term) -> bool:
        if type(deref(goal)) is Var:
            return False
        for key, term in possible_calls(goal, self._clauses_of):
            if self._is_builtin(key) and key not in self._bounded:
                return False
            if type(term) is Struct:
                args = [deref(a) for a in term.args]
                if any(type(args[i]) is Var for i in _GOAL_ARGUMENTS.get(key, ())):
                    return False  # a goal built at run time
                if key in _NEED_A_BOUND_ARGUMENT and all(type(a) is Var for a in args):
                    return False
        return True
