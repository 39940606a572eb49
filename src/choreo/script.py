"""The plain-text script form of a scene: one clause a sentence, parsed by rules (no NLP model).

Example::

    Mike punches Tom in the head. Tom falls. John and David shake hands.
    Then David kicks John hard in the stomach. John angrily punches him back.

Each sentence (ended by ``.``, ``!`` or ``?``, or a blank line) is one clause::

    [connective[,]] SUBJECTS [adverbs] VERB [OBJECTS] [phrases and adverbs, any order]

* **Subjects and objects** are capitalised names (``Mike``; ``John and David``; ``A, B and
  C``), ``everyone`` / ``everybody`` / ``all`` (every character of the script), or pronouns:
  ``him`` / ``her`` / ``them`` are the previous clause's participants other than this clause's
  subjects (``him``/``her`` only when that is one person), ``he`` / ``she`` / ``they`` the
  previous clause's participants (``he``/``she`` only when that was one person).  Anything
  ambiguous is a problem; write the name.  The characters of the scene are the names found,
  in order of first mention.
* **Verbs** (:data:`VERB_FORMS`, any inflection: ``punch``, ``punches``, ``punched``,
  ``punching``) map onto the database vocabulary, with synonyms: hits / strikes / jabs ->
  punch (``with his foot`` -> kick, ``with a sword`` -> slash), slashes / cuts -> slash,
  ``knocks X down/out`` -> punch with strength high, ``shake hands`` (``A and B shake
  hands``, ``A shakes hands with B``, ``A shakes B's hand``), ``hold hands``, ``link arms``
  (also ``walk hand in hand`` / ``arm in arm``), ``throws [the ball] to X``, ``comforts X`` /
  ``consoles X`` / ``puts a hand on X's shoulder``, ``bows [to X]``, ``waves [at X]``,
  ``waves goodbye`` / ``says goodbye`` -> bye, ``calls [X] [over]`` / ``beckons`` -> call,
  ``points [at X]`` / ``shows [X] the way`` / ``guides X`` -> guide, ``responds`` /
  ``answers`` -> respond, ``raises his hands`` / ``cheers`` / ``celebrates`` -> raise_hands,
  ``jumps`` / ``leaps`` -> jump, ``waits`` / ``idles`` / ``rests`` / ``watches`` -> idle.
  One-person verbs take no objects in the database: ``bows to Tom`` makes Tom a character but
  not a participant of the bow.  The passive ``Tom is punched by Mike`` works for attacks.
  ``greets`` is ambiguous (bow, wave or shake_hands) and reported as such.
* **Phrases**: body parts ``in / on / to the head`` (face, jaw, chin, nose -> head; throat ->
  neck; ribs -> chest; belly, gut -> stomach; groin, hip -> pelvis; ``left/right`` shoulder,
  arm, forearm, hand, thigh, leg, shin, knee, foot), ``in the back`` -> direction back;
  strength adverbs (``hard``, ``strongly``, ``heavily`` -> high; ``lightly``, ``gently``,
  ``softly`` -> low; ``firmly``, ``moderately`` -> medium); direction ``from the left / right
  / front``, ``from behind``, ``from above / below``; style adverbs (``angrily`` -> angry,
  ``proudly`` -> proud, ``tiredly`` -> tired, ``sadly``, ``happily``, ``childishly``,
  ``energetically`` -> active, ``timidly`` -> not-confident, ``like a thug`` -> chimpira,
  ... :data:`STYLE_WORDS`); ignorable time words (then, again, back, also, suddenly, ...).

**Falling and catching are the responsive half of the previous clause**, because the
database has no 'fall' or 'catch' clips of their own: the falls are the ``high`` strength
hit reactions, the catches the responsive clips of ``throw``.  So ``Tom falls.`` (falls
down, collapses, goes down, is knocked down/out) right after an attack on Tom sets that
attack's strength to ``high`` (Tom is knocked down) and adds no event; after an attack with
no object it makes Tom the object.  ``Tom catches it.`` after ``Mike throws the ball`` makes
Tom the catcher (``catches the keys from Mike`` on its own is a throw Mike -> Tom).  If the
previous clause is not such an attack (throw), the sentence is a problem naming it.

Every sentence either becomes an event (or completes the previous one) or is reported as a
problem with its number, its text and what was not understood; nothing is dropped.  The
resulting spec is then checked against the database vocabulary like any YAML spec
(:func:`choreo.spec.check_spec`), and its problems are reported against the sentence that
made the event.  Show the result with :func:`choreo.spec.scene_to_yaml`.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .annotations import VERBS
from .spec import IDLE, Problem, Scene, Vocabulary, check_spec

__all__ = ["VERB_FORMS", "STYLE_WORDS", "STRENGTH_WORDS", "Sentence", "ParsedScript", "split_sentences",
           "script_to_spec", "parse_script"]


# --------------------------------------------------------------------------- lexicon


def _inflect(base: str, *irregular: str) -> set[str]:
    """Forms of an English verb: base, 3rd person, past (-ed), -ing, plus irregular forms."""
    if base.endswith(("s", "sh", "ch", "x", "z")):
        third = base + "es"
    elif base.endswith("y") and base[-2:-1] not in "aeiou":
        third = base[:-1] + "ies"
    else:
        third = base + "s"
    if base.endswith("e"):
        past, ing = base + "d", base[:-1] + "ing"
    else:
        past, ing = base + "ed", base + "ing"
    return {base, third, past, ing, *irregular}


# (lemma, irregular forms) -> what the verb means.  ``kind`` says how the rest of the clause is read:
#   attack: [objects] [phrases] (instrument 'with ...' may change the verb)
#   sym: 'A and B V' | 'A V with B' | "A V B's hand/arm"   (the second word of the verb is given separately)
#   throw: [NP] to|at OBJECT | OBJECT NP | nothing
#   transitive: OBJECT required (comfort)
#   single: [to|at|towards|for ADDRESSEE] (addressee becomes a character, not a participant)
#   idle: like single
#   fall / catch: the responsive half of the previous clause
_VERBS: list[tuple[str, tuple[str, ...], str, str]] = [
    ("punch", (), "punch", "attack"),
    ("hit", ("hitting",), "punch", "attack"),
    ("strike", ("struck", "striking"), "punch", "attack"),
    ("jab", ("jabbed", "jabbing"), "punch", "attack"),
    ("attack", (), "punch", "attack"),
    ("kick", (), "kick", "attack"),
    ("slash", (), "slash", "attack"),
    ("cut", ("cutting",), "slash", "attack"),
    ("stab", ("stabbed", "stabbing"), "slash", "attack"),
    ("knock", (), "punch", "knock"),
    ("throw", ("threw", "thrown"), "throw", "throw"),
    ("toss", (), "throw", "throw"),
    ("pass", (), "throw", "throw"),
    ("comfort", (), "comfort", "transitive"),
    ("console", (), "comfort", "transitive"),
    ("bow", (), "bow", "single"),
    ("wave", (), "wave", "single"),
    ("call", (), "call", "single"),
    ("beckon", (), "call", "single"),
    ("guide", (), "guide", "single"),
    ("point", (), "guide", "single"),
    ("respond", (), "respond", "single"),
    ("answer", (), "respond", "single"),
    ("reply", ("replied",), "respond", "single"),
    ("cheer", (), "raise_hands", "single"),
    ("celebrate", (), "raise_hands", "single"),
    ("jump", (), "jump", "single"),
    ("leap", ("leapt",), "jump", "single"),
    ("wait", (), IDLE, "single"),
    ("walk", (), IDLE, "single"),
    ("run", ("ran", "running"), IDLE, "single"),
    ("stand", ("stood",), IDLE, "single"),
    ("turn", (), IDLE, "single"),
    ("approach", (), IDLE, "single"),
    ("step", ("stepped", "stepping"), IDLE, "single"),
    ("idle", (), IDLE, "single"),
    ("rest", (), IDLE, "single"),
    ("watch", (), IDLE, "single"),
    ("fall", ("fell", "fallen"), "", "fall"),
    ("collapse", (), "", "fall"),
    ("catch", ("caught",), "", "catch"),
]

#: Surface word -> (verb, kind) for every inflection of every verb above.
VERB_FORMS: dict[str, tuple[str, str]] = {}
for _lemma, _irr, _verb, _kind in _VERBS:
    for _form in _inflect(_lemma, *_irr):
        VERB_FORMS.setdefault(_form, (_verb, _kind))
_SHAKE = _inflect("shake", "shook", "shaken")
_HOLD = _inflect("hold", "held")
_LINK = _inflect("link")
_WALK = _inflect("walk")
_RAISE = _inflect("raise") | _inflect("lift")
_SAY = _inflect("say", "said")
_SHOW = _inflect("show", "shown")
_GO = _inflect("go", "went", "gone", "goes")
_GET = _inflect("get", "got", "gotten", "getting")
_BE = {"is", "are", "was", "were", "be", "been", "being"}
_PUT = _inflect("put", "putting")
_GREET = _inflect("greet")
#: Common verbs of fight scripts the database has no clips for (reported without a spelling guess).
_UNSUPPORTED = ("push", "pull", "shove", "grab", "slap", "choke", "yell", "shout", "sit", "lie", "hug", "kiss",
                "dodge", "block", "duck", "bump", "tackle", "trip", "spin", "bite", "scream", "laugh", "cry",
                "stretch", "exercise", "dance", "talk", "look", "stare")

STRENGTH_WORDS: dict[str, str] = {
    "hard": "high", "harder": "high", "strongly": "high", "heavily": "high", "powerfully": "high",
    "violently": "high", "brutally": "high", "fiercely": "high",
    "lightly": "low", "gently": "low", "softly": "low", "weakly": "low", "feebly": "low",
    "firmly": "medium", "moderately": "medium",
}
#: Style adverbs -> the style words of the database (Bandai Namco's styles).
STYLE_WORDS: dict[str, str] = {
    "angrily": "angry", "furiously": "angry", "proudly": "proud", "tiredly": "tired", "wearily": "tired",
    "sadly": "sad", "happily": "happy", "cheerfully": "happy", "joyfully": "happy", "gladly": "happy",
    "childishly": "childish", "energetically": "active", "vigorously": "active", "eagerly": "active",
    "actively": "active", "timidly": "not-confident", "shyly": "not-confident", "hesitantly": "not-confident",
    "nervously": "not-confident", "unconfidently": "not-confident", "normally": "normal",
    "femininely": "feminine", "manfully": "masculinity", "thuggishly": "chimpira", "musically": "musical",
    "rhythmically": "musical",
}
#: "like a ..." phrases -> style.
_LIKE = {"thug": "chimpira", "gangster": "chimpira", "giant": "giant", "old": "old", "child": "childish",
         "kid": "childish", "dancer": "musical", "man": "masculinity", "lady": "feminine", "woman": "feminine"}
_DIRECTION = {"left": "left", "right": "right", "front": "front", "behind": "back", "back": "back",
              "above": "up", "below": "down", "the left": "left", "the right": "right", "the front": "front",
              "the back": "back", "the side": None}
_PARTS = {
    "head": "head", "face": "head", "jaw": "head", "chin": "head", "nose": "head", "mouth": "head",
    "temple": "head", "ear": "head", "eye": "head", "neck": "neck", "throat": "neck", "chest": "chest",
    "ribs": "chest", "breast": "chest", "stomach": "stomach", "belly": "stomach", "gut": "stomach",
    "guts": "stomach", "abdomen": "stomach", "tummy": "stomach", "midsection": "stomach",
    "pelvis": "pelvis", "groin": "pelvis", "hip": "pelvis", "hips": "pelvis", "crotch": "pelvis",
}
_SIDED = {"shoulder": "shoulder", "arm": "upper_arm", "upper arm": "upper_arm", "forearm": "lower_arm",
          "lower arm": "lower_arm", "hand": "hand", "thigh": "upper_leg", "leg": "upper_leg",
          "upper leg": "upper_leg", "shin": "lower_leg", "calf": "lower_leg", "knee": "lower_leg",
          "lower leg": "lower_leg", "foot": "foot"}
_INSTRUMENT = {"fist": "punch", "fists": "punch", "hand": "punch", "hands": "punch", "elbow": "punch",
               "foot": "kick", "feet": "kick", "leg": "kick", "knee": "kick", "shin": "kick",
               "sword": "slash", "knife": "slash", "blade": "slash", "stick": "slash", "machete": "slash",
               "katana": "slash", "axe": "slash"}
_DET = {"the", "a", "an", "his", "her", "their", "its", "my", "your", "our", "both", "one", "some"}
_PREP_PART = {"in", "on", "to", "into", "at", "across", "over"}
_IGNORE = {"then", "again", "also", "too", "back", "suddenly", "immediately", "finally", "quickly", "once",
           "now", "still", "just", "first", "next", "later", "meanwhile", "afterwards", "soon", "together"}
_CONNECTIVE_PHRASES = ("and then", "after that", "at last", "at once", "in return", "once more", "right away")
_SUBJECT_PRONOUNS = {"he", "she", "they"}
_OBJECT_PRONOUNS = {"him", "her", "them"}
_REFLEXIVE = {"himself", "herself", "themselves"}
_EVERYONE = {"everyone", "everybody", "all"}
_FUNCTION = (_DET | _PREP_PART | _IGNORE | _SUBJECT_PRONOUNS | _OBJECT_PRONOUNS | _REFLEXIVE | _EVERYONE
             | {"and", "with", "by", "from", "for", "towards", "toward", "out", "down", "up", "over", "like", "it",
                "i", "we", "you", "this", "that", "there", "here", "when", "while", "after", "before", "so"})


# --------------------------------------------------------------------------- sentences


@dataclass(frozen=True)
class Sentence:
    """One sentence of a script: 1-based ``index``, its ``text`` and the ``line`` it starts on."""

    index: int
    text: str
    line: int


_SENTENCE_END = re.compile(r"[.!?]+(?=\s|$)|\n[ \t]*\n")


def split_sentences(text: str) -> list[Sentence]:
    """The sentences of ``text``: ended by ``.``/``!``/``?`` followed by a space or the end,
    or by a blank line; empty ones are skipped."""
    out, start = [], 0
    for m in list(_SENTENCE_END.finditer(text)) + [None]:
        stop = m.start() if m else len(text)
        chunk = text[start:stop]
        stripped = chunk.strip()
        if stripped:
            lead = len(chunk) - len(chunk.lstrip())
            line = text.count("\n", 0, start + lead) + 1
            out.append(Sentence(len(out) + 1, " ".join(stripped.split()), line))
        if m is None:
            break
        start = m.end()
    return out


_TOKEN = re.compile(r"[A-Za-z][A-Za-z0-9_\-]*(?:['’]s\b|['’][A-Z][A-Za-z0-9_\-]*|['’])?|,|[^\sA-Za-z,]+")


class _NotUnderstood(Exception):
    def __init__(self, message: str):
        super().__init__(message)
        self.message = message


@dataclass
class _Clause:
    sentence: Sentence
    kind: str                      # event | fall | catch
    verb: str = ""
    subjects: list[str] = field(default_factory=list)
    objects: list[str] = field(default_factory=list)
    addressees: list[str] = field(default_factory=list)
    phrases: dict[str, str] = field(default_factory=dict)
    source: list[str] = field(default_factory=list)   # 'from X' of a catch
    knocked: list[str] = field(default_factory=list)  # objects a later 'X falls' knocks down (not all)

    @property
    def participants(self) -> list[str]:
        return list(dict.fromkeys(self.subjects + self.objects))


class _Parser:
    """A cursor over the tokens of one sentence."""

    def __init__(self, sentence: Sentence, previous: _Clause | None, everyone: list[str]):
        self.s = sentence
        self.tokens = _TOKEN.findall(sentence.text)
        self.lower = [t.lower().replace("’", "'") for t in self.tokens]
        self.i = 0
        self.generic = False
        self.subjects: list[str] = []
        self.previous = previous
        self.everyone = everyone

    # ---------------------------------------------------------------- cursor
    def peek(self, k: int = 0) -> str | None:
        j = self.i + k
        return self.lower[j] if j < len(self.lower) else None

    def accept(self, *words: str) -> bool:
        """Consume the words ``words`` (a phrase) if they come next."""
        n = len(words)
        if tuple(self.lower[self.i:self.i + n]) == words:
            self.i += n
            return True
        return False

    def rest(self) -> str:
        return " ".join(self.tokens[self.i:])

    def done(self) -> bool:
        return self.i >= len(self.tokens)

    # ---------------------------------------------------------------- names
    def is_name(self, k: int = 0) -> bool:
        j = self.i + k
        if j >= len(self.tokens):
            return False
        t = self.tokens[j]
        base = re.sub(r"['’]s?$", "", t)
        return bool(base) and base[0].isupper() and base.lower() not in _FUNCTION and base.lower() not in VERB_FORMS

    def name(self) -> tuple[str, bool]:
        """The next name and whether it was possessive (``David's``)."""
        t = self.tokens[self.i]
        self.i += 1
        base = re.sub(r"['’]s?$", "", t)
        if re.search(r"['’][A-Z]", base):
            raise _NotUnderstood(f"{base!r}: names cannot hold an apostrophe; write it without one "
                                 f"({base.replace(chr(39), '').replace('’', '')!r})")
        return base, base != t

    def starts_person(self, k: int, role: str) -> bool:
        w = self.peek(k)
        if w is None:
            return False
        if role == "subject":
            return self.is_name(k) or w in _EVERYONE
        return self.is_name(k) or w in _OBJECT_PRONOUNS or w in _REFLEXIVE

    def people(self, role: str) -> tuple[list[str], bool]:
        """Names joined by ',' and 'and', pronouns, 'everyone': ``(people, last one possessive)``."""
        out: list[str] = []
        possessive = False
        while True:
            w = self.peek()
            if w is None:
                break
            if self.is_name():
                n, possessive = self.name()
                out.append(n)
            elif role == "subject" and w in _EVERYONE:
                self.i += 1
                if not self.everyone:
                    raise _NotUnderstood(f"{w!r}: the script names no one")
                out += self.everyone
            elif role == "subject" and w in _SUBJECT_PRONOUNS and not out:
                self.i += 1
                out += self.pronoun(w, [])
            elif role != "subject" and w in _OBJECT_PRONOUNS:
                self.i += 1
                out += self.pronoun(w, self.subjects)
            elif role != "subject" and w in _REFLEXIVE:
                self.i += 1
                out += self.subjects
            else:
                break
            if self.peek() == "," and self.starts_person(1, role):
                self.i += 1
            elif self.peek() == "," and self.peek(1) == "and" and self.starts_person(2, role):
                self.i += 2
            elif self.peek() == "and" and self.starts_person(1, role) and not (
                    role != "subject" and self.clause_follows(2)):
                self.i += 1
            else:
                break
        return out, possessive

    def clause_follows(self, k: int) -> bool:
        """Whether a verb follows the name at ``k - 1`` ('... and Tom falls': a second clause)."""
        w = self.peek(k)
        return w is not None and (w in VERB_FORMS or w in _BE or w in _GET) and w not in ("cut", "hit")

    def pronoun(self, w: str, subjects: list[str]) -> list[str]:
        prev = self.previous
        if prev is None and self.s.index > 1:
            raise _NotUnderstood(f"{w!r} refers back to sentence {self.s.index - 1}, which was not understood "
                                 "(its own problem says why); write the name")
        if prev is None:
            raise _NotUnderstood(f"{w!r} refers back to the sentence before, and there is none; write the name")
        if w in _SUBJECT_PRONOUNS:
            cands = prev.participants
            if w != "they" and len(cands) != 1:
                raise _NotUnderstood(f"{w!r} is ambiguous: sentence {prev.sentence.index} has "
                                     f"{_and(cands)}; write the name")
        else:
            cands = [c for c in prev.participants if c not in subjects]
            if w != "them" and len(cands) != 1:
                what = f"could be {_or(cands)}" if cands else "has no one left it could be"
                raise _NotUnderstood(f"{w!r} is ambiguous: it {what} (from sentence {prev.sentence.index}); "
                                     "write the name")
        if not cands:
            raise _NotUnderstood(f"{w!r} has no one to refer to in sentence {prev.sentence.index}; write the name")
        return list(cands)

    # ---------------------------------------------------------------- clause
    def parse(self) -> _Clause:
        self.skip_connectives()
        self.subjects, _ = self.people("subject")
        if not self.subjects:
            w = self.tokens[self.i] if not self.done() else ""
            hint = " (names are capitalised)" if w[:1].islower() and w.lower() not in VERB_FORMS else ""
            raise _NotUnderstood(f"no subject: expected a name at {w!r}{hint}" if w else "no subject")
        clause = _Clause(self.s, "event", subjects=list(self.subjects))
        self.modifiers(clause)
        self.verb(clause)
        self.tail(clause)
        return clause

    def skip_connectives(self) -> None:
        while True:
            for phrase in _CONNECTIVE_PHRASES:
                if self.accept(*phrase.split()):
                    break
            else:
                if self.peek() in _IGNORE or self.peek() == ",":
                    self.i += 1
                else:
                    return

    def modifiers(self, c: _Clause) -> bool:
        """Adverbs and phrases at the cursor (strength, style, direction, body part, time words)."""
        found = False
        while not self.done():
            w = self.peek()
            if w in _IGNORE or w == ",":
                self.i += 1
            elif any(self.accept(*p.split()) for p in _CONNECTIVE_PHRASES):
                pass
            elif w in STRENGTH_WORDS:
                self.set(c, "strength", STRENGTH_WORDS[w], w)
                self.i += 1
            elif w in STYLE_WORDS:
                self.set(c, "style", STYLE_WORDS[w], w)
                self.i += 1
            elif w == "like" and self.like(c):
                pass
            elif w == "from" and self.direction(c):
                pass
            elif w in _PREP_PART and self.body_part(c):
                pass
            elif w == "with" and self.peek(1) in ("force", "all") and self.force(c):
                pass
            else:
                return found
            found = True
        return found

    def set(self, c: _Clause, key: str, value: str, word: str) -> None:
        if key in c.phrases and c.phrases[key] != value:
            raise _NotUnderstood(f"{word!r} contradicts the {key} already given ({c.phrases[key]!r})")
        c.phrases[key] = value

    def like(self, c: _Clause) -> bool:
        j = 1
        if self.peek(j) in _DET:
            j += 1
        noun = self.peek(j)
        if noun == "old" and self.peek(j + 1) in ("man", "woman", "lady", "person"):
            j += 1
        if noun in _LIKE:
            self.set(c, "style", _LIKE[noun], "like a " + noun)
            self.i += j + 1
            return True
        return False

    def force(self, c: _Clause) -> bool:
        for phrase in (("with", "force"), ("with", "all", "his", "might"), ("with", "all", "her", "might"),
                       ("with", "all", "their", "might"), ("with", "all", "his", "strength"),
                       ("with", "all", "her", "strength"), ("with", "full", "force")):
            if self.accept(*phrase):
                self.set(c, "strength", "high", " ".join(phrase))
                return True
        return False

    def direction(self, c: _Clause) -> bool:
        w1, w2 = self.peek(1), self.peek(2)
        for phrase, n in ((f"{w1} {w2}", 3), (w1, 2)):
            if phrase in _DIRECTION:
                d = _DIRECTION[phrase]
                if d is None:
                    raise _NotUnderstood(f"'from {phrase}': say from the left or from the right")
                self.set(c, "direction", d, "from " + phrase)
                self.i += n
                return True
        return False

    def body_part(self, c: _Clause) -> bool:
        j = 1
        if self.peek(j) in _DET:
            j += 1
        side = None
        if self.peek(j) in ("left", "right"):
            side = self.peek(j)
            j += 1
        one, two = self.peek(j), f"{self.peek(j)} {self.peek(j + 1)}"
        if side is None and one == "back":
            self.set(c, "direction", "back", "in the back")
            self.i += j + 1
            return True
        if side is None and one in _PARTS:
            self.set(c, "body_part", _PARTS[one], one)
            self.i += j + 1
            return True
        for noun, n in ((two, 2), (one, 1)):
            if noun in _SIDED:
                if side is None:
                    raise _NotUnderstood(f"which {noun}? say 'left {noun}' or 'right {noun}'")
                self.set(c, "body_part", f"{side}_{_SIDED[noun]}", f"{side} {noun}")
                self.i += j + n
                return True
        return False

    # ---------------------------------------------------------------- verbs
    def verb(self, c: _Clause) -> None:
        w = self.peek()
        if w is None:
            raise _NotUnderstood(f"no verb after {_and(c.subjects)}")
        # passive: 'is punched by', 'gets hit', 'is knocked down'
        if w in _BE or w in _GET:
            form = self.peek(1)
            if form in VERB_FORMS and VERB_FORMS[form][1] in ("attack", "knock"):
                self.generic = form in _GENERIC_ATTACKS
                self.i += 2
                self.passive(c, *VERB_FORMS[form], form)
                return
        if w in _GO and self.peek(1) == "down":
            self.i += 2
            c.kind = "fall"
            return
        if w in _SHAKE | _HOLD | _LINK | _WALK:
            if self.symmetric(c):
                return
        if w in _RAISE and self.raise_hands(c):
            return
        if w in _SAY and self.peek(1) in ("goodbye", "bye"):
            self.i += 2
            self.single(c, "bye")
            return
        if w in _SHOW and self.show_way(c):
            return
        if w in _PUT and self.hand_on_shoulder(c):
            return
        if w in _GREET:
            raise _NotUnderstood(f"{self.tokens[self.i]!r} is ambiguous in the database vocabulary: write "
                                 "bows, waves or shake hands")
        if w not in VERB_FORMS:
            raise _NotUnderstood(self.unknown_verb(w))
        verb, kind = VERB_FORMS[w]
        self.generic = w in _GENERIC_ATTACKS
        self.i += 1
        if kind == "attack":
            self.attack(c, verb)
        elif kind == "knock":
            self.knock(c)
        elif kind == "throw":
            self.throw(c, verb)
        elif kind == "transitive":
            c.verb = verb
            self.modifiers(c)
            c.objects, _ = self.people("object")
            if not c.objects:
                raise _NotUnderstood(f"{w!r}: whom? expected a name after it")
        elif kind == "single":
            if verb == "wave" and self.peek() in ("goodbye", "bye", "farewell"):
                self.i += 1
                verb = "bye"
            if verb == "guide" and self.is_name():   # 'guides David': David is shown the way
                c.addressees, _ = self.people("object")
            self.single(c, verb)
        elif kind == "fall":
            self.accept("down") or self.accept("over")
            self.accept("to", "the", "ground") or self.accept("to", "the", "floor")
            c.kind = "fall"
        elif kind == "catch":
            c.kind = "catch"
            self.noun_phrase()
            if self.accept("from"):
                c.source, _ = self.people("object")
                if not c.source:
                    raise _NotUnderstood("'from' whom? expected a name")

    def unknown_verb(self, w: str) -> str:
        lemma = next((b for b in _UNSUPPORTED if w in _inflect(b)), None)
        if lemma:
            hint = f" ({lemma!r} has no clips)"
        else:
            near = difflib.get_close_matches(w, list(VERB_FORMS), n=1, cutoff=0.75)
            hint = f"; did you mean {near[0]!r} ({VERB_FORMS[near[0]][0] or near[0]})?" if near else ""
        verbs = sorted({v for v, k in VERB_FORMS.values() if v} | set(VERBS))  # (bye: 'waves goodbye', ...)
        return (f"{self.tokens[self.i]!r} is not a verb of the database vocabulary{hint} "
                f"(verbs: {', '.join(verbs)}; see choreo.script.VERB_FORMS for the words understood)")

    def attack(self, c: _Clause, verb: str) -> None:
        c.verb = verb
        self.modifiers(c)
        c.objects, _ = self.people("object")
        self.instrument(c)

    def instrument(self, c: _Clause) -> None:
        self.modifiers(c)
        if self.peek() != "with":
            return
        j = 1
        if self.peek(j) in _DET:
            j += 1
        side = self.peek(j) if self.peek(j) in ("left", "right") else None
        noun = self.peek(j + (1 if side else 0))
        if noun not in _INSTRUMENT:
            return
        if side:
            raise _NotUnderstood(f"'with the {side} {noun}': the striking side cannot be chosen "
                                 "(phrases name the part hit); leave out the side")
        want = _INSTRUMENT[noun]
        if c.verb != want and not (c.verb == "punch" and self.generic):
            raise _NotUnderstood(f"'{c.verb}' with a {noun} does not fit; use '{want}'")
        c.verb = want
        self.i += j + 1

    def knock(self, c: _Clause) -> None:
        """'knocks X down/out' = an attack that lands 'high'."""
        c.verb = "punch"
        self.modifiers(c)
        if self.accept("down") or self.accept("out"):
            c.objects, _ = self.people("object")
        else:
            c.objects, _ = self.people("object")
            if not (self.accept("down") or self.accept("out") or self.accept("over")):
                raise _NotUnderstood("'knocks' needs 'down' or 'out' (knocks Tom down)")
        if not c.objects:
            raise _NotUnderstood("'knocks down' whom? expected a name")
        self.set(c, "strength", "high", "knocks down")
        self.instrument(c)

    def passive(self, c: _Clause, verb: str, kind: str, form: str) -> None:
        victims = list(c.subjects)
        c.verb = verb
        if kind == "knock":
            if not (self.accept("down") or self.accept("out") or self.accept("over")):
                raise _NotUnderstood("'is knocked' needs 'down' or 'out'")
            self.set(c, "strength", "high", "knocked down")
        self.modifiers(c)
        self.instrument(c)
        if not self.accept("by"):
            if kind == "knock" and self.done():
                c.kind = "fall"
                c.verb = ""
                return
            raise _NotUnderstood(f"{form!r} names no attacker; write who does it (e.g. 'Mike punches "
                                 f"{victims[0]}' or '{victims[0]} is {form} by Mike')")
        c.subjects, _ = self.people("subject")
        if not c.subjects:
            raise _NotUnderstood("'by' whom? expected a name")
        c.objects = victims
        self.instrument(c)

    def symmetric(self, c: _Clause) -> bool:
        w = self.peek()
        nxt = self.peek(1)
        if w in _WALK:
            for phrase, verb in ((("hand", "in", "hand"), "hold_hands"), (("arm", "in", "arm"), "link_arms")):
                if tuple(self.lower[self.i + 1:self.i + 4]) == phrase:
                    self.i += 4
                    return self.partners(c, verb)
            return False
        verb = ("shake_hands" if w in _SHAKE else "hold_hands" if w in _HOLD else "link_arms")
        noun = "arms" if verb == "link_arms" else "hands"
        if nxt in (noun, noun[:-1]):
            self.i += 2
            return self.partners(c, verb)
        # "shakes David's hand"
        self.i += 1
        if self.is_name():
            other, possessive = self.people("object")
            if possessive and (self.accept(noun[:-1]) or self.accept(noun)):
                c.verb = verb
                c.subjects = c.subjects + [o for o in other if o not in c.subjects]
                return True
        raise _NotUnderstood(f"expected '{verb.replace('_', ' ')}' (e.g. 'A and B {verb.replace('_', ' ')}' or "
                             f"'A {w} {noun} with B')")

    def partners(self, c: _Clause, verb: str) -> bool:
        c.verb = verb
        self.modifiers(c)
        if self.accept("with"):
            others, _ = self.people("object")
            if not others:
                raise _NotUnderstood("'with' whom? expected a name")
            c.subjects = c.subjects + [o for o in others if o not in c.subjects]
        return True

    def raise_hands(self, c: _Clause) -> bool:
        j = 1
        while self.peek(j) in _DET:
            j += 1
        if self.peek(j) in ("hands", "arms", "hand", "arm", "fists", "fist"):
            self.i += j + 1
            self.accept("up") or self.accept("high")
            self.single(c, "raise_hands")
            return True
        return False

    def show_way(self, c: _Clause) -> bool:
        """'shows [David] the way'."""
        save = self.i
        self.i += 1
        people, _ = self.people("object")
        if self.accept("the", "way"):
            c.addressees = people
            self.single(c, "guide")
            return True
        self.i = save
        return False

    def hand_on_shoulder(self, c: _Clause) -> bool:
        save = self.i
        self.i += 1
        if self.peek() in _DET:
            self.i += 1
        if self.accept("hand", "on") or self.accept("arm", "around") or self.accept("arm", "round"):
            other, possessive = self.people("object")
            if other and possessive and (self.accept("shoulder") or self.accept("shoulders")):
                c.verb = "comfort"
                c.objects = other
                return True
        self.i = save
        return False

    def throw(self, c: _Clause, verb: str) -> None:
        c.verb = verb
        self.modifiers(c)
        if self.is_name() or self.peek() in _OBJECT_PRONOUNS:       # 'throws David the ball'
            c.objects, _ = self.people("object")
            self.noun_phrase()
        else:
            self.noun_phrase()
            self.accept("back")  # 'throws it back to Mike'
            if self.accept("to") or self.accept("at") or self.accept("towards"):
                c.objects, _ = self.people("object")
                if not c.objects:
                    raise _NotUnderstood("thrown to whom? expected a name")

    def noun_phrase(self) -> None:
        """Skip 'the ball', 'his keys', 'it' (the thing thrown or caught)."""
        if self.accept("it") or self.accept("them") or self.accept("this") or self.accept("that"):
            return
        if self.peek() in _DET:
            self.i += 1
            while not self.done() and self.peek() not in ("to", "at", "towards", "from", ",") \
                    and not self.is_name() and self.peek() not in STRENGTH_WORDS | STYLE_WORDS.keys():
                self.i += 1

    def single(self, c: _Clause, verb: str) -> None:
        c.verb = verb
        self.modifiers(c)
        self.accept("up") or self.accept("out") or self.accept("over") or self.accept("back")
        if verb == IDLE:
            self.accept("for", "a", "while") or self.accept("around")
        if self.peek() in ("to", "at", "towards", "toward", "for") and (
                self.is_name(1) or self.peek(1) in _OBJECT_PRONOUNS):
            self.i += 1
            c.addressees, _ = self.people("object")
        elif verb in ("call", "respond", IDLE) and (self.is_name() or self.peek() in _OBJECT_PRONOUNS):
            c.addressees, _ = self.people("object")  # 'calls Tom', 'watches Tom', 'approaches Tom'
        self.accept("over") or self.accept("back") or self.accept("goodbye")

    def tail(self, c: _Clause) -> None:
        self.modifiers(c)
        if c.kind == "event" and c.verb in ("punch", "kick", "slash"):
            self.instrument(c)
            self.modifiers(c)
        if self.done():
            return
        rest = self.rest()
        if self.accept("each", "other") or self.accept("one", "another"):
            raise _NotUnderstood("'each other' is two events: write one sentence for each direction")
        if self.peek() in (".", "!", "?") and self.is_name(1):
            raise _NotUnderstood(f"put a space after {self.tokens[self.i]!r} before {self.tokens[self.i + 1]!r}: "
                                 "a sentence ends at '.', '!' or '?' followed by a space")
        if self.peek() in ("and", ",", "but", "while", "as", "then") or any(
                w in VERB_FORMS for w in self.lower[self.i:]):
            raise _NotUnderstood(f"one clause per sentence: end the sentence before {rest!r}")
        raise _NotUnderstood(f"did not understand {rest!r}")


def _and(names: list[str]) -> str:
    return ", ".join(names[:-1]) + (" and " if len(names) > 1 else "") + names[-1] if names else "no one"


def _or(names: list[str]) -> str:
    return ", ".join(names[:-1]) + (" or " if len(names) > 1 else "") + names[-1] if names else "no one"


# --------------------------------------------------------------------------- script -> spec


_GENERIC_ATTACKS = {f for f in VERB_FORMS if VERB_FORMS[f] == ("punch", "attack")} - _inflect("punch")


@dataclass(frozen=True)
class ParsedScript:
    """What the rules understood of a script.

    ``spec``: the spec mapping (reads with :func:`choreo.spec.check_spec`); ``event_sentences``:
    the sentence index of each event; ``first_mention``: character -> sentence index;
    ``problems``: the sentences not understood.
    """

    spec: dict[str, Any]
    event_sentences: tuple[int, ...]
    first_mention: dict[str, int]
    problems: tuple[Problem, ...]


def _parse_all(sentences: list[Sentence], everyone: list[str]) -> tuple[list[_Clause], list[Problem]]:
    clauses: list[_Clause] = []
    problems: list[Problem] = []
    events: list[_Clause] = []
    previous: _Clause | None = None
    for s in sentences:
        try:
            c = _Parser(s, previous, everyone).parse()
            if c.kind != "event":
                _attach(c, previous)
        except _NotUnderstood as e:
            problems.append(Problem(f"sentence {s.index}", f"{s.text!r}: {e.message}", s.line))
            previous = None
            continue
        clauses.append(c)
        if c.kind == "event":
            events.append(c)
        previous = c
    return clauses, problems


def script_to_spec(text: str, name: str = "script") -> ParsedScript:
    """Parse a script by the rules alone (the vocabulary is checked by :func:`parse_script`)."""
    sentences = split_sentences(text)
    if not sentences:
        empty = {"version": 1, "name": name, "characters": [], "events": []}
        return ParsedScript(empty, (), {}, (Problem("", "the script is empty: write one clause a sentence, "
                                                        "e.g. 'Mike punches Tom.'"),))
    # 'everyone' means every character the script names, so read it twice: first to find them
    first, _ = _parse_all(sentences, [])
    everyone = list(dict.fromkeys(n for c in first for n in c.subjects + c.objects + c.addressees + c.source))
    clauses, problems = _parse_all(sentences, everyone)
    # one character however a sentence capitalises it ('TOM' for emphasis): its first spelling
    # that is not all capitals, else its first
    forms: dict[str, list[str]] = {}
    for c in clauses:
        for n in c.subjects + c.objects + c.addressees + c.source:
            forms.setdefault(n.lower(), []).append(n)
    spelling = {k: next((f for f in v if not (len(f) > 1 and f.isupper())), v[0]) for k, v in forms.items()}
    for c in clauses:
        for names in (c.subjects, c.objects, c.addressees, c.source):
            names[:] = [spelling[n.lower()] for n in names]
    mentioned: dict[str, int] = {}
    for c in clauses:
        for n in c.subjects + c.objects + c.addressees + c.source:
            mentioned.setdefault(n, c.sentence.index)
    events = [c for c in clauses if c.kind == "event"]
    spec_events, sentence_of = [], []
    for c in events:
        subjects, objects = list(dict.fromkeys(c.subjects)), list(dict.fromkeys(c.objects))
        info = VERBS.get(c.verb)
        if info is not None and info.pair and not info.symmetric and objects and len(subjects) * len(objects) > 1:
            # the database's clips of a two-person verb are captured pairs: 'Mike punches Tom and
            # Ann' is Mike punching Tom, then Ann (each subject in turn, each object in turn)
            groups = [([a], [b]) for a in subjects for b in objects]
        else:
            groups = [(subjects, objects)]
        for g, (subj, obj) in enumerate(groups):
            d: dict[str, Any] = {"id": f"e{len(spec_events) + 1}", "verb": c.verb, "subjects": subj}
            if obj:
                d["objects"] = obj
            phrases = dict(c.phrases)
            if obj and obj[0] in c.knocked:
                phrases["strength"] = "high"
            if phrases.get("strength") == "high" and any(o == obj for _, o in groups[g + 1:]):
                del phrases["strength"]  # a knock-down is the last blow its character takes
            if phrases:
                d["phrases"] = phrases
            spec_events.append(d)
            sentence_of.append(c.sentence.index)
    spec = {"version": 1, "name": name, "characters": list(mentioned), "events": spec_events}
    return ParsedScript(spec, tuple(sentence_of), mentioned, tuple(problems))


def _attach(c: _Clause, previous: _Clause | None) -> None:
    """A fall or a catch completes the previous clause (see the module docstring)."""
    who = c.subjects
    before = f"sentence {c.sentence.index - 1}" if c.sentence.index > 1 else "nothing (it is the first sentence)"
    if c.kind == "fall":
        if previous is None or previous.kind != "event" or previous.verb not in ("punch", "kick", "slash"):
            raise _NotUnderstood(f"falling is not a motion of its own in the database: it is the 'high' hit "
                                 f"reaction of an attack, so it must follow an attack on {_and(who)}, and "
                                 f"{before} is not one")
        if not previous.objects:
            previous.objects = list(who)
        missing = [w for w in who if w not in previous.objects]
        if missing:
            raise _NotUnderstood(f"{_and(missing)} {'was' if len(missing) == 1 else 'were'} not hit in {before}, "
                                 f"so cannot fall from it")
        if previous.phrases.get("strength", "high") != "high":
            raise _NotUnderstood(f"the attack in {before} is {previous.phrases['strength']!r}; only a 'high' hit "
                                 "knocks someone down")
        if len(who) != len(previous.objects):  # split into one event per pair: only those blows knock down
            if previous.phrases.get("strength") == "high":
                raise _NotUnderstood(f"the attack in {before} is 'high' on all of {_and(previous.objects)}, so all "
                                     "of them fall")
            if {k: v for k, v in c.phrases.items() if k != "strength"}:
                raise _NotUnderstood(f"only {_and(who)} of {_and(previous.objects)} fall: give the fall no "
                                     "phrases, or write the blows as sentences of their own")
            previous.knocked = list(dict.fromkeys(previous.knocked + list(who)))
            return
        for key, value in {**c.phrases, "strength": c.phrases.get("strength", "high")}.items():
            if key == "strength" and value != "high":
                raise _NotUnderstood(f"a fall is a 'high' hit reaction, not {value!r}")
            if previous.phrases.get(key, value) != value:
                raise _NotUnderstood(f"{key} {value!r} contradicts {previous.phrases[key]!r} in {before}")
            previous.phrases[key] = value
        return
    # catch
    if previous is not None and previous.kind == "event" and previous.verb == "throw" and \
            (not previous.objects or set(who) <= set(previous.objects)) and \
            (not c.source or set(c.source) <= set(previous.subjects)):
        if not previous.objects:
            previous.objects = list(who)
        return
    if c.source:
        c.kind = "event"
        c.verb = "throw"
        c.subjects, c.objects = list(c.source), list(who)
        c.source = []
        return
    raise _NotUnderstood(f"catching is the responsive half of 'throw' in the database: say who throws "
                         f"('catches the ball from Mike'), or put it right after the throw ({before} is not one)")


_EVENT_PATH = re.compile(r"^events\[(\d+)\]")
_CHARACTER_PATH = re.compile(r"^characters\[(\d+)\]")


def parse_script(text: str, vocabulary: Vocabulary | Mapping[str, Mapping[str, int]],
                 name: str = "script") -> tuple[Scene | None, list[Problem]]:
    """Parse a plain-text script and check it against the database vocabulary.

    Returns ``(Scene, [])`` or ``(None, problems)``.  A problem's ``path`` is ``"sentence N"``
    (1-based), its message quotes the sentence and says what was wrong, its ``line`` is the
    line the sentence starts on.  Events are named ``e1, e2, ...`` in sentence order and every
    character's events are in sentence order.
    """
    parsed = script_to_spec(text, name)
    problems = list(parsed.problems)
    sentences = {s.index: s for s in split_sentences(text)}
    scene, checked = check_spec(parsed.spec, vocabulary)
    characters = parsed.spec["characters"]
    for p in checked:
        k, message = None, p.message
        m = _EVENT_PATH.match(p.path)
        if m:
            k = parsed.event_sentences[int(m.group(1))]
        elif (m := _CHARACTER_PATH.match(p.path)):
            who = characters[int(m.group(1))]
            k = parsed.first_mention.get(who)
            if "takes part in no event" in message:
                message = (f"{who} is only addressed; one-person verbs take no objects in the database, so {who} "
                           "has nothing to do: give them an event of their own")
        if k is None:
            if p.path in ("events", "characters") and problems:
                continue  # an empty scene: the sentences' own problems say why
            problems.append(Problem("", f"{p.path}: {message}" if p.path else message))
            continue
        s = sentences[k]
        problems.append(Problem(f"sentence {k}", f"{s.text!r}: {message}", s.line))
    problems.sort(key=lambda p: (p.line is None, p.line or 0, int(p.path.split()[-1]) if p.path else 0))
    return (None, problems) if problems else (scene, [])
