"""Schemas for triples, ontologies, rules and prefixes."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic.config import JsonDict

from artprof_server.api.schemas.common import StrictModel


class LiteralIn(StrictModel):
    value: str | int | float | bool
    datatype: str | None = Field(default=None, description="Datatype IRI (full or prefix:local).")
    lang: str | None = Field(default=None, description="Language tag, e.g. en.")


class TripleIn(StrictModel):
    subject: str = Field(description="IRI, full or prefix:local (or _:blank).")
    predicate: str = Field(description="IRI, full or prefix:local.")
    object: str | LiteralIn = Field(description="An IRI string, or a literal object.")


_EXAMPLE: JsonDict = {
    "triples": [
        {"subject": "artprof:apple_7", "predicate": "rdf:type", "object": "artprof:Apple"},
        {
            "subject": "artprof:apple_7",
            "predicate": "artprof:length",
            "object": {"value": 0.08, "datatype": "xsd:double"},
        },
    ]
}


class TripleRemoval(StrictModel):
    """Triples to remove (no ``ttl``: a removal does not expire)."""

    triples: list[TripleIn] = Field(min_length=1, max_length=100_000)
    graph: Literal["abox", "tbox"] = Field(
        default="abox", description="Which graph to write (assert) or to remove from."
    )

    model_config = ConfigDict(
        strict=True, extra="forbid", json_schema_extra={"examples": [_EXAMPLE]}
    )


class TripleBatch(TripleRemoval):
    """Triples to assert, optionally with a lifespan."""

    ttl: float | None = Field(
        default=None,
        gt=0,
        description="Asserting into the ABox only: seconds until these triples expire "
        "(asserting one again renews it). Without it the ontology's artprof:lifespan "
        "defaults apply.",
    )

    model_config = ConfigDict(
        strict=True, extra="forbid", json_schema_extra={"examples": [_EXAMPLE]}
    )


class ChangeResult(BaseModel):
    added: int = 0
    removed: int = 0


class RulesResult(BaseModel):
    source: str
    predicates: list[str] = Field(description="name/arity of each predicate the text defines.")


class Prefix(StrictModel):
    prefix: str = Field(pattern=r"^[A-Za-z_][A-Za-z0-9_.-]*$")
    iri: str

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        json_schema_extra={"examples": [{"prefix": "ex", "iri": "http://example.org/kb#"}]},
    )


class PrefixTable(BaseModel):
    prefixes: dict[str, str]
