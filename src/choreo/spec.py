"""Scene specifications: the event graph a user writes, validated against the database.

A scene is a set of *characters* and *events* (paper §3: a clause with a verb, one or more
subjects, possibly objects and phrases).  Each character takes part in its events in an
order; consecutive events of one character are the edges of the event graph.  The full
format, with examples, is ``docs/SPEC.md``; in short::

    version: 1                       # optional; the only version there is
    name: three_people               # optional; default: the file name without .yaml
    description: free text           # optional
    characters: [John, David, Mike]  # required, at least one; names [A-Za-z][A-Za-z0-9_-]*
    events:                          # required, at least one, in story order
      - id: greet                    # optional, unique; default e<position> (e1, e2, ...)
        verb: shake_hands            # a database verb (annotations.VERBS) or 'idle'
        subjects: [John, David]      # the active role (for one-person verbs: everyone doing it)
      - id: hit
        verb: punch
        subjects: [Mike]             # a single name may be written without the brackets
        objects: [John]              # optional: the responsive role
        phrases: {body_part: head, strength: high}   # optional filters on the clips
        notes: free text             # optional
    order:                           # optional: a character's events in another order than listed
      John: [hit, greet]

Roles.  Subjects take the ``active`` role of a two-person verb (``annotations.VERBS[verb].pair``)
or the ``single`` role of a one-person verb; objects take the ``responsive`` role.  A symmetric
verb (shake_hands, hold_hands, link_arms: both performers active) lists everyone as subjects.
Events may have one, two or more participants (at most :data:`MAX_PARTICIPANTS`); a one-person
verb with several subjects is done by all of them at once.  A two-person verb's clips are
captured pairs, so with objects it takes one subject and one object, and a symmetric verb two
subjects; without objects an attack, a throw or a comfort is done alone by every subject (the
active half of a pair: a punch in the air).  ``idle`` is an event where the subjects idle for a while (no clip;
idle filler motion), which is also the verb of the pseudo nodes the event graph inserts
(``pseudo: true``; only written back by :func:`scene_to_yaml`).

Phrases (paper Table 2) filter the clips an event may use; which role's clips a phrase
filters is :func:`phrase_role`: for an attack (punch, kick, slash) with objects, ``body_part``
is the part hit, ``strength`` how hard the blow lands (``high``: the hit character falls and
lies on the floor), ``direction`` the side the blow comes from -- all on the responsive
(hit-reaction) clips -- and ``style`` the attacker's manner; otherwise every phrase filters
the subjects' clips.

Validation (:func:`check_spec`) reports every problem at once, each with its path in the
spec (``events[2].subjects[0]``) and, for YAML text, its line: YAML syntax, wrong types and
unknown fields, unknown or duplicate characters (with the closest name), unknown verbs (with
the closest verb), events with no matching clips in the database (the
:class:`Vocabulary`), a character acting on itself, duplicate event ids, an empty scene,
absurd counts, order lists that mention events a character is not in or miss some, orders
that contradict each other (an event would have to come before itself), phrases outside the
vocabulary, and a character that acts after being knocked down (a ``high`` hit reaction ends
lying on the floor and the database has no motion of getting up).  Nothing is built from an
invalid spec: :func:`check_spec` returns ``(None, problems)``.
"""

from __future__ import annotations

import datetime
import difflib
import os
import re
import reprlib
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import networkx as nx
import yaml
from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, TypeAdapter, ValidationError

from .annotations import BODY_PARTS, DIRECTIONS, STRENGTHS, VERBS, UniqueKeyLoader

__all__ = [
    "FORMAT_VERSION",
    "IDLE",
    "PHRASE_KEYS",
    "MAX_CHARACTERS",
    "MAX_EVENTS",
    "MAX_PARTICIPANTS",
    "Event",
    "Scene",
    "Problem",
    "SpecError",
    "Vocabulary",
    "EventSpec",
    "phrase_role",
    "phrase_filters",
    "clip_matches",
    "check_spec",
    "load_scene",
    "scene_to_mapping",
    "scene_to_yaml",
]

FORMAT_VERSION = 1
#: The verb of idle events and of the pseudo event nodes the event graph inserts.
IDLE = "idle"
PHRASE_KEYS = ("body_part", "strength", "direction", "style")

#: Limits beyond which a spec is certainly a mistake (paper's largest scene: 20 actors, 268 events).
MAX_CHARACTERS = 200
MAX_EVENTS = 5000
MAX_PARTICIPANTS = 20
MAX_TEXT_BYTES = 20_000_000

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,39}")
_EVENT_ID = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")
_STYLE = re.compile(r"[a-z]+(-[a-z]+)*")
_TOP_KEYS = ("version", "name", "description", "characters", "events", "order")


# --------------------------------------------------------------------------- the scene


@dataclass(frozen=True)
class Event:
    """One event node: ``verb`` done by ``subjects`` (active role) to ``objects`` (responsive).

    ``phrases`` are optional clip filters (keys of :data:`PHRASE_KEYS`); ``pseudo`` marks an
    idle node inserted by the event graph rather than written by the user.
    """

    id: str
    verb: str
    subjects: tuple[str, ...]
    objects: tuple[str, ...] = ()
    phrases: dict[str, str] = field(default_factory=dict)
    pseudo: bool = False

    @property
    def participants(self) -> tuple[str, ...]:
        return self.subjects + self.objects

    @property
    def roles(self) -> tuple[str, ...]:
        """The clip role of each participant, aligned with :attr:`participants`:
        ``active`` / ``single`` for subjects (two-person / one-person verb), ``responsive``
        for objects, ``idle`` for everyone in an idle event."""
        if self.verb == IDLE:
            return (IDLE,) * len(self.participants)
        subject = "active" if VERBS[self.verb].pair else "single"
        return (subject,) * len(self.subjects) + ("responsive",) * len(self.objects)

    def role_of(self, character: str) -> str:
        """The role ``character`` takes in this event; ``KeyError`` if it takes no part."""
        for c, r in zip(self.participants, self.roles):
            if c == character:
                return r
        raise KeyError(f"{character!r} takes no part in event {self.id!r}")


@dataclass(frozen=True)
class Scene:
    """A validated scene: characters, events, and each character's events in order.

    ``chains[c]`` lists the ids of the events ``c`` takes part in, in the order it does them;
    consecutive pairs are the edges of the event graph (:meth:`edges`).
    """

    name: str
    characters: tuple[str, ...]
    events: tuple[Event, ...]
    chains: dict[str, tuple[str, ...]]

    def event(self, event_id: str) -> Event:
        for e in self.events:
            if e.id == event_id:
                return e
        raise KeyError(f"no event {event_id!r} in scene {self.name!r}")

    def edges(self) -> list[tuple[str, str, str]]:
        """Event-graph edges ``(character, from_event, to_event)``, characters in scene order."""
        return [(c, a, b) for c in self.characters for a, b in zip(self.chains[c], self.chains[c][1:])]


# --------------------------------------------------------------------------- problems


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a spec: ``path`` inside it (``events[3].objects[0]``; empty for
    the whole spec), ``message``, and the YAML ``line`` (1-based) when known."""

    path: str
    message: str
    line: int | None = None

    def __str__(self) -> str:
        if not self.path:
            return f"line {self.line}: {self.message}" if self.line else self.message
        return f"{self.path}: {self.message}" + (f" (line {self.line})" if self.line else "")


class SpecError(ValueError):
    """A spec that cannot be used; ``problems`` lists every problem found."""

    def __init__(self, problems: Iterable[Problem], source: str = ""):
        self.problems = list(problems)
        self.source = source
        n = len(self.problems)
        head = f"{source}: " if source else ""
        head += f"{n} problem{'s' if n != 1 else ''} in the scene spec"
        super().__init__(head + ":\n" + "\n".join(f"  {p}" for p in self.problems))


def _suggest(word: str, choices: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices``, or ``""``."""
    choices = list(choices)
    lower = {c.lower(): c for c in choices}
    close = difflib.get_close_matches(str(word).lower(), list(lower), n=1, cutoff=0.6)
    return f"; did you mean {lower[close[0]]!r}?" if close else ""


# --------------------------------------------------------------------------- vocabulary

_WILD = "*"  # a phrase value not known before the database is built (matches any filter)


@dataclass(frozen=True)
class Vocabulary:
    """What the motion database can play: clips per verb and role, and their phrases.

    ``counts[verb][role]`` is the number of clips.  ``phrases[(verb, role)]``, when present,
    lists the distinct phrase dicts of those clips with how many clips carry each; a value
    ``"*"`` means "not known yet" (matches any filter).  Without an entry for ``(verb, role)``
    phrases of that role are not checked against clips, only against the static vocabulary.
    """

    counts: Mapping[str, Mapping[str, int]]
    phrases: Mapping[tuple[str, str], tuple[tuple[Mapping[str, str], int], ...]] = field(default_factory=dict)
    source: str = ""

    @classmethod
    def from_counts(cls, counts: Mapping[str, Mapping[str, int]], source: str = "counts") -> "Vocabulary":
        """From ``verb -> role -> number of clips`` alone (phrases are then not checked against clips)."""
        return cls({str(v): {str(r): int(n) for r, n in roles.items()} for v, roles in counts.items()}, {}, source)

    @classmethod
    def from_clips(cls, clips: Iterable[Mapping[str, Any]], source: str = "clips") -> "Vocabulary":
        """From clip records with ``verb``, ``role`` and ``phrases`` (``Database.clips`` dicts)."""
        counts: dict[str, Counter] = {}
        phr: dict[tuple[str, str], Counter] = {}
        for c in clips:
            verb, role = str(c["verb"]), str(c["role"])
            counts.setdefault(verb, Counter())[role] += 1
            p = {k: str(v) for k, v in (c.get("phrases") or {}).items() if k in PHRASE_KEYS and v is not None}
            phr.setdefault((verb, role), Counter())[tuple(sorted(p.items()))] += 1
        return cls(
            {v: dict(r) for v, r in counts.items()},
            {k: tuple((dict(p), n) for p, n in sorted(cnt.items())) for k, cnt in phr.items()},
            source,
        )

    @classmethod
    def from_database(cls, db: Any) -> "Vocabulary":
        """The vocabulary of a built :class:`choreo.database.Database` (its ``clips`` records)."""
        return cls.from_clips(db.clips, source=f"database {getattr(db, 'key', '')[:12]}".strip())

    @classmethod
    def from_annotations(cls, annotations: Any, synthesize_reactions: bool = True) -> "Vocabulary":
        """An estimate before the database is built: the annotated clips, plus (like the
        database build, ``BuildOptions.synthesize_reactions``) one responsive clip per attack
        clip and strength, whose part hit and direction are not known yet."""
        records = [{"verb": c.verb, "role": c.role, "phrases": c.phrases.model_dump(exclude_none=True)}
                   for _, c in annotations.clips()]
        if synthesize_reactions:
            for r in list(records):
                if VERBS[r["verb"]].attack and r["role"] == "active":
                    records += [{"verb": r["verb"], "role": "responsive",
                                 "phrases": {"strength": s, "body_part": _WILD, "direction": _WILD}}
                                for s in STRENGTHS]
        return cls.from_clips(records, source="annotations")

    def roles(self, verb: str) -> dict[str, int]:
        """``role -> number of clips`` of ``verb`` (empty if the database has none)."""
        return {r: n for r, n in self.counts.get(verb, {}).items() if n > 0}

    @property
    def verbs(self) -> list[str]:
        """Verbs with at least one clip, in :data:`VERBS` order, then any others."""
        have = [v for v in self.counts if self.roles(v)]
        return [v for v in VERBS if v in have] + sorted(v for v in have if v not in VERBS)

    @property
    def styles(self) -> frozenset[str] | None:
        """Style words some clip carries; ``None`` when the vocabulary has no phrase data."""
        if not self.phrases:
            return None
        return frozenset(p["style"] for entries in self.phrases.values() for p, _ in entries
                         if p.get("style") not in (None, _WILD))

    def match(self, verb: str, role: str, wanted: Mapping[str, str]) -> int | None:
        """Number of clips of ``verb``/``role`` whose phrases satisfy ``wanted``;
        ``None`` if this vocabulary has no phrase data for them."""
        entries = self.phrases.get((verb, role))
        if entries is None:
            return None
        return sum(n for p, n in entries if all(p.get(k) in (v, _WILD) for k, v in wanted.items()))

    def values(self, verb: str, role: str, key: str) -> list[str]:
        """The values of phrase ``key`` that clips of ``verb``/``role`` carry (sorted)."""
        return sorted({p[key] for p, _ in self.phrases.get((verb, role), ()) if key in p and p[key] != _WILD})


def phrase_role(verb: str, key: str, has_objects: bool) -> str:
    """The role whose clips phrase ``key`` of an event with ``verb`` filters.

    Attacks with objects: ``body_part`` (the part hit), ``strength`` (how hard the blow lands)
    and ``direction`` (where it comes from) filter the responsive hit reactions; ``style`` the
    attacker.  Everything else filters the subjects' clips (``active`` or ``single``).
    """
    if verb == IDLE:
        return IDLE
    info = VERBS[verb]
    if info.attack and has_objects and key != "style":
        return "responsive"
    return "active" if info.pair else "single"


def phrase_filters(event: Event) -> dict[str, dict[str, str]]:
    """``role -> {phrase key: value}`` the clips of each role of ``event`` must carry."""
    out: dict[str, dict[str, str]] = {}
    for k, v in event.phrases.items():
        out.setdefault(phrase_role(event.verb, k, bool(event.objects)), {})[k] = v
    return out


def clip_matches(event: Event, role: str, clip_phrases: Mapping[str, Any]) -> bool:
    """Whether a clip with ``clip_phrases`` may play ``role`` in ``event`` (phrase filters only;
    the caller checks verb and role)."""
    wanted = phrase_filters(event).get(role, {})
    return all(clip_phrases.get(k) == v for k, v in wanted.items())


# --------------------------------------------------------------------------- pydantic models


def _int_to_str(v: Any) -> Any:
    return str(v) if isinstance(v, int) and not isinstance(v, bool) else v


def _as_list(v: Any) -> Any:
    return [v] if isinstance(v, (str, int)) and not isinstance(v, bool) else v


def _or_empty(empty: Any):
    """A before-validator: an optional field written with no value (``objects:``, ``phrases:
    null``) is as if it were left out."""
    return lambda v: empty if v is None else v


def _check_name(v: str) -> str:
    if not _NAME.fullmatch(v):
        raise ValueError(f"{_show(v)} is not a valid character name: an ASCII letter (A-Z, a-z), then ASCII "
                         "letters, digits, '_' or '-' (at most 40 characters)")
    return v


def _check_event_id(v: str) -> str:
    if not _EVENT_ID.fullmatch(v):
        raise ValueError(f"{_show(v)} is not a valid event id: ASCII letters, digits, '_', '.' or '-' "
                         "(at most 64 characters)")
    return v


def _choice(choices: Iterable[str], what: str):
    choices = tuple(choices)

    def check(v: str) -> str:
        if v not in choices:
            raise ValueError(f"unknown {what} {v!r}{_suggest(v, choices)} (known: {', '.join(choices)})")
        return v

    return check


def _check_style(v: str) -> str:
    if not _STYLE.fullmatch(v):
        raise ValueError(f"style {v!r} must be a lower-case word, e.g. angry or not-confident")
    return v


_Str = Annotated[str, Field(strict=True)]
Name = Annotated[_Str, AfterValidator(_check_name)]
EventId = Annotated[_Str, BeforeValidator(_int_to_str), AfterValidator(_check_event_id)]


class PhraseSpec(BaseModel):
    """Phrases of an event, as written (every key optional)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    body_part: Annotated[_Str, AfterValidator(_choice(BODY_PARTS, "body part"))] | None = None
    strength: Annotated[_Str, AfterValidator(_choice(STRENGTHS, "strength"))] | None = None
    direction: Annotated[_Str, AfterValidator(_choice(DIRECTIONS, "direction"))] | None = None
    style: Annotated[_Str, AfterValidator(_check_style)] | None = None


class EventSpec(BaseModel):
    """One event as written in the spec (types only; meaning is checked against the scene)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    id: EventId | None = None
    verb: _Str
    subjects: Annotated[list[Name], BeforeValidator(_as_list)]
    objects: Annotated[list[Name], BeforeValidator(_as_list), BeforeValidator(_or_empty([]))] = []
    phrases: Annotated[PhraseSpec, BeforeValidator(_or_empty({}))] = PhraseSpec()
    pseudo: Annotated[bool, Field(strict=True)] = False
    notes: Annotated[_Str, BeforeValidator(_or_empty(""))] = ""


_NAME_T = TypeAdapter(Name)
_ORDER_T = TypeAdapter(list[EventId])
_TEXT_T = TypeAdapter(_Str)


_TYPE_TAG = re.compile(r"function-[a-z]+\[.*\]|str|int|bool|list\[.*\]|constrained-str|json-or-python\[.*\]")


def _loc_path(prefix: tuple, loc: tuple) -> tuple:
    """The spec path of a pydantic error location (without pydantic's validator/type tags)."""
    return prefix + tuple(p for p in loc if not (isinstance(p, str) and _TYPE_TAG.fullmatch(p)))


def _pydantic_problems(prefix: tuple, err: ValidationError) -> list[tuple[tuple, str]]:
    out = []
    for e in err.errors(include_url=False):
        loc = _loc_path(prefix, tuple(e["loc"]))
        kind, got = e["type"], e.get("input")
        if kind == "value_error":
            msg = e["msg"].removeprefix("Value error, ")
        elif kind == "missing":
            msg = "required field is missing"
        elif kind == "extra_forbidden":
            fields = _fields_at(loc)
            msg = f"unknown field {loc[-1]!r}{_suggest(loc[-1], fields)} (fields: {', '.join(fields)})"
        elif kind == "string_type":
            msg = f"must be text, got {_yaml_type(got)}" + ("" if got is None else f" {_show(got)}")
            if isinstance(got, bool):
                msg += " (YAML reads yes/no/on/off/true/false as booleans: put the name in quotes)"
        elif kind == "list_type":
            msg = f"must be a list, got {_yaml_type(got)}"
        elif kind in ("model_type", "model_attributes_type", "dict_type"):
            msg = f"must be a mapping of keys to values, got {_yaml_type(got)}"
        elif kind == "bool_type":
            msg = f"must be true or false, got {_show(got)}"
        else:
            msg = e["msg"] + ("" if isinstance(got, (dict, list)) else f" (got {_show(got)})")
        out.append((loc, msg))
    return out


def _fields_at(loc: tuple) -> tuple[str, ...]:
    if "phrases" in loc:
        return tuple(PhraseSpec.model_fields)
    if loc and loc[0] == "events":
        return tuple(EventSpec.model_fields)
    return _TOP_KEYS


def _yaml_type(v: Any) -> str:
    return {bool: "a boolean", int: "a number", float: "a number", str: "text", list: "a list",
            dict: "a mapping", type(None): "nothing", datetime.date: "a date",
            datetime.datetime: "a date and time"}.get(type(v), type(v).__name__)


_SHOW = reprlib.Repr()
_SHOW.maxlevel, _SHOW.maxlist, _SHOW.maxdict, _SHOW.maxstring, _SHOW.maxother = 2, 4, 4, 60, 60


def _show(v: Any) -> str:
    """A value as a message quotes it: short, however large or deeply nested it is (a few
    hundred bytes of YAML aliases can expand to gigabytes)."""
    if isinstance(v, (datetime.date, datetime.datetime)):
        return v.isoformat()
    return _SHOW.repr(v)


#: Longest message a problem carries (characters); longer ones are cut with a note.
_MAX_MESSAGE = 2000


# --------------------------------------------------------------------------- YAML with line numbers


_Loader = UniqueKeyLoader  # safe, refuses duplicate keys (shared with the annotation files)


def _line_map(root: yaml.Node) -> dict[tuple, int]:
    """Path tuple (keys, list indices) -> 1-based line of every node of a composed YAML tree.

    A node reached again through an alias is not walked twice (no blow-up on nested aliases).
    """
    out: dict[tuple, int] = {}
    seen: set[int] = set()
    stack: list[tuple[yaml.Node, tuple]] = [(root, ())]
    while stack:
        node, path = stack.pop()
        out.setdefault(path, node.start_mark.line + 1)
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if isinstance(k, yaml.ScalarNode):
                    out[path + (k.value,)] = k.start_mark.line + 1
                    stack.append((v, path + (k.value,)))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((v, path + (i,)) for i, v in enumerate(node.value))
    return out


def _parse_yaml(text: str) -> tuple[Any, dict[tuple, int], list[Problem]]:
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None, {}, [Problem("", "the spec is empty: it needs 'characters' and 'events'")]
        data = loader.construct_document(node)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        what = getattr(e, "problem", None) or str(e)
        context = getattr(e, "context", None)
        if context:
            what = f"{what} ({context})"
        line = mark.line + 1 if mark else None
        at = f" (column {mark.column + 1})" if mark else ""
        return None, {}, [Problem("", f"not valid YAML: {what}{at}", line)]
    finally:
        loader.dispose()
    return data, _line_map(node), []


def _path_str(loc: tuple) -> str:
    out = ""
    for p in loc:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out


# --------------------------------------------------------------------------- checking


class _Report:
    """Collects problems as (path tuple, message); lines are looked up at the end."""

    def __init__(self, lines: Mapping[tuple, int] | None = None):
        self.items: list[tuple[tuple, str]] = []
        self.lines = lines or {}

    def add(self, loc: tuple, message: str) -> None:
        if len(message) > _MAX_MESSAGE:
            message = f"{message[:_MAX_MESSAGE]} ... ({len(message) - _MAX_MESSAGE:,} more characters)"
        self.items.append((tuple(loc), message))

    def line(self, loc: tuple) -> int | None:
        for n in range(len(loc), -1, -1):
            if loc[:n] in self.lines:
                return self.lines[loc[:n]]
        return None

    def problems(self) -> list[Problem]:
        out = [Problem(_path_str(loc), msg, self.line(loc)) for loc, msg in self.items]
        order = sorted(range(len(out)), key=lambda i: (out[i].line is None, out[i].line or 0, i))
        return [out[i] for i in order]


def _read_source(source: Any) -> tuple[Any, str, str | None, list[Problem]]:
    """``(text or mapping, default name, file name, problems)`` of what check_spec was given."""
    if isinstance(source, Mapping):
        return source, "scene", None, []
    is_path = isinstance(source, os.PathLike) or (
        isinstance(source, str) and "\n" not in source
        and (source.endswith((".yaml", ".yml")) or (len(source) < 4096 and Path(source).is_file())))
    if not is_path:
        if not isinstance(source, str):
            return None, "scene", None, [Problem("", f"a spec is YAML text, a file path or a mapping, not {type(source).__name__}")]
        return source, "scene", None, []
    path = Path(source)
    try:
        if path.stat().st_size > MAX_TEXT_BYTES:
            return None, path.stem, str(path), [Problem("", f"{path} is larger than {MAX_TEXT_BYTES // 1_000_000} MB; "
                                                             "that is not a scene spec")]
        return path.read_text(encoding="utf-8"), path.stem, str(path), []
    except (OSError, UnicodeDecodeError) as e:
        return None, path.stem, str(path), [Problem("", f"cannot read the spec file {path}: {e}")]


def check_spec(source: Any, vocabulary: Vocabulary | Mapping[str, Mapping[str, int]]) -> tuple[Scene | None, list[Problem]]:
    """Validate a scene spec; ``(Scene, [])`` when it is good, else ``(None, every problem)``.

    ``source``: YAML text, a path (``os.PathLike``, or a one-line string ending in ``.yaml`` /
    ``.yml`` or naming an existing file), or an already-parsed mapping.  ``vocabulary``: a
    :class:`Vocabulary`, or ``verb -> role -> number of clips`` in the database.
    """
    vocab = vocabulary if isinstance(vocabulary, Vocabulary) else Vocabulary.from_counts(vocabulary)
    raw, default_name, _, problems = _read_source(source)
    if problems:
        return None, problems
    lines: dict[tuple, int] = {}
    try:
        if isinstance(raw, str):
            if len(raw.encode("utf-8", "replace")) > MAX_TEXT_BYTES:
                return None, [Problem("", f"the spec is larger than {MAX_TEXT_BYTES // 1_000_000} MB; that is not a "
                                          "scene spec")]
            raw, lines, problems = _parse_yaml(raw)
            if problems:
                return None, problems
        report = _Report(lines)
        scene = _check(raw, default_name, vocab, report)
    except RecursionError:  # hundreds of nested lists or mappings: the parser and checks recurse
        return None, [Problem("", "the spec is nested far too deeply (hundreds of levels); a scene spec is a "
                                  "mapping of lists of events, a few levels deep")]
    problems = report.problems()
    return (None, problems) if problems else (scene, [])


def load_scene(source: Any, vocabulary: Vocabulary | Mapping[str, Mapping[str, int]]) -> Scene:
    """:func:`check_spec` that raises :class:`SpecError` with every problem instead."""
    scene, problems = check_spec(source, vocabulary)
    if scene is None:
        name = str(source) if isinstance(source, (os.PathLike, str)) and "\n" not in str(source) else ""
        raise SpecError(problems, name)
    return scene


def _check(raw: Any, default_name: str, vocab: Vocabulary, report: _Report) -> Scene | None:
    if not isinstance(raw, Mapping):
        report.add((), f"the spec must be a mapping with 'characters' and 'events', got {_yaml_type(raw)}")
        return None
    for k in raw:
        if k not in _TOP_KEYS:
            report.add((k,), f"unknown field {k!r}{_suggest(str(k), _TOP_KEYS)} (fields: {', '.join(_TOP_KEYS)})")
    if "version" in raw and (raw["version"] != FORMAT_VERSION or isinstance(raw["version"], bool)):
        v = raw["version"]
        hint = f" (it is text; write the number {FORMAT_VERSION})" if str(v).strip() == str(FORMAT_VERSION) else ""
        report.add(("version",), f"unknown format version {_show(v)}{hint}; the only version is {FORMAT_VERSION}")
    name = default_name
    for key in ("name", "description"):
        if key in raw:
            try:
                value = _TEXT_T.validate_python(raw[key])
                if key == "name":
                    name = value
            except ValidationError as e:
                for loc, msg in _pydantic_problems((key,), e):
                    report.add(loc, msg)

    characters = _check_characters(raw, report)
    events, broken = _check_event_types(raw, report)
    known = [c for c in characters if c is not None]
    ids = _check_events(events, broken, known, vocab, report)
    chains = _check_order(raw, known, events, ids, set(broken), report)
    if chains is not None and len(set(ids)) == len(ids):
        _check_time(chains, ids, report)
        _check_knockdowns(chains, events, ids, report)
    for i, c in enumerate(characters):
        if c is not None and chains is not None and not chains.get(c):
            report.add(("characters", i), f"{c} takes part in no event; give it one (an 'idle' event will do) "
                                           "or remove it")
    if report.items:
        return None
    evs = tuple(Event(ids[i], e.verb, tuple(e.subjects), tuple(e.objects), e.phrases.model_dump(exclude_none=True),
                      e.pseudo) for i, e in enumerate(events))
    return Scene(name, tuple(known), evs, {c: tuple(chains[c]) for c in known})


def _check_characters(raw: Mapping, report: _Report) -> list[str | None]:
    if "characters" not in raw:
        report.add(("characters",), "required field is missing: list the characters, e.g. characters: [John, David]")
        return []
    value = raw["characters"]
    if not isinstance(value, list):
        report.add(("characters",), f"must be a list of names, got {_yaml_type(value)}")
        return []
    if not value:
        report.add(("characters",), "the scene has no characters")
    if len(value) > MAX_CHARACTERS:
        report.add(("characters",), f"{len(value)} characters is more than {MAX_CHARACTERS}; split the scene")
    out: list[str | None] = []
    seen: dict[str, int] = {}
    for i, v in enumerate(value):
        try:
            name = _NAME_T.validate_python(v)
        except ValidationError as e:
            for loc, msg in _pydantic_problems(("characters", i), e):
                report.add(loc, msg)
            out.append(None)
            continue
        key = name.lower()
        if key in seen:
            first = value[seen[key]]
            same = "is already" if first == name else f"differs only in case from {first!r},"
            report.add(("characters", i), f"{name!r} {same} characters[{seen[key]}]")
            out.append(None)
            continue
        seen[key] = i
        out.append(name)
    return out


_BROKEN = "\0"  # verb of an event whose verb field could not be read


def _check_event_types(raw: Mapping, report: _Report) -> tuple[list[EventSpec], dict[int, set[str]]]:
    """Every event's types; a broken event is kept with its unreadable fields dropped (so the
    rest of it is still checked); the second value maps its index to the dropped fields."""
    if "events" not in raw:
        report.add(("events",), "required field is missing: list the events, e.g. "
                                "events: [{verb: punch, subjects: [Mike], objects: [Tom]}]")
        return [], {}
    value = raw["events"]
    if not isinstance(value, list):
        report.add(("events",), f"must be a list of events, got {_yaml_type(value)}")
        return [], {}
    if not value:
        report.add(("events",), "the scene has no events")
    if len(value) > MAX_EVENTS:
        report.add(("events",), f"{len(value)} events is more than {MAX_EVENTS}; split the scene")
    out: list[EventSpec] = []
    broken: dict[int, set[str]] = {}
    for i, v in enumerate(value):
        try:
            out.append(EventSpec.model_validate(v))
            continue
        except ValidationError as e:
            for loc, msg in _pydantic_problems(("events", i), e):
                report.add(loc, msg)
            bad = {str(err["loc"][0]) for err in e.errors() if err["loc"]}
        broken[i] = bad
        part = {k: x for k, x in v.items() if k not in bad} if isinstance(v, Mapping) else {}
        part = {"verb": _BROKEN, "subjects": [], **{k: x for k, x in part.items() if k in EventSpec.model_fields}}
        try:
            out.append(EventSpec.model_validate(part))
        except ValidationError:
            out.append(EventSpec(verb=_BROKEN, subjects=[]))
    return out, broken


def _check_events(events: list[EventSpec], broken: Mapping[int, set[str]], characters: list[str], vocab: Vocabulary,
                  report: _Report) -> list[str]:
    """Per-event checks; returns every event's id."""
    known_chars = set(characters)
    char_list = ", ".join(characters)
    ids: list[str] = []
    first_of: dict[str, int] = {}
    styles = vocab.styles
    for i, e in enumerate(events):
        eid = f"e{i + 1}" if e.id is None else e.id
        ids.append(eid)
        at = ("events", i)
        if eid in first_of:
            how = "" if e.id is not None else " (events without an id are named e<position>)"
            report.add(at + ("id",), f"{eid!r} is already used by events[{first_of[eid]}]{how}")
        else:
            first_of[eid] = i

        # participants
        if not e.subjects and "subjects" not in broken.get(i, ()):
            report.add(at + ("subjects",), "an event needs at least one subject")
        n = len(e.subjects) + len(e.objects)
        if n > MAX_PARTICIPANTS:
            report.add(at, f"{n} participants is more than {MAX_PARTICIPANTS}; split the event")
        seen: dict[str, str] = {}
        for field_name in ("subjects", "objects"):
            for j, c in enumerate(getattr(e, field_name)):
                loc = at + (field_name, j)
                if characters and c not in known_chars:
                    report.add(loc, f"unknown character {c!r}{_suggest(c, characters)} (characters: {char_list})")
                if c in seen:
                    if seen[c] != field_name:
                        report.add(loc, f"{c} cannot act on itself: it is both a subject and an object")
                    else:
                        report.add(loc, f"{c} is listed twice in {field_name}")
                seen.setdefault(c, field_name)

        # verb, roles, clips
        if e.verb != _BROKEN and _check_verb(e, at, vocab, report):
            _check_phrases(e, at, vocab, styles, report)
    return ids


def _check_verb(e: EventSpec, at: tuple, vocab: Vocabulary, report: _Report) -> bool:
    """Verb, roles and clips of one event; False when the verb itself is unusable."""
    verb = e.verb
    if e.pseudo and verb != IDLE:
        report.add(at + ("pseudo",), f"a pseudo event is an inserted idle node; its verb must be {IDLE!r}, not {verb!r}")
    if verb == IDLE:
        if e.objects:
            report.add(at + ("objects",), "an idle event has no objects; list everyone who idles as subjects")
        if e.phrases.model_dump(exclude_none=True):
            report.add(at + ("phrases",), "an idle event takes no phrases")
        return False
    if verb not in VERBS:
        have = vocab.verbs
        report.add(at + ("verb",), f"unknown verb {verb!r}{_suggest(verb, list(VERBS) + [IDLE])} "
                                   f"(verbs with clips in the database: {', '.join(dict.fromkeys(have + [IDLE]))})")
        return False
    info = VERBS[verb]
    have = vocab.roles(verb)
    if not have:
        report.add(at + ("verb",), f"the database has no clips of {verb!r} "
                                   f"(verbs with clips: {', '.join(dict.fromkeys(vocab.verbs + [IDLE]))})")
        return False
    if not info.pair and e.objects:
        report.add(at + ("objects",), f"{verb!r} is a one-person verb (clips in the 'single' role); it takes no "
                                      f"objects: list everyone who does it as subjects")
    elif info.symmetric and e.objects:
        report.add(at + ("objects",), f"in {verb!r} both characters do the same (both 'active'); "
                                      f"list them all as subjects")
    elif info.symmetric and len(e.subjects) != 2:
        fix = "list both who do it as subjects" if len(e.subjects) < 2 else "write one event per pair"
        report.add(at + ("subjects",), f"{verb!r} is done by two characters together (its clips are captured "
                                       f"pairs); it has {_count(len(e.subjects), 'subject')}: {fix}")
    elif info.pair and e.subjects and e.objects and (len(e.subjects), len(e.objects)) != (1, 1):
        pairs = ", then ".join(f"{{subjects: [{a}], objects: [{b}]}}" for a in e.subjects for b in e.objects)
        report.add(at, f"{verb!r} with objects is done in pairs (its clips are captured pairs: one "
                       f"{'attacker' if info.attack else 'active character'}, one "
                       f"{'character hit' if info.attack else 'responsive one'}); this event has "
                       f"{_count(len(e.subjects), 'subject')} and {_count(len(e.objects), 'object')}: write one "
                       f"event per pair, in the order they happen: {pairs}")
    subject_role = "active" if info.pair else "single"
    for role, who in ((subject_role, e.subjects), ("responsive", e.objects)):
        if not who or (role == "responsive" and (not info.pair or info.symmetric)):
            continue
        if have.get(role, 0) == 0:
            held = ", ".join(f"{n} {r}" for r, n in sorted(have.items()))
            report.add(at + ("objects" if role == "responsive" else "subjects",),
                       f"no clips of {verb!r} in the {role!r} role in the database (it has {held})")
    return True


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _check_phrases(e: EventSpec, at: tuple, vocab: Vocabulary, styles: frozenset[str] | None,
                   report: _Report) -> None:
    phrases = e.phrases.model_dump(exclude_none=True)
    if not phrases:
        return
    ok = True
    if "style" in phrases and styles is not None and phrases["style"] not in styles:
        report.add(at + ("phrases", "style"), f"no clip in the database has style {phrases['style']!r}"
                                              f"{_suggest(phrases['style'], styles)} (styles: {', '.join(sorted(styles)) or 'none'})")
        ok = False
    if not ok:
        return
    by_role: dict[str, dict[str, str]] = {}
    for k, v in phrases.items():
        by_role.setdefault(phrase_role(e.verb, k, bool(e.objects)), {})[k] = v
    for role, wanted in by_role.items():
        n = vocab.match(e.verb, role, wanted)
        if n is None or n > 0:
            continue
        keys = list(wanted)
        loc = at + ("phrases",) + ((keys[0],) if len(keys) == 1 else ())
        asked = " and ".join(f"{k} {v!r}" for k, v in wanted.items())
        offer = "; ".join(f"{k}: {', '.join(vocab.values(e.verb, role, k)) or 'none'}" for k in keys)
        report.add(loc, f"no {role!r} clip of {e.verb!r} in the database has {asked} (they have {offer})")


def _check_order(raw: Mapping, characters: list[str], events: list[EventSpec], ids: list[str],
                 broken: set[int], report: _Report) -> dict[str, list[str]] | None:
    """Each character's chain of event ids; None when some event was broken."""
    takes_part: dict[str, list[int]] = {c: [] for c in characters}
    for i, e in enumerate(events):
        for c in dict.fromkeys(e.subjects + e.objects):
            if c in takes_part:
                takes_part[c].append(i)
    chains = {c: [ids[i] for i in idx] for c, idx in takes_part.items()}
    order = raw.get("order", {})
    if order is None:
        order = {}
    if not isinstance(order, Mapping):
        report.add(("order",), f"must be a mapping of character -> list of event ids, got {_yaml_type(order)}")
        return None
    index_of = {eid: i for i, eid in enumerate(ids)}
    for c, listed in order.items():
        loc = ("order", c)
        if c not in takes_part:
            report.add(loc, f"unknown character {c!r}{_suggest(str(c), characters)} "
                            f"(characters: {', '.join(characters)})")
            continue
        try:
            listed = _ORDER_T.validate_python(listed)
        except ValidationError as err:
            for l2, msg in _pydantic_problems(loc, err):
                report.add(l2, msg)
            continue
        mine = set(chains[c])
        seen: set[str] = set()
        good = True
        for j, eid in enumerate(listed):
            if eid not in index_of:
                report.add(loc + (j,), f"no event {eid!r}{_suggest(eid, ids)}")
                good = False
            elif eid not in mine:
                if index_of[eid] in broken:  # its participants are not known for sure
                    good = False
                    continue
                e = events[index_of[eid]]
                who = ", ".join(e.subjects + e.objects)
                report.add(loc + (j,), f"{c} does not take part in {eid!r} (its participants: {who})")
                good = False
            elif eid in seen:
                report.add(loc + (j,), f"{eid!r} is listed twice")
                good = False
            seen.add(eid)
        missing = [eid for eid in chains[c] if eid not in seen]
        if missing:
            report.add(loc, f"misses {', '.join(repr(m) for m in missing)}: {c} takes part in "
                            f"{'it' if len(missing) == 1 else 'them'}; list every event of {c}")
            good = False
        if good:
            chains[c] = list(listed)
    return None if broken else chains


def _check_time(chains: Mapping[str, list[str]], ids: list[str], report: _Report) -> None:
    """The characters' orders must agree: the event graph read forwards in time has no cycle."""
    g = nx.DiGraph()
    g.add_nodes_from(ids)
    by: dict[tuple[str, str], list[str]] = {}
    for c, chain in chains.items():
        for a, b in zip(chain, chain[1:]):
            g.add_edge(a, b)
            by.setdefault((a, b), []).append(c)
    try:
        cycle = nx.find_cycle(g)
    except nx.NetworkXNoCycle:
        return
    steps = ", ".join(f"{a} -> {b} ({'/'.join(by[(a, b)])})" for a, b in cycle)
    report.add(("order",), f"the characters' orders contradict each other: {steps}; an event cannot come "
                           "before itself")


def _check_knockdowns(chains: Mapping[str, list[str]], events: list[EventSpec | None], ids: list[str],
                      report: _Report) -> None:
    """A 'high' hit reaction ends lying on the floor; nothing in the database gets up again."""
    index_of = {eid: i for i, eid in enumerate(ids)}
    for c, chain in chains.items():
        for k, eid in enumerate(chain[:-1]):
            i = index_of[eid]
            e = events[i]
            if not (e.verb in VERBS and VERBS[e.verb].attack and c in e.objects and e.phrases.strength == "high"):
                continue
            nxt = index_of[chain[k + 1]]
            ne = events[nxt]
            part = "subjects" if c in ne.subjects else "objects"
            j = getattr(ne, part).index(c)
            report.add(("events", nxt, part, j),
                       f"{c} is knocked down in {eid!r} (events[{i}]: a 'high' {e.verb}, whose hit reaction ends "
                       f"lying on the floor; the database has no motion of getting up), so {c} cannot take part "
                       f"in later events: end {c}'s part there or lower that strength")
            break


# --------------------------------------------------------------------------- writing


def scene_to_mapping(scene: Scene) -> dict[str, Any]:
    """The spec mapping of ``scene`` (what :func:`check_spec` reads back to an equal scene);
    ``order`` lists only characters whose chain differs from the listing order."""
    events = []
    for e in scene.events:
        d: dict[str, Any] = {"id": e.id, "verb": e.verb, "subjects": list(e.subjects)}
        if e.objects:
            d["objects"] = list(e.objects)
        if e.phrases:
            d["phrases"] = {k: e.phrases[k] for k in PHRASE_KEYS if k in e.phrases}
        if e.pseudo:
            d["pseudo"] = True
        events.append(d)
    listed = {c: tuple(e.id for e in scene.events if c in e.participants) for c in scene.characters}
    order = {c: list(scene.chains[c]) for c in scene.characters if tuple(scene.chains[c]) != listed[c]}
    out: dict[str, Any] = {"version": FORMAT_VERSION, "name": scene.name, "characters": list(scene.characters),
                           "events": events}
    if order:
        out["order"] = order
    return out


def _flow(v: Any) -> str:
    """One YAML flow value, quoted where YAML would misread it."""
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_flow(k)}: {_flow(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_flow(x) for x in v) + "]"
    if isinstance(v, str) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", v):
        plain = yaml.safe_load(v)
        if plain == v:
            return v
    return yaml.safe_dump(v, default_flow_style=True, width=10_000).strip().removesuffix("...").strip()


def scene_to_yaml(scene: Scene | Mapping[str, Any], description: str | None = None) -> str:
    """``scene`` as spec YAML, one event a line (round-trips through :func:`check_spec`).

    ``scene`` may also be a spec mapping (e.g. what :func:`choreo.script.script_to_spec`
    understood of a script that has problems); it is written as given.
    """
    m = scene_to_mapping(scene) if isinstance(scene, Scene) else dict(scene)
    lines = [f"version: {m.get('version', FORMAT_VERSION)}", f"name: {_flow(m.get('name', 'scene'))}"]
    description = description if description is not None else m.get("description")
    if description:
        lines.append(f"description: {_flow(description)}")
    lines.append(f"characters: {_flow(m['characters'])}")
    lines.append("events:" if m["events"] else "events: []")
    lines += [f"  - {_flow(e)}" for e in m["events"]]
    if "order" in m:
        lines.append("order:")
        lines += [f"  {_flow(c)}: {_flow(ids)}" for c, ids in m["order"].items()]
    return "\n".join(lines) + "\n"
