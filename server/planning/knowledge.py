"""The knowledge side of planning: Algorithm 1's :class:`~.algorithm.Domain` over the
knowledge base and the rules of ``ontology/rules/planning.pl``.

Everything action-specific is knowledge; this module only asks the rules:

=====================================  ==============================================
Domain method                          rule it asks (planning.pl)
=====================================  ==============================================
``unmet(a)``                           ``unmet_precondition(A, Cond)`` (first solution)
``pre_actions(a, cond)``               ``pre_action_candidate(A, Cond, Seq, Reason)``
                                       (every solution, in order; ``Seq`` a list of
                                       ``action(Class, Object)`` or
                                       ``action(Class, Object, Location)``)
effects of a succeeded action          ``action_effect(A, Effect)``, Effect one of
                                       ``add(S, P, O)`` / ``del(S, P, O)`` (unbound =
                                       any)
a class role at issue time             ``resolve_object(ClassOrIndividual, Individual)``
=====================================  ==============================================

Goals are built as terms (no parsing per call). Plan actions are individuals in the
``plans`` graph, so the rules read their roles with plain ``rdf/3``.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

from rdflib import RDF, Literal, URIRef
from rdflib.term import Node

from artprof_server.errors import ArtprofError, InvalidInput
from artprof_server.kb import Batch, KnowledgeBase, Pattern, Triple
from artprof_server.kb.ontology import is_declared_class, local_name
from artprof_server.namespaces import ARTPROF
from artprof_server.planning.algorithm import Candidate, Condition
from artprof_server.planning.results import ActionStatus
from artprof_server.planning.state import Trace, nodes_from_json, nodes_to_json
from artprof_server.planning.tasks import PLAN_NS, ROLES
from artprof_server.query import Term, rdf_terms, terms
from artprof_server.query.parser import parse_term
from artprof_server.query.writer import term_to_text

if TYPE_CHECKING:
    from artprof_server.query import Engine


@dataclass(eq=False)
class PlanAction:
    """One action of a plan (identity-hashed: two NavigatingTo(plate) are two actions).

    ``iri`` is None until the action is materialised in the plans graph (depth-0
    actions at plan creation; pre-actions when their candidate is entered)."""

    cls: URIRef
    roles: dict[URIRef, Node] = field(default_factory=dict)
    depth: int = 0
    iri: URIRef | None = None
    parent: PlanAction | None = None
    reason: str = ""
    status: ActionStatus = "pending"
    attempts: int = 0

    @property
    def obj(self) -> Node | None:
        return self.roles.get(ARTPROF.objectActedOn)

    @property
    def location(self) -> Node | None:
        return self.roles.get(ARTPROF.toLocation)


class Rules:
    """Calls into the query engine with terms (the planner's only way to the rules)."""

    def __init__(self, engine: Engine, kb: KnowledgeBase) -> None:
        self.engine = engine
        self.kb = kb

    def solve(self, name: str, *args: object, limit: int | None = None) -> list[list[Term]]:
        """Solutions of ``name(args...)``; an argument None is an output variable. Each
        solution lists the output values (resolved terms) in argument order."""
        goal_args: list[Term] = []
        outputs: list[terms.Var] = []
        for arg in args:
            if arg is None:
                var = terms.Var("_")
                goal_args.append(var)
                outputs.append(var)
            else:
                goal_args.append(self.to_term(arg))
        goal = terms.Struct(name, tuple(goal_args))
        found: list[list[Term]] = []
        with self.engine.query(goal) as query:
            while limit is None or len(found) < limit:
                if query.next_solution() is None:
                    break
                found.append([terms.resolve(v) for v in outputs])
        return found

    def first(self, name: str, *args: object) -> list[Term] | None:
        found = self.solve(name, *args, limit=1)
        return found[0] if found else None

    def to_term(self, value: object) -> Term:
        """A node as its term, a name as an atom; anything else is a term already (the
        callers pass nodes, predicate names or terms they built)."""
        if isinstance(value, Node):
            return rdf_terms.from_node(value)
        if isinstance(value, str):
            return terms.Atom(value)
        return cast(Term, value)

    def to_node(self, term: Term) -> Node | None:
        """A term to an rdflib node; None for an unbound variable (a wildcard)."""
        term = terms.deref(term)
        if type(term) is terms.Var:
            return None
        return rdf_terms.to_node(term, strict=False)


class Show:
    """Short readable names: prefix:local for vocabulary, the local name for plan
    actions and perceived objects, Prolog-ish text for condition terms."""

    def __init__(self, kb: KnowledgeBase) -> None:
        self.kb = kb

    def iri(self, node: object) -> str:
        text = str(node)
        if text.startswith("http://artprof.org/kb/"):
            return local_name(text)
        best = ""
        best_prefix = ""
        for prefix, namespace in self.kb.prefixes.items():
            if text.startswith(namespace) and len(namespace) > len(best):
                best, best_prefix = namespace, prefix
        if best and text[len(best) :].replace("_", "a").isalnum():
            return f"{best_prefix}:{text[len(best) :]}"
        return text

    def term(self, term: Term) -> str:
        term = terms.deref(term)
        if type(term) is terms.Atom:
            return self.iri(term.name) if ":" in term.name else term.name
        if type(term) is terms.Var:
            return "_"
        if type(term) is terms.Struct:
            items = terms.list_to_python(term)
            if items is not None and term.name == terms.LIST_FUNCTOR:
                return "[" + ", ".join(self.term(i) for i in items) + "]"
            if term.name == "literal" and len(term.args) == 1:
                inner = terms.deref(term.args[0])
                if type(inner) is terms.Struct and inner.name == "type" and len(inner.args) == 2:
                    return self.term(inner.args[1])
                return self.term(inner)
            return f"{term.name}({', '.join(self.term(a) for a in term.args)})"
        if isinstance(term, str):
            return repr(term)
        return str(term)

    def action(self, action: PlanAction) -> str:
        name = local_name(action.iri) if action.iri is not None else local_name(action.cls)
        args = [self.iri(v) for v in (action.obj, action.location) if v is not None]
        return f"{name}({', '.join(args)})"


class KnowledgeDomain:
    """Algorithm 1's Domain for one plan (its own action instances and status).

    Every answer it gives the run is recorded in :attr:`trace`; while the trace
    replays (a plan restored from the knowledge, :mod:`.state`) the answers come from
    it instead of the rules, and entering a candidate writes nothing (its actions are
    in the knowledge already)."""

    def __init__(self, kb: KnowledgeBase, rules: Rules, plan_id: str) -> None:
        self.kb = kb
        self.rules = rules
        self.show = Show(kb)
        self.plan_id = plan_id
        self.namespace = f"{PLAN_NS}{plan_id}/"
        self.actions: list[PlanAction] = []
        self._numbers: dict[str, itertools.count[int]] = {}
        self.subjects: set[URIRef] = set()
        self.dropped: list[PlanAction] = []  # dropped since the last decision was written
        self._unmet_memo: dict[tuple[PlanAction, int], Condition | None] = {}
        self._achieved: dict[tuple[PlanAction, int], bool] = {}
        self.trace = Trace()

    # ------------------------------------------------------------ Domain

    def unmet(self, action: PlanAction) -> Condition | None:
        trace = self.trace
        if trace.replaying:
            entry = trace.take("u")
            if entry[1] is None:
                return None
            evidence = str(entry[3]) if len(entry) > 3 else ""  # traces stored before it
            return Condition(entry[1], parse_term(entry[2]), evidence)
        condition = self._unmet(action)
        trace.record(
            ["u", None]
            if condition is None
            else [
                "u",
                condition.text,
                # every Condition this Domain makes holds a term (see _unmet)
                term_to_text(cast(Term, condition.term), quoted=True),
                condition.evidence,
            ]
        )
        return condition

    def _unmet(self, action: PlanAction) -> Condition | None:
        # Algorithm 1 asks about the same action several times within one decision;
        # between two writes of the knowledge base the answer cannot change, so it is
        # memoised per kb.generation (the planner also clears the memo before every
        # decision, so rules consulted meanwhile are seen).
        key = (action, self.kb.generation)
        if key in self._unmet_memo:
            return self._unmet_memo[key]
        found = self.rules.first("unmet_precondition", action.iri, None)
        condition = (
            None
            if found is None
            else Condition(self.show.term(found[0]), found[0], self.evidence(found[0]))
        )
        if len(self._unmet_memo) > 256:
            self._unmet_memo.clear()
        self._unmet_memo[key] = condition
        return condition

    def evidence(self, condition: object) -> str:
        """Every ``condition_evidence(Cond, Why)`` of a condition term, as text ("" for
        none): why the knowledge says it does not hold (an object no longer seen)."""
        found = self.rules.solve("condition_evidence", condition, None)
        return "; ".join(dict.fromkeys(self.show.term(why) for (why,) in found))

    def forget(self) -> None:
        """Drop memoised answers (before a decision)."""
        self._unmet_memo.clear()
        self._achieved.clear()

    def pre_actions(self, action: PlanAction, unmet: Condition) -> Iterable[Candidate[PlanAction]]:
        trace = self.trace
        if trace.replaying:
            while trace.peek() == "c":
                _, reason, sequence = trace.take("c")
                yield Candidate(
                    tuple(
                        PlanAction(
                            cls=URIRef(cls), roles=nodes_from_json(roles), depth=action.depth + 1
                        )
                        for cls, roles in sequence
                    ),
                    reason,
                )
            trace.take("e")
            return
        for candidate in self._pre_actions(action, unmet):
            trace.record(
                [
                    "c",
                    candidate.reason,
                    [[str(a.cls), nodes_to_json(a.roles)] for a in candidate.actions],
                ]
            )
            yield candidate
        trace.record(["e"])

    def _pre_actions(self, action: PlanAction, unmet: Condition) -> Iterable[Candidate[PlanAction]]:
        seen: set[tuple[object, ...]] = set()
        for seq_term, reason_term in self.rules.solve(
            "pre_action_candidate", action.iri, unmet.term, None, None
        ):
            actions = self._sequence(seq_term, action)
            key = tuple((a.cls, tuple(sorted(a.roles.items()))) for a in actions)
            if not actions or key in seen:
                continue
            seen.add(key)
            yield Candidate(tuple(actions), self.show.term(reason_term))

    def achieved(self, action: PlanAction) -> bool:
        """Executed with success, or its goals (``already_achieved/1``) hold already."""
        trace = self.trace
        if trace.replaying:
            return bool(trace.take("a")[1])
        found = self._is_achieved(action)
        trace.record(["a", found])
        return found

    def _is_achieved(self, action: PlanAction) -> bool:
        if action.status == "succeeded":
            return True
        if action.iri is None:
            return False
        key = (action, self.kb.generation)
        found = self._achieved.get(key)
        if found is None:
            found = self.rules.first("already_achieved", action.iri) is not None
            if len(self._achieved) > 256:
                self._achieved.clear()
            self._achieved[key] = found
        return found

    def enter(self, candidate: Candidate[PlanAction], depth: int, parent: PlanAction) -> None:
        batch = Batch(graph="plans")
        for action in candidate.actions:
            if action.iri is None:
                action.depth = depth
                action.parent = parent
                action.reason = f"pre-action for {self.show.action(parent)}: {candidate.reason}"
                self.materialise(action, batch)
        if not self.trace.replaying:  # replayed actions are in the knowledge already
            self.kb.apply(batch)

    def describe(self, action: PlanAction) -> str:
        return self.show.action(action)

    def drop(self, action: PlanAction, reason: str) -> None:
        """Record that an entered pre-action will not run (status ``dropped``, and why
        in its ``planReason``); the planner writes it with the next decision."""
        action.reason = f"{action.reason}; {reason}" if action.reason else reason
        self.dropped.append(action)

    # ----------------------------------------------------------- helpers

    def new_action(self, cls: URIRef, roles: dict[URIRef, Node], depth: int = 0) -> PlanAction:
        return PlanAction(cls=cls, roles=dict(roles), depth=depth)

    def mint(self, cls: Node) -> URIRef:
        name = local_name(cls)
        counter = self._numbers.setdefault(name, itertools.count(1))
        return URIRef(f"{self.namespace}{name}_{next(counter):03d}")

    def materialise(self, action: PlanAction, batch: Batch) -> URIRef:
        """Give the action an IRI and write it (type, roles, bookkeeping) into ``batch``
        (a plans-graph batch)."""
        action.iri = self.mint(action.cls)
        self.actions.append(action)
        self.subjects.add(action.iri)
        batch.add(action.iri, RDF.type, action.cls)
        for prop, value in action.roles.items():
            batch.add(action.iri, prop, value)
        batch.add(action.iri, ARTPROF.actionStatus, Literal(action.status))
        if action.parent is not None and action.parent.iri is not None:
            batch.add(action.iri, ARTPROF.preActionFor, action.parent.iri)
        if action.reason:
            batch.add(action.iri, ARTPROF.planReason, Literal(action.reason))
        return action.iri

    def set_status(self, action: PlanAction, status: ActionStatus, batch: Batch) -> None:
        """Record ``status`` in ``batch`` (a plans batch that may already hold a status
        change of the same action: the last one wins)."""
        if action.iri is not None:
            iri = action.iri
            batch.additions = [
                t for t in batch.additions if not (t[0] == iri and t[1] == ARTPROF.actionStatus)
            ]
            batch.removals.extend(self.kb.triples(iri, ARTPROF.actionStatus, None))
            batch.add(iri, ARTPROF.actionStatus, Literal(status))
        action.status = status

    def resolve_roles(self, action: PlanAction, batch: Batch) -> list[str]:
        """Replace every class-valued role by the individual ``resolve_choice/3`` gives
        (the held one, else the candidate of least ``choice_cost/2``); leave it when
        there is none. Returns why, for each role where there was a choice to make."""
        choices: list[str] = []
        for prop in ROLES:
            value = action.roles.get(prop)
            if value is None or not is_declared_class(self.kb, value):
                continue
            found = self.rules.first("resolve_choice", value, None, None)
            if found is None:
                continue
            choice = self._choice_text(found[1])
            # Instances that no longer count (absent: seen missing), so the trace says why
            # the one taken is not the one the plan went for before.
            evidence = self.evidence(terms.Struct("perceived", (self.rules.to_term(value),)))
            if evidence:
                choice = (
                    f"{choice}; not counted: {evidence}" if choice else f"(not counted: {evidence})"
                )
            if choice:
                choices.append(f"{local_name(prop)} {self.show.term(found[0])} {choice}")
            node = self.rules.to_node(found[0])
            if node is None or node == value:
                continue
            if action.iri is not None:
                batch.remove(action.iri, prop, value)
                batch.add(action.iri, prop, node)
            action.roles[prop] = node
        return choices

    def _choice_text(self, why: Term) -> str:
        """``chosen(O, Cost, over([Cost-X, ...]))`` as text; "" when there was no other
        candidate (nothing to explain)."""
        why = terms.deref(why)
        if type(why) is not terms.Struct or why.name != "chosen" or len(why.args) != 3:
            return ""
        over = terms.deref(why.args[2])
        others = terms.list_to_python(over.args[0]) if type(over) is terms.Struct else None
        if not others:
            return ""
        shown = []
        for pair in others:
            pair = terms.deref(pair)
            if type(pair) is terms.Struct and pair.name == "-" and len(pair.args) == 2:
                shown.append(f"{self.show.term(pair.args[1])} {self.show.term(pair.args[0])}")
            else:
                shown.append(self.show.term(pair))
        return (
            f"chosen by choice_cost/2 {self.show.term(why.args[1])} over "
            f"{', '.join(shown)} (cost: [not within reach, distance in m, closed "
            "containers it is in], smallest first)"
        )

    def effects(self, action: PlanAction) -> tuple[list[Pattern], list[Triple]]:
        """(deletion patterns, additions) of ``action_effect/2`` for a succeeded action."""
        deletions: list[Pattern] = []
        additions: list[Triple] = []
        for (effect,) in self.rules.solve("action_effect", action.iri, None):
            effect = terms.deref(effect)
            if type(effect) is not terms.Struct or effect.name not in ("add", "del"):
                raise InvalidInput(f"action_effect/2 gave {self.show.term(effect)}")
            if len(effect.args) != 3:
                raise InvalidInput(f"action_effect/2 gave {self.show.term(effect)}")
            try:
                s, p, o = (self.rules.to_node(a) for a in effect.args)
            except ArtprofError as exc:
                raise InvalidInput(
                    f"action_effect/2 gave {self.show.term(effect)}: {exc.message}"
                ) from None
            if effect.name == "add":
                if s is None or p is None or o is None:
                    raise InvalidInput(f"add effect with a variable: {self.show.term(effect)}")
                additions.append((s, p, o))
            else:
                deletions.append((s, p, o))
        return deletions, additions

    def _sequence(self, seq_term: Term, parent: PlanAction) -> list[PlanAction]:
        items = terms.list_to_python(terms.deref(seq_term))
        if items is None:
            raise InvalidInput(
                f"pre_action_candidate/4 for {self.show.action(parent)} gave a sequence "
                f"that is not a list: {self.show.term(seq_term)}"
            )
        actions: list[PlanAction] = []
        for item in items:
            item = terms.deref(item)
            if (
                type(item) is not terms.Struct
                or item.name != "action"
                or len(item.args)
                not in (
                    2,
                    3,
                )
            ):
                raise InvalidInput(
                    "pre_action_candidate/4: a sequence holds action(Class, Object) or "
                    f"action(Class, Object, Location), not {self.show.term(item)}"
                )
            cls = self.rules.to_node(item.args[0])
            if not isinstance(cls, URIRef):
                raise InvalidInput(
                    f"pre_action_candidate/4: bad action class in {self.show.term(item)}"
                )
            roles: dict[URIRef, Node] = {}
            obj = self.rules.to_node(item.args[1])
            if obj is not None:
                roles[ARTPROF.objectActedOn] = obj
            if len(item.args) == 3:
                loc = self.rules.to_node(item.args[2])
                if loc is not None:
                    roles[ARTPROF.toLocation] = loc
            actions.append(PlanAction(cls=cls, roles=roles, depth=parent.depth + 1))
        return actions
