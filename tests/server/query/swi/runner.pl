% The SWI-Prolog half of the differential harness (tests/server/query/swi).
%
%   swipl -q runner.pl DATA.ttl RULES.pl GOALS.txt RESULTS.jsonl
%
% Loads the Turtle data with semweb rdf_db, consults the rules, then runs every goal of
% GOALS.jsonl (one JSON string per line) and writes one JSON object per line: the first
% solutions (at most 11: ten to compare and one to see that there are more) or the ball
% of the error. Each goal runs in a module of its own (so what it asserts stays there)
% and the Prolog flags the corpus changes are restored after it.

:- use_module(library(semweb/rdf_db)).
:- use_module(library(semweb/rdfs)).
:- use_module(library(semweb/turtle)).
:- use_module(library(http/json)).
:- use_module(library(time)).
:- use_module(library(solution_sequences)).
:- use_module(library(aggregate)).
:- use_module(library(apply)).
:- use_module(library(lists)).
:- use_module(library(pairs)).
:- use_module(library(yall)).

:- initialization(main, main).

max_solutions(11).
restored_flags([double_quotes, unknown, occurs_check]).

main :-
    current_prolog_flag(argv, [Data, Rules, GoalsFile, ResultsFile|_]),
    rdf_register_prefix(artprof, 'http://artprof.org/ontology#'),
    rdf_load(Data, [format(turtle), silent(true)]),
    load_files(user:Rules, [silent(true)]),
    setup_call_cleanup(
        open(GoalsFile, read, In, [encoding(utf8)]),
        setup_call_cleanup(
            open(ResultsFile, write, Out, [encoding(utf8)]),
            run_all(In, Out, 1),
            close(Out)),
        close(In)).

run_all(In, Out, N) :-
    read_line_to_string(In, Line),
    (   Line == end_of_file
    ->  true
    ;   run_one(N, Line, Result),
        json_write_dict(Out, Result, [width(0)]),
        nl(Out),
        N1 is N + 1,
        run_all(In, Out, N1)
    ).

run_one(N, Text, Result) :-
    format(atom(M), 'g~w', [N]),
    restored_flags(Names),
    maplist([F, F-V]>>current_prolog_flag(F, V), Names, Saved),
    catch(term_string(T, Text, [variable_names(Bindings), module(M)]), E, true),
    (   nonvar(E)
    ->  Result = _{syntax: true}
    ;   include([Name=_]>>(\+ sub_atom(Name, 0, 1, _, '_')), Bindings, Named),
        pairs_values_eq(Named, Vars),
        expand_goal(T, G),
        max_solutions(Max),
        catch(call_with_time_limit(2, findnsols(Max, Vars, M:G, Sols)), Ball, true),
        (   var(Ball)
        ->  strip_module_qualifier(M, Sols, Plain),
            maplist(encode_solution, Plain, Encoded),
            Result = _{solutions: Encoded}
        ;   Ball = time_limit_exceeded
        ->  Result = _{timeout: true}
        ;   strip_module_qualifier(M, Ball, Plain),
            error_part(Plain, Formal),
            encode_term(Formal, EB),
            Result = _{error: EB}
        )
    ),
    forall(member(F-V, Saved), set_prolog_flag(F, V)),
    !.
run_one(_, _, _{solutions: []}).

pairs_values_eq([], []).
pairs_values_eq([_=V|T], [V|Vs]) :- pairs_values_eq(T, Vs).

% error(Formal, Context): only Formal is compared (contexts differ in wording)
error_part(error(Formal, _), error(Formal)) :- !.
error_part(Ball, Ball).

strip_module_qualifier(M, T0, T) :-
    (   var(T0) -> T = T0
    ;   T0 = M2:X, M2 == M -> strip_module_qualifier(M, X, T)
    ;   compound(T0) -> T0 =.. [F|As0], maplist(strip_module_qualifier(M), As0, As), T =.. [F|As]
    ;   T = T0
    ).

encode_solution(Values, Encoded) :-
    copy_term(Values, Copy),
    numbervars(Copy, 0, _, [singletons(false)]),
    maplist(encode_term, Copy, Encoded).

encode_term(T, _{other: S}) :- is_dict(T), !, format(string(S), "~q", [T]).
encode_term(T, _{v: N}) :- T = '$VAR'(N), integer(N), !.
encode_term(T, _{a: T}) :- atom(T), blob(T, text), !.
encode_term([], _{a: '[]'}) :- !.
encode_term(T, _{i: S}) :- integer(T), !, number_string(T, S).
encode_term(T, _{f: S}) :- float(T), !, format(string(S), "~w", [T]).
encode_term(T, _{s: T}) :- string(T), !.
encode_term([H|T], _{c: '.', args: [EH, ET]}) :- !, encode_term(H, EH), encode_term(T, ET).
encode_term(T, _{c: Name, args: EArgs}) :-
    compound(T), !,
    compound_name_arguments(T, Name, Args),
    maplist(encode_term, Args, EArgs).
encode_term(T, _{other: S}) :- format(string(S), "~q", [T]).
