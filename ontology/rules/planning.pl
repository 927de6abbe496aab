% Dynamic task planning (paper §5): preconditions, pre-action candidates (Algorithm 1's
% getPreActionsList) and effects of actions, as knowledge.
%
% Everything is keyed by ACTION CLASS and inherited along rdfs:subClassOf: an action
% individual A of class C has the preconditions and effects of C and of every superclass
% of C (OpeningAFridge ⊑ OpeningAContainer gets the container clauses). A new action or
% container class needs no code, only knowledge and, if it differs, new clauses.
%
% EXTENSION POINTS (add clauses with POST /rules; clauses from several sources add up):
%
%   precondition(+ActionClass, +Action, -Condition)
%       Condition must hold before Action can execute. Clause order is the order in
%       which the preconditions of one class are checked.
%   satisfied(+Condition)
%       How a condition is checked (define it for a new kind of condition).
%   pre_action_candidate(+Action, +Condition, -Sequence, -Reason)
%       A sequence of actions that may make Condition hold: a list of
%       action(ActionClass, Object) or action(ActionClass, Object, Location);
%       Reason is any term saying which rule or prior proposed it. Solutions are tried
%       in the order they come.
%   effect(+ActionClass, +Action, -Effect)
%       What a succeeded Action changes: add(S, P, O) or del(S, P, O) (an unbound
%       argument of del matches anything). Robot-reported facts win over effects.
%
% USED BY THE PLANNER:
%
%   unmet_precondition(+Action, -Condition)   the first precondition that does not hold
%   action_effect(+Action, -Effect)           every effect of a succeeded Action
%   already_achieved(+Action)                 its goals hold already: skip it
%   resolve_object(+ClassOrIndividual, -Individual)
%       the individual a role names: an individual itself; for a class, the instance
%       the robot holds, else the candidate of least choice_cost/2 (reachable first,
%       then nearest, then fewest containers to open).
%   resolve_choice(+Class, -Individual, -Why)   the same with the reason (the trace).
%
% CONDITIONS DEFINED HERE:
%
%   perceived(X)     X (or, X a class, some instance of it) has a latestDetection and
%                    is not absent/1 (a later view saw its place without it)
%   within_reach(X)  planar distance robot–X ≤ the robot's armReach (X a class: some
%                    perceived instance of it)
%   gripper_free     the robot holds nothing
%   held(X)          the robot holds X (X a class: an instance of it)
%   closed(X)        X is not isOpen true
%   known(X)         X has a position: a latest detection, or its own positionX/Y
%   nothing_left_open(A)  no container an opening action of A's plan opened is open
%                    (the tidy finish, goal of TidyingUp)
%   unobstructed(X)  no other object hides X now (hidden_by/3: an open upper drawer
%                    hides the lower one), so X can be opened
%
% WHAT HIDES WHAT (ontology/planning.ttl, artprof:Occlusion individuals):
%
%   hidden_by(?Container, ?Occluder, ?Occlusion)
%       now, Occluder hides Container by Occlusion (its occluderClass, occluderState,
%       occludedClass and occlusionRelation all hold; a closed container hides its own
%       inside by artprof:closedContainerHidesItsInside).
%   spatial_relation(+Relation, ?Occluder, ?Occluded)   (EXTENSION POINT)
%       the meaning of a SpatialRelation individual: artprof:itself,
%       artprof:belowInSameFurniture (same partOf, lower object_z/2).
%
% The robot is the individual of class artprof:Robot (or a subclass); its pose is
% artprof:positionX/Y, its reach artprof:armReach (metres), its load artprof:holds.

% ---------------------------------------------------------------- preconditions

precondition(artprof:'PickingUpAnObject', A, perceived(O)) :- action_object(A, O).
precondition(artprof:'PickingUpAnObject', A, within_reach(O)) :- action_object(A, O).
precondition(artprof:'PickingUpAnObject', _, gripper_free).

precondition(artprof:'PuttingDownAnObject', A, held(O)) :- action_object(A, O).
precondition(artprof:'PuttingDownAnObject', A, known(L)) :- action_location(A, L).
precondition(artprof:'PuttingDownAnObject', A, within_reach(L)) :- action_location(A, L).

precondition(artprof:'OpeningAContainer', A, known(C)) :- action_object(A, C).
precondition(artprof:'OpeningAContainer', A, closed(C)) :- action_object(A, C).
precondition(artprof:'OpeningAContainer', A, within_reach(C)) :- action_object(A, C).
precondition(artprof:'OpeningAContainer', A, unobstructed(C)) :- action_object(A, C).

precondition(artprof:'ClosingAContainer', A, known(C)) :- action_object(A, C).
precondition(artprof:'ClosingAContainer', A, within_reach(C)) :- action_object(A, C).

precondition(artprof:'NavigatingTo', A, known(O)) :- action_object(A, O).

% ------------------------------------------------------- pre-action candidates

% Out of reach: drive next to it.
pre_action_candidate(_, within_reach(X), [action(artprof:'NavigatingTo', O)],
                     navigate_next_to(O)) :-
    resolve_object(X, O),
    object_position(O, _, _).

% Not seen, and a container this plan opened to look into is closed again (someone
% pushed it shut before the robot saw what is inside): open it again, before trying any
% other container. The reason names the opening the world undid (the plan's first on
% that container), so the proposal is the same each time: it is tried once, and a
% container shut once more is re-opened only by the planner's "the world changed"
% re-try, bounded by its retries. (A container seen empty and shut afterwards is opened
% once more too: the knowledge does not record what was seen inside it.)
pre_action_candidate(A, perceived(C), [action(Open, K)], closed_again(K, opened_by(X))) :-
    is_class(C),
    plan_task(A, T),
    prior_for(C, _, _, KC, _),
    rdfs_individual_of(K, KC),
    \+ is_open(K),
    once(opened_by_plan(T, K, X)),
    opening_action(K, Open).

% Not seen: reveal the known containers whose inside is hidden where the containment
% priors say such objects may be — by prior rank, then nearest container first. A
% closed container is opened; an open one that another object hides (an open drawer
% above it) has that object's state undone (the upper drawer closed).
pre_action_candidate(_, perceived(C), [action(Reveal, Obj)],
                     containment_prior(P, ObjectClass, ContainerClass, Rank)) :-
    is_class(C),
    findall(k(Rank0, D)-c(P0, OC0, KC0, Reveal0, Obj0),
            ( prior_for(C, P0, OC0, KC0, Rank0),
              rdfs_individual_of(K0, KC0),
              reveal_action(K0, Reveal0, Obj0),
              container_distance(K0, D) ),
            Keyed),
    keysort(Keyed, Sorted),
    member(k(Rank, _)-c(P, ObjectClass, ContainerClass, Reveal, Obj), Sorted).

% Hidden by another object: undo the state in which that object hides (close the open
% drawer above). The reason names the occluder and the Occlusion individual.
pre_action_candidate(_, unobstructed(K), [action(Undo, O)], hidden_by(K, O, V)) :-
    hidden_by(K, O, V),
    O \== K,
    undo_action(V, O, Undo).

% A location (or target) that is not known is looked for the same way.
pre_action_candidate(A, known(C), Seq, Reason) :-
    is_class(C),
    pre_action_candidate(A, perceived(C), Seq, Reason).

% -------------------------------------------------------------------- effects

effect(artprof:'PickingUpAnObject', A, del(R, artprof:holds, _)) :- planning_robot(R), action_object(A, _).
effect(artprof:'PickingUpAnObject', A, add(R, artprof:holds, O)) :- planning_robot(R), action_object(A, O).
effect(artprof:'PickingUpAnObject', A, del(O, artprof:on, _)) :- action_object(A, O).
effect(artprof:'PickingUpAnObject', A, del(O, artprof:in, _)) :- action_object(A, O).

effect(artprof:'PuttingDownAnObject', A, del(R, artprof:holds, O)) :- planning_robot(R), action_object(A, O).
effect(artprof:'PuttingDownAnObject', A, add(O, artprof:on, L)) :- action_object(A, O), action_location(A, L).

effect(artprof:'OpeningAContainer', A, del(C, artprof:isOpen, _)) :- action_object(A, C).
effect(artprof:'OpeningAContainer', A, add(C, artprof:isOpen, literal(type(xsd:boolean, true)))) :-
    action_object(A, C).

effect(artprof:'ClosingAContainer', A, del(C, artprof:isOpen, _)) :- action_object(A, C).
effect(artprof:'ClosingAContainer', A, add(C, artprof:isOpen, literal(type(xsd:boolean, false)))) :-
    action_object(A, C).

% ---------------------------------------------------------------------- goals

% goal(+ActionClass, +A, -Cond): what holds once A is done. An action whose goals all
% hold already is achieved without being executed (after a server restart the robot
% may still hold the apple: picking it up again is not needed). An action class
% without goals is never skipped.
goal(artprof:'PickingUpAnObject', A, held(O)) :- action_object(A, O).
goal(artprof:'OpeningAContainer', A, opened(C)) :- action_object(A, C).
goal(artprof:'ClosingAContainer', A, closed(C)) :- action_object(A, C).

% Tidy finish: a TidyingUp step (the last of a task class's subActionSequence) is done
% when nothing this plan opened is still open; until then, close one after the other.
goal(artprof:'TidyingUp', A, nothing_left_open(A)).
precondition(artprof:'TidyingUp', A, nothing_left_open(A)).

satisfied(nothing_left_open(A)) :- \+ left_open(A, _, _).

pre_action_candidate(_, nothing_left_open(A), [action(Close, K)], opened_by(X)) :-
    left_open(A, K, X),
    closing_action(K, Close).

% left_open(+Step, -Container, -Opening): an opening action of Step's plan succeeded on
% Container, which is open now.
left_open(A, K, X) :-
    rdf(T, artprof:subAction, A),
    opened_by_plan(T, K, X),
    is_open(K).

% opened_by_plan(+Task, ?Container, -Opening): an opening action of the task's plan (a
% step or a pre-action at any depth) succeeded on Container.
opened_by_plan(T, K, X) :-
    plan_action(T, X),
    rdf(X, rdf:type, C),
    rdfs_subclass_of(C, artprof:'OpeningAContainer'),
    rdf(X, artprof:actionStatus, literal(succeeded)),
    action_object(X, K).

% plan_task(+Action, -Task): the task instance whose plan Action belongs to (a step, or
% a pre-action inserted, at any depth, for one).
plan_task(A, T) :- rdf(A, artprof:preActionFor, B), !, plan_task(B, T).
plan_task(S, T) :- rdf(T, artprof:subAction, S), !.

% plan_action(+Task, -Action): a step of the task instance, or a pre-action inserted
% (at any depth) for one.
plan_action(T, X) :- rdf(T, artprof:subAction, S), inserted_for(X, S).
inserted_for(S, S).
inserted_for(X, S) :- rdf(Y, artprof:preActionFor, S), inserted_for(X, Y).

satisfied(opened(X)) :- \+ satisfied(closed(X)).

% ------------------------------------------------------------------- planner API

already_achieved(A) :-
    findall(G, action_goal(A, G), Goals),
    Goals \= [],
    forall(member(G, Goals), satisfied(G)).

action_goal(A, G) :-
    rdf(A, rdf:type, T),
    rdfs_subclass_of(T, C),
    goal(C, A, G).

unmet_precondition(A, Cond) :-
    action_precondition(A, Cond),
    \+ satisfied(Cond),
    !.

action_precondition(A, Cond) :-
    rdf(A, rdf:type, T),
    rdfs_subclass_of(T, C),
    precondition(C, A, Cond).

action_effect(A, Effect) :-
    rdf(A, rdf:type, T),
    rdfs_subclass_of(T, C),
    effect(C, A, Effect).

resolve_object(X, O) :- is_class(X), !, resolve_choice(X, O, _).
resolve_object(X, X).

% resolve_choice(+Class, -Individual, -Why): the instance a class-valued role means now
% and why: the one the robot holds, else the candidate of least choice_cost/2.
resolve_choice(X, O, held_by_the_robot) :- held_instance(X, O), !.
resolve_choice(X, O, Why) :- object_choice(X, O, Why).

% ------------------------------------------------------------------ choosing
%
% When a role names a class (an apple, a plate) and several individuals fit, the planner
% takes the one of least cost. The candidates are the perceived instances and those not
% seen but known to be in a container (apple_2 in box_1).
%
%   choice_cost(+Individual, -Cost)    (EXTENSION POINT; the first clause that gives a
%       cost wins, so a user's clause posted before ... or a replaced source decides)
%       Cost is a list compared in the standard order of terms, smaller first. Shipped:
%       [Unreachable, Distance, ToOpen]: 0 when within reach, else 1; the planar
%       distance from the robot in metres (to the container for an unseen one), to the
%       centimetre; how many closed containers it is known to be in.

object_choice(C, O, chosen(O, Cost, over(Others))) :-
    findall(Cost0-X, (choice_candidate(C, X), choice_cost(X, Cost0)), Pairs),
    keysort(Pairs, [Cost-O|Others]).

choice_candidate(C, O) :- perceived_instance(C, O).
choice_candidate(C, O) :-
    rdfs_individual_of(O, C),
    \+ located_detection(O, _),
    rdf(O, artprof:in, _).

choice_cost(O, [R, D, N]) :-
    (   satisfied(within_reach(O)) -> R = 0 ; R = 1 ),
    (   choice_distance(O, D0) -> D is round(D0 * 100) / 100 ; D = 1000000 ),
    containers_to_open(O, N), !.

choice_distance(O, D) :- robot_distance(O, D), !.
choice_distance(O, D) :- rdf(O, artprof:in, K), robot_distance(K, D), !.

containers_to_open(O, N) :-
    findall(K, (rdf(O, artprof:in, K), \+ is_open(K)), Ks),
    length(Ks, N).

% ------------------------------------------------------------------ conditions

satisfied(perceived(X)) :- is_class(X), !, perceived_instance(X, _), !.
satisfied(perceived(X)) :- located_detection(X, _), !.
satisfied(within_reach(X)) :-
    robot_pose(RX, RY, Reach),
    reach_target(X, O),
    object_position(O, PX, PY),
    (PX - RX) ** 2 + (PY - RY) ** 2 =< Reach ** 2, !.
satisfied(gripper_free) :- planning_robot(R), \+ rdf(R, artprof:holds, _).
satisfied(held(X)) :-
    planning_robot(R),
    rdf(R, artprof:holds, O),
    (   is_class(X) -> rdfs_individual_of(O, X) ; O == X ), !.
satisfied(closed(X)) :- resolve_object(X, O), \+ is_open(O).
satisfied(known(X)) :- resolve_object(X, O), object_position(O, _, _), !.
satisfied(unobstructed(X)) :- resolve_object(X, K), \+ (hidden_by(K, O, _), O \== K).

% ------------------------------------------------------------ evidence
%
% condition_evidence(+Cond, -Why)   (EXTENSION POINT)
%   what the knowledge says about why Cond does not hold, for the trace: shown after
%   the condition in every reason that names it, and after a class-valued role's
%   choice. Shipped: an object (or an instance of a class) that was seen but is absent
%   now — a later camera view covered where it was and did not see it (absent/1).

condition_evidence(Cond, absent(O, unseen_at(T))) :-
    evidence_subject(Cond, X),
    absent_instance(X, O),
    rdf(O, artprof:unseenAt, literal(type(_, T))).

evidence_subject(perceived(X), X).
evidence_subject(known(X), X).
evidence_subject(within_reach(X), X).

absent_instance(X, O) :- is_class(X), !, rdfs_individual_of(O, X), absent(O).
absent_instance(X, X) :- absent(X).

% ------------------------------------------------------------ what hides what

hidden_by(K, O, V) :-
    rdf(V, rdf:type, artprof:'Occlusion'),
    rdf(V, artprof:occludedClass, KC),
    rdfs_individual_of(K, KC),
    rdf(V, artprof:occlusionRelation, Rel),
    spatial_relation(Rel, O, K),
    rdf(V, artprof:occluderClass, OC),
    rdfs_individual_of(O, OC),
    rdf(V, artprof:occluderState, S),
    in_state(O, S).

spatial_relation(artprof:itself, K, K).
spatial_relation(artprof:belowInSameFurniture, Upper, Lower) :-
    rdf(Lower, artprof:partOf, F),
    rdf(Upper, artprof:partOf, F),
    Upper \== Lower,
    object_z(Upper, ZU),
    object_z(Lower, ZL),
    ZL < ZU.

in_state(O, artprof:'Opened') :- is_open(O).
in_state(O, artprof:'Closed') :- \+ is_open(O).

% undo_action(+Occlusion, +Occluder, -ActionClass): the action that ends the state in
% which Occluder hides (an open one is closed, a closed one opened).
undo_action(V, O, Undo) :-
    rdf(V, artprof:occluderState, S),
    (   S == artprof:'Opened' -> closing_action(O, Undo) ; opening_action(O, Undo) ).

% reveal_action(+Container, -ActionClass, -Object): what makes the inside of Container
% visible: open it when it is closed, else undo what another object hides it by.
reveal_action(K, Open, K) :- \+ is_open(K), !, opening_action(K, Open).
reveal_action(K, Undo, O) :- hidden_by(K, O, V), O \== K, undo_action(V, O, Undo), !.

% ------------------------------------------------------------------- helpers

action_object(A, O) :- rdf(A, artprof:objectActedOn, O), !.
action_location(A, L) :- rdf(A, artprof:toLocation, L), !.

planning_robot(R) :- rdfs_individual_of(R, artprof:'Robot'), !.

is_class(X) :- rdf(X, rdf:type, owl:'Class'), !.
is_class(X) :- rdf(X, rdf:type, rdfs:'Class'), !.

is_open(K) :- rdf(K, artprof:isOpen, literal(type(_, true))).

perceived_instance(C, O) :-
    rdfs_individual_of(O, C),
    located_detection(O, _).

held_instance(C, O) :-
    planning_robot(R),
    rdf(R, artprof:holds, O),
    rdfs_individual_of(O, C), !.

% reach_target(+X, -O): what must be within reach for within_reach(X): X itself, or
% (X a class) any perceived instance of it.
reach_target(X, O) :- is_class(X), !, perceived_instance(X, O).
reach_target(X, X).

% robot_pose(-X, -Y, -Reach): the robot's planar position and arm reach.
robot_pose(RX, RY, Reach) :-
    planning_robot(R),
    rdf(R, artprof:positionX, literal(type(_, RX))),
    rdf(R, artprof:positionY, literal(type(_, RY))),
    rdf(R, artprof:armReach, literal(type(_, Reach))), !.

% object_position(+X, -PX, -PY): where X is: its latest detection (unless X is absent
% since: a later view saw the place without it), else its own positionX/Y (a mapped
% location, or the robot).
object_position(X, PX, PY) :-
    located_detection(X, P), !,
    rdf(P, artprof:positionX, literal(type(_, PX))),
    rdf(P, artprof:positionY, literal(type(_, PY))).
object_position(X, PX, PY) :-
    rdf(X, artprof:positionX, literal(type(_, PX))),
    rdf(X, artprof:positionY, literal(type(_, PY))).

robot_distance(X, D) :-
    robot_pose(RX, RY, _),
    object_position(X, PX, PY),
    D is sqrt((PX - RX) ** 2 + (PY - RY) ** 2).

container_distance(K, D) :- robot_distance(K, D), !.
container_distance(_, inf).

% prior_for(+Class, -Prior, -ObjectClass, -ContainerClass, -Rank): the containment
% priors that apply to Class (their object class is Class or a superclass of it).
prior_for(C, P, OC, KC, Rank) :-
    rdf(P, rdf:type, artprof:'ContainmentPrior'),
    rdf(P, artprof:priorObjectClass, OC),
    rdfs_subclass_of(C, OC),
    rdf(P, artprof:priorContainerClass, KC),
    (   rdf(P, artprof:priorRank, literal(type(_, Rank))) -> true ; Rank = 1000 ).

% opening_action(+Container, -ActionClass): the openingAction of the container's
% class or of its nearest superclass that has one; closing_action/2 the same for
% artprof:closingAction.
opening_action(K, Open) :-
    rdf(K, rdf:type, T),
    rdfs_subclass_of(T, S),
    rdf(S, artprof:openingAction, Open), !.
closing_action(K, Close) :-
    rdf(K, rdf:type, T),
    rdfs_subclass_of(T, S),
    rdf(S, artprof:closingAction, Close), !.

% object_z(+X, -Z): X's height: its own positionZ (a surveyed part of furniture: a
% camera sees only a drawer's front), else its latest detection's.
object_z(X, Z) :- rdf(X, artprof:positionZ, literal(type(_, Z))), !.
object_z(X, Z) :-
    rdf(X, artprof:latestDetection, P),
    rdf(P, artprof:positionZ, literal(type(_, Z))).
