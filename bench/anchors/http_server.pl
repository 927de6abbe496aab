% SWI-Prolog's own HTTP server with a json_prolog-like /query handler: the anchor
% bench_anchors.py measures ARTProF's POST /query against, side by side in one run.
%
%   swipl http_server.pl --port=PORT [--pengines]
%
% POST /query {"query": "<goal text>"} -> {"solutions": [{Var: value, ...}], "more": false}
% (every solution, variables starting with _ omitted, as ARTProF answers). With
% --pengines the same server also runs SWI's pengines (POST /pengine/create).

:- use_module(library(http/thread_httpd)).
:- use_module(library(http/http_dispatch)).
:- use_module(library(http/http_json)).
:- use_module(library(main)).

:- initialization(main, main).

:- http_handler(root(query), answer_query, [method(post)]).
:- http_handler(root(health), health, [method(get)]).

health(_Request) :-
    reply_json_dict(_{status: ok}).

answer_query(Request) :-
    http_read_json_dict(Request, Body),
    term_string(Goal, Body.query, [variable_names(Names)]),
    include(public_variable, Names, Shown),
    findall(Solution, (call(Goal), solution(Shown, Solution)), Solutions),
    reply_json_dict(_{solutions: Solutions, more: false}).

public_variable(Name = _) :-
    \+ sub_atom(Name, 0, _, _, '_').

solution(Names, Solution) :-
    findall(Name-Json, (member(Name = Value, Names), json_value(Value, Json)), Pairs),
    dict_pairs(Solution, _, Pairs).

json_value(Value, Value) :- number(Value), !.
json_value(Value, Value) :- atom(Value), !.
json_value(Value, Value) :- string(Value), !.
json_value(Value, Text) :- term_string(Value, Text).

main(Argv) :-
    argv_options(Argv, _, Options),
    option(port(Port), Options),
    (   option(pengines(true), Options)
    ->  use_module(library(pengines))
    ;   true
    ),
    http_server(http_dispatch, [port(localhost:Port)]),
    format("listening ~w~n", [Port]),
    flush_output,
    thread_get_message(_).
