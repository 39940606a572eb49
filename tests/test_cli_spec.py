"""`choreo spec check` and `choreo spec show` on the shipped examples and on bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from choreo import config
from choreo.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
pytestmark = pytest.mark.skipif(not config.data_path().is_dir(), reason="motion data not found")


@pytest.mark.parametrize("name", ["three_people", "payback", "tournament", "movie", "random_fight"])
def test_shipped_examples_check_clean(name, capsys):
    assert main(["spec", "check", str(EXAMPLES / f"{name}.yaml")]) == 0
    assert "ok" in capsys.readouterr().out


def test_every_problem_reported_with_its_path(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("characters: [John, David]\nevents:\n"
                   " - {id: a, verb: punsh, subjects: [John], objects: [David]}\n"
                   " - {id: a, verb: punch, subjects: [Jon], objects: [David]}\n"
                   " - {id: c, verb: punch, subjects: [David], objects: [David]}\n")
    assert main(["spec", "check", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "events[0].verb" in err and "punch" in err          # unknown verb, with a suggestion
    assert "events[1].id" in err                              # duplicate id
    assert "events[1].subjects[0]" in err and "Jon" in err    # unknown character
    assert "events[2]" in err and "itself" in err             # acting on itself


def test_script_round_trip(tmp_path, capsys):
    script = tmp_path / "fight.txt"
    script.write_text("Mike punches Tom in the head. Tom falls. John and David shake hands.\n")
    assert main(["spec", "show", str(script)]) == 0
    out = capsys.readouterr().out
    assert "verb: punch" in out and "body_part: head" in out and "strength: high" in out
    assert "shake_hands" in out
    assert main(["spec", "check", str(script), "--show"]) == 0
    assert "characters: [Mike, Tom, John, David]" in capsys.readouterr().out


def test_unreadable_spec(tmp_path):
    with pytest.raises(SystemExit) as e:
        main(["spec", "check", str(tmp_path / "missing.yaml")])
    assert e.value.code == 2


@pytest.mark.parametrize("command", [["generate", str(EXAMPLES / "movie.yaml"), "-n", "2"], ["main"]])
def test_bad_worker_count_is_refused_before_any_work(command, tmp_path, capsys):
    assert main(command + ["--workers", "0", "--out", str(tmp_path / "out")]) == 2
    assert "--workers 0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_main_job_export_is_the_same_from_one_process_or_two(real_database, tmp_path):
    # the main job exports its top scenes with forked workers: same files, bytes and order as one process
    from choreo.cli import _export_top
    from choreo.synthesis import SynthesisConfig, generate
    from choreo.spec import Vocabulary, load_scene

    db, graph, paths = real_database
    spec = EXAMPLES / "small" / "greeting.yaml"
    scene = load_scene(spec, Vocabulary.from_database(db))
    result = generate(scene, db, graph, paths, n=2, seed=3, config=SynthesisConfig(samples_per_cycle=200), workers=1)
    text = spec.read_text(encoding="utf-8")
    lists = []
    for w in (1, 2):
        out = tmp_path / f"w{w}"
        files = _export_top((result, db, paths, text, out), [(1, 1), (2, 0)], w)
        lists.append([p.relative_to(out) for p in files])
        assert sorted(files) == sorted(p for p in out.rglob("*") if p.is_file())  # every file listed, once
    assert lists[0] == lists[1]  # in the same order: scene by scene, BVH, GLB, GIF, PNG
    assert [p.parts[0] for p in lists[0]] == sorted(p.parts[0] for p in lists[0])
    assert [p.suffix for p in lists[0] if p.parts[0] == "top1"][-2:] == [".gif", ".png"]
    for rel in lists[0]:
        assert (tmp_path / "w1" / rel).read_bytes() == (tmp_path / "w2" / rel).read_bytes(), rel
