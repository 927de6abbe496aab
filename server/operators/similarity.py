"""Object similarity of §4.3 (Eq. 1), with its parameters read from the knowledge base.

    SIM(a, b) = Sig(S_1 + ... + S_n),   Sig(x) = 1 / (1 + exp(-k x))

Everything numeric comes from the similarity-model data (``ontology/similarity.ttl``,
``artprof:defaultSimilarityModel``): the slope ``k`` (``artprof:sigmoidSlope``), the
categorical features of Table 1 (scores for same / different / unknown) and the size
features of Table 2 (unit ``d`` in SI, score bands). Missing or broken model data raises
:class:`~artprof_server.errors.InvalidInput` naming what is wrong.

Features of an object (a class or an individual):

* a **categorical** feature's value (category, shape, material) is the individual's own
  value of the feature property if asserted, else the value on its nearest class (its
  direct types, then their superclasses, breadth first; ties by IRI). A feature with
  ``artprof:defaultsToClass true`` (the category) falls back to the most specific class
  itself (for a class: the class). No value -> *unknown*, scored ``scoreUnknown`` (0).
* a **size** feature's value is the product of its dimensions (length; or length x width
  x height for the volume), in SI. A dimension of an individual is its measured value
  (``artprof:length``...) if present, else the typical value (``artprof:typicalLength``...)
  of its nearest class. If either object lacks any dimension of the feature, the feature
  is *unknown* and scores ``scoreUnknown`` (0) -- a missing size says nothing about
  similarity, so it neither rewards nor punishes.
* deviations ``|a - b| / d`` are rounded to :data:`DEVIATION_DECIMALS` decimals before
  banding, so 2.0000000001 units (float round-off of an exact 2 d) is in the ``<= 2 d``
  band.

Derived data is cached: the model and class features until a schema-level write
(``kb.schema_generation``), an individual's features until any write.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

from rdflib import RDF, Literal, URIRef
from rdflib.term import Node

from artprof_server.errors import InvalidInput
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.ontology import (
    is_class_or_has_superclass,
    local_name,
    most_specific_class,
    named_types,
)
from artprof_server.namespaces import ARTPROF
from artprof_server.operators._kbutil import (
    kb_cache,
    nearest_value,
    number,
    require_known,
    schema_cache,
    show,
    string,
)

__all__ = [
    "DEFAULT_MODEL",
    "DEVIATION_DECIMALS",
    "Band",
    "CategoricalFeature",
    "FeatureScore",
    "ObjectFeatures",
    "SimilarityExplanation",
    "SimilarityModel",
    "SizeDimension",
    "SizeFeature",
    "TargetScorer",
    "load_model",
    "object_features",
    "similarity",
    "similarity_of_features",
    "similarity_value",
]

DEFAULT_MODEL: URIRef = ARTPROF.defaultSimilarityModel
"""The model individual used unless a caller names another."""

DEVIATION_DECIMALS = 6
"""Deviations (in units d) are rounded to this many decimals before banding."""


# ----------------------------------------------------------------------------- model


@dataclass(frozen=True)
class Band:
    """Deviations up to ``upper`` units (inclusive; None = no limit) score ``score``."""

    upper: float | None
    score: float


@dataclass(frozen=True)
class CategoricalFeature:
    """A Table 1 feature: values compared for identity."""

    iri: Node
    name: str
    order: int
    prop: Node
    defaults_to_class: bool
    same: float
    different: float
    unknown: float

    def score(self, a: Node | None, b: Node | None) -> float:
        if a is None or b is None:
            return self.unknown
        return self.same if a == b else self.different


@dataclass(frozen=True)
class SizeDimension:
    """A linear dimension: measured on individuals, typical on classes."""

    iri: Node
    measured: Node
    typical: Node


@dataclass(frozen=True)
class SizeFeature:
    """A Table 2 feature: the product of ``dimensions`` (SI), banded by deviation in
    ``unit`` (SI per paper unit d)."""

    iri: Node
    name: str
    order: int
    dimensions: tuple[SizeDimension, ...]
    unit: float
    unit_label: str | None
    unknown: float
    bounds: tuple[float, ...]
    bound_scores: tuple[float, ...]
    open_score: float

    @property
    def bands(self) -> tuple[Band, ...]:
        closed = tuple(Band(u, s) for u, s in zip(self.bounds, self.bound_scores, strict=True))
        return (*closed, Band(None, self.open_score))

    def deviation(self, a: float, b: float) -> float:
        """``|a - b|`` in units of d, rounded to :data:`DEVIATION_DECIMALS` decimals."""
        return round(abs(a - b) / self.unit, DEVIATION_DECIMALS)

    def band_score(self, deviation: float) -> float:
        """The score of the first band whose upper bound is >= ``deviation``."""
        index = bisect_left(self.bounds, deviation)
        return self.bound_scores[index] if index < len(self.bounds) else self.open_score


Feature = CategoricalFeature | SizeFeature


# (is_size, unknown, same, different, unit, bounds, bound_scores, open_score)
_Spec = tuple[bool, float, float, float, float, tuple[float, ...], tuple[float, ...], float]


@dataclass(frozen=True)
class SimilarityModel:
    """Eq. 1 as read from the KB: slope ``k`` and the features in explanation order."""

    iri: Node
    k: float
    features: tuple[Feature, ...]

    @cached_property
    def compiled(self) -> tuple[_Spec, ...]:
        """The features as plain tuples for :func:`_score_keys` (the hot loop)."""
        specs: list[_Spec] = []
        for f in self.features:
            if isinstance(f, SizeFeature):
                specs.append(
                    (True, f.unknown, 0.0, 0.0, f.unit, f.bounds, f.bound_scores, f.open_score)
                )
            else:
                specs.append((False, f.unknown, f.same, f.different, 1.0, (), (), 0.0))
        return tuple(specs)

    @property
    def dimensions(self) -> tuple[SizeDimension, ...]:
        """Every dimension some size feature uses, once, in first-use order."""
        found: dict[Node, SizeDimension] = {}
        for feature in self.features:
            if isinstance(feature, SizeFeature):
                for dim in feature.dimensions:
                    found.setdefault(dim.iri, dim)
        return tuple(found.values())


def _one(
    kb: KnowledgeBase, node: Node, prop: Node, what: str, required: bool = True
) -> Node | None:
    values = kb.objects(node, prop)
    if len(values) > 1:
        listed = ", ".join(sorted(str(v) for v in values))
        raise InvalidInput(
            f"similarity model: {show(node)} has {len(values)} values of {show(prop)} "
            f"({listed}); {what} needs exactly one",
            subject=str(node),
            property=str(prop),
        )
    if not values:
        if required:
            raise InvalidInput(
                f"similarity model: {show(node)} has no {show(prop)} ({what})",
                subject=str(node),
                property=str(prop),
            )
        return None
    return values[0]


def _one_number(
    kb: KnowledgeBase, node: Node, prop: Node, what: str, required: bool = True
) -> float | None:
    value = _one(kb, node, prop, what, required)
    if value is None:
        return None
    found = number(value)
    if found is None or not math.isfinite(found):
        raise InvalidInput(
            f"similarity model: {show(node)} {show(prop)} is {show(value)}, not a number ({what})",
            subject=str(node),
            property=str(prop),
        )
    return found


def _read_dimension(kb: KnowledgeBase, node: Node) -> SizeDimension:
    measured = _one(kb, node, ARTPROF.measuredProperty, "the measured-size property")
    typical = _one(kb, node, ARTPROF.typicalProperty, "the typical-size property")
    assert measured is not None and typical is not None
    return SizeDimension(iri=node, measured=measured, typical=typical)


def _read_feature(kb: KnowledgeBase, node: Node) -> Feature:
    types = kb.types_of(node)
    name_node = _one(kb, node, ARTPROF.featureName, "the feature name", required=False)
    name = string(name_node) or local_name(node)
    order_value = _one_number(kb, node, ARTPROF.featureOrder, "the order", required=False)
    order = int(order_value) if order_value is not None else 1_000_000
    unknown = _one_number(kb, node, ARTPROF.scoreUnknown, "the score for an unknown value")
    assert unknown is not None
    if ARTPROF.CategoricalFeature in types:
        prop = _one(kb, node, ARTPROF.featureProperty, "the property holding the value")
        default = _one(kb, node, ARTPROF.defaultsToClass, "a boolean", required=False)
        same = _one_number(kb, node, ARTPROF.scoreSame, "the score for equal values")
        different = _one_number(kb, node, ARTPROF.scoreDifferent, "the score for different values")
        assert prop is not None and same is not None and different is not None
        return CategoricalFeature(
            iri=node,
            name=name,
            order=order,
            prop=prop,
            defaults_to_class=isinstance(default, Literal) and default.toPython() is True,
            same=same,
            different=different,
            unknown=unknown,
        )
    if ARTPROF.SizeFeature in types:
        dims = sorted(kb.objects(node, ARTPROF.sizeDimension), key=str)
        if not dims:
            raise InvalidInput(
                f"similarity model: size feature {show(node)} has no artprof:sizeDimension",
                subject=str(node),
            )
        unit = _one_number(kb, node, ARTPROF.featureUnit, "the unit d in SI")
        assert unit is not None
        if unit <= 0:
            raise InvalidInput(
                f"similarity model: {show(node)} artprof:featureUnit must be positive, not {unit}",
                subject=str(node),
            )
        label = string(_one(kb, node, ARTPROF.unitLabel, "a unit label", required=False))
        closed: list[tuple[float, float]] = []
        open_scores: list[float] = []
        for band in sorted(kb.objects(node, ARTPROF.hasBand), key=str):
            score = _one_number(kb, band, ARTPROF.bandScore, "the band's score")
            upper = _one_number(kb, band, ARTPROF.upperBound, "the band's bound", required=False)
            assert score is not None
            if upper is None:
                open_scores.append(score)
            else:
                closed.append((upper, score))
        closed.sort()
        bounds = tuple(u for u, _ in closed)
        if len(open_scores) != 1:
            raise InvalidInput(
                f"similarity model: size feature {show(node)} needs exactly one open band "
                f"(a band without artprof:upperBound), has {len(open_scores)}",
                subject=str(node),
            )
        if len(set(bounds)) != len(bounds) or any(b < 0 for b in bounds):
            raise InvalidInput(
                f"similarity model: size feature {show(node)} has duplicate or negative band "
                f"bounds {list(bounds)}",
                subject=str(node),
            )
        return SizeFeature(
            iri=node,
            name=name,
            order=order,
            dimensions=tuple(_read_dimension(kb, d) for d in dims),
            unit=unit,
            unit_label=label,
            unknown=unknown,
            bounds=bounds,
            bound_scores=tuple(s for _, s in closed),
            open_score=open_scores[0],
        )
    raise InvalidInput(
        f"similarity model: feature {show(node)} is neither an artprof:CategoricalFeature "
        "nor an artprof:SizeFeature",
        subject=str(node),
    )


def load_model(kb: KnowledgeBase, model: Node = DEFAULT_MODEL) -> SimilarityModel:
    """The similarity model ``model`` as read from the KB (cached per generation).

    Raises InvalidInput when the model is missing (``ontology/similarity.ttl`` not
    loaded) or any parameter is absent, duplicated or not a number.
    """
    cache = schema_cache(kb)
    key = ("similarity-model", model)
    found: SimilarityModel | None = cache.get(key)
    if found is not None:
        return found
    features = sorted(kb.objects(model, ARTPROF.hasFeature), key=str)
    if not features and not kb.objects(model, RDF.type):
        raise InvalidInput(
            f"similarity model {show(model)} is not in the knowledge base "
            "(load ontology/similarity.ttl)",
            model=str(model),
        )
    if not features:
        raise InvalidInput(
            f"similarity model {show(model)} has no artprof:hasFeature", model=str(model)
        )
    k = _one_number(kb, model, ARTPROF.sigmoidSlope, "the sigmoid slope k")
    assert k is not None
    read = sorted((_read_feature(kb, f) for f in features), key=lambda f: (f.order, f.name))
    found = SimilarityModel(iri=model, k=k, features=tuple(read))
    cache[key] = found
    return found


# -------------------------------------------------------------------------- features


@dataclass(frozen=True)
class ObjectFeatures:
    """The feature values of one object, aligned with ``model.features``: a node (or
    None) per categorical feature, an SI value (or None) per size feature."""

    node: Node
    is_class: bool
    values: tuple[Node | float | None, ...]
    keys: tuple[str | float | None, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Plain str / float versions of the values: C-level comparisons in the hot loop.
        keys = tuple(v if v is None or isinstance(v, float) else str(v) for v in self.values)
        object.__setattr__(self, "keys", keys)


def _extract(kb: KnowledgeBase, node: Node, model: SimilarityModel) -> ObjectFeatures:
    node_is_class = is_class_or_has_superclass(kb, node)
    start = [node] if node_is_class else named_types(kb, node)
    dims: dict[Node, float | None] = {}
    for dim in model.dimensions:
        own = None if node_is_class else number(kb.value(node, dim.measured))
        if own is None:
            own = number(nearest_value(kb, start, dim.typical))
        dims[dim.iri] = own
    values: list[Node | float | None] = []
    for feature in model.features:
        if isinstance(feature, CategoricalFeature):
            own_values = [] if node_is_class else kb.objects(node, feature.prop)
            value = min(own_values, key=str) if own_values else None
            if value is None:
                value = nearest_value(kb, start, feature.prop)
            if value is None and feature.defaults_to_class:
                value = most_specific_class(kb, start)
            values.append(value)
        else:
            product: float | None = 1.0
            for dim in feature.dimensions:
                size = dims[dim.iri]
                if size is None or product is None:
                    product = None
                else:
                    product *= size
            values.append(product)
    return ObjectFeatures(node=node, is_class=node_is_class, values=tuple(values))


def object_features(
    kb: KnowledgeBase, obj: Node, model: Node = DEFAULT_MODEL, *, check: bool = True
) -> ObjectFeatures:
    """The features of an object class or individual (cached per KB generation).

    With ``check`` (the default) an IRI the KB knows nothing about raises NotFound.
    """
    loaded = load_model(kb, model)
    cache = schema_cache(kb) if is_class_or_has_superclass(kb, obj) else kb_cache(kb)
    key = ("features", model, obj)
    found = cache.get(key)
    if found is None:
        if check:
            require_known(kb, obj, "object")
        found = _extract(kb, obj, loaded)
        cache[key] = found
    return found


# ------------------------------------------------------------------------ similarity


class FeatureScore(NamedTuple):
    """One line of an explanation: the feature, both values (nodes, or SI numbers for
    sizes; None = unknown), the deviation in units d (sizes only, None if unknown), and
    the score."""

    name: str
    value_a: Node | float | None
    value_b: Node | float | None
    deviation: float | None
    score: float


@dataclass(frozen=True)
class SimilarityExplanation:
    """SIM(a, b) with the per-feature scores it was computed from."""

    a: Node
    b: Node
    similarity: float
    features: list[FeatureScore]
    sum: float
    k: float


def _sigmoid(k: float, x: float) -> float:
    z = -k * x
    if z > 700:  # exp overflow: the limit is 0
        return 0.0
    return 1.0 / (1.0 + math.exp(z))


def _score_keys(
    specs: tuple[_Spec, ...], a: tuple[str | float | None, ...], b: tuple[str | float | None, ...]
) -> float:
    """The sum of feature scores over compiled specs and feature keys (see the model)."""
    total = 0.0
    for (is_size, unknown, same, different, unit, bounds, scores, open_score), x, y in zip(
        specs, a, b, strict=True
    ):
        if x is None or y is None:
            total += unknown
        elif is_size:
            deviation = round(abs(x - y) / unit, DEVIATION_DECIMALS)  # type: ignore[operator]
            index = bisect_left(bounds, deviation)
            total += scores[index] if index < len(bounds) else open_score
        else:
            total += same if x == y else different
    return total


class TargetScorer:
    """SIM of many candidates against one fixed object (the hot loop of ranking).

    Equivalent to :func:`similarity_of_features`, but the target's values are folded in
    up front: its unknown features become a constant, and each size feature's band
    edges become absolute SI thresholds around the target's value (``|x - y| / d``
    rounded to :data:`DEVIATION_DECIMALS` decimals is <= bound exactly when
    ``|x - y| < (bound + 0.5e-DEVIATION_DECIMALS) * d``).
    """

    __slots__ = ("_base", "_categorical", "_k", "_size")

    def __init__(self, model: SimilarityModel, target: ObjectFeatures) -> None:
        half = 0.5 * 10.0**-DEVIATION_DECIMALS
        self._k = model.k
        self._base = 0.0
        categorical: list[tuple[int, str | float, float, float, float]] = []
        size: list[tuple[int, float, tuple[float, ...], tuple[float, ...], float, float]] = []
        for index, (spec, y) in enumerate(zip(model.compiled, target.keys, strict=True)):
            is_size, unknown, same, different, unit, bounds, scores, open_score = spec
            if y is None:
                self._base += unknown
            elif is_size:
                thresholds = tuple((b + half) * unit for b in bounds)
                size.append((index, float(y), thresholds, scores, open_score, unknown))
            else:
                categorical.append((index, y, same, different, unknown))
        self._categorical = tuple(categorical)
        self._size = tuple(size)

    def __call__(self, keys: tuple[str | float | None, ...]) -> float:
        """SIM(candidate, target) for a candidate's :attr:`ObjectFeatures.keys`."""
        total = self._base
        for index, y, same, different, unknown in self._categorical:
            x = keys[index]
            total += unknown if x is None else (same if x == y else different)
        for index, y, thresholds, scores, open_score, unknown in self._size:
            x = keys[index]
            if x is None:
                total += unknown
            else:
                band = bisect_right(thresholds, abs(x - y))  # type: ignore[operator]
                total += scores[band] if band < len(thresholds) else open_score
        return _sigmoid(self._k, total)


def similarity_of_features(model: SimilarityModel, a: ObjectFeatures, b: ObjectFeatures) -> float:
    """SIM of two already-extracted feature sets (the fast path for ranking)."""
    return _sigmoid(model.k, _score_keys(model.compiled, a.keys, b.keys))


def similarity_value(kb: KnowledgeBase, a: Node, b: Node, model: Node = DEFAULT_MODEL) -> float:
    """SIM(a, b) as a float; NotFound for an unknown object, InvalidInput for bad model
    data."""
    loaded = load_model(kb, model)
    return similarity_of_features(
        loaded, object_features(kb, a, model), object_features(kb, b, model)
    )


def similarity(
    kb: KnowledgeBase, a: Node, b: Node, model: Node = DEFAULT_MODEL
) -> SimilarityExplanation:
    """SIM(a, b) of two object classes or individuals, explained feature by feature."""
    loaded = load_model(kb, model)
    fa = object_features(kb, a, model)
    fb = object_features(kb, b, model)
    lines: list[FeatureScore] = []
    for feature, va, vb in zip(loaded.features, fa.values, fb.values, strict=True):
        if isinstance(feature, SizeFeature):
            if va is None or vb is None:
                lines.append(FeatureScore(feature.name, va, vb, None, feature.unknown))
            else:
                dev = feature.deviation(va, vb)  # type: ignore[arg-type]
                lines.append(FeatureScore(feature.name, va, vb, dev, feature.band_score(dev)))
        else:
            lines.append(
                FeatureScore(feature.name, va, vb, None, feature.score(va, vb))  # type: ignore[arg-type]
            )
    total = sum(line.score for line in lines)
    return SimilarityExplanation(
        a=a, b=b, similarity=_sigmoid(loaded.k, total), features=lines, sum=total, k=loaded.k
    )
