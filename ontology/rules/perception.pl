% Perception rules (paper §3) over the vocabulary of docs/contracts.md.
%
% Typed numeric literals are bound as literal(type(Datatype, Number)), so the
% numbers come out as Prolog numbers. A pose is pose(X, Y, Z, QX, QY, QZ, QW).
% object_pose_at/3, object_class/2 and comp_object_detect/2 are Python built-ins
% (artprof_server.perception.builtins).

% latest_detection(?Obj, ?D): D is the object's most recent Perception.
latest_detection(Obj, D) :-
    rdf(Obj, artprof:latestDetection, D).

% absent(?Obj): negative evidence — a camera frame that declared its view saw where the
% object was last seen, with nothing in front of it, after its latest detection, and did
% not detect it (artprof:unseenAt, written by ingest). An absent object is no longer
% located where it was seen; the planner neither counts it as perceived nor takes its
% position from that sighting. A newer sighting (anywhere) ends the absence.
absent(Obj) :-
    rdf(Obj, artprof:unseenAt, literal(type(_, Missed))),
    latest_detection(Obj, D),
    rdf(D, artprof:timestamp, literal(type(_, Seen))),
    Missed > Seen.

% located_detection(?Obj, ?D): the latest detection, when it still says where Obj is.
located_detection(Obj, D) :-
    latest_detection(Obj, D),
    \+ absent(Obj).

% perception_pose(+D, ?Pose): the pose a Perception saw its object in.
perception_pose(D, pose(X, Y, Z, QX, QY, QZ, QW)) :-
    rdf(D, artprof:positionX, literal(type(_, X))),
    rdf(D, artprof:positionY, literal(type(_, Y))),
    rdf(D, artprof:positionZ, literal(type(_, Z))),
    rdf(D, artprof:orientationX, literal(type(_, QX))),
    rdf(D, artprof:orientationY, literal(type(_, QY))),
    rdf(D, artprof:orientationZ, literal(type(_, QZ))),
    rdf(D, artprof:orientationW, literal(type(_, QW))).

% object_pose(?Obj, ?Pose): the object's pose at its latest detection.
object_pose(Obj, Pose) :-
    latest_detection(Obj, D),
    perception_pose(D, Pose).

% object_size(?Obj, ?L, ?W, ?H): the measured size (metres) of the object, from
% its newest sighting's bounding box (x -> length, y -> width, z -> height).
object_size(Obj, L, W, H) :-
    rdf(Obj, artprof:length, literal(type(_, L))),
    rdf(Obj, artprof:width, literal(type(_, W))),
    rdf(Obj, artprof:height, literal(type(_, H))).
