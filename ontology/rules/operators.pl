% Operator helpers over the built-ins of artprof_server.operators.builtins.
%
% get_operator/3, select_operator/4, object_similarity/3 and object_features/2 are
% built-ins (exact operator first, else the most similar object class's operator).

% operator_service(?Operator, ?ServiceName, ?ServiceReq, ?ServiceRes, ?ServiceSrv)
%   The service strings of an operator (atoms), as the robot bridge needs them.
operator_service(Operator, Name, Req, Res, Srv) :-
    rdf(Operator, 'http://www.w3.org/1999/02/22-rdf-syntax-ns#type',
        'http://artprof.org/ontology#Algorithm'),
    rdf(Operator, 'http://artprof.org/ontology#serviceName', literal(Name)),
    rdf(Operator, 'http://artprof.org/ontology#serviceReq', literal(Req)),
    rdf(Operator, 'http://artprof.org/ontology#serviceRes', literal(Res)),
    rdf(Operator, 'http://artprof.org/ontology#serviceSrv', literal(Srv)).

% action_service(+Action, +Object, -Operator, -ServiceName)
%   The operator get_operator/3 chooses for Action on Object, and its service name.
action_service(Action, Object, Operator, Name) :-
    get_operator(Action, Object, Operator),
    rdf(Operator, 'http://artprof.org/ontology#serviceName', literal(Name)).
