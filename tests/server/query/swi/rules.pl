% Rules consulted by both systems for the differential harness (cut, if-then-else,
% negation, recursion, accumulators).

parent(tom, bob).
parent(tom, liz).
parent(bob, ann).
parent(bob, pat).
parent(pat, jim).

ancestor(X, Y) :- parent(X, Y).
ancestor(X, Y) :- parent(X, Z), ancestor(Z, Y).

first_child(P, C) :- parent(P, C), !.

classify(N, negative) :- N < 0, !.
classify(0, zero) :- !.
classify(_, positive).

sign_of(N, S) :- ( N > 0 -> S = 1 ; N < 0 -> S = -1 ; S = 0 ).

childless(P) :- \+ parent(P, _).

len([], 0).
len([_|T], N) :- len(T, N0), N is N0 + 1.

sum_acc([], S, S).
sum_acc([H|T], S0, S) :- S1 is S0 + H, sum_acc(T, S1, S).

max_of(X, Y, Z) :- ( X >= Y -> Z = X ; Z = Y ).

color(red). color(green). color(blue).

pick(X) :- color(X), X \== green.

count_down(0, [0]) :- !.
count_down(N, [N|T]) :- N1 is N - 1, count_down(N1, T).

fruit_in(X, Place) :- rdfs_individual_of(X, artprof:'Fruit'), rdf_has(X, artprof:locatedAt, Place).

safe_div(_, 0, undefined) :- !.
safe_div(X, Y, Z) :- Z is X / Y.

once_member(X, L) :- member(X, L), !.

grade(S, G) :- ( S >= 90 -> G = a ; S >= 80 -> G = b ; S >= 70 -> G = c ; G = f ).

cut_in_disjunction(X) :- ( X = 1, ! ; X = 2 ).

tail_len(L, N) :- tail_len(L, 0, N).
tail_len([], N, N).
tail_len([_|T], N0, N) :- N1 is N0 + 1, tail_len(T, N1, N).
