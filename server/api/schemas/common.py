"""Models shared by every route."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field
from pydantic.json_schema import JsonSchemaMode, models_json_schema


class StrictModel(BaseModel):
    """Request models reject unknown fields and never coerce types."""

    model_config = ConfigDict(strict=True, extra="forbid")


def _whole_float_as_int(value: Any) -> Any:
    """JSON has one number type: 63.0 is the integer 63 (JSON Schema's ``integer`` says so,
    and so do clients that serialise every number as a float). Other values are left to the
    strict check, which refuses 63.5 and "63"."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


# Metadata of an integer field of a request body, after its bounds (``Annotated[int,
# Field(ge=1), WHOLE_FLOAT]``, so that the bounds stay in the JSON Schema): strict, but
# 63.0 is 63.
WHOLE_FLOAT = BeforeValidator(_whole_float_as_int)


class ErrorBody(BaseModel):
    """The one error shape of every 4xx/5xx response."""

    error: str = Field(description="Stable machine-readable code, e.g. syntax_error, WRONG_ID.")
    message: str = Field(description="What was wrong, and where.")
    details: dict[str, Any] = Field(
        default_factory=dict,
        description="Structured context: line and column of a syntax error, the predicate, "
        "the offending field or index, ...; for every Prolog error `error` is its ISO "
        "error term error(Formal, Context) in json_prolog's term encoding.",
    )
    status: str | None = Field(
        default=None,
        description="json_prolog status word where it applies (QUERY_FAILED, WRONG_ID).",
    )

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "error": "syntax_error",
                    "message": "unexpected ')' at line 1, column 9",
                    "details": {"line": 1, "column": 9},
                }
            ]
        }
    )


def error_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses=`` entries documenting the error model for each status."""
    text = {
        400: "Bad input (syntax error, unknown predicate, invalid IRI, ...) or a failed query",
        401: "Missing or wrong bearer token",
        403: "The token's role is too low for this operation (details.required_role)",
        404: "Not found (unknown IRI, plan or query id: WRONG_ID)",
        409: "Conflict with the current state (e.g. a query id in use)",
        406: "No accepted media type can carry the answer (details.available lists them)",
        415: "A request body of a media type this route does not read",
        422: "Request body or parameters of the wrong shape or type",
        502: "A perception service did not answer",
    }
    return {s: {"model": ErrorBody, "description": text.get(s, "Error")} for s in statuses}


def model_example(model: type[BaseModel]) -> Any:
    """The first of the ``examples`` a model declares in its ``json_schema_extra``."""
    extra = model.model_config.get("json_schema_extra")
    if not isinstance(extra, dict) or not extra.get("examples"):
        raise ValueError(f"{model.__name__} declares no examples")
    return extra["examples"][0]  # type: ignore[index]


def body_example(
    example: Any, media_type: str = "application/json", *, required: bool | None = None
) -> dict[str, Any]:
    """``openapi_extra=`` putting ``example`` on the operation's request body.

    FastAPI only copies a model's ``examples`` into its component schema; generators and
    "try it out" UIs read the media type's ``example``, so the contract carries both.
    FastAPI deep-merges ``openapi_extra`` into the operation it generated, so the
    body's schema stays the one it derived from the model.
    """
    body: dict[str, Any] = {"content": {media_type: {"example": example}}}
    if required is not None:
        body["required"] = required
    return {"requestBody": body}


# An RDF document's text: never empty or blank (such a body is refused, 400). A JSON-LD
# document is JSON: an object or an array, not a string (said with oneOf: given as a type
# list, openapi-python-client leaves the whole operation out of the generated client).
RDF_TEXT_SCHEMA: dict[str, Any] = {"type": "string", "minLength": 1, "pattern": r"\S"}
JSON_LD_SCHEMA: dict[str, Any] = {"oneOf": [{"type": "object"}, {"type": "array", "items": {}}]}


def rdf_body_schemas(media_types: Iterable[str]) -> dict[str, dict[str, Any]]:
    """A request body's ``content`` for a route reading an RDF document by media type."""
    return {
        media: {"schema": JSON_LD_SCHEMA if media == "application/ld+json" else RDF_TEXT_SCHEMA}
        for media in media_types
    }


def add_component_schemas(
    document: dict[str, Any], models: Sequence[tuple[type[BaseModel], JsonSchemaMode]]
) -> None:
    """Put the JSON schemas of models no route declares (a socket's messages) into an
    OpenAPI document's components, each referenced as ``#/components/schemas/<Model>``;
    a name the document has already keeps its schema."""
    _, schemas = models_json_schema(models, ref_template="#/components/schemas/{model}")
    components = document.setdefault("components", {}).setdefault("schemas", {})
    for name, schema in schemas.get("$defs", {}).items():
        components.setdefault(name, schema)
