"""Roles: tokens to principals, the role a goal needs, and the run-time guard."""

from __future__ import annotations

import pytest

from artprof_server.access import (
    ANONYMOUS,
    Role,
    TokenTable,
    acting_as,
    demand,
    require,
)
from artprof_server.config import Settings
from artprof_server.errors import Forbidden, Unauthenticated
from artprof_server.goal_effects import BUILTIN_ROLES, GoalAccess
from artprof_server.query import Engine, parse_query
from artprof_server.services import build_services

# Built-ins that only read (or change nothing outside the query). A built-in missing from
# both this set and BUILTIN_ROLES fails test_every_builtin_is_classified: whoever adds a
# built-in decides here whether it has side effects.
_READ_ONLY_TEXT = """!/0 *->/2 ,/2 ->/2 :/2 ;/2 </2 =../2 =/2 =:=/2 =</2 ==/2 =\\=/2 >/2 >=/2 >>/2 >>/3
    >>/4 >>/5 >>/6 >>/7 >>/8 >>/9 @</2 @=</2 @>/2 @>=/2 \\+/1 \\=/2 \\==/2 ^/2 aggregate_all/3
    =@=/2 \\=@=/2 subsumes_term/2 acyclic_term/1 cyclic_term/1 numbervars/3
    $must_be_list/1 $reverse/2 $skip_list/3
    limit/2 offset/2 call_nth/2 distinct/1 distinct/2 order_by/2 must_be/2 is_of_type/2 aggregate/3
    compound_name_arity/3 compound_name_arguments/3 text_to_string/2
    write/2 print/2 writeln/2 writeq/2 write_canonical/2 nl/1 tab/2 atomics_to_string/2
    bagof/3 setof/3 current_prolog_flag/2 repeat/0
    with_output_to/2 string_code/3 nb_getval/2 nb_setval/2
    arg/3 atom/1 atom_chars/2 atom_codes/2 atom_concat/3 atom_length/2 atom_number/2
    atom_string/2 atom_to_term/3 atomic/1 atomic_list_concat/2 atomic_list_concat/3
    between/3 call/1 call/2 call/3 call/4 call/5 call/6 call/7 call/8 callable/1 catch/3
    char_code/2 clause/2 compare/3 compound/1 concat_atom/2 concat_atom/3 copy_term/2
    current_predicate/1 discontiguous/1 downcase_atom/2 ensure_loaded/1 fail/0 false/0
    findall/3 findall/4 flatten/2 float/1 forall/2 format/1 format/2 format/3 functor/3
    get_operator/3 get_time/1 ground/1 ignore/1 integer/1 is/2 is_assoc/1 is_dict/1
    is_list/1 keysort/2 length/2 list_to_set/2 max_list/2 max_member/2 memberchk/2
    min_list/2 min_member/2 module/2 msort/2 multifile/1 nl/0 nonvar/1 not/1 nth0/3
    nth1/3 number/1 number_chars/2 number_codes/2 number_string/2 numlist/3
    object_class/2 object_features/2 object_pose_at/3 object_similarity/3 once/1
    otherwise/0 pairs_keys_values/3 plus/3 print/1 print_message/2 rdf/3 rdf/4
    rdf_current_prefix/2 rdf_equal/2 rdf_global_id/2 rdf_has/3 rdf_has/4 rdf_is_bnode/1
    rdf_is_literal/1 rdf_is_resource/1 rdf_literal_value/2 rdf_resource/1 rdf_subject/1
    rdfs_individual_of/2 rdfs_subclass_of/2 rdfs_subproperty_of/2 read_term_from_atom/3
    reverse/2 select_operator/4 setarg/3 sformat/3 sort/2 sort/4
    split_string/4 statistics/2 string/1 string_chars/2 string_codes/2 string_concat/3
    string_length/2 string_lower/2 string_to_atom/2 string_upper/2 style_check/1
    sub_atom/5 sub_string/5 succ/2 sum_list/2 sumlist/2 tab/1 table/1 term_string/2
    term_to_atom/2 term_variables/2 text_concat/3 throw/1 true/0
    unify_with_occurs_check/2 upcase_atom/2 use_module/1 use_module/2 var/1 write/1
    write_canonical/1 writeln/1 writeq/1 |/2"""
READ_ONLY_BUILTINS = frozenset(_READ_ONLY_TEXT.split())


@pytest.fixture(scope="module")
def engine():
    services = build_services(Settings())
    yield services.engine
    services.close()


def test_every_builtin_is_classified(engine: Engine) -> None:
    classified = READ_ONLY_BUILTINS | {f"{n}/{a}" for n, a in BUILTIN_ROLES}
    unclassified = sorted(set(engine.builtins.indicators()) - classified)
    assert not unclassified, (
        f"built-ins {unclassified} are not classified: list a built-in with side effects "
        "in artprof_server.goal_effects.BUILTIN_ROLES, a read-only one in READ_ONLY_BUILTINS"
    )


def test_roles_are_ordered() -> None:
    assert Role.ADMIN.allows(Role.WRITE) and Role.WRITE.allows(Role.READ)
    assert not Role.READ.allows(Role.WRITE) and not Role.WRITE.allows(Role.ADMIN)


def test_token_table_authenticates_without_repeating_tokens() -> None:
    table = TokenTable({"r-secret": Role.READ, "a-secret": Role.ADMIN})
    assert table.authenticate("r-secret").role is Role.READ
    assert table.authenticate("a-secret").role is Role.ADMIN
    # the owner name is stable and says nothing of the token
    owner = table.authenticate("r-secret").owner
    assert owner == table.authenticate("r-secret").owner and "r-secret" not in owner
    for given in (None, "", "r-secre", "r-secret "):
        with pytest.raises(Unauthenticated) as info:
            table.authenticate(given)
        assert "secret" not in info.value.message
    assert "secret" not in repr(table)


def test_no_tokens_means_anonymous_admin() -> None:
    assert TokenTable({}).authenticate(None) is ANONYMOUS
    assert ANONYMOUS.role is Role.ADMIN


def test_require_names_the_role_needed() -> None:
    reader = TokenTable({"t": Role.READ}).authenticate("t")
    with pytest.raises(Forbidden) as info:
        require(reader, Role.WRITE, "asserting triples")
    assert info.value.details == {"required_role": "write", "role": "read"}
    require(reader, Role.READ, "reading")  # enough: no error


def test_demand_checks_only_inside_a_query() -> None:
    demand(Role.ADMIN, "anything")  # outside a query: the route checked already
    with acting_as(Role.READ), pytest.raises(Forbidden):
        demand(Role.WRITE, "changing the knowledge base")
    with acting_as(Role.WRITE):
        demand(Role.WRITE, "changing the knowledge base")
        with pytest.raises(Forbidden):
            demand(Role.ADMIN, "registering a prefix")
    demand(Role.ADMIN, "anything")  # the role is reset after the block


def _needed(engine: Engine, text: str) -> tuple[Role, str | None]:
    goal, _ = parse_query(text, engine.kb.prefixes)
    effect = GoalAccess(engine.clause_terms).required_role(goal)
    return effect.role, effect.predicate


@pytest.mark.parametrize(
    ("text", "role", "predicate"),
    [
        ("X = 1", Role.READ, None),
        ("rdfs_individual_of(X, artprof:'Fruit')", Role.READ, None),
        ("precondition(A, B, C)", Role.READ, None),  # the planning rules only read
        ("rdf_assert(artprof:a, artprof:b, artprof:c)", Role.WRITE, "rdf_assert/3"),
        ("X = 1, (X > 0 -> assertz(seen(X)) ; true)", Role.WRITE, "assertz/1"),
        ("retract((precondition(A,B,C) :- D))", Role.WRITE, "retract/1"),
        ("findall(X, (member(X, [1]), retractall(p(X))), _)", Role.WRITE, "retractall/1"),
        ("G = rdf_retract(_, _, _), call(G)", Role.WRITE, "rdf_retract/3"),
        ("comp_object_detect(cam, Objects)", Role.WRITE, "comp_object_detect/2"),
        ("rdf_register_prefix(ex, 'http://example.org/')", Role.ADMIN, "rdf_register_prefix/2"),
        ("assertz(x), rdf_register_prefix(ex, 'http://example.org/')", Role.ADMIN, None),
    ],
)
def test_the_role_a_goal_needs(engine: Engine, text: str, role: Role, predicate: str) -> None:
    found_role, found_predicate = _needed(engine, text)
    assert found_role is role
    if predicate is not None:
        assert found_predicate == predicate


def test_side_effects_are_found_through_rules(engine: Engine) -> None:
    engine.consult(
        "logs(X) :- helper(X).\nhelper(X) :- assertz(logged(X)).\nsafe(X) :- X > 1.\n",
        source="effects-test",
    )
    try:
        assert _needed(engine, "logs(1)") == (Role.WRITE, "assertz/1")
        assert _needed(engine, "safe(2)") == (Role.READ, None)
        # a recursive rule is searched once, and ends
        engine.consult("loop(X) :- loop(X).\n", source="effects-loop")
        assert _needed(engine, "loop(1)") == (Role.READ, None)
    finally:
        engine.unload("effects-test")
        engine.unload("effects-loop")
