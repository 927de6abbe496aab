"""The one settings object: every knob is an ``ARTPROF_*`` environment variable.

Settings are validated when the server starts; a bad value stops it with a message
naming the variable.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from artprof_ontology import DIRECTORY as ONTOLOGY_DIRECTORY


class Settings(BaseSettings):
    """Server settings. Each field ``name`` is read from ``ARTPROF_NAME``."""

    model_config = SettingsConfigDict(env_prefix="ARTPROF_", extra="forbid")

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

    ontology: list[Path] = Field(
        default_factory=lambda: [ONTOLOGY_DIRECTORY],
        description="Ontology files or folders (*.owl, *.ttl, *.rdf, *.nt) loaded into the "
        "TBox at start; a folder's rules/*.pl files are loaded as rules.",
    )
    rules: list[Path] = Field(
        default_factory=list, description="Extra rule files (*.pl) loaded at start."
    )

    store: Literal["memory", "disk"] = Field(
        default="memory", description="Knowledge store backend (see artprof_server.kb.store)."
    )
    store_path: Path | None = Field(
        default=None, description="The disk store's folder (required when store is 'disk')."
    )
    store_fsync: bool = Field(
        default=True, description="Whether the disk store fsyncs each write before acknowledging."
    )

    query_time_limit: float = Field(
        default=5.0, gt=0, description="Seconds one query (or one next-solution step) may run."
    )
    query_idle_timeout: float = Field(
        default=300.0, gt=0, description="Seconds an incremental query may sit unused."
    )
    max_open_queries: int = Field(default=1000, ge=1)
    max_solutions_per_request: int = Field(default=10000, ge=1)
    max_trail: int = Field(
        default=5_000_000, ge=1000, description="Bindings one query may hold (memory bound)."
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

    api_token: SecretStr | None = Field(
        default=None, description="When set, every request but /health needs 'Bearer <token>'."
    )

    @field_validator("ontology", "rules")
    @classmethod
    def _paths_exist(cls, paths: list[Path]) -> list[Path]:
        missing = [str(p) for p in paths if not p.exists()]
        if missing:
            raise ValueError(f"no such file or folder: {', '.join(missing)}")
        return paths

    @model_validator(mode="after")
    def _store_path_given(self) -> Settings:
        if self.store == "disk" and self.store_path is None:
            raise ValueError(
                "the disk store needs a folder: set ARTPROF_STORE_PATH (store_path) "
                "when ARTPROF_STORE is 'disk'"
            )
        return self


def load_settings(**overrides: object) -> Settings:
    """Settings from the environment, with explicit overrides (command-line flags) on top."""
    return Settings(**{k: v for k, v in overrides.items() if v is not None})
