"""Labels on the motion database: clips with a verb, a role, a partner, phrases and contacts.

Format (version 1)
==================

Annotation files are YAML, ``src/choreo/data/annotations/*.yaml``; every file in that folder
is loaded and merged by :func:`load_annotations`.  One file looks like this::

    version: 1                        # required; the only version there is
    description: CMU two-person pairs # optional free text
    files:
      cmu/mb/018/18_01.bvh:           # BVH path relative to the data folder, '/' separators
        exclude: [[0, 3]]             # optional: canonical frame ranges [start, stop) to drop
        notes: free text              # optional: about the file (why frames are excluded, ...)
        clips:
          - id: shake_hands_18_01     # unique across ALL annotation files: [a-z0-9_]+
            verb: shake_hands         # a key of VERBS
            role: active              # active | responsive | single (allowed: VERBS[verb].roles)
            start: 40                 # canonical frame, inclusive
            stop: 75                  # canonical frame, exclusive; stop > start
            partner: shake_hands_19_01  # optional: the captured partner's clip id
            phrases:                  # optional, every key optional
              body_part: right_hand   # a key of BODY_PARTS
              strength: medium        # low | medium | high
              direction: front        # left | right | front | back | up | down
              style: angry            # lower-case adverb: [a-z]+(-[a-z]+)*  (e.g. not-confident)
            contacts:                 # optional physical contacts
              - frame: 58             # canonical frame in [start, stop)
                part: right_hand      # BODY_PARTS key, this clip's character
                partner_part: right_hand  # BODY_PARTS key of the partner, or null (object, ground)
            verified: true            # frames and contacts checked by eye on rendered frames
            notes: free text

Frames are *canonical frames* of that file: canonical frame ``k`` is source time ``k / 30`` s
after the first kept source frame (the converter's T-pose frame dropped), i.e. frame ``k`` of
the motion retargeted to the canonical skeleton at 30 fps.  Every frame not covered by a clip
(and not excluded) is idle filler; locomotion (walk, turn, run, stand) is idle, not a verb.

Rules checked when a file is parsed (:func:`parse_annotation_file`): the structure and types
above, no unknown keys; ``stop > start >= 0``; contact frames inside their clip; the role is
one the verb allows; a ``single`` clip has no partner and no ``partner_part``; exclude ranges
are valid and no clip overlaps one; clip ids are unique in the file.  Rules checked across
files (:func:`load_annotations`): ids unique everywhere, a BVH file annotated in one file
only, partners exist, are in another BVH file, name each other back, have the same verb,
overlap in time, and take roles active + responsive (active + active for symmetric verbs).
:func:`check_against_frames` checks the labels against the real frame counts.

Every problem is an :class:`AnnotationError` naming the annotation file and the path inside
it, e.g. ``cmu_pairs.yaml: files['cmu/mb/018/18_01.bvh'].clips[0].stop: must be greater than
start (40)``; all problems of a file are reported together.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .config import PACKAGE_DATA

__all__ = [
    "VERBS",
    "UniqueKeyLoader",
    "VerbInfo",
    "ROLES",
    "BODY_PARTS",
    "STRENGTHS",
    "DIRECTIONS",
    "AnnotationError",
    "Problem",
    "Contact",
    "Phrases",
    "Clip",
    "FileAnnotation",
    "AnnotationFile",
    "Annotations",
    "default_folder",
    "parse_annotation_file",
    "load_annotations",
    "check_against_frames",
    "part_positions",
]

FORMAT_VERSION = 1
ROLES = ("active", "responsive", "single")
STRENGTHS = ("low", "medium", "high")
DIRECTIONS = ("left", "right", "front", "back", "up", "down")


@dataclass(frozen=True)
class VerbInfo:
    """What a verb allows.

    ``roles``: the roles a clip of this verb may take; ``pair``: a two-person verb (its clips
    are active or responsive, a partner clip is allowed); ``symmetric``: both performers do
    the same thing, so a captured pair is active + active; ``attack``: active hits, responsive
    is the hit reaction (paper §6 builds such pairs by Partner Changing).
    """

    roles: tuple[str, ...]
    pair: bool = False
    symmetric: bool = False
    attack: bool = False
    description: str = ""


_PAIR = ("active", "responsive")
_SINGLE = ("single",)

#: The verb vocabulary.  One source of truth: the loader, the database and the CLI read it.
VERBS: Mapping[str, VerbInfo] = {
    "punch": VerbInfo(_PAIR, pair=True, attack=True, description="a fist strike; responsive = hit reaction"),
    "kick": VerbInfo(_PAIR, pair=True, attack=True, description="a leg strike; responsive = hit reaction"),
    "slash": VerbInfo(_PAIR, pair=True, attack=True, description="a sword/arm slash; responsive = hit reaction"),
    "shake_hands": VerbInfo(("active",), pair=True, symmetric=True, description="right hands clasp and shake"),
    "hold_hands": VerbInfo(("active",), pair=True, symmetric=True, description="walk holding hands"),
    "link_arms": VerbInfo(("active",), pair=True, symmetric=True, description="walk with arms linked"),
    "throw": VerbInfo(_PAIR, pair=True, description="active throws an object, responsive catches it"),
    "comfort": VerbInfo(_PAIR, pair=True, description="active puts a hand on the responsive's shoulder"),
    "bow": VerbInfo(_SINGLE, description="bow"),
    "wave": VerbInfo(_SINGLE, description="wave one or both hands"),
    "bye": VerbInfo(_SINGLE, description="wave goodbye"),
    "call": VerbInfo(_SINGLE, description="call someone over"),
    "guide": VerbInfo(_SINGLE, description="show the way with an arm"),
    "respond": VerbInfo(_SINGLE, description="answer a call"),
    "raise_hands": VerbInfo(_SINGLE, description="raise both hands"),
    "jump": VerbInfo(_SINGLE, description="jump"),
}

#: Body parts -> the canonical joints whose mean is the part's point for contact distances.
#: Limb segments use the midpoint of their two end joints; hands and feet their far points.
BODY_PARTS: Mapping[str, tuple[str, ...]] = {
    "head": ("Head", "Head_End"),
    "neck": ("Neck",),
    "chest": ("Chest",),
    "stomach": ("Spine",),
    "pelvis": ("Hips",),
    **{
        f"{side}_{part}": tuple(j.format(S=side.capitalize()) for j in joints)
        for side in ("left", "right")
        for part, joints in {
            "shoulder": ("{S}Arm",),
            "upper_arm": ("{S}Arm", "{S}ForeArm"),
            "lower_arm": ("{S}ForeArm", "{S}Hand"),
            "hand": ("{S}Hand_End",),
            "upper_leg": ("{S}UpLeg", "{S}Leg"),
            "lower_leg": ("{S}Leg", "{S}Foot"),
            "foot": ("{S}Toe",),
        }.items()
    },
}


def part_positions(positions: np.ndarray, names: tuple[str, ...] | list[str], part: str) -> np.ndarray:
    """World position ``(..., 3)`` of body part ``part`` from joint positions ``(..., J, 3)``.

    ``names`` are the joint names of the skeleton (canonical names, see :data:`BODY_PARTS`).
    """
    if part not in BODY_PARTS:
        raise KeyError(f"unknown body part {part!r} (known: {', '.join(BODY_PARTS)})")
    index = {n: i for i, n in enumerate(names)}
    try:
        joints = [index[j] for j in BODY_PARTS[part]]
    except KeyError as e:
        raise KeyError(f"body part {part!r} needs joint {e.args[0]!r}, which the skeleton lacks") from None
    return np.asarray(positions)[..., joints, :].mean(axis=-2)


# --------------------------------------------------------------------------- errors


@dataclass(frozen=True)
class Problem:
    """One thing wrong: the annotation ``file``, the ``where`` path inside it, the ``message``."""

    file: str
    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}: {self.where}: {self.message}" if self.where else f"{self.file}: {self.message}"


class AnnotationError(ValueError):
    """Annotation files that cannot be used; ``problems`` lists every problem found."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        n = len(self.problems)
        head = f"{n} problem{'s' if n != 1 else ''} in annotations:\n" if n > 1 else ""
        super().__init__(head + "\n".join(f"  {p}" if n > 1 else str(p) for p in self.problems))


def _problems(*items: tuple[str, str]):
    """Raise the semantic problems of one model, as ``(sub-path, message)`` pairs."""
    raise PydanticCustomError("choreo", "{summary}", {"summary": "; ".join(m for _, m in items), "items": items})


# --------------------------------------------------------------------------- models

_ID = re.compile(r"[a-z0-9_]+")
_STYLE = re.compile(r"[a-z]+(-[a-z]+)*")


def _check_rel_path(p: str) -> str:
    if "\\" in p or p.startswith("/") or re.match(r"^[A-Za-z]:", p):
        raise ValueError("must be a path relative to the data folder with '/' separators")
    if any(part in ("", ".", "..") for part in p.split("/")):
        raise ValueError("must not contain empty, '.' or '..' components")
    if not p.lower().endswith(".bvh"):
        raise ValueError("must name a .bvh file")
    return p


def _check_choice(choices, what: str):
    def check(v: str) -> str:
        if v not in choices:
            raise ValueError(f"unknown {what} {v!r}; known: {', '.join(choices)}")
        return v

    return check


def _check_regex(rx: re.Pattern, what: str):
    def check(v: str) -> str:
        if not rx.fullmatch(v):
            raise ValueError(f"{what} {v!r} must match {rx.pattern}")
        return v

    return check


RelPath = Annotated[str, AfterValidator(_check_rel_path)]
Verb = Annotated[str, AfterValidator(_check_choice(VERBS, "verb"))]
BodyPart = Annotated[str, AfterValidator(_check_choice(BODY_PARTS, "body part"))]
ClipId = Annotated[str, AfterValidator(_check_regex(_ID, "clip id"))]
Frame = Annotated[int, Field(ge=0, strict=True)]

_STRICT = ConfigDict(extra="forbid", frozen=True)


class Contact(BaseModel):
    """A physical contact at canonical ``frame``: ``part`` of this character touches
    ``partner_part`` of the partner's (``None``: an object or the ground)."""

    model_config = _STRICT
    frame: Frame
    part: BodyPart
    partner_part: BodyPart | None = None


class Phrases(BaseModel):
    """Adverbial phrases of a clip (paper Table 2): what acts or is hit, how hard, where, how."""

    model_config = _STRICT
    body_part: BodyPart | None = None
    strength: Literal["low", "medium", "high"] | None = None
    direction: Literal["left", "right", "front", "back", "up", "down"] | None = None
    style: Annotated[str, AfterValidator(_check_regex(_STYLE, "style"))] | None = None


class Clip(BaseModel):
    """One labelled clip: canonical frames ``[start, stop)`` of one BVH file."""

    model_config = _STRICT
    id: ClipId
    verb: Verb
    role: Literal["active", "responsive", "single"]
    start: Frame
    stop: Frame
    partner: ClipId | None = None
    phrases: Phrases = Phrases()
    contacts: tuple[Contact, ...] = ()
    verified: Annotated[bool, Field(strict=True)] = False
    notes: Annotated[str, Field(strict=True)] = ""

    @model_validator(mode="after")
    def _semantics(self) -> "Clip":
        bad: list[tuple[str, str]] = []
        if self.stop <= self.start:
            bad.append(("stop", f"must be greater than start ({self.start})"))
        info = VERBS[self.verb]
        if self.role not in info.roles:
            bad.append(("role", f"verb {self.verb!r} allows roles {', '.join(info.roles)}, not {self.role!r}"))
        if self.role == "single" and self.partner is not None:
            bad.append(("partner", "a 'single' clip has no partner"))
        if self.partner is not None and self.partner == self.id:
            bad.append(("partner", "a clip cannot be its own partner"))
        for i, c in enumerate(self.contacts):
            if not self.start <= c.frame < self.stop:
                bad.append((f"contacts[{i}].frame", f"{c.frame} is outside the clip [{self.start}, {self.stop})"))
            if self.role == "single" and c.partner_part is not None:
                bad.append((f"contacts[{i}].partner_part", "a 'single' clip has no partner to touch; use null"))
        if bad:
            _problems(*bad)
        return self

    @property
    def n_frames(self) -> int:
        return self.stop - self.start


class FileAnnotation(BaseModel):
    """The labels of one BVH file: excluded frame ranges and clips."""

    model_config = _STRICT
    exclude: tuple[tuple[Frame, Frame], ...] = ()
    clips: tuple[Clip, ...] = ()
    notes: Annotated[str, Field(strict=True)] = ""

    @field_validator("exclude")
    @classmethod
    def _ranges(cls, v: tuple[tuple[int, int], ...]) -> tuple[tuple[int, int], ...]:
        bad = [(f"[{i}]", f"[{a}, {b}): stop must be greater than start") for i, (a, b) in enumerate(v) if b <= a]
        if bad:
            _problems(*bad)
        return v

    @model_validator(mode="after")
    def _semantics(self) -> "FileAnnotation":
        bad: list[tuple[str, str]] = []
        seen: dict[str, int] = {}
        for k, c in enumerate(self.clips):
            if c.id in seen:
                bad.append((f"clips[{k}].id", f"{c.id!r} is already used by clips[{seen[c.id]}]"))
            seen.setdefault(c.id, k)
            for i, (a, b) in enumerate(self.exclude):
                if c.start < b and a < c.stop:
                    bad.append((f"clips[{k}]", f"[{c.start}, {c.stop}) overlaps exclude[{i}] [{a}, {b})"))
        if bad:
            _problems(*bad)
        return self


class AnnotationFile(BaseModel):
    """One annotation file as written."""

    model_config = _STRICT
    version: Literal[1]
    description: str = ""
    files: dict[RelPath, FileAnnotation] = Field(default_factory=dict)


# --------------------------------------------------------------------------- parsing


def _where(loc: tuple) -> str:
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        elif i > 0 and loc[i - 1] == "files":
            out += f"[{part!r}]"
        elif part == "[key]":
            out += " (key)"
        else:
            out += f".{part}" if out else str(part)
    return out


def _pydantic_problems(file: str, err: ValidationError) -> list[Problem]:
    out = []
    for e in err.errors(include_url=False):
        loc = tuple(p for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-after[")))
        if e["type"] == "choreo":
            for sub, msg in e["ctx"]["items"]:
                where = _where(loc)
                out.append(Problem(file, f"{where}.{sub}" if where and not sub.startswith("[") else where + sub, msg))
            continue
        msg = e["msg"]
        if e["type"] == "value_error":  # our own validators already quote the value
            msg = msg.removeprefix("Value error, ")
        elif e["type"] == "missing":
            msg = "required field is missing"
        elif e["type"] == "extra_forbidden":
            msg = "unknown field (misspelt?)"
        elif not isinstance(e.get("input"), (dict, list)):
            msg += f" (got {e['input']!r})"
        out.append(Problem(file, _where(loc), msg))
    return out


class UniqueKeyLoader(yaml.SafeLoader):
    """A safe YAML loader that refuses duplicate mapping keys instead of keeping the last
    (used for annotation files and scene specs)."""


def _mapping_no_duplicates(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False):
    keys = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in keys:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        keys.add(key)
    return loader.construct_mapping(node, deep)


UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_no_duplicates)


def parse_annotation_file(path: str | os.PathLike) -> AnnotationFile:
    """Read and validate one annotation file; :class:`AnnotationError` with every problem."""
    path = Path(path)
    name = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise AnnotationError([Problem(name, "", f"cannot read the file: {e}")]) from None
    try:
        raw = yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = getattr(e, "problem", None) or str(e)
        raise AnnotationError([Problem(name, at, f"not valid YAML: {what}")]) from None
    if not isinstance(raw, dict):
        raise AnnotationError([Problem(name, "", "must be a YAML mapping with 'version' and 'files'")])
    try:
        return AnnotationFile.model_validate(raw)
    except ValidationError as e:
        raise AnnotationError(_pydantic_problems(name, e)) from None


# --------------------------------------------------------------------------- merged labels


@dataclass(frozen=True)
class Annotations:
    """Every label, merged from the annotation files.

    ``files``: BVH path (relative to the data folder) -> its :class:`FileAnnotation`;
    ``origin``: BVH path -> the annotation file it came from.
    """

    files: Mapping[str, FileAnnotation]
    origin: Mapping[str, str]
    _by_id: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_id = {}
        for rel, fa in self.files.items():
            for c in fa.clips:
                by_id.setdefault(c.id, (rel, c))
        object.__setattr__(self, "_by_id", by_id)

    def clips(self) -> Iterator[tuple[str, Clip]]:
        """Every ``(BVH path, clip)``, in file order."""
        for rel, fa in self.files.items():
            for c in fa.clips:
                yield rel, c

    def clip(self, clip_id: str) -> tuple[str, Clip]:
        """``(BVH path, clip)`` of ``clip_id``; ``KeyError`` if there is none."""
        try:
            return self._by_id[clip_id]
        except KeyError:
            raise KeyError(f"no clip {clip_id!r} in the annotations") from None

    def verb_counts(self) -> dict[str, dict[str, int]]:
        """verb -> role -> number of clips (verbs in :data:`VERBS` order, only those used)."""
        out: dict[str, dict[str, int]] = {}
        for _, c in self.clips():
            out.setdefault(c.verb, {}).setdefault(c.role, 0)
            out[c.verb][c.role] += 1
        return {v: out[v] for v in VERBS if v in out}

    def pairs(self) -> list[tuple[str, str]]:
        """Captured pairs as ``(clip id, partner id)``, each pair once (ids sorted)."""
        return sorted({tuple(sorted((c.id, c.partner))) for _, c in self.clips() if c.partner})

    def idle_ranges(self, rel_path: str, n_frames: int) -> list[tuple[int, int]]:
        """Frame ranges ``[start, stop)`` of ``rel_path`` covered by no clip and not excluded."""
        free = np.ones(n_frames, bool)
        fa = self.files.get(rel_path)
        if fa is not None:
            for a, b in fa.exclude:
                free[a:b] = False
            for c in fa.clips:
                free[c.start:c.stop] = False
        edges = np.flatnonzero(np.diff(np.r_[0, free.astype(np.int8), 0]))
        return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def default_folder() -> Path:
    """The annotation folder that ships with choreo."""
    return PACKAGE_DATA / "annotations"


def load_annotations(folder: str | os.PathLike | None = None) -> Annotations:
    """Load, validate and merge every ``*.yaml`` file in ``folder`` (default :func:`default_folder`).

    Raises :class:`AnnotationError` listing every problem of every file, then the cross-file
    problems (see the module docstring).
    """
    folder = Path(folder) if folder is not None else default_folder()
    if not folder.is_dir():
        raise AnnotationError([Problem(str(folder), "", "annotation folder does not exist")])
    paths = sorted(folder.glob("*.yaml"))
    problems: list[Problem] = []
    parsed: list[tuple[str, AnnotationFile]] = []
    for p in paths:
        try:
            parsed.append((str(p), parse_annotation_file(p)))
        except AnnotationError as e:
            problems.extend(e.problems)

    files: dict[str, FileAnnotation] = {}
    origin: dict[str, str] = {}
    where_id: dict[str, tuple[str, str, int, str]] = {}  # id -> (annotation file, rel, index, path)
    for name, af in parsed:
        for rel, fa in af.files.items():
            fw = f"files[{rel!r}]"
            if rel in files:
                problems.append(Problem(name, fw, f"this BVH file is already annotated in {origin[rel]}"))
                continue
            files[rel], origin[rel] = fa, name
            for k, c in enumerate(fa.clips):
                if c.id in where_id:
                    other = where_id[c.id]
                    if other[1] != rel:  # duplicates within one BVH file were reported by the parser
                        problems.append(Problem(name, f"{fw}.clips[{k}].id",
                                                f"{c.id!r} is already used in {other[0]}: {other[3]}"))
                    continue
                where_id[c.id] = (name, rel, k, f"{fw}.clips[{k}]")

    ann = Annotations(files, origin)
    for cid, (name, rel, k, cw) in where_id.items():
        c = files[rel].clips[k]
        if c.partner is None:
            continue
        pw = f"{cw}.partner"
        if c.partner not in where_id:
            problems.append(Problem(name, pw, f"no clip {c.partner!r} in any annotation file"))
            continue
        prel, p = ann.clip(c.partner)
        if prel == rel:
            problems.append(Problem(name, pw, f"{c.partner!r} is in the same BVH file; a partner is another performer"))
        if p.partner != c.id:
            back = "names no partner" if p.partner is None else f"names {p.partner!r}"
            problems.append(Problem(name, pw, f"{c.partner!r} {back}; partners must name each other"))
        if p.verb != c.verb:
            problems.append(Problem(name, pw, f"partner {c.partner!r} has verb {p.verb!r}, this clip {c.verb!r}"))
        elif cid < c.partner:  # check each pair's roles once
            want = ("active", "active") if VERBS[c.verb].symmetric else ("active", "responsive")
            if tuple(sorted((c.role, p.role))) != want:
                problems.append(Problem(name, f"{cw}.role",
                                        f"{c.verb!r} pairs are {' + '.join(want)}; this pair is "
                                        f"{c.role} ({cid}) + {p.role} ({c.partner})"))
        if not (c.start < p.stop and p.start < c.stop):
            problems.append(Problem(name, pw, f"partner {c.partner!r} [{p.start}, {p.stop}) does not overlap "
                                              f"this clip [{c.start}, {c.stop}) in time"))
    if problems:
        raise AnnotationError(problems)
    return ann


def check_against_frames(annotations: Annotations, n_frames: Mapping[str, int]) -> list[str]:
    """Problems of the labels against the real data, one message each (empty: all good).

    ``n_frames``: BVH path (relative to the data folder) -> its number of canonical frames.
    Reports annotated files that are not in ``n_frames``, exclude ranges and clips that run
    past the last frame, and contacts outside their clip or past the last frame.
    """
    out: list[str] = []
    for rel, fa in annotations.files.items():
        src = annotations.origin.get(rel, "?")
        fw = f"{src}: files[{rel!r}]"
        if rel not in n_frames:
            out.append(f"{fw}: no such file in the motion data")
            continue
        n = int(n_frames[rel])
        for i, (a, b) in enumerate(fa.exclude):
            if b > n:
                out.append(f"{fw}.exclude[{i}]: [{a}, {b}) runs past the last frame ({n} frames)")
        for k, c in enumerate(fa.clips):
            if c.stop > n:
                out.append(f"{fw}.clips[{k}] ({c.id}): [{c.start}, {c.stop}) runs past the last frame ({n} frames)")
            for i, ct in enumerate(c.contacts):
                if not c.start <= ct.frame < min(c.stop, n):
                    out.append(f"{fw}.clips[{k}].contacts[{i}].frame: {ct.frame} is outside the clip "
                               f"[{c.start}, {min(c.stop, n)}) of {n} frames")
    return out
