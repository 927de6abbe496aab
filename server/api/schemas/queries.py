"""Schemas of the json_prolog mirror: one-shot and incremental queries."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from artprof_server.api.schemas.common import WHOLE_FLOAT, StrictModel

Solution = dict[str, Any]

_GOAL = "rdfs_individual_of(X, artprof:'Fruit')"

# an optional field of every query reply (json_prolog's replies stay as they were)
WARNINGS: Any = Field(
    default=None,
    description="Present only when there is something to warn about: each IRI the goal "
    "names that no triple of the knowledge base mentions (checked before the goal runs), "
    'with the nearest IRIs that are, e.g. "artprof:Aple is not mentioned anywhere; did '
    'you mean artprof:Apple?". The solutions are the same with or without it.',
)


class RunQuery(StrictModel):
    query: str = Field(description="A Prolog goal, e.g. " + _GOAL, min_length=1)
    limit: Annotated[int, Field(ge=1), WHOLE_FLOAT] | None = Field(
        default=None, description="At most this many solutions."
    )

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        json_schema_extra={"examples": [{"query": _GOAL, "limit": 10}]},
    )


class RunQueryResult(BaseModel):
    solutions: list[Solution] = Field(
        description="Variable bindings, json_prolog encoding: atoms and IRIs as strings, "
        'numbers as numbers, lists as arrays, compounds as {"term": [functor, args...]}.'
    )
    more: bool = Field(description="True when the query has solutions beyond the limit.")
    warnings: list[str] | None = WARNINGS


class CreateQuery(StrictModel):
    query: str = Field(min_length=1, description="A Prolog goal.")
    id: str | None = Field(
        default=None,
        min_length=1,
        max_length=200,
        pattern=r"^[A-Za-z0-9_.:-]+$",
        description="Your id for the query (json_prolog's id); one is made up when absent.",
    )
    mode: Literal["incremental", "all"] = Field(
        default="incremental",
        description="incremental: solutions computed on demand (INCREMENTAL=1); "
        "all: every solution computed now (ALL_SOLUTIONS=0).",
    )

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        json_schema_extra={"examples": [{"query": _GOAL, "id": "fruit-1", "mode": "incremental"}]},
    )


class CreateQueryResult(BaseModel):
    id: str
    ok: bool = True
    message: str = ""
    warnings: list[str] | None = WARNINGS


class NextSolutionResult(BaseModel):
    status: Literal["OK", "NO_SOLUTION"] = Field(
        description="OK with a solution (or solutions when n was given); NO_SOLUTION when "
        "the query has no more."
    )
    solution: Solution | None = None
    solutions: list[Solution] | None = None
    warnings: list[str] | None = WARNINGS


class FinishResult(BaseModel):
    finished: int = Field(description="How many queries were finished.")
