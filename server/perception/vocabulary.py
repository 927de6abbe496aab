"""The perception vocabulary (docs/contracts.md) and fast literal construction."""

from __future__ import annotations

from rdflib import RDF, XSD, Literal, Namespace, URIRef

from artprof_server.namespaces import ARTPROF

KB_NS = Namespace("http://artprof.org/kb/")
OBJECT_NS = "http://artprof.org/kb/object/"
PERCEPTION_NS = "http://artprof.org/kb/perception/"

TYPE = RDF.type
OBJECT = ARTPROF.Object
PERCEPTION = ARTPROF.Perception
TRACKING_ID = ARTPROF.trackingId
DETECTED_LABEL = ARTPROF.detectedLabel
LENGTH = ARTPROF.length
WIDTH = ARTPROF.width
HEIGHT = ARTPROF.height
LATEST_DETECTION = ARTPROF.latestDetection
DETECTION_OF = ARTPROF.detectionOf
TIMESTAMP = ARTPROF.timestamp
POSITION_X = ARTPROF.positionX
POSITION_Y = ARTPROF.positionY
POSITION_Z = ARTPROF.positionZ
ORIENTATION_X = ARTPROF.orientationX
ORIENTATION_Y = ARTPROF.orientationY
ORIENTATION_Z = ARTPROF.orientationZ
ORIENTATION_W = ARTPROF.orientationW
DETECTION_SCORE = ARTPROF.detectionScore
FRAME_ID = ARTPROF.frameId
UNSEEN_AT = ARTPROF.unseenAt

SIZE_PREDICATES: tuple[URIRef, URIRef, URIRef] = (LENGTH, WIDTH, HEIGHT)
POSE_PREDICATES: tuple[URIRef, ...] = (
    POSITION_X,
    POSITION_Y,
    POSITION_Z,
    ORIENTATION_X,
    ORIENTATION_Y,
    ORIENTATION_Z,
    ORIENTATION_W,
)

_DOUBLE = XSD.double


def _double_slow(value: float) -> Literal:
    return Literal(value, datatype=_DOUBLE)


def _double_fast(value: float) -> Literal:
    # rdflib's Literal constructor costs ~7 µs (type dispatch, datatype checks); a
    # perception writes ten doubles, so this alone would be a third of the ingest budget.
    # The literal built here is field for field what ``Literal(value, datatype=XSD.double)``
    # builds (lexical form ``repr(value)``); _self_test() checks that at import and falls
    # back to the constructor if a future rdflib differs.
    lit = str.__new__(Literal, repr(value))
    lit._value = value
    lit._datatype = _DOUBLE
    lit._language = None
    lit._ill_typed = None  # what the constructor leaves for a Python float
    return lit


def _self_test() -> bool:
    try:
        for sample in (0.0, -0.0, 0.1, 1.0, -2.5, 1e20, 1e-7, 1700000000.123456, 5e-324):
            fast, slow = _double_fast(sample), _double_slow(sample)
            if not (
                fast == slow
                and hash(fast) == hash(slow)
                and str(fast) == str(slow)
                and fast.value == slow.value
                and fast.datatype == slow.datatype
                and fast.language == slow.language
                and fast.ill_typed == slow.ill_typed
                and fast.n3() == slow.n3()
            ):
                return False
    except Exception:  # any incompatibility in rdflib's internals: use the constructor
        return False
    return True


double = _double_fast if _self_test() else _double_slow
"""``double(x)``: an xsd:double literal of a finite float, built fast."""


def float_value(node: object, default: float) -> float:
    """The float value of a numeric literal node, else ``default``."""
    if isinstance(node, Literal):
        value = node.value
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
    return default


def string(value: str) -> Literal:
    """A plain string literal (xsd:string), as the contract's string properties use."""
    return Literal(value)
