"""Scene specs: good specs become the Scene the rest of the pipeline reads, and every kind of
mistake is reported -- all at once, each with its path and line -- and nothing is built from it."""

from __future__ import annotations

import textwrap

import pytest

from choreo.annotations import STRENGTHS, load_annotations
from choreo.spec import (
    MAX_CHARACTERS,
    MAX_EVENTS,
    MAX_PARTICIPANTS,
    Event,
    Scene,
    SpecError,
    Vocabulary,
    check_spec,
    clip_matches,
    load_scene,
    phrase_filters,
    phrase_role,
    scene_to_mapping,
    scene_to_yaml,
)


def _clips(verb, role, n, **phrases):
    return [{"verb": verb, "role": role, "phrases": dict(phrases)} for _ in range(n)]


#: A small hand-made database vocabulary: what clips exist, with which phrases.
VOCAB = Vocabulary.from_clips(
    _clips("punch", "active", 2, body_part="right_hand", style="normal")
    + _clips("punch", "responsive", 1, body_part="head", strength="low")
    + _clips("punch", "responsive", 1, body_part="head", strength="high")
    + _clips("punch", "responsive", 1, body_part="chest", strength="medium")
    + _clips("kick", "active", 1, body_part="right_foot", strength="high")
    + _clips("kick", "responsive", 2, body_part="stomach", strength="high")
    + _clips("shake_hands", "active", 2, body_part="right_hand")
    + _clips("throw", "active", 1)        # no catcher clips
    + _clips("bow", "single", 1, style="proud")
    + _clips("bow", "single", 1, style="angry")
    + _clips("raise_hands", "single", 1)
)

GOOD = """\
name: fight
characters: [John, David, Mike]
events:
  - {id: greet, verb: shake_hands, subjects: [John, David]}
  - id: jab
    verb: punch
    subjects: Mike
    objects: [John]
    phrases: {body_part: head, strength: low}
  - {verb: bow, subjects: [John, David, Mike], phrases: {style: proud}}
  - {id: 7, verb: kick, subjects: [David], objects: [Mike], phrases: {strength: high}}
  - {verb: raise_hands, subjects: [David]}
order:
  John: [jab, greet, e3]
"""


def check(text, vocab=VOCAB):
    return check_spec(textwrap.dedent(text), vocab)


def problems_of(text, vocab=VOCAB):
    scene, problems = check(text, vocab)
    assert scene is None, "a spec with problems must not give a scene"
    assert problems
    return problems


def paths(problems):
    return [p.path for p in problems]


def one(text, path, *words, vocab=VOCAB):
    """The spec has exactly the problem at ``path``, whose message has ``words``."""
    problems = problems_of(text, vocab)
    assert paths(problems) == [path], [str(p) for p in problems]
    for w in words:
        assert w in problems[0].message, str(problems[0])
    return problems[0]


HEAD = "characters: [John, David, Mike]\nevents:\n"
#: Last event of the specs built by ev(): gives every character an event (else that is a problem too).
REST = "  - {id: rest, verb: idle, subjects: [John, David, Mike]}\n"


def ev(block: str, rest: bool = True) -> str:
    """A spec: the three characters, the events (one flow mapping a line) and order of ``block``,
    then the idle REST event; indentation in ``block`` does not matter."""
    events, _, order = block.partition("order:")
    lines = ["  " + line.strip() for line in events.splitlines() if line.strip()]
    orders = ["  " + line.strip() for line in order.splitlines() if line.strip()]
    return HEAD + "".join(x + "\n" for x in lines) + (REST if rest else "") + \
        ("order:\n" + "".join(x + "\n" for x in orders) if order else "")


# --------------------------------------------------------------------------- good specs


def test_good_spec_gives_the_scene():
    scene, problems = check_spec(GOOD, VOCAB)
    assert problems == []
    assert scene.name == "fight"
    assert scene.characters == ("John", "David", "Mike")
    assert [e.id for e in scene.events] == ["greet", "jab", "e3", "7", "e5"]
    jab = scene.event("jab")
    assert jab == Event("jab", "punch", ("Mike",), ("John",), {"body_part": "head", "strength": "low"})
    assert jab.participants == ("Mike", "John") and jab.roles == ("active", "responsive")
    assert scene.event("greet").roles == ("active", "active")          # symmetric: both active
    bow = scene.event("e3")
    assert bow.participants == ("John", "David", "Mike") and bow.roles == ("single",) * 3
    assert bow.role_of("Mike") == "single"
    with pytest.raises(KeyError):
        bow.role_of("Nobody")
    # default order = listing order; order: overrides
    assert scene.chains == {"John": ("jab", "greet", "e3"), "David": ("greet", "e3", "7", "e5"),
                            "Mike": ("jab", "e3", "7")}
    assert scene.edges() == [("John", "jab", "greet"), ("John", "greet", "e3"), ("David", "greet", "e3"),
                             ("David", "e3", "7"), ("David", "7", "e5"), ("Mike", "jab", "e3"), ("Mike", "e3", "7")]


def test_order_overrides_the_listing_order():
    scene, problems = check(ev("""\
          - {id: a, verb: bow, subjects: [John]}
          - {id: b, verb: bow, subjects: [John, David]}
          - {id: c, verb: punch, subjects: [Mike], objects: [John]}
        order:
          John: [c, a, b]
        """, rest=False))
    assert problems == []
    assert scene.chains["John"] == ("c", "a", "b") and scene.chains["David"] == ("b",)


def test_round_trip_through_yaml():
    scene, _ = check_spec(GOOD, VOCAB)
    text = scene_to_yaml(scene)
    again, problems = check_spec(text, VOCAB)
    assert problems == [] and again == scene
    assert "order:\n  John: [jab, greet, e3]\n" in text
    assert "David:" not in text           # only orders that differ from the listing are written
    # names and ids YAML would misread are quoted
    odd = Scene("x", ("No", "On"), (Event("1", "bow", ("No", "On")), Event("true", "bow", ("No",))),
                {"No": ("true", "1"), "On": ("1",)})
    back, problems = check_spec(scene_to_yaml(odd), VOCAB)
    assert problems == [] and back == odd
    assert scene_to_mapping(odd)["order"] == {"No": ["true", "1"]}


def test_path_and_mapping_sources(tmp_path):
    f = tmp_path / "my_scene.yaml"
    f.write_text(GOOD.replace("name: fight\n", ""))
    scene, problems = check_spec(f, VOCAB)
    assert problems == [] and scene.name == "my_scene"
    scene2, _ = check_spec(str(f), VOCAB)
    assert scene2 == scene
    scene3, _ = check_spec(scene_to_mapping(scene), VOCAB)
    assert scene3 == scene
    missing = tmp_path / "nope.yaml"
    scene, problems = check_spec(missing, VOCAB)
    assert scene is None and "cannot read the spec file" in problems[0].message and "nope.yaml" in problems[0].message


def test_load_scene_raises_with_every_problem():
    with pytest.raises(SpecError) as e:
        load_scene(ev("  - {verb: punsh, subjects: [Jon]}\n"), VOCAB)
    assert paths(e.value.problems) == ["events[0].subjects[0]", "events[0].verb"]
    assert "2 problems" in str(e.value)
    assert load_scene(GOOD, VOCAB).name == "fight"


def test_counts_mapping_is_accepted_as_vocabulary():
    counts = {"punch": {"active": 3, "responsive": 9}, "bow": {"single": 2}, "shake_hands": {"active": 2}}
    scene, problems = check_spec(ev("  - {verb: punch, subjects: Mike, objects: John, phrases: {style: any-style}}\n"),
                                 counts)
    assert problems == []      # without phrase data only the static vocabulary is checked
    assert scene.events[0].phrases == {"style": "any-style"}


# --------------------------------------------------------------------------- problems, one kind each


def test_yaml_syntax_error_has_its_line():
    p = one("characters: [John]\nevents:\n  - {verb: bow, subjects: [John}\n", "", "not valid YAML")
    assert p.line == 3 and str(p).startswith("line 3: ")


def test_duplicate_yaml_key():
    p = one("characters: [John]\ncharacters: [Mike]\nevents: []\n", "", "duplicate key 'characters'")
    assert p.line == 2


def test_empty_and_non_mapping_specs():
    assert "empty" in problems_of("")[0].message
    assert "must be a mapping" in problems_of("- 1\n- 2\n")[0].message


def test_empty_scene():
    problems = problems_of("characters: []\nevents: []\n")
    assert paths(problems) == ["characters", "events"]
    assert "no characters" in problems[0].message and "no events" in problems[1].message
    assert paths(problems_of("name: x\n")) == ["characters", "events"]     # both missing


def test_wrong_types():
    problems = problems_of(ev("""\
          - {verb: bow, subjects: 5}
          - {verb: bow, subjects: [John], phrases: [hard]}
          - {verb: idle, subjects: [Mike], pseudo: "yes"}
          - {verb: [bow], subjects: [David]}
        """))
    assert paths(problems) == ["events[0].subjects[0]", "events[1].phrases", "events[2].pseudo", "events[3].verb"]
    assert check(ev("  - {verb: bow, subjects: Mike}\n"))[1] == []       # one name without brackets is fine
    assert "must be text, got a number 5" in problems[0].message
    assert "mapping" in problems[1].message and "true or false" in problems[2].message


def test_boolean_names_get_a_hint():
    p = one("characters: [John, yes]\nevents:\n  - {verb: bow, subjects: [John]}\n", "characters[1]", "quotes")
    assert p.line == 1


def test_unknown_fields_with_suggestions():
    problems = problems_of("charcters: [John]\nevents:\n  - {verb: bow, subjets: [John], phrases: {strenght: low}}\n")
    assert paths(problems) == ["charcters", "characters", "events[0].subjects", "events[0].phrases.strenght",
                               "events[0].subjets"]
    assert "did you mean 'characters'" in problems[0].message
    assert "required field is missing" in problems[2].message
    assert "did you mean 'strength'" in problems[3].message
    assert "did you mean 'subjects'" in problems[4].message


def test_unknown_character_with_the_closest_name():
    p = one(ev("  - {verb: punch, subjects: [Mike], objects: [David]}\n"
                   "  - {verb: punch, subjects: [Jon], objects: [David]}\n"),
            "events[1].subjects[0]", "unknown character 'Jon'", "did you mean 'John'", "(characters: John, David, Mike)")
    assert p.line == 4
    assert str(p) == ("events[1].subjects[0]: unknown character 'Jon'; did you mean 'John'? "
                      "(characters: John, David, Mike) (line 4)")


def test_unknown_verb_lists_the_known_ones_and_suggests():
    p = one(ev("  - {verb: punsh, subjects: [Mike]}\n"), "events[0].verb", "unknown verb 'punsh'",
            "did you mean 'punch'")
    assert "punch, kick, shake_hands, throw, bow, raise_hands, idle" in p.message   # verbs with clips


def test_verb_without_clips():
    one(ev("  - {verb: jump, subjects: [Mike]}\n"), "events[0].verb", "no clips of 'jump'")


def test_one_person_verb_given_objects():
    one(ev("  - {verb: bow, subjects: [Mike], objects: [John]}\n"), "events[0].objects", "one-person verb",
        "subjects")


def test_symmetric_verb_lists_everyone_as_subjects():
    one(ev("  - {verb: shake_hands, subjects: [Mike], objects: [John]}\n"), "events[0].objects",
        "both 'active'")
    one(ev("  - {verb: shake_hands, subjects: [Mike]}\n"), "events[0].subjects", "two characters together",
        "list both")
    one(ev("  - {verb: shake_hands, subjects: [Mike, John, David]}\n"), "events[0].subjects", "3 subjects",
        "one event per pair")


def test_two_person_verb_with_objects_takes_one_subject_and_one_object():
    # the database's clips of a two-person verb are captured pairs: generate could not play
    # two attackers on one character, so spec check refuses it and lists the pairs to write
    p = one(ev("  - {verb: punch, subjects: [Mike, John], objects: [David]}\n"), "events[0]",
            "done in pairs", "2 subjects and 1 object",
            "{subjects: [Mike], objects: [David]}, then {subjects: [John], objects: [David]}")
    assert p.line == 3
    one(ev("  - {verb: kick, subjects: [Mike], objects: [David, John]}\n"), "events[0]", "1 subject and 2 objects")
    assert check(ev("  - {verb: punch, subjects: [Mike, John]}\n"))[1] == []  # two punching the air


def test_pair_verb_without_responsive_clips():
    one(ev("  - {verb: throw, subjects: [Mike], objects: [John]}\n"), "events[0].objects",
        "no clips of 'throw' in the 'responsive' role", "1 active")
    assert check(ev("  - {verb: throw, subjects: [Mike]}\n"))[1] == []          # a throw to nobody


def test_acting_on_itself_and_listed_twice():
    problems = problems_of(ev("  - {verb: punch, subjects: [Mike], objects: [Mike]}\n"
                                  "  - {verb: bow, subjects: [John, John]}\n"))
    assert paths(problems) == ["events[0].objects[0]", "events[1].subjects[1]"]
    assert "cannot act on itself" in problems[0].message and "listed twice" in problems[1].message


def test_event_without_subjects():
    one(ev("  - {verb: punch, subjects: [], objects: [John]}\n"), "events[0].subjects", "at least one subject")


def test_duplicate_ids_explicit_and_default():
    problems = problems_of(ev("  - {id: a, verb: bow, subjects: [John]}\n"
                              "  - {id: a, verb: bow, subjects: [David]}\n"
                              "  - {id: e4, verb: bow, subjects: [Mike]}\n"
                              "  - {verb: bow, subjects: [Mike]}\n"))
    assert paths(problems) == ["events[1].id", "events[3].id"]
    assert "'a' is already used by events[0]" in problems[0].message
    assert "'e4' is already used by events[2]" in problems[1].message and "e<position>" in problems[1].message


def test_duplicate_characters_also_ignoring_case():
    problems = problems_of("characters: [John, Mike, John, mike]\nevents:\n  - {verb: bow, subjects: [John, Mike]}\n")
    assert paths(problems) == ["characters[2]", "characters[3]"]
    assert "already characters[0]" in problems[0].message and "only in case" in problems[1].message


def test_bad_names_and_ids():
    problems = problems_of("characters: [John, 'Big Tom']\nevents:\n  - {id: 'a b', verb: bow, subjects: [John]}\n")
    assert paths(problems) == ["characters[1]", "events[0].id"]


def test_absurd_counts():
    many = [f"C{i}" for i in range(MAX_CHARACTERS + 1)]
    spec = {"characters": many, "events": [{"verb": "bow", "subjects": [c]} for c in many]}
    assert paths(check_spec(spec, VOCAB)[1]) == ["characters"]
    spec = {"characters": ["A"], "events": [{"verb": "bow", "subjects": ["A"]}] * (MAX_EVENTS + 1)}
    assert paths(check_spec(spec, VOCAB)[1]) == ["events"]
    crowd = [f"C{i}" for i in range(MAX_PARTICIPANTS + 1)]
    scene, problems = check_spec({"characters": crowd, "events": [{"verb": "bow", "subjects": crowd}]}, VOCAB)
    assert paths(problems) == ["events[0]"] and "participants" in problems[0].message
    # the largest allowed event is fine
    ok = crowd[:MAX_PARTICIPANTS]
    assert check_spec({"characters": ok, "events": [{"verb": "bow", "subjects": ok}]}, VOCAB)[1] == []


def test_order_problems():
    problems = problems_of(ev("""\
          - {id: a, verb: bow, subjects: [John]}
          - {id: b, verb: bow, subjects: [David]}
          - {id: c, verb: punch, subjects: [Mike], objects: [John]}
          - {id: d, verb: bow, subjects: [John]}
        order:
          John: [a, b, zz, a, d]
          Jon: [a]
          Mike: c
        """, rest=False))
    assert paths(problems) == ["order.John[1]", "order.John[2]", "order.John[3]", "order.John", "order.Jon",
                               "order.Mike"]
    msgs = [p.message for p in problems]
    assert "John does not take part in 'b'" in msgs[0]
    assert "no event 'zz'" in msgs[1]
    assert "listed twice" in msgs[2]
    assert "misses 'c'" in msgs[3]
    assert "unknown character 'Jon'" in msgs[4] and "did you mean 'John'" in msgs[4]
    assert "must be a list" in msgs[5]
    assert [p.line for p in problems] == [8, 8, 8, 8, 9, 10]


def test_orders_that_contradict_each_other():
    p = one("characters: [John, David]\nevents:\n"
            "  - {id: x, verb: punch, subjects: [John], objects: [David]}\n"
            "  - {id: y, verb: bow, subjects: [John, David]}\n"
            "order:\n  David: [y, x]\n", "order", "contradict", "x -> y (John)", "y -> x (David)")
    assert p.line == 5


def test_phrases_outside_the_vocabulary():
    problems = problems_of(ev("""\
          - {verb: punch, subjects: [Mike], objects: [John], phrases: {body_part: haed}}
          - {verb: punch, subjects: [Mike], objects: [John], phrases: {strength: extreme}}
          - {verb: punch, subjects: [Mike], objects: [John], phrases: {direction: sideways}}
          - {verb: bow, subjects: [Mike], phrases: {style: angrily}}
          - {verb: bow, subjects: [Mike], phrases: {style: Angry}}
        """))
    assert paths(problems) == ["events[0].phrases.body_part", "events[1].phrases.strength",
                               "events[2].phrases.direction", "events[3].phrases.style", "events[4].phrases.style"]
    assert "did you mean 'head'" in problems[0].message
    assert "low, medium, high" in problems[1].message
    assert "style 'angrily'" in problems[3].message and "did you mean 'angry'" in problems[3].message
    assert "lower-case" in problems[4].message


def test_phrases_no_clip_carries():
    problems = problems_of(ev("""\
          - {verb: punch, subjects: [Mike], objects: [John], phrases: {body_part: stomach}}
          - {verb: punch, subjects: [Mike], objects: [John], phrases: {body_part: head, strength: medium}}
          - {verb: punch, subjects: [Mike], objects: [John], phrases: {style: angry}}
          - {verb: kick, subjects: [Mike], objects: [John], phrases: {strength: low}}
        """))
    assert paths(problems) == ["events[0].phrases.body_part", "events[1].phrases", "events[2].phrases.style",
                               "events[3].phrases.strength"]
    assert "no 'responsive' clip of 'punch'" in problems[0].message and "(they have body_part: chest, head)" in problems[0].message
    assert "body_part 'head' and strength 'medium'" in problems[1].message
    assert "no 'active' clip of 'punch'" in problems[2].message and "normal" in problems[2].message
    # each filter alone exists, and so do head+high and chest+medium
    assert check("characters: [Mike, John]\nevents:\n"
                 "  - {verb: punch, subjects: [Mike], objects: [John], phrases: {body_part: chest, strength: medium}}\n"
                 "  - {verb: punch, subjects: [Mike], objects: [John], phrases: {body_part: head, strength: high}}\n"
                 )[1] == []


def test_knocked_down_characters_do_not_get_up():
    p = one(ev("""\
          - {id: ko, verb: kick, subjects: [Mike], objects: [John], phrases: {strength: high}}
          - {verb: bow, subjects: [David]}
          - {verb: raise_hands, subjects: [John]}
        """), "events[2].subjects[0]", "John is knocked down in 'ko'", "no motion of getting up")
    assert p.line == 5
    # a 'high' attack with no object is the attacker's own strength: nobody falls
    assert check(ev("  - {verb: kick, subjects: [Mike], phrases: {strength: high}}\n"
                        "  - {verb: bow, subjects: [John, David, Mike]}\n"))[1] == []


def test_character_without_events_and_pseudo_and_idle():
    one("characters: [John, Mike]\nevents:\n  - {verb: bow, subjects: [John]}\n", "characters[1]",
        "Mike takes part in no event")
    one(ev("  - {verb: bow, subjects: [John, David, Mike], pseudo: true}\n"), "events[0].pseudo", "'idle'")
    scene, problems = check(ev("  - {verb: idle, subjects: [John, David, Mike], pseudo: true}\n"))
    assert problems == [] and scene.events[0].pseudo and scene.events[0].roles == ("idle",) * 3
    one(ev("  - {verb: idle, subjects: [John], objects: [Mike]}\n"), "events[0].objects", "idle")


def test_every_problem_is_reported_at_once():
    bad = """\
        version: 2
        name: broken
        characters: [John, David, Mike, John]
        events:
          - {id: a, verb: punsh, subjects: [Mike], objects: [Jon]}
          - {id: a, verb: bow, subjects: [John], objects: [David]}
          - {verb: punch, subjects: [Mike], objects: [Mike], phrases: {body_part: haed}}
          - {verb: shake_hands, subjects: [David], objects: [John]}
          - {verb: jump, subjects: [David], colour: red}
        order:
          David: [b]
        """
    problems = problems_of(bad)
    assert paths(problems) == [
        "version", "characters[3]", "events[0].objects[0]", "events[0].verb", "events[1].id", "events[1].objects",
        "events[2].phrases.body_part", "events[2].objects[0]", "events[3].objects", "events[4].colour",
        "events[4].verb", "order.David[0]", "order.David",
    ]
    assert [p.line for p in problems] == [1, 3, 5, 5, 6, 6, 7, 7, 8, 9, 9, 11, 11]


# --------------------------------------------------------------------------- vocabulary and phrase semantics


def test_vocabulary_from_clips():
    assert VOCAB.roles("punch") == {"active": 2, "responsive": 3}
    assert VOCAB.roles("jump") == {}
    assert VOCAB.verbs == ["punch", "kick", "shake_hands", "throw", "bow", "raise_hands"]
    assert VOCAB.styles == {"normal", "proud", "angry"}
    assert VOCAB.match("punch", "responsive", {"body_part": "head"}) == 2
    assert VOCAB.match("punch", "responsive", {"body_part": "head", "strength": "medium"}) == 0
    assert VOCAB.match("jump", "single", {}) is None
    assert VOCAB.values("punch", "responsive", "strength") == ["high", "low", "medium"]


def test_vocabulary_from_annotations_adds_reactions():
    ann = load_annotations()
    vocab = Vocabulary.from_annotations(ann)
    counts = ann.verb_counts()
    for verb, roles in counts.items():
        for role, n in roles.items():
            assert vocab.roles(verb)[role] >= n
    if "punch" in counts:
        assert vocab.roles("punch")["responsive"] == counts["punch"].get("responsive", 0) + len(STRENGTHS) * counts["punch"]["active"]
        # strength of the reactions is known, the part hit not yet: any part matches
        assert vocab.match("punch", "responsive", {"strength": "high", "body_part": "neck"}) == counts["punch"]["active"]
    plain = Vocabulary.from_annotations(ann, synthesize_reactions=False)
    assert all("responsive" not in plain.roles(v) for v in ("punch", "kick", "slash"))


def test_phrase_role_and_filters():
    assert phrase_role("punch", "body_part", True) == "responsive"
    assert phrase_role("punch", "strength", True) == "responsive"
    assert phrase_role("punch", "style", True) == "active"
    assert phrase_role("punch", "strength", False) == "active"        # a punch in the air
    assert phrase_role("throw", "strength", True) == "active"
    assert phrase_role("bow", "style", False) == "single"
    e = Event("x", "kick", ("A",), ("B",), {"body_part": "stomach", "strength": "high", "style": "angry"})
    assert phrase_filters(e) == {"responsive": {"body_part": "stomach", "strength": "high"}, "active": {"style": "angry"}}
    assert clip_matches(e, "responsive", {"body_part": "stomach", "strength": "high", "direction": "front"})
    assert not clip_matches(e, "responsive", {"body_part": "stomach", "strength": "low"})
    assert not clip_matches(e, "active", {"style": "normal"})
    assert clip_matches(Event("y", "bow", ("A",)), "single", {"style": "sad"})


@pytest.mark.parametrize("text", [
    "characters: " + "[" * 1000 + "]" * 1000 + "\nevents: []\n",
    "characters: [A]\nevents:\n" + "".join("  " * i + "- a:\n" for i in range(1, 300)),
])
def test_absurdly_nested_yaml_is_a_problem_not_a_crash(text):
    scene, problems = check(text)
    assert scene is None and problems
