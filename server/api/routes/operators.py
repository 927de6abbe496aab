"""Operators and the similarity model (§4.2–4.3): why an operator was chosen."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role
from artprof_server.api.deps import ServicesDep, role
from artprof_server.api.schemas.common import error_responses
from artprof_server.api.schemas.operators import (
    FeatureScoreOut,
    OperatorRanking,
    RankedOperatorOut,
    SimilarityOut,
)
from artprof_server.kb.nodes import resource
from artprof_server.operators import rank_operators, similarity

# Documented here, not in app.py: the app adds the token check to this whole router.
router = APIRouter(tags=["operators"], responses=error_responses(401, 403))

IriParam = Annotated[str, Query(min_length=1, description="IRI, full or prefix:local.")]


def _text(value: object) -> str | float | None:
    return value if value is None or isinstance(value, float | int) else str(value)


@router.get(
    "/operators",
    operation_id="getOperators",
    response_model=OperatorRanking,
    responses=error_responses(400, 404, 422),
    openapi_extra=role(Role.READ),
)
async def get_operators(
    action: IriParam,
    object: IriParam,
    services: ServicesDep,
    limit: Annotated[int | None, Query(ge=1, description="Only the best `limit`.")] = None,
) -> OperatorRanking:
    """Every operator of ``action`` ranked for ``object`` (a class or a detected
    individual), best first: exact operators, then by similarity (Eq. 1)."""
    prefixes = services.kb.prefixes
    action_node = resource(action, prefixes, where="action")
    object_node = resource(object, prefixes, where="object")
    ranking = await run_in_threadpool(rank_operators, services.kb, action_node, object_node)
    return OperatorRanking(
        action=str(action_node),
        object=str(object_node),
        operators=[RankedOperatorOut.of(r) for r in ranking[:limit]],
    )


@router.get(
    "/similarity",
    operation_id="getSimilarity",
    response_model=SimilarityOut,
    responses=error_responses(400, 404, 422),
    openapi_extra=role(Role.READ),
)
async def get_similarity(a: IriParam, b: IriParam, services: ServicesDep) -> SimilarityOut:
    """SIM(a, b) of Eq. 1 with each feature's values, deviation and score."""
    prefixes = services.kb.prefixes
    a_node = resource(a, prefixes, where="a")
    b_node = resource(b, prefixes, where="b")
    found = await run_in_threadpool(similarity, services.kb, a_node, b_node)
    return SimilarityOut(
        a=str(found.a),
        b=str(found.b),
        similarity=found.similarity,
        features=[
            FeatureScoreOut(
                feature=f.name,
                a=_text(f.value_a),
                b=_text(f.value_b),
                deviation=f.deviation,
                score=f.score,
            )
            for f in found.features
        ],
        sum=found.sum,
        k=found.k,
    )
