% SWI-Prolog semweb in-process: the anchor for ARTProF's engine on the same data.
%
%   swipl semweb.pl REPEAT GOALS_FILE ABOX.nt TBOX.ttl...
%
% Loads the same Turtle TBox and N-Triples ABox that bench_anchors.py gives ARTProF,
% then times every goal of GOALS_FILE (lines "name<TAB>goal text", the very text ARTProF
% runs) REPEAT times after one untimed run, and prints "name<TAB>median ms<TAB>solutions".
% Goals are read once and their prefix:local resources expanded once (rdf_global_term/2),
% as a compiled program has them; each run finds every solution.

:- use_module(library(semweb/rdf_db)).
:- use_module(library(semweb/rdfs)).
:- use_module(library(semweb/turtle)).
:- use_module(library(readutil)).
:- use_module(library(apply)).
:- use_module(library(lists)).

:- initialization(main, main).

:- rdf_register_prefix(artprof, 'http://artprof.org/ontology#').
:- rdf_register_prefix(ex, 'http://artprof.org/kb/bench/').

main([Repeat0, GoalsFile, ABox | TBox]) :-
    atom_number(Repeat0, Repeat),
    forall(member(File, TBox), rdf_load(File, [format(turtle), silent(true)])),
    rdf_load(ABox, [format(turtle), silent(true)]),
    read_file_to_string(GoalsFile, Text, []),
    split_string(Text, "\n", "", Lines),
    forall(( member(Line, Lines), Line \== "" ), run_line(Line, Repeat)).

run_line(Line, Repeat) :-
    split_string(Line, "\t", "", [Name, GoalText]),
    term_string(Goal0, GoalText),
    rdf_global_term(Goal0, Goal),
    aggregate_all(count, Goal, Solutions),
    numlist(1, Repeat, Runs),
    maplist(time_run(Goal), Runs, Times),
    msort(Times, Sorted),
    length(Sorted, N),
    Middle is N // 2,
    nth0(Middle, Sorted, Median),
    Ms is Median * 1000,
    format("~w\t~6f\t~d~n", [Name, Ms, Solutions]),
    flush_output.

time_run(Goal, _, Seconds) :-
    get_time(Start),
    forall(Goal, true),
    get_time(End),
    Seconds is End - Start.
