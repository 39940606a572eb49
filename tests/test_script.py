"""The plain-text script form: rules over the vocabulary turn sentences into events; every
sentence either becomes (part of) an event or is reported with its number and text."""

from __future__ import annotations

import pytest

from choreo.script import VERB_FORMS, parse_script, script_to_spec, split_sentences
from choreo.spec import Vocabulary, check_spec, scene_to_yaml


def _clips(verb, role, n, **phrases):
    return [{"verb": verb, "role": role, "phrases": dict(phrases)} for _ in range(n)]


VOCAB = Vocabulary.from_clips(
    _clips("punch", "active", 3, style="normal")
    + [{"verb": v, "role": "responsive", "phrases": {"body_part": part, "strength": s, "direction": "front"}}
       for v, parts in (("punch", ("head", "chest")), ("kick", ("chest", "stomach")), ("slash", ("head", "chest")))
       for part in parts for s in ("low", "medium", "high")]
    + _clips("kick", "active", 1) + _clips("slash", "active", 1)
    + _clips("shake_hands", "active", 2) + _clips("hold_hands", "active", 2) + _clips("link_arms", "active", 2)
    + _clips("throw", "active", 1) + _clips("throw", "responsive", 1)
    + _clips("comfort", "active", 1) + _clips("comfort", "responsive", 1)
    + [{"verb": v, "role": "single", "phrases": {"style": st}}
       for v in ("bow", "bye", "guide") for st in ("normal", "proud", "angry", "tired", "sad", "chimpira")]
    + _clips("wave", "single", 2) + _clips("call", "single", 1) + _clips("respond", "single", 1)
    + _clips("raise_hands", "single", 2)
)


@pytest.fixture(scope="module")
def real_vocabulary():
    """The default database's vocabulary (cached after the first build); without the motion data,
    the shipped annotations plus synthesized reactions."""
    from choreo import config
    from choreo.annotations import load_annotations
    from choreo.database import load_or_build

    if not (config.data_path() / "MANIFEST.tsv").exists():
        return Vocabulary.from_annotations(load_annotations())
    db, _ = load_or_build(config.data_path(), config.cache_path())
    return Vocabulary.from_database(db)


def parse(text, vocab=VOCAB):
    scene, problems = parse_script(text, vocab)
    assert problems == [], [str(p) for p in problems]
    return scene


def events(text):
    return [(e.verb, e.subjects, e.objects, e.phrases) for e in parse(text).events]


def problems(text, vocab=VOCAB):
    scene, found = parse_script(text, vocab)
    assert scene is None and found
    return found


def test_the_issue_example_tom_falls():
    scene = parse("Mike punches Tom in the head. Tom falls.")
    assert scene.characters == ("Mike", "Tom")
    # "Tom falls" is the responsive half of the punch: its hit reaction is the 'high' one (a fall)
    assert [(e.id, e.verb, e.subjects, e.objects, e.phrases) for e in scene.events] == [
        ("e1", "punch", ("Mike",), ("Tom",), {"body_part": "head", "strength": "high"})]
    assert scene.chains == {"Mike": ("e1",), "Tom": ("e1",)}


def test_falling_needs_an_attack_on_the_faller_just_before():
    p, = problems("John and David shake hands. Tom falls.")
    assert p.path == "sentence 2" and "'Tom falls'" in p.message and "sentence 1 is not one" in p.message
    p, = problems("Mike punches Tom. John falls.")
    assert p.path == "sentence 2" and "John was not hit in sentence 1" in p.message
    p, = problems("Mike punches Tom lightly. Tom falls.")
    assert p.path == "sentence 2" and "'low'" in p.message
    p, = problems("Tom falls. Mike punches Tom.")
    assert p.path == "sentence 1" and "first sentence" in p.message
    # an attack with no object: the one who falls is its object
    assert events("Mike punches. Tom collapses.") == [("punch", ("Mike",), ("Tom",), {"strength": "high"})]
    assert events("Mike kicks Tom. Tom goes down.") == [("kick", ("Mike",), ("Tom",), {"strength": "high"})]
    assert events("Mike knocks Tom down.") == [("punch", ("Mike",), ("Tom",), {"strength": "high"})]
    # phrases of the fall go to the attack
    assert events("Mike kicks Tom. Tom falls hard in the stomach.") == [
        ("kick", ("Mike",), ("Tom",), {"strength": "high", "body_part": "stomach"})]
    p, = problems("Mike kicks Tom in the chest. Tom falls in the stomach.")
    assert "contradicts 'chest' in sentence 1" in p.message


def test_several_paragraphs_with_line_numbers():
    text = ("Mike punches Tom in the head.\nTom falls.\n\n"
            "John and David shake hands\n\n"          # a blank line ends a sentence too
            "Then David kicks John in the stomach!\n"
            "John punches him back.\n"
            "David pushes John hard.\n")
    sents = split_sentences(text)
    assert [(s.index, s.line) for s in sents] == [(1, 1), (2, 2), (3, 4), (4, 6), (5, 7), (6, 8)]
    scene, found = parse_script(text, VOCAB)
    assert scene is None
    assert [(p.path, p.line) for p in found] == [("sentence 6", 8)]
    assert "'pushes' is not a verb of the database vocabulary" in found[0].message
    assert "'David pushes John hard'" in found[0].message
    # what was understood, shown back as YAML
    parsed = script_to_spec(text)
    assert [e["verb"] for e in parsed.spec["events"]] == ["punch", "shake_hands", "kick", "punch"]
    assert parsed.event_sentences == (1, 3, 4, 5)
    yaml_text = scene_to_yaml(parsed.spec)
    assert "{id: e4, verb: punch, subjects: [John], objects: [David]}" in yaml_text


def test_inflections_and_verb_frames():
    for form in ("punch", "punches", "punched", "punching"):
        assert VERB_FORMS[form] == ("punch", "attack")
    assert events("Mike punched Tom.") == events("Mike punches Tom.") == [("punch", ("Mike",), ("Tom",), {})]
    assert events("John shakes hands with David.") == [("shake_hands", ("John", "David"), (), {})]
    assert events("John and David shook hands.") == [("shake_hands", ("John", "David"), (), {})]
    assert events("John shakes David's hand.") == [("shake_hands", ("John", "David"), (), {})]
    assert events("John throws the ball to David.") == [("throw", ("John",), ("David",), {})]
    assert events("John threw David the keys.") == [("throw", ("John",), ("David",), {})]
    assert events("Mike kicks Tom in the stomach.") == [("kick", ("Mike",), ("Tom",), {"body_part": "stomach"})]
    assert events("Tom comforts Ann. Ann holds hands with Tom. Tom and Ann link arms.") == [
        ("comfort", ("Tom",), ("Ann",), {}), ("hold_hands", ("Ann", "Tom"), (), {}),
        ("link_arms", ("Tom", "Ann"), (), {})]
    assert events("Tom puts a hand on Ann's shoulder. Tom and Ann walk hand in hand.") == [
        ("comfort", ("Tom",), ("Ann",), {}), ("hold_hands", ("Tom", "Ann"), (), {})]
    assert events("Ann raises both hands. Ann waves goodbye. Ann says goodbye. Ann cheers.") == [
        ("raise_hands", ("Ann",), (), {}), ("bye", ("Ann",), (), {}), ("bye", ("Ann",), (), {}),
        ("raise_hands", ("Ann",), (), {})]
    assert events("Ann waits. Ann calls Tom over. Tom answers. Tom points at Ann.") == [
        ("idle", ("Ann",), (), {}), ("call", ("Ann",), (), {}), ("respond", ("Tom",), (), {}),
        ("guide", ("Tom",), (), {})]


def test_one_person_verbs_take_no_objects():
    scene = parse("Mike bows to Tom. Tom waves at Mike.")
    assert [(e.verb, e.subjects, e.objects) for e in scene.events] == [("bow", ("Mike",), ()), ("wave", ("Tom",), ())]
    assert scene.characters == ("Mike", "Tom")
    # Tom only addressed: he would have nothing to do
    p, = problems("Mike bows to Tom.")
    assert p.path == "sentence 1" and "Tom is only addressed" in p.message


def test_synonyms():
    assert events("Mike hits Tom. Mike strikes Tom. Mike slashes Tom. Mike cuts Tom.") == [
        ("punch", ("Mike",), ("Tom",), {}), ("punch", ("Mike",), ("Tom",), {}),
        ("slash", ("Mike",), ("Tom",), {}), ("slash", ("Mike",), ("Tom",), {})]
    assert events("Mike hits Tom with his foot. Mike strikes Tom with a sword.") == [
        ("kick", ("Mike",), ("Tom",), {}), ("slash", ("Mike",), ("Tom",), {})]
    p, = problems("Mike punches Tom with his foot.")
    assert "use 'kick'" in p.message
    p, = problems("Mike greets Tom.")
    assert "ambiguous" in p.message and "bows, waves or shake hands" in p.message


def test_passive_attacks():
    assert events("Tom is punched in the head by Mike.") == [("punch", ("Mike",), ("Tom",), {"body_part": "head"})]
    p, = problems("Tom gets hit.")
    assert p.path == "sentence 1" and "names no attacker" in p.message


def test_pronouns():
    assert events("Mike punches Tom. Mike kicks him.")[1] == ("kick", ("Mike",), ("Tom",), {})
    assert events("Mike punches Tom. Tom kicks him.")[1] == ("kick", ("Tom",), ("Mike",), {})
    assert events("John and David shake hands. Mike punches them.")[1:] == [("punch", ("Mike",), ("John",), {}),
                                                                            ("punch", ("Mike",), ("David",), {})]
    assert events("John and David shake hands. They bow.")[1] == ("bow", ("John", "David"), (), {})
    assert events("Mike punches Tom. Tom falls. Mike raises his hands. John comforts him.")[-1] == \
        ("comfort", ("John",), ("Mike",), {})
    p, = problems("John and David shake hands. Mike punches him.")
    assert p.path == "sentence 2" and "'him' is ambiguous" in p.message and "John or David" in p.message
    p, = problems("Mike punches him.")
    assert "there is none" in p.message
    p, = problems("John and David shake hands. He bows.")
    assert "'he' is ambiguous" in p.message


def test_phrases_and_adverbs():
    assert events("Mike punches Tom hard.") == [("punch", ("Mike",), ("Tom",), {"strength": "high"})]
    assert events("Mike gently kicks Tom in the chest.") == [
        ("kick", ("Mike",), ("Tom",), {"strength": "low", "body_part": "chest"})]
    assert events("Mike slashes Tom in the face from the front.") == [
        ("slash", ("Mike",), ("Tom",), {"body_part": "head", "direction": "front"})]
    assert events("Mike bows proudly. Tom angrily points at Mike. Tom bows like a thug.") == [
        ("bow", ("Mike",), (), {"style": "proud"}), ("guide", ("Tom",), (), {"style": "angry"}),
        ("bow", ("Tom",), (), {"style": "chimpira"})]
    # phrases the vocabulary lacks are problems of that sentence
    p, = problems("Mike punches Tom. Mike punches Tom from the left.")
    assert p.path == "sentence 2" and "direction 'left'" in p.message
    p, = problems("Tom sadly waves.")
    assert "style 'sad'" in p.message
    p, = problems("Mike kicks Tom in the shoulder.")
    assert "which shoulder" in p.message
    p, = problems("Mike gently punches Tom hard.")
    assert "contradicts" in p.message


def test_everyone_and_groups():
    scene = parse("Mike, Tom and John bow. Everyone waves.")
    assert scene.events[0].subjects == ("Mike", "Tom", "John")
    assert scene.events[1].subjects == ("Mike", "Tom", "John")



def test_two_person_verbs_are_split_into_pairs():
    # the clips of a two-person verb are captured pairs: one attacker and one character hit
    assert events("Mike punches Tom and John.") == [("punch", ("Mike",), ("Tom",), {}),
                                                    ("punch", ("Mike",), ("John",), {})]
    # a knock-down is the last blow a character takes: the earlier ones keep their other phrases
    assert events("Mike and John kick Tom hard in the stomach.") == [
        ("kick", ("Mike",), ("Tom",), {"body_part": "stomach"}),
        ("kick", ("John",), ("Tom",), {"body_part": "stomach", "strength": "high"})]
    assert events("Mike punches Tom and John. Tom and John fall.") == [("punch", ("Mike",), ("Tom",), {"strength": "high"}),
                                                              ("punch", ("Mike",), ("John",), {"strength": "high"})]
    assert events("Mike punches Tom and Ann. Ann falls.") == [("punch", ("Mike",), ("Tom",), {}),
                                                             ("punch", ("Mike",), ("Ann",), {"strength": "high"})]
    assert events("Mike punches.") == [("punch", ("Mike",), (), {})]  # a punch in the air
    parsed = script_to_spec("Mike bows. Mike punches Tom and John. Tom waves.")
    assert parsed.event_sentences == (1, 2, 2, 3)


def test_catching_completes_the_throw():
    assert events("Mike throws the ball. Tom catches it.") == [("throw", ("Mike",), ("Tom",), {})]
    assert events("Mike throws the keys to Tom. Tom catches them.") == [("throw", ("Mike",), ("Tom",), {})]
    assert events("Tom catches the wallet from Mike.") == [("throw", ("Mike",), ("Tom",), {})]
    p, = problems("Mike bows. Tom catches it.")
    assert "responsive half of 'throw'" in p.message


def test_nothing_is_dropped():
    text = ("Mike punches Tom and Tom falls. Mike and Tom punch each other. Mike jumps over the moon. "
            "Tom laughs. John bows. mike waves.")
    found = problems(text)
    assert [p.path for p in found] == ["sentence 1", "sentence 2", "sentence 3", "sentence 4", "sentence 6"]
    assert "one clause per sentence" in found[0].message and "'and Tom falls'" in found[0].message
    assert "each other" in found[1].message
    assert "did not understand 'the moon'" in found[2].message
    assert "'laughs'" in found[3].message
    assert "no subject" in found[4].message and "capitalised" in found[4].message
    # every sentence is an event, completes one, or is a problem
    parsed = script_to_spec(text)
    assert len(parsed.spec["events"]) + len(parsed.problems) == len(split_sentences(text))


def test_problems_say_what_to_change():
    p, = problems("Mike punches Tom.Tom falls.")
    assert "put a space after '.' before 'Tom'" in p.message
    p, = problems("O'Brien punches Tom.")
    assert "cannot hold an apostrophe" in p.message and "'OBrien'" in p.message
    first, second = problems("John pushes David. He punches David.")
    assert "'pushes'" in first.message
    assert second.path == "sentence 2" and "sentence 1, which was not understood" in second.message


def test_names_idle_objects_and_throwing_back():
    assert events("Tom_2 bows.") == [("bow", ("Tom_2",), (), {})]  # names as the YAML form allows them
    assert events("Mike watches Tom. Tom bows.") == [("idle", ("Mike",), (), {}), ("bow", ("Tom",), (), {})]
    assert events("Ann throws the ball to Ben. Ben catches it. Ben throws it back to Ann.") == [
        ("throw", ("Ann",), ("Ben",), {}), ("throw", ("Ben",), ("Ann",), {})]


def test_vocabulary_problems_point_at_the_sentence():
    small = Vocabulary.from_counts({"punch": {"active": 1}, "bow": {"single": 1}})
    found = problems("Mike bows. Mike punches Tom. Tom jumps.", small)
    assert [p.path for p in found] == ["sentence 2", "sentence 3"]
    assert "no clips of 'punch' in the 'responsive' role" in found[0].message
    assert "no clips of 'jump'" in found[1].message and "'Tom jumps'" in found[1].message
    found = problems("Mike kicks Tom hard. Tom bows.")
    assert found[0].path == "sentence 2" and "knocked down" in found[0].message


def test_empty_script():
    found = problems("   \n\n ")
    assert "empty" in found[0].message


def test_result_round_trips_as_yaml():
    scene = parse("Mike punches Tom in the head. John and David shake hands. David throws the ball to Mike. "
                  "Mike catches it. Tom bows to John.")
    back, found = check_spec(scene_to_yaml(scene), VOCAB)
    assert found == [] and back == scene


@pytest.mark.parametrize("text", ["Mike punches Tom.", "Mike punches Tom. Tom kicks Mike in the stomach."])
def test_script_against_the_real_database_vocabulary(real_vocabulary, text):
    scene, found = parse_script(text, real_vocabulary)
    assert found == [] and scene is not None


def test_one_character_however_a_sentence_capitalises_it():
    assert events("Mike punches TOM. Tom punches Mike.") == [("punch", ("Mike",), ("Tom",), {}),
                                                           ("punch", ("Tom",), ("Mike",), {})]
    assert parse("Mike punches TOM. Tom punches Mike.").characters == ("Mike", "Tom")
