"""Schemas for operator rankings and similarity explanations (§4)."""

from __future__ import annotations

from pydantic import BaseModel, Field

from artprof_server.operators.selection import RankedOperator
from artprof_server.planning.state import operator_fields


class RankedOperatorOut(BaseModel):
    operator: str = Field(description="The operator's IRI (an artprof:Algorithm individual).")
    objectActedOn: str | None = Field(description="The object class the operator is for.")
    similarity: float = Field(description="1.0 for an exact operator, else Eq. 1's SIM.")
    exact: bool = Field(
        description="True when the operator is for the object's class or a superclass."
    )
    serviceName: str | None
    serviceReq: str | None
    serviceRes: str | None
    serviceSrv: str | None

    @classmethod
    def of(cls, ranked: RankedOperator) -> RankedOperatorOut:
        object_class = ranked.object_class
        return cls.model_validate(
            {
                **operator_fields(ranked),
                "objectActedOn": str(object_class) if object_class is not None else None,
            }
        )


class OperatorRanking(BaseModel):
    action: str
    object: str
    operators: list[RankedOperatorOut] = Field(description="Best first.")


class FeatureScoreOut(BaseModel):
    feature: str
    a: str | float | None = Field(description="Value for a: an IRI, or a size in SI units.")
    b: str | float | None
    deviation: float | None = Field(description="Size deviation in the paper's units d.")
    score: float


class SimilarityOut(BaseModel):
    a: str
    b: str
    similarity: float
    features: list[FeatureScoreOut]
    sum: float
    k: float
