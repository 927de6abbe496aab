"""Library predicates defined in Prolog (loaded as built-ins users cannot redefine)."""

_LISTS = r"""
append([], L, L).
append([H|T], L, [H|R]) :- append(T, L, R).
append(Lists, List) :- '$must_be_list'(Lists), '$append_lists'(Lists, List).
'$append_lists'([], []).
'$append_lists'([L|Ls], As) :- append(L, Ws, As), '$append_lists'(Ls, Ws).
member(X, [X|_]).
member(X, [_|T]) :- member(X, T).
select(X, [X|T], T).
select(X, [H|T], [H|R]) :- select(X, T, R).
selectchk(X, L, R) :- select(X, L, R), !.
select(X, Xs, Y, Ys) :- '$select4'(Xs, X, Y, Ys).
'$select4'([X|T], X, Y, [Y|T]).
'$select4'([H|T], X, Y, [H|T2]) :- '$select4'(T, X, Y, T2).
exclude(_, [], []).
exclude(P, [H|T], R) :- ( call(P, H) -> R = R1 ; R = [H|R1] ), exclude(P, T, R1).
include(_, [], []).
include(P, [H|T], R) :- ( call(P, H) -> R = [H|R1] ; R = R1 ), include(P, T, R1).
partition(_, [], [], []).
partition(P, [H|T], I, E) :-
    ( call(P, H) -> I = [H|I1], E = E1 ; I = I1, E = [H|E1] ),
    partition(P, T, I1, E1).
maplist(_, []).
maplist(G, [A|As]) :- call(G, A), maplist(G, As).
maplist(_, [], []).
maplist(G, [A|As], [B|Bs]) :- call(G, A, B), maplist(G, As, Bs).
maplist(_, [], [], []).
maplist(G, [A|As], [B|Bs], [C|Cs]) :- call(G, A, B, C), maplist(G, As, Bs, Cs).
maplist(_, [], [], [], []).
maplist(G, [A|As], [B|Bs], [C|Cs], [D|Ds]) :- call(G, A, B, C, D), maplist(G, As, Bs, Cs, Ds).
foldl(G, L, V0, V) :- '$foldl'(L, G, V0, V).
'$foldl'([], _, V, V).
'$foldl'([X|Xs], G, V0, V) :- call(G, X, V0, V1), '$foldl'(Xs, G, V1, V).
foldl(G, L1, L2, V0, V) :- '$foldl'(L1, L2, G, V0, V).
'$foldl'([], [], _, V, V).
'$foldl'([X|Xs], [Y|Ys], G, V0, V) :- call(G, X, Y, V0, V1), '$foldl'(Xs, Ys, G, V1, V).
foldl(G, L1, L2, L3, V0, V) :- '$foldl'(L1, L2, L3, G, V0, V).
'$foldl'([], [], [], _, V, V).
'$foldl'([X|Xs], [Y|Ys], [Z|Zs], G, V0, V) :-
    call(G, X, Y, Z, V0, V1), '$foldl'(Xs, Ys, Zs, G, V1, V).
last([X|Xs], Last) :- '$last'(Xs, X, Last).
'$last'([], Last, Last).
'$last'([X|Xs], _, Last) :- '$last'(Xs, X, Last).
nextto(X, Y, [X, Y|_]).
nextto(X, Y, [_|T]) :- nextto(X, Y, T).
proper_length(List, Length) :- is_list(List), length(List, Length).
% nth0/4, nth1/4: the element at an index and the list without it (or, with the list
% unbound, the list with Elem put in at the index)
nth0(N, List, Elem, Rest) :- integer(N), N >= 0, !, '$nth_del'(N, List, Elem, Rest).
nth0(N, List, Elem, Rest) :- var(N), !, '$nth_gen'(List, Elem, Rest, 0, N).
nth0(N, _, _, _) :- must_be(nonneg, N).
nth1(N, List, Elem, Rest) :-
    integer(N), N >= 1, !, N0 is N - 1, '$nth_del'(N0, List, Elem, Rest).
nth1(N, List, Elem, Rest) :- var(N), !, '$nth_gen'(List, Elem, Rest, 1, N).
nth1(N, _, _, _) :- must_be(positive_integer, N).
'$nth_del'(0, [Elem|Rest], Elem, Rest) :- !.
'$nth_del'(N, [H|T], Elem, [H|Rest]) :- N1 is N - 1, '$nth_del'(N1, T, Elem, Rest).
'$nth_gen'([Elem|Rest], Elem, Rest, N, N).
'$nth_gen'([H|T], Elem, [H|Rest], N0, N) :- N1 is N0 + 1, '$nth_gen'(T, Elem, Rest, N1, N).
partition(Pred, List, Less, Equal, Greater) :- '$partition'(List, Pred, Less, Equal, Greater).
'$partition'([], _, [], [], []).
'$partition'([H|T], Pred, L, E, G) :- call(Pred, H, Diff), '$partition'(Diff, H, Pred, T, L, E, G).
'$partition'(<, H, Pred, T, [H|L], E, G) :- !, '$partition'(T, Pred, L, E, G).
'$partition'(=, H, Pred, T, L, [H|E], G) :- !, '$partition'(T, Pred, L, E, G).
'$partition'(>, H, Pred, T, L, E, [H|G]) :- !, '$partition'(T, Pred, L, E, G).
'$partition'(Diff, _, _, _, _, _, _) :- must_be(oneof([<, =, >]), Diff).
% clumped/2: each run of identical (==) items as Item-Count
clumped([], []).
clumped([H|T0], [H-C|T]) :- '$clumped'(T0, H, 1, C, T1), clumped(T1, T).
'$clumped'([H|T0], P, C0, C, T) :- H == P, !, C1 is C0 + 1, '$clumped'(T0, P, C1, C, T).
'$clumped'(L, _, C, C, L).
is_set(Set) :- is_list(Set), length(Set, N), sort(Set, Sorted), length(Sorted, N).
same_length([], []).
same_length([_|Xs], [_|Ys]) :- same_length(Xs, Ys).
selectchk(X, Xs, Y, Ys) :- select(X, Xs, Y, Ys), !.
map_list_to_pairs(Function, List, Pairs) :- '$map_pairs'(List, Function, Pairs).
'$map_pairs'([], _, []).
'$map_pairs'([H|T], Function, [K-H|Pairs]) :-
    call(Function, H, K), '$map_pairs'(T, Function, Pairs).
transpose_pairs(Pairs, Transposed) :- '$flip_pairs'(Pairs, Flipped), keysort(Flipped, Transposed).
'$flip_pairs'([], []).
'$flip_pairs'([K-V|T], [V-K|Flipped]) :- '$flip_pairs'(T, Flipped).
% max_member/3, min_member/3: the extreme by an ordering predicate; the best so far
% stays only while call(Pred, Next, Best) (max) or call(Pred, Best, Next) (min) holds,
% so of equal elements the last wins, as in SWI-Prolog
max_member(Pred, Max, [H|T]) :- '$max_member'(T, Pred, H, Max).
'$max_member'([], _, Max, Max).
'$max_member'([H|T], Pred, Max0, Max) :-
    ( call(Pred, H, Max0) -> Max1 = Max0 ; Max1 = H ), '$max_member'(T, Pred, Max1, Max).
min_member(Pred, Min, [H|T]) :- '$min_member'(T, Pred, H, Min).
'$min_member'([], _, Min, Min).
'$min_member'([H|T], Pred, Min0, Min) :-
    ( call(Pred, Min0, H) -> Min1 = Min0 ; Min1 = H ), '$min_member'(T, Pred, Min1, Min).
% Both lists get one length first (a proper list's fixes the other's; two partial lists
% take each length in turn): otherwise a partial first list, permutation(P, [a, b]),
% runs forever after its answers. Clauses, not length/2, so that the cost of a goal
% calling it stays bounded (artprof_server.query.cost).
permutation(Xs, Ys) :-
    '$skip_list'(_, Xs, Xt), '$skip_list'(_, Ys, Yt),
    (   ( Xt == [] ; var(Xt) ), ( Yt == [] ; var(Yt) )
    ->  same_length(Xs, Ys)
    ;   '$must_be_list'(Xs), '$must_be_list'(Ys)
    ),
    '$permutation'(Xs, Ys).
'$permutation'([], []).
'$permutation'(L, [H|T]) :- select(H, L, R), '$permutation'(R, T).
% A proper list is reversed in Python; otherwise the reversal is built cell by cell,
% bounded by the second list's length when that is known (reverse(X, [1, 2])).
reverse(Xs, Ys) :- is_list(Xs), !, '$reverse'(Xs, Ys).
reverse(Xs, Ys) :- '$reverse'(Xs, [], Ys, Ys).
'$reverse'([], Ys, Ys, []).
'$reverse'([X|Xs], Reversed, Ys, [_|Bound]) :- '$reverse'(Xs, [X|Reversed], Ys, Bound).
delete([], _, []).
delete([H|T], X, R) :- ( H \= X -> R = [H|R1] ; R = R1 ), delete(T, X, R1).
subtract([], _, []).
subtract([H|T], L, R) :- ( memberchk(H, L) -> R = R1 ; R = [H|R1] ), subtract(T, L, R1).
intersection([], _, []).
intersection([H|T], L, R) :- ( memberchk(H, L) -> R = [H|R1] ; R = R1 ), intersection(T, L, R1).
union([], L, L).
union([H|T], L, R) :- ( memberchk(H, L) -> R = R1 ; R = [H|R1] ), union(T, L, R1).
pairs_keys([], []).
pairs_keys([K-_|T], [K|Ks]) :- pairs_keys(T, Ks).
pairs_values([], []).
pairs_values([_-V|T], [V|Vs]) :- pairs_values(T, Vs).
predsort(P, L, Sorted) :-
    length(L, N),
    '$predsort'(P, N, L, _, Sorted1), !,
    Sorted = Sorted1.
'$predsort'(P, 2, [X1,X2|L], L, R) :- !,
    call(P, Delta, X1, X2),
    '$sort2'(Delta, X1, X2, R).
'$predsort'(_, 1, [X|L], L, [X]) :- !.
'$predsort'(_, 0, L, L, []) :- !.
'$predsort'(P, N, L1, L3, R) :-
    N1 is N // 2, plus(N1, N2, N),
    '$predsort'(P, N1, L1, L2, R1),
    '$predsort'(P, N2, L2, L3, R2),
    '$predmerge'(P, R1, R2, R).
'$sort2'(<, X1, X2, [X1,X2]).
'$sort2'(=, X1, _, [X1]).
'$sort2'(>, X1, X2, [X2,X1]).
'$predmerge'(_, [], R, R) :- !.
'$predmerge'(_, R, [], R) :- !.
'$predmerge'(P, [H1|T1], [H2|T2], Result) :-
    call(P, Delta, H1, H2), !,
    '$predmerge_'(Delta, P, H1, H2, T1, T2, Result).
'$predmerge_'(<, P, H1, H2, T1, T2, [H1|R]) :- '$predmerge'(P, T1, [H2|T2], R).
'$predmerge_'(=, P, H1, _, T1, T2, [H1|R]) :- '$predmerge'(P, T1, T2, R).
'$predmerge_'(>, P, H1, H2, T1, T2, [H2|R]) :- '$predmerge'(P, [H1|T1], T2, R).
"""

# library(ordsets): sets as lists sorted in the standard order of terms, without
# duplicates (what sort/2 makes); each operation is a merge by compare/3.
_ORDSETS = r"""
list_to_ord_set(List, Set) :- sort(List, Set).
ord_empty([]).
ord_seteq(Set1, Set2) :- Set1 == Set2.
ord_union([], Set, Set).
ord_union([A|As], Bs, Union) :- '$ord_union'(Bs, A, As, Union).
'$ord_union'([], B, Bs, [B|Bs]).
'$ord_union'([A|As], B, Bs, Union) :- compare(O, A, B), '$ord_union'(O, A, As, B, Bs, Union).
'$ord_union'(<, A, As, B, Bs, [A|Union]) :- '$ord_union'(As, B, Bs, Union).
'$ord_union'(=, A, As, _, Bs, [A|Union]) :- ord_union(As, Bs, Union).
'$ord_union'(>, A, As, B, Bs, [B|Union]) :- '$ord_union'(Bs, A, As, Union).
ord_union(Sets, Set) :- append(Sets, Elements), sort(Elements, Set).
ord_add_element(Set1, Element, Set2) :- ord_union(Set1, [Element], Set2).
ord_subtract([], _, []).
ord_subtract([A|As], Bs, Difference) :- '$ord_subtract'(Bs, A, As, Difference).
'$ord_subtract'([], A, As, [A|As]).
'$ord_subtract'([B|Bs], A, As, Difference) :-
    compare(O, A, B), '$ord_subtract'(O, A, As, B, Bs, Difference).
'$ord_subtract'(<, A, As, B, Bs, [A|Difference]) :- ord_subtract(As, [B|Bs], Difference).
'$ord_subtract'(=, _, As, _, Bs, Difference) :- ord_subtract(As, Bs, Difference).
'$ord_subtract'(>, A, As, _, Bs, Difference) :- '$ord_subtract'(Bs, A, As, Difference).
ord_del_element(Set, Element, NewSet) :- ord_subtract(Set, [Element], NewSet).
ord_intersection([], _, []).
ord_intersection([A|As], Bs, Common) :- '$ord_intersection'(Bs, A, As, Common).
'$ord_intersection'([], _, _, []).
'$ord_intersection'([B|Bs], A, As, Common) :-
    compare(O, A, B), '$ord_intersection'(O, A, As, B, Bs, Common).
'$ord_intersection'(<, _, As, B, Bs, Common) :- '$ord_intersection'(As, B, Bs, Common).
'$ord_intersection'(=, A, As, _, Bs, [A|Common]) :- ord_intersection(As, Bs, Common).
'$ord_intersection'(>, A, As, _, Bs, Common) :- '$ord_intersection'(Bs, A, As, Common).
ord_symdiff(Set1, Set2, Difference) :-
    ord_subtract(Set1, Set2, Only1), ord_subtract(Set2, Set1, Only2),
    ord_union(Only1, Only2, Difference).
ord_memberchk(Item, [X|Xs]) :- compare(O, Item, X), '$ord_memberchk'(O, Item, Xs).
'$ord_memberchk'(=, _, _).
'$ord_memberchk'(>, Item, Xs) :- ord_memberchk(Item, Xs).
ord_subset([], _).
ord_subset([A|As], Set) :- '$ord_subset'(Set, A, As).
'$ord_subset'([B|Bs], A, As) :- compare(O, A, B), '$ord_subset'(O, A, As, Bs).
'$ord_subset'(=, _, As, Bs) :- ord_subset(As, Bs).
'$ord_subset'(>, A, As, Bs) :- '$ord_subset'(Bs, A, As).
ord_intersect([A|As], [B|Bs]) :- compare(O, A, B), '$ord_intersect'(O, A, As, B, Bs).
'$ord_intersect'(=, _, _, _, _).
'$ord_intersect'(<, _, As, B, Bs) :- ord_intersect(As, [B|Bs]).
'$ord_intersect'(>, A, As, _, Bs) :- ord_intersect([A|As], Bs).
ord_disjoint(Set1, Set2) :- \+ ord_intersect(Set1, Set2).
ord_selectchk(Item, Set, Rest) :- ord_memberchk(Item, Set), ord_del_element(Set, Item, Rest).
"""

PRELUDE = _LISTS + _ORDSETS
