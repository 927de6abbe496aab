"""The one settings object: every knob is an ``ARTPROF_*`` environment variable.

Settings are validated when the server starts; a bad value stops it with a message
naming the variable.
"""

from __future__ import annotations

import ipaddress
import json
import re
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, SecretStr, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict
from pydantic_settings.exceptions import SettingsError

from artprof_ontology import DIRECTORY as ONTOLOGY_DIRECTORY
from artprof_server.access import Role

ROLES = tuple(role.value for role in Role)

# Hosts that only this machine can reach: a server on them may run without tokens.
LOOPBACK_NAMES = frozenset({"localhost", "localhost.localdomain", "ip6-localhost"})


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a listen address) is reachable from this machine only."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False  # a host name other than localhost: it may resolve to anything


ENV_PREFIX = "ARTPROF_"


class Settings(BaseSettings):
    """Server settings. Each field ``name`` is read from ``ARTPROF_NAME``."""

    # hide_input_in_errors: a bad ARTPROF_TOKENS must not print the tokens it holds.
    model_config = SettingsConfigDict(
        env_prefix=ENV_PREFIX, extra="forbid", hide_input_in_errors=True
    )

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    access_log: bool = Field(
        default=False,
        description="Log every HTTP request (off by default: a robot asks hundreds a second).",
    )
    hot_paths: bool = Field(
        default=True,
        description="Answer POST /query, POST /queries/{id}/next and GET /health on the fast "
        "path (artprof_server.api.fastpath); off sends them through FastAPI's routes, which "
        "answer the same.",
    )
    bounded_query_budget: float = Field(
        default=0.002,
        ge=0.0,
        le=0.05,
        description="Seconds a bounded query (artprof_server.query.cost: it only reads, "
        "each step is short) may run on the fast path's event loop before it is handed to "
        "a worker thread and run again there; 0 sends every query to a thread.",
    )

    ontology: list[Path] = Field(
        default_factory=lambda: [ONTOLOGY_DIRECTORY],
        description="Ontology files or folders (*.owl, *.ttl, *.rdf, *.nt) loaded into the "
        "TBox at start; a folder's rules/*.pl files are loaded as rules.",
    )
    rules: list[Path] = Field(
        default_factory=list, description="Extra rule files (*.pl) loaded at start."
    )

    store: Literal["memory", "sqlite", "disk", "postgres"] = Field(
        default="memory",
        description="Knowledge store backend: memory, sqlite (a log in one file), disk (the "
        "sqlite store in a folder, <folder>/artprof.sqlite3; a JSON-lines journal found "
        "there is migrated at the first start) or postgres (a log shared by replicas).",
    )
    store_path: Path | None = Field(
        default=None,
        description="The sqlite store's file, or the disk store's folder (required for both).",
    )
    store_url: SecretStr | None = Field(
        default=None,
        description="The postgres store's libpq URL, postgresql://user:password@host/db "
        "(required when store is 'postgres').",
    )
    store_fsync: bool = Field(
        default=True,
        description="Whether the SQLite store syncs each write to disk before acknowledging "
        "(synchronous=FULL; off: NORMAL, which survives a crash of the process only).",
    )
    store_compact_batches: int = Field(
        default=10_000,
        ge=1,
        description="Log rows after the newest snapshot that make a durable store write a "
        "new snapshot (and delete the rows no replica still needs).",
    )
    store_poll_interval: float = Field(
        default=0.5,
        gt=0,
        le=60,
        description="Seconds a postgres replica waits for a notification before it polls "
        "the log anyway.",
    )
    store_replica: str | None = Field(
        default=None,
        description="This replica's name in the shared log's metrics (default: host:port).",
    )
    store_read_after_timeout: float = Field(
        default=5.0,
        gt=0,
        description="Seconds a request carrying ARTProF-Read-After may wait for this "
        "replica to apply that log position (then 503).",
    )

    max_body_bytes: int = Field(
        default=16 * 1024 * 1024,
        ge=1024,
        description="Largest request body in bytes; a larger one is answered 413 before it "
        "is read.",
    )
    max_query_text: int = Field(
        default=65536,
        ge=64,
        description="Longest query text (characters) POST /query and /queries take (413).",
    )
    query_time_limit: float = Field(
        default=5.0, gt=0, description="Seconds one query (or one next-solution step) may run."
    )
    query_idle_timeout: float = Field(
        default=300.0, gt=0, description="Seconds an incremental query may sit unused."
    )
    max_open_queries: int = Field(
        default=1000, ge=1, description="Incremental queries open at once, over all tokens."
    )
    max_open_queries_per_token: int = Field(
        default=100, ge=1, description="Incremental queries one token may have open at once."
    )
    max_solutions_per_request: int = Field(default=10000, ge=1)
    max_integer_size: int = Field(
        default=2048,
        ge=8,
        le=1024 * 1024,
        description="Largest integer arithmetic may make, in bytes (SWI-Prolog's "
        "max_integer_size flag): a larger result is a resource error, refused before the "
        "operation runs. Big-number operations hold the interpreter while they run, so a "
        "larger bound lets one query stall the others for longer.",
    )
    max_atom_length: int = Field(
        default=1024 * 1024,
        ge=1024,
        description="Longest atom or string a query may build at run time, in characters "
        "(atom_concat/3, atomic_list_concat/2,3, format/2,3, atom_codes/2, tab/1 ...): "
        "checked from the parts' lengths before the text is built; longer is "
        "resource_error(max_atom_length), 400. (Atoms in a query's text are bounded by "
        "max_query_text.)",
    )
    max_trail: int = Field(
        default=5_000_000, ge=1000, description="Bindings one query may hold (memory bound)."
    )
    max_query_cells: int = Field(
        default=1_000_000,
        ge=1000,
        description="Memory one query may hold, in cells (~140 bytes each): its bindings, "
        "the list cells built-ins make for it (numlist/3, findall/3, atom_codes/2 ...; "
        "refused before they are built) and the solutions kept for it. Past it: "
        "resource_error(memory), 400.",
    )
    max_total_query_cells: int = Field(
        default=4_000_000,
        ge=1000,
        description="Memory all open queries may hold together, in cells (see "
        "max_query_cells); the query whose growth would pass it is stopped (400).",
    )

    sparql_service_endpoints: list[str] = Field(
        default_factory=list,
        description="SPARQL endpoints a query's SERVICE may call (exact URLs; one ending in "
        "'/' allows everything under it). Empty: SERVICE is refused.",
    )
    sparql_load_sources: list[str] = Field(
        default_factory=list,
        description="URLs SPARQL Update's LOAD may fetch (as for SERVICE). Empty: LOAD is refused.",
    )
    detection_history: int = Field(
        default=50, ge=1, description="Perception instances kept per object (oldest dropped)."
    )
    association_radius: float = Field(
        default=0.15,
        gt=0,
        description="Metres within which an untracked sighting of the same "
        "class is taken for the same object.",
    )
    perception_hosts: list[str] = Field(
        default_factory=lambda: ["127.0.0.0/8", "::1", "localhost", "bridge", "server"],
        description="Where perception services may be: host names and networks (JSON list). "
        "The default: loopback and the compose file's service names. Link-local addresses "
        "(169.254.169.254, the cloud metadata service) are refused whatever this says.",
    )
    perception_timeout: float = Field(
        default=5.0, gt=0, description="Seconds a synchronous perception service may take."
    )

    plan_max_depth: int = Field(
        default=2, ge=0, description="Algorithm 1's MAXLEN: how deep pre-actions may nest."
    )
    plan_retries: int = Field(
        default=3, ge=0, description="Retries of an action that failed while still executable."
    )
    plans_kept: int = Field(
        default=100,
        ge=1,
        description="Ended plans kept for their history; older ones are forgotten when a new "
        "plan is made.",
    )

    step_pictures_bytes: int = Field(
        default=64 * 1024 * 1024,
        ge=1024,
        description="Bytes of plan-step pictures (PUT /plans/{id}/steps/{n}/picture) kept in "
        "memory; the oldest are dropped first.",
    )

    max_subscriptions: int = Field(
        default=10_000, ge=1, description="Live subscriptions open on the server at once."
    )
    max_subscriptions_per_connection: int = Field(
        default=1000, ge=1, description="Live subscriptions one /events WebSocket may hold."
    )
    event_queue_size: int = Field(
        default=100,
        ge=1,
        description="Events queued for one subscription; past it a slow consumer gets one "
        "'lost' event with the current solutions instead.",
    )

    api_token: SecretStr | None = Field(
        default=None,
        description="One admin token (kept beside ARTPROF_TOKENS): when any token is set, "
        "every request but /health, /docs, /openapi.json and /asyncapi.json needs 'Bearer "
        "<token>'.",
    )
    tokens: dict[str, Role] = Field(
        default_factory=dict,
        repr=False,
        description='JSON object token -> role ("read", "write" or "admin"), e.g. '
        '\'{"s3cret": "admin", "r0bot": "write"}\'.',
    )
    allow_open_network: bool = Field(
        default=False,
        description="Let the server listen on a non-loopback host with no token configured "
        "(anyone who can reach it may then change everything).",
    )

    @field_validator("tokens", mode="before")
    @classmethod
    def _token_table(cls, value: Any) -> Any:
        """Check the token table here, so that no error message names a token."""
        if isinstance(value, str | bytes):
            try:
                value = json.loads(value)
            except ValueError:
                raise ValueError("not a JSON object of token -> role") from None
        if not isinstance(value, dict):
            raise ValueError("a JSON object of token -> role is needed")
        for number, (token, role) in enumerate(value.items(), start=1):
            if not isinstance(token, str) or not token.strip():
                raise ValueError(f"token #{number} is empty")
            if role not in ROLES:
                raise ValueError(
                    f"token #{number} has role {role!r}; a role is one of {', '.join(ROLES)}"
                )
        return value

    @field_validator("ontology", "rules")
    @classmethod
    def _paths_exist(cls, paths: list[Path]) -> list[Path]:
        missing = [str(p) for p in paths if not p.exists()]
        if missing:
            raise ValueError(f"no such file or folder: {', '.join(missing)}")
        return paths

    @model_validator(mode="after")
    def _store_location_given(self) -> Settings:
        if self.store in ("sqlite", "disk") and self.store_path is None:
            what = "file" if self.store == "sqlite" else "folder"
            raise ValueError(
                f"the {self.store} store needs a {what}: set ARTPROF_STORE_PATH (store_path) "
                f"when ARTPROF_STORE is '{self.store}'"
            )
        if self.store == "postgres" and self.store_url is None:
            raise ValueError(
                "the postgres store needs a database: set ARTPROF_STORE_URL (store_url) to "
                "postgresql://user:password@host:port/database when ARTPROF_STORE is 'postgres'"
            )
        return self

    @model_validator(mode="after")
    def _not_open_to_the_network(self) -> Settings:
        if not is_loopback(self.host) and not self.has_tokens and not self.allow_open_network:
            raise ValueError(
                f"refusing to listen on {self.host!r} (not a loopback address) with no token: "
                "set ARTPROF_TOKENS or ARTPROF_API_TOKEN, or ARTPROF_ALLOW_OPEN_NETWORK=true "
                "to run unauthenticated on purpose"
            )
        return self

    @property
    def has_tokens(self) -> bool:
        return bool(self.tokens) or self.api_token is not None

    def token_roles(self) -> dict[str, Role]:
        """Every configured token with its role; ``api_token`` is an admin token."""
        table: dict[str, Role] = dict(self.tokens)
        if self.api_token is not None:
            table[self.api_token.get_secret_value()] = Role.ADMIN
        return table


def load_settings(**overrides: Any) -> Settings:
    """Settings from the environment, with explicit overrides (command-line flags) on top
    (any value: pydantic validates each as its setting's type)."""
    return Settings(**{k: v for k, v in overrides.items() if v is not None})


def env_name(field: str) -> str:
    """The environment variable of a settings field: ``port`` → ``ARTPROF_PORT``."""
    return ENV_PREFIX + field.upper()


_SETTINGS_ERROR_FIELD = re.compile(r'field "([a-z_]+)"')


def describe_settings_error(exc: ValidationError | SettingsError) -> list[str]:
    """One line per problem, each naming the environment variable a user sets (what a
    person reads when the server refuses to start), not the Python field name."""
    if isinstance(exc, SettingsError):
        found = _SETTINGS_ERROR_FIELD.search(str(exc))
        name = env_name(found.group(1)) if found else "an ARTPROF_* variable"
        return [f"{name}: cannot be parsed (a list is JSON, e.g. '[\"a.ttl\"]')"]
    lines: list[str] = []
    for error in exc.errors():
        loc = error.get("loc") or ()
        field = str(loc[0]) if loc else ""
        name = env_name(field) if field in Settings.model_fields else field or "settings"
        message = str(error.get("msg", "invalid")).removeprefix("Value error, ")
        # No input values: a bad ARTPROF_TOKENS must not print the tokens it holds.
        lines.append(f"{name}: {message}")
    return lines
