"""The text form of batches and terms that durable stores write.

In a batch record a term is written in N-Triples syntax on one line (newlines in
literals escaped) and read back with ``rdflib.util.from_n3``; blank node labels are
kept, so a blank node is the same node across graphs and restarts.

A snapshot names each term once, in a *term table* keyed by the number the graph's index
gave it, and its triples are rows of three such numbers (:mod:`.index`): a term repeated
a million times is read once, and nothing is parsed but the table. The table is JSON
groups of terms of one kind (:func:`term_groups`, store format 3): ``[kind, tag,
[numbers], [texts]]``, so that a million literals of one datatype are two JSON lists of
plain values; format 2 wrote one entry per term (``[number, kind, ...]``), which
:meth:`TermTable.read_entries` still reads.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from typing import Any, NamedTuple

from rdflib import BNode, Literal, URIRef
from rdflib.term import Node, _well_formed_by_value
from rdflib.term import _castLexicalToPython as _cast_lexical
from rdflib.term import _check_well_formed_types as _WELL_FORMED
from rdflib.term import _toPythonMapping as _TO_PYTHON
from rdflib.util import from_n3

Triple = tuple[Node, Node, Node]


def term_to_nt(term: Node) -> str:
    """A term in N-Triples syntax (one line: newlines in literals are escaped)."""
    if isinstance(term, Literal):
        lexical = (
            str(term)
            .replace("\\", "\\\\")
            .replace('"', '\\"')
            .replace("\n", "\\n")
            .replace("\r", "\\r")
        )
        if term.language:
            return f'"{lexical}"@{term.language}'
        if term.datatype is not None:
            return f'"{lexical}"^^<{term.datatype}>'
        return f'"{lexical}"'
    if isinstance(term, URIRef | BNode):
        return term.n3()
    raise TypeError(f"cannot store {type(term).__name__} term {term!r}")


def term_from_nt(text: str) -> Node:
    """The term written by :func:`term_to_nt`; ValueError for anything else."""
    if not isinstance(text, str) or not _looks_like_a_term(text):
        raise ValueError(f"not a term: {text!r}")
    try:
        term = from_n3(text)
    except Exception as exc:  # from_n3 raises assorted types for bad input
        raise ValueError(f"not a term: {text!r} ({exc})") from exc
    if not isinstance(term, URIRef | BNode | Literal):
        raise ValueError(f"not a term: {text!r}")
    if isinstance(term, Literal):
        # from_n3 builds the literal normalised ("01"^^xsd:integer becomes "1"): a stored
        # literal comes back with exactly the lexical form it had, or a log replay would
        # merge literals the knowledge base held apart (and lose triples)
        return Literal(
            _lexical_of(text), lang=term.language, datatype=term.datatype, normalize=False
        )
    return term


def _lexical_of(text: str) -> str:
    """The lexical form of an N-Triples literal, unescaped as ``from_n3`` unescapes it."""
    value = text.rsplit('"', 1)[0][1:]
    value = value.replace(r"\"", '"').replace(r"\x", r"\\x")
    return value.encode("raw-unicode-escape").decode("unicode-escape")


def _looks_like_a_term(text: str) -> bool:
    """The outline of an N-Triples term (``from_n3`` itself accepts nearly anything)."""
    if text.startswith("<"):
        return len(text) > 2 and text.endswith(">") and ">" not in text[1:-1]
    if text.startswith("_:"):
        return len(text) > 2 and " " not in text
    if text.startswith('"'):
        end = text.rfind('"')
        suffix = text[end + 1 :]
        return end > 0 and (
            suffix == ""
            or (suffix.startswith("@") and len(suffix) > 1)
            or (suffix.startswith("^^<") and suffix.endswith(">"))
        )
    return False


def triple_from_nt(terms: list[Any]) -> Triple:
    s, p, o = (term_from_nt(t) for t in terms)
    if isinstance(s, Literal) or not isinstance(p, URIRef):
        raise ValueError(f"not a triple: {terms!r}")
    return s, p, o


class DecodedBatch(NamedTuple):
    """One batch record: removals first, then additions, each naming its graph; and the
    expiry schedule changes it made (:mod:`.lifespans`: ``[key, wall-clock time or
    None]``, None making a fact permanent again)."""

    removals: list[tuple[str, Triple]]
    additions: list[tuple[str, Triple]]
    id: str | None
    expiries: Sequence[list[Any]] = ()
    created: Sequence[str] = ()
    """Client graphs the batch created (before its additions), empty ones included."""
    dropped: Sequence[str] = ()
    """Client graphs the batch dropped (after its removals emptied them)."""


def encode_batch(
    added: Iterable[tuple[str, Triple]],
    removed: Iterable[tuple[str, Triple]],
    batch_id: str | None = None,
    expiries: list[list[Any]] | None = None,
    created: Sequence[str] = (),
    dropped: Sequence[str] = (),
) -> str:
    """A batch as one line of JSON: ``{"add": [[graph, s, p, o]...], "del": [[graph, s,
    p, o]...]}`` with terms in N-Triples syntax and graphs as plain strings (a built-in
    graph's word or a client graph's IRI); ``id``, when given, names the batch so a
    writer can tell whether an interrupted commit landed; ``new`` and ``drop``, when
    given, the client graphs it created and dropped (a graph created empty exists only
    there)."""
    nt = term_to_nt
    record: dict[str, Any] = {
        "add": [[name, nt(s), nt(p), nt(o)] for name, (s, p, o) in added],
        "del": [[name, nt(s), nt(p), nt(o)] for name, (s, p, o) in removed],
    }
    if batch_id is not None:
        record["id"] = batch_id
    if expiries:
        record["exp"] = expiries
    if created:
        record["new"] = list(created)
    if dropped:
        record["drop"] = list(dropped)
    return json.dumps(record, ensure_ascii=False, separators=(",", ":"))


_RECORD_KEYS = frozenset({"add", "del"})
_OPTIONAL_KEYS = frozenset({*_RECORD_KEYS, "id", "exp", "new", "drop"})


def decode_batch(raw: str | bytes, is_graph: Callable[[str], bool]) -> DecodedBatch:
    """The batch written by :func:`encode_batch`; ValueError naming what is wrong
    (``is_graph``: whether a record may name that graph)."""
    try:
        record = json.loads(raw)
    except ValueError as exc:
        raise ValueError(f"not JSON ({exc})") from exc
    if not isinstance(record, dict) or not (_RECORD_KEYS <= set(record) <= _OPTIONAL_KEYS):
        raise ValueError("not a batch record")
    expiries = record.get("exp", [])
    if not isinstance(expiries, list) or not all(
        isinstance(e, list) and len(e) == 2 and isinstance(e[0], str) for e in expiries
    ):
        raise ValueError(f"bad expiries {expiries!r}")
    batch_id = record.get("id")
    if batch_id is not None and not isinstance(batch_id, str):
        raise ValueError(f"bad batch id {batch_id!r}")
    graphs: dict[str, list[str]] = {}
    for key in ("new", "drop"):
        names = record.get(key, [])
        if not isinstance(names, list) or not all(
            isinstance(name, str) and is_graph(name) for name in names
        ):
            raise ValueError(f"bad {key!r} graphs {names!r}")
        graphs[key] = names
    parts: dict[str, list[tuple[str, Triple]]] = {}
    read = TermReader()  # a row repeats its predicates and subjects: each parsed once
    for key in ("add", "del"):
        if not isinstance(record[key], list):
            raise ValueError(f"{key!r} must be a list")
        found = parts[key] = []
        for item in record[key]:
            if (
                not isinstance(item, list)
                or len(item) != 4
                or not isinstance(item[0], str)
                or not is_graph(item[0])
            ):
                raise ValueError(f"bad {'addition' if key == 'add' else 'removal'} {item!r}")
            s, p, o = item[1:]
            if not (isinstance(s, str) and isinstance(p, str) and isinstance(o, str)):
                raise ValueError(f"not a triple: {item[1:]!r}")
            found.append((item[0], read.triple(s, p, o)))
    return DecodedBatch(
        parts["del"], parts["add"], batch_id, expiries, graphs["new"], graphs["drop"]
    )


class TermReader:
    """:func:`term_from_nt` with a memo: a snapshot repeats its predicates and classes
    millions of times, and each is parsed once (IRIs without ``from_n3`` at all).

    Terms without escapes are built directly (:func:`stored_iri`,
    :func:`stored_literal`): a stored term is one that was in memory before, so it
    keeps exactly its lexical form (rdflib's constructors would validate and normalise
    it again, the most part of the cost of reopening a store)."""

    def __init__(self) -> None:
        self._seen: dict[str, Node] = {}
        self._languages: set[str] = set()

    def __call__(self, text: str) -> Node:
        term = self._seen.get(text)
        if term is None:
            term = self._parse(text)
            if len(self._seen) < 2_000_000:
                self._seen[text] = term
        return term

    def _parse(self, text: str) -> Node:
        # the outline checks of _looks_like_a_term, done while taking the term apart
        if "\\" not in text:
            first = text[:1]
            if first == "<":
                if len(text) > 2 and text.find(">") == len(text) - 1:
                    return stored_iri(text[1:-1])
            elif first == '"':  # a literal without escapes: no from_n3 round
                end = text.rfind('"')
                lexical = text[1:end]
                if end > 0 and '"' not in lexical:
                    if end == len(text) - 1:
                        return stored_literal(lexical, None, None)
                    if text[end + 1] == "@" and len(text) > end + 2:
                        language = text[end + 2 :]
                        if language not in self._languages:
                            Literal("", lang=language)  # ValueError for a bad tag
                            self._languages.add(language)
                        return stored_literal(lexical, language, None)
                    if text.startswith("^^<", end + 1) and text[-1] == ">":
                        datatype = self(text[end + 3 :])
                        if isinstance(datatype, URIRef):
                            return stored_literal(lexical, None, datatype)
        return term_from_nt(text)

    def triple(self, s: str, p: str, o: str) -> Triple:
        # called once per stored triple on reopen: the memo read inline, and exact type
        # tests before isinstance (an ABC check, three times slower)
        seen = self._seen
        subject = seen.get(s)
        if subject is None:
            subject = self(s)
        predicate = seen.get(p)
        if predicate is None:
            predicate = self(p)
        obj = seen.get(o)
        if obj is None:
            obj = self(o)
        if type(predicate) is not URIRef and not isinstance(predicate, URIRef):
            raise ValueError(f"not a triple: {[s, p, o]!r}")
        if type(subject) is not URIRef and isinstance(subject, Literal):
            raise ValueError(f"not a triple: {[s, p, o]!r}")
        return subject, predicate, obj


def term_groups(numbered: Iterable[tuple[int, Node]]) -> list[list[Any]]:
    """A snapshot's term table: the terms grouped by kind, in the order they came within
    each group. A group is ``["u", null, numbers, IRIs]``, ``["b", null, numbers,
    labels]``, ``["l", datatype IRI or null, numbers, lexical forms]`` or ``["lang",
    language tag, numbers, lexical forms]``."""
    groups: dict[tuple[str, str | None], tuple[list[int], list[str]]] = {}
    for number, term in numbered:
        if isinstance(term, Literal):
            language = term.language
            if language:
                key: tuple[str, str | None] = ("lang", language)
            else:
                datatype = term.datatype
                key = ("l", None if datatype is None else str(datatype))
        elif isinstance(term, URIRef):
            key = ("u", None)
        elif isinstance(term, BNode):
            key = ("b", None)
        else:
            raise TypeError(f"cannot store {type(term).__name__} term {term!r}")
        group = groups.get(key)
        if group is None:
            group = groups[key] = ([], [])
        group[0].append(number)
        group[1].append(str(term))
    return [[kind, tag, numbers, texts] for (kind, tag), (numbers, texts) in groups.items()]


# rdflib's own objects for the datatypes it converts, which :func:`stored_iri` returns:
# a literal's datatype is the key of rdflib's tables wherever rdflib looks it up (its
# value, its comparisons), and an identical key is found without a Python ``__eq__``
# (1.3 of 3.4 µs per literal built, measured before :func:`literal_builder` made those
# lookups once per datatype)
_RDFLIB_DATATYPES: dict[str, URIRef] = {
    str(datatype): datatype for datatype in _TO_PYTHON if isinstance(datatype, URIRef)
}


class TermTable:
    """The nodes of a snapshot's term table (:func:`term_groups`; format 2's entries by
    :meth:`read_entries`), built the way :class:`TermReader` builds stored terms (without
    rdflib's re-validation), each datatype IRI once and each language tag checked once."""

    def __init__(self) -> None:
        self.nodes: dict[int, Node] = {}
        # the literal builders met so far, by datatype IRI and by language tag
        self._datatypes: dict[str, Callable[[str], Literal]] = {}
        self._languages: dict[str, Callable[[str], Literal]] = {}
        self._plain = literal_builder(None, None)

    def read_groups(self, groups: list[Any]) -> None:
        """Add the nodes of a chunk's term groups to :attr:`nodes`; ValueError naming a
        bad group."""
        # a group's checks are C loops over its lists (the reopen's million literals),
        # and its terms are made by one builder mapped over its texts
        nodes = self.nodes
        for group in groups:
            try:
                kind, tag, numbers, texts = group
                if type(numbers) is not list or type(texts) is not list:
                    raise ValueError
                if len(numbers) != len(texts) or not numbers:
                    raise ValueError
                if set(map(type, numbers)) != {int} or set(map(type, texts)) != {str}:
                    raise ValueError
                if min(numbers) < 0 or max(numbers) >= 4294967296:
                    raise ValueError
                if kind == "b" and not all(texts):
                    raise ValueError
                make = self._maker(kind, tag)
                before = len(nodes)
                nodes.update(zip(numbers, map(make, texts), strict=True))
                if len(nodes) != before + len(numbers):  # a number given twice
                    raise ValueError
            except (ValueError, TypeError):
                raise ValueError(f"bad term table group {_outline(group)}") from None

    def _maker(self, kind: object, tag: object) -> Callable[[str], Node]:
        """How a group's terms are made from their texts; ValueError for a bad kind or
        tag."""
        if kind == "l":
            return self._plain if tag is None else self._datatype(tag)
        if kind == "lang":
            return self._language(tag)
        if tag is not None:
            raise ValueError
        if kind == "u":
            return stored_iri
        if kind == "b":
            return BNode
        raise ValueError

    def _datatype(self, tag: object) -> Callable[[str], Literal]:
        if not isinstance(tag, str):
            raise ValueError
        build = self._datatypes.get(tag)
        if build is None:
            build = self._datatypes[tag] = literal_builder(stored_iri(tag), None)
        return build

    def _language(self, tag: object) -> Callable[[str], Literal]:
        if not isinstance(tag, str):
            raise ValueError
        build = self._languages.get(tag)
        if build is None:
            if not tag:
                raise ValueError
            Literal("", lang=tag)  # ValueError for a bad tag
            build = self._languages[tag] = literal_builder(None, tag)
        return build

    def read_entries(self, entries: list[Any]) -> None:
        """Add the nodes of format 2's term table entries (``[number, "u", iri]``,
        ``[number, "b", label]``, ``[number, "l", lexical form, datatype IRI or null,
        language tag or null]``) to :attr:`nodes`; ValueError naming a bad entry."""
        nodes = self.nodes
        for entry in entries:
            try:
                size = len(entry)
                if size == 5:
                    number, kind, lexical, datatype, language = entry
                    if kind != "l" or type(lexical) is not str:
                        raise ValueError
                    if datatype is not None:
                        if language is not None:
                            raise ValueError
                        term: Node = self._datatype(datatype)(lexical)
                    elif language is not None:
                        term = self._language(language)(lexical)
                    else:
                        term = self._plain(lexical)
                elif size == 3:
                    number, kind, lexical = entry
                    if type(lexical) is not str:
                        raise ValueError
                    if kind == "u":
                        term = stored_iri(lexical)
                    elif kind == "b" and lexical:
                        term = BNode(lexical)
                    else:
                        raise ValueError
                else:
                    raise ValueError
                if type(number) is not int or not 0 <= number < 4294967296 or number in nodes:
                    raise ValueError
                nodes[number] = term
            except (ValueError, TypeError):
                raise ValueError(f"bad term table entry {entry!r}") from None


def _outline(group: object) -> str:
    """A group as an error names it: its kind, tag and size, not its million texts."""
    if isinstance(group, list) and len(group) == 4 and isinstance(group[2], list):
        return f"[{group[0]!r}, {group[1]!r}, {len(group[2])} numbers]"
    return repr(group)[:120]


def stored_iri(iri: str) -> URIRef:
    """``URIRef(iri)`` without the validity check (which only logs a warning): the
    IRI was an IRI of the knowledge base when it was stored. A datatype rdflib converts
    comes back as rdflib's own object (:data:`_RDFLIB_DATATYPES`)."""
    return _RDFLIB_DATATYPES.get(iri) or str.__new__(URIRef, iri)


def stored_literal(lexical: str, language: str | None, datatype: URIRef | None) -> Literal:
    """The literal with exactly this lexical form, as ``Literal(lexical, lang=...,
    datatype=..., normalize=False)`` builds it: its value parsed and its well-formedness
    noted the way rdflib does, without rdflib's re-validation of the datatype IRI on
    every literal. ``language`` must be a valid tag (checked by the caller)."""
    return literal_builder(datatype, language)(lexical)


_NO_CONVERTER = object()  # a datatype rdflib has no entry for: no value


def literal_builder(datatype: URIRef | None, language: str | None) -> Callable[[str], Literal]:
    """:func:`stored_literal` for one datatype (or language tag), its lookups in
    rdflib's tables made once: a term table builds a million literals of a few kinds.
    Made per use, not cached for the process: ``rdflib.term.bind`` may change the
    tables."""
    convert: Any = _TO_PYTHON.get(datatype, _NO_CONVERTER)
    check: Callable[[str, Any], bool] | None = None
    if datatype is not None and datatype in _TO_PYTHON:
        check = _WELL_FORMED.get(datatype, _well_formed_by_value)
    language = language or None
    by_value = check is _well_formed_by_value

    def build(lexical: str) -> Literal:
        literal = str.__new__(Literal, lexical)
        if convert is None:  # no converter: the value is the lexical form
            value: Any = lexical
        elif convert is _NO_CONVERTER:
            value = None
        else:
            try:
                value = convert(lexical)
            except Exception:  # rdflib's own path for it: its warning, no value
                value = _cast_lexical(lexical, datatype)
        literal._language = language
        literal._datatype = datatype
        literal._value = value
        if by_value:  # rdflib's default check (`value is not None`), without the call
            literal._ill_typed = value is None
        else:
            literal._ill_typed = None if check is None else not check(lexical, value)
        return literal

    return build
