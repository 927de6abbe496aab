"""Differential harness: the same goals in SWI-Prolog (the oracle) and in the engine.

A corpus is a folder of ``*.txt`` files, one goal per line (``%`` starts a comment line).
:func:`run_swi` runs the whole corpus in one ``swipl`` process (``runner.pl``: semweb
``rdf_db``/``rdfs`` over ``data.ttl``, ``rules.pl`` consulted); :func:`run_engine` runs
it in a fresh :class:`Engine` over a knowledge base holding the same Turtle and rules.
Both give, per goal, one outcome in the same JSON shape:

* ``{"solutions": [[value, ...], ...]}``: the first 11 solutions (10 to compare, one to
  see that there are more), each the values of the goal's named variables in order of
  appearance, variables numbered in order of first appearance (``{"v": n}``);
* ``{"error": ball}``: the ball of an uncaught error, ``error(Formal)`` for ISO
  ``error(Formal, Context)`` (contexts are wording, not compared);
* ``{"syntax": true}`` (the goal text does not parse) or ``{"timeout": true}``.

A variable written into text (``term_to_atom(f(X), A)``) is ``_`` and a number whose
digits depend on memory addresses in both systems: both sides' atoms and strings have
such names replaced by ``_`` before comparing.

Values: ``{"a": name}`` atom, ``{"s": text}`` string, ``{"i": "digits"}`` integer,
``{"f": text}`` float, ``{"c": name, "args": [...]}`` compound (lists as ``'.'/2``).
"""

from __future__ import annotations

import json
import math
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from artprof_server.errors import ArtprofError, QuerySyntaxError, QueryTimeout
from artprof_server.kb.knowledge_base import KnowledgeBase
from artprof_server.query import Atom, Engine, Struct, Var, deref
from artprof_server.query.iso import error_term

HERE = Path(__file__).parent
DATA = HERE / "data.ttl"
RULES = HERE / "rules.pl"
RUNNER = HERE / "runner.pl"
MAX_SOLUTIONS = 11
GOAL_TIME_LIMIT = 2.0


@dataclass(frozen=True)
class Goal:
    family: str  # the corpus file's stem
    line: int
    text: str


def load_corpus(folder: Path) -> list[Goal]:
    goals: list[Goal] = []
    for path in sorted(folder.glob("*.txt")):
        for number, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            text = raw.strip()
            if text and not text.startswith("%"):
                goals.append(Goal(path.stem, number, text))
    return goals


# ------------------------------------------------------------------ SWI-Prolog


def run_swi(swipl: str, goals: list[Goal], workdir: Path) -> list[Any]:
    """Every goal's outcome in SWI-Prolog, from one ``swipl`` process."""
    goals_file = workdir / "goals.txt"
    results_file = workdir / "results.jsonl"
    goals_file.write_text("".join(g.text + "\n" for g in goals), encoding="utf-8")
    subprocess.run(
        [swipl, "-q", str(RUNNER), str(DATA), str(RULES), str(goals_file), str(results_file)],
        check=True,
        timeout=600,
        capture_output=True,
    )
    lines = results_file.read_text(encoding="utf-8").splitlines()
    assert len(lines) == len(goals), f"swipl answered {len(lines)} of {len(goals)} goals"
    return [_written_variables(_normalise_swi(json.loads(line))) for line in lines]


_WRITTEN_VARIABLE = re.compile(r"(?<![A-Za-z0-9_])_G?\d+(?![A-Za-z0-9_])")


def _written_variables(value: Any) -> Any:
    """The outcome with variable names inside atoms and strings written as ``_``."""
    if isinstance(value, dict):
        return {
            k: _WRITTEN_VARIABLE.sub("_", v) if k in ("a", "s") else _written_variables(v)
            for k, v in value.items()
        }
    if isinstance(value, list):
        return [_written_variables(v) for v in value]
    return value


def _normalise_swi(value: Any) -> Any:
    """SWI's json_write writes the atoms true, false and null as JSON literals."""
    if isinstance(value, dict):
        if "a" in value and not isinstance(value["a"], str):
            literal = value["a"]
            return {"a": "null" if literal is None else ("true" if literal else "false")}
        if "f" in value:
            return {"f": _float_text(_swi_float(value["f"]))}
        return {k: _normalise_swi(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_normalise_swi(v) for v in value]
    return value


def _swi_float(text: str) -> float:
    if "Inf" in text:
        return -math.inf if text.startswith("-") else math.inf
    if "NaN" in text:
        return math.nan
    return float(text)


def _float_text(value: float) -> str:
    # one spelling per float value, whichever system printed it
    return "nan" if math.isnan(value) else repr(value)


# ---------------------------------------------------------------------- engine


def engine_for_corpus() -> Engine:
    kb = KnowledgeBase()
    kb.prefixes.register("artprof", "http://artprof.org/ontology#")
    kb.load(DATA.read_text(encoding="utf-8"), rdf_format="turtle", source=str(DATA))
    engine = Engine(kb, time_limit=GOAL_TIME_LIMIT)
    engine.consult(RULES.read_text(encoding="utf-8"), source=str(RULES))
    return engine


def run_engine(engine: Engine, goals: list[Goal]) -> list[Any]:
    """Every goal's outcome in the engine; the clause database and the flags are put
    back after each goal, as the SWI runner does with a module per goal."""
    outcomes = []
    for goal in goals:
        saved_preds = dict(engine.database.preds)
        saved_flags = engine.flags.snapshot()
        try:
            outcomes.append(_written_variables(_run_one(engine, goal.text)))
        finally:
            engine.database.preds = saved_preds
            engine.flags.restore(saved_flags)
    return outcomes


def _run_one(engine: Engine, text: str) -> Any:
    solutions = []
    try:
        with engine.query(text, time_limit=GOAL_TIME_LIMIT) as query:
            while len(solutions) < MAX_SOLUTIONS:
                found = query.next_solution()
                if found is None:
                    break
                solutions.append(encode_solution(list(found.values())))
    except QuerySyntaxError as exc:
        if exc.ball is None:
            return {"syntax": True}
        return _error(exc)
    except QueryTimeout:
        return {"timeout": True}
    except ArtprofError as exc:
        return _error(exc)
    except Exception as exc:  # a bug: over HTTP this would be a 500
        return {"crash": f"{type(exc).__name__}: {exc}"}
    return {"solutions": solutions}


def _error(exc: ArtprofError) -> Any:
    ball = error_term(exc)
    if type(ball) is Struct and ball.name == "error" and len(ball.args) == 2:
        ball = Struct("error", (ball.args[0],))
    return {"error": encode_value(ball, {})}


def encode_solution(values: list[Any]) -> list[Any]:
    numbering: dict[Var, int] = {}
    return [encode_value(v, numbering) for v in values]


def encode_value(term: Any, numbering: dict[Var, int]) -> Any:
    term = deref(term)
    t = type(term)
    if t is Var:
        if term not in numbering:
            numbering[term] = len(numbering)
        return {"v": numbering[term]}
    if t is Atom:
        return {"a": term.name}
    if t is int:
        return {"i": str(term)}
    if t is float:
        return {"f": _float_text(term)}
    if t is str:
        return {"s": term}
    if t is Struct:
        return {"c": term.name, "args": [encode_value(a, numbering) for a in term.args]}
    return {"other": repr(term)}


# ---------------------------------------------------------------------- report


@dataclass(frozen=True)
class Comparison:
    goals: list[Goal]
    swi: list[Any]
    engine: list[Any]

    @property
    def disagreements(self) -> list[tuple[Goal, Any, Any]]:
        return [
            (g, s, e) for g, s, e in zip(self.goals, self.swi, self.engine, strict=True) if s != e
        ]

    @property
    def agreement(self) -> float:
        return 1 - len(self.disagreements) / len(self.goals)

    def by_family(self) -> dict[str, tuple[int, int]]:
        counts: dict[str, list[int]] = {}
        for g, s, e in zip(self.goals, self.swi, self.engine, strict=True):
            c = counts.setdefault(g.family, [0, 0])
            c[0] += s == e
            c[1] += 1
        return {k: (v[0], v[1]) for k, v in sorted(counts.items())}

    def report(self, title: str, show: int = 400) -> str:
        lines = [
            f"{title}: {self.agreement:.1%} agreement with SWI-Prolog on {len(self.goals)} goals"
        ]
        for family, (agree, total) in self.by_family().items():
            lines.append(f"  {family:<16} {agree:>4}/{total:<4}")
        for g, s, e in self.disagreements[:show]:
            lines.append(
                f"- {g.family}:{g.line}: {g.text}\n    swi:    {_short(s)}\n    engine: {_short(e)}"
            )
        return "\n".join(lines)


def _short(outcome: Any) -> str:
    text = json.dumps(outcome, ensure_ascii=False)
    return text if len(text) < 400 else text[:400] + "..."
