"""Operators and object similarity (§4.2, §4.3 of the ARTProF paper).

* :mod:`~artprof_server.operators.similarity` -- Eq. 1 over features read from the KB,
  parameters from ``ontology/similarity.ttl``.
* :mod:`~artprof_server.operators.selection` -- which operator (Algorithm individual)
  executes an action on an object: exact operators first, then by similarity.
* :mod:`~artprof_server.operators.builtins` -- the query predicates ``get_operator/3``,
  ``select_operator/4``, ``object_similarity/3``, ``object_features/2``.

Pure functions over a :class:`~artprof_server.kb.KnowledgeBase`; no HTTP.
"""

from artprof_server.operators.selection import (
    OperatorRecord,
    RankedOperator,
    operator_records,
    operators_for,
    rank_operators,
    select_operator,
)
from artprof_server.operators.similarity import (
    DEFAULT_MODEL,
    FeatureScore,
    ObjectFeatures,
    SimilarityExplanation,
    SimilarityModel,
    load_model,
    object_features,
    similarity,
    similarity_value,
)

__all__ = [
    "DEFAULT_MODEL",
    "FeatureScore",
    "ObjectFeatures",
    "OperatorRecord",
    "RankedOperator",
    "SimilarityExplanation",
    "SimilarityModel",
    "load_model",
    "object_features",
    "operator_records",
    "operators_for",
    "rank_operators",
    "select_operator",
    "similarity",
    "similarity_value",
]
