"""`choreo generate`, `rank`, `export` and `main` on bad arguments, unwritable places and damaged
candidate folders: a one-line error naming the file or argument (exit 2), checked before the
work where it can be, nothing half-written left behind, and the inputs untouched."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from choreo import config
from choreo.cli import _clear_outputs, main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
GREETING = str(EXAMPLES / "small" / "greeting.yaml")
pytestmark = pytest.mark.skipif(not config.data_path().is_dir(), reason="motion data not found")


def _exit_code(args) -> int:
    try:
        return main(args)
    except SystemExit as e:  # argparse and early checks exit
        return int(e.code)


@pytest.mark.parametrize("args, says", [
    (["generate", GREETING, "-n", "2", "--seed", "-1"], "--seed: -1: give 0 or more"),
    (["generate", GREETING, "-n", "0"], "-n: 0: give between 1 and 1,000,000"),
    (["generate", GREETING, "-n", "2", "--samples", "0"], "--samples: 0"),
    (["main", "-n", "-3"], "-n: -3"),
    (["main", "--top", "0"], "--top: 0: give between 1 and 100"),
    (["main", "--top", "-1"], "--top: -1"),
])
def test_bad_counts_are_refused_before_any_work(args, says, tmp_path, capsys):
    assert _exit_code(args + ["--out", str(tmp_path / "out")]) == 2
    assert says in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", [["generate", GREETING, "-n", "2"], ["main", "-n", "2"]])
def test_an_out_that_cannot_be_a_folder_is_refused_before_any_work(command, tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    for out, says in ((afile, "is a file; give a folder"), (afile / "sub", "cannot create the folder")):
        assert _exit_code(command + ["--workers", "1", "--out", str(out)]) == 2
        assert says in capsys.readouterr().err
    assert afile.read_text() == "mine"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """Three generated candidates of the small greeting scene."""
    out = tmp_path_factory.mktemp("gen") / "greeting"
    assert main(["generate", GREETING, "-n", "3", "--seed", "1", "--samples", "200", "--workers", "1",
                 "--out", str(out)]) == 0
    return out


def test_export_paths_that_cannot_be_written(folder, tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    (tmp_path / "dir.glb").mkdir()
    cases = [("bvh", tmp_path / "a.bvh", "one file per character"),
             ("bvh", afile, "is a file, not a folder"),
             ("glb", afile / "x.glb", "is a file, not a folder"),
             ("glb", tmp_path / "dir.glb", "is a folder"),
             ("glb", tmp_path / "b.bvh", "a .bvh path for a GLB export"),
             ("png", tmp_path / "c.gif", "a .gif path for a PNG export"),
             ("glb", tmp_path / "d.gltf", "a .gltf path for a GLB export"),
             ("png", tmp_path / "e.jpg", "a .jpg path for a PNG export")]
    for fmt, out, says in cases:
        assert _exit_code(["export", str(folder), "--scene", "0", "--format", fmt, "--out", str(out)]) == 2, out
        assert says in capsys.readouterr().err, out
    assert afile.read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "dir.glb"]  # nothing made, no .tmp left
    assert not any((tmp_path / "dir.glb").iterdir())


def test_export_sidecar_holds_the_scene_as_yaml(folder, tmp_path):
    from choreo.spec import check_spec

    assert main(["export", str(folder), "--scene", "1", "--format", "bvh", "--out", str(tmp_path)]) == 0
    sidecar = json.loads(next(tmp_path.glob("*.json")).read_text())
    text = sidecar["spec"]
    assert text.startswith("version: 1\nname: greeting\n")
    scene, problems = check_spec(text, {"bow": {"single": 1}, "wave": {"single": 1}, "call": {"single": 1},
                                        "raise_hands": {"single": 1}, "respond": {"single": 1},
                                        "guide": {"single": 1}, "jump": {"single": 1}, "bye": {"single": 1}})
    assert problems == [] and scene.name == "greeting"


def _damaged(folder: Path, tmp_path: Path, name: str, damage) -> Path:
    d = tmp_path / name
    shutil.copytree(folder, d)
    damage(d)
    return d


def _npz_without(d: Path, key: str, cut: int | None = None) -> None:
    with np.load(d / "candidates.npz") as z:
        arrays = {k: z[k] for k in z.files}
    if cut is None:
        del arrays[key]
    else:
        arrays[key] = arrays[key][:cut]
    np.savez(d / "candidates.npz", **arrays)


DAMAGE = {
    "truncated npz": (lambda d: (d / "candidates.npz").write_bytes((d / "candidates.npz").read_bytes()[:300]),
                      "candidates.npz: not a readable candidates file"),
    "empty npz": (lambda d: (d / "candidates.npz").write_bytes(b""), "candidates.npz: not a readable"),
    "pickled npz": (lambda d: (d / "candidates.npz").write_bytes(b"\x80\x04garbage" * 50), "candidates.npz"),
    "summary a list": (lambda d: (d / "summary.json").write_text("[1, 2]"), "expected a JSON object"),
    "summary binary": (lambda d: (d / "summary.json").write_bytes(b"\xb7\xff\x00"), "summary.json: not readable"),
    "summary cut": (lambda d: (d / "summary.json").write_text((d / "summary.json").read_text()[:200]),
                    "summary.json: not readable as JSON"),
    "no scene": (lambda d: (d / "summary.json").write_text(json.dumps(
        {k: v for k, v in json.loads((d / "summary.json").read_text()).items() if k != "scene"})),
        "summary.json: missing scene"),
    "no placement": (lambda d: _npz_without(d, "placement"), "missing the arrays placement"),
    "short arrays": (lambda d: _npz_without(d, "start_time", cut=1), "start_time has 1 rows"),
    "fewer metrics": (lambda d: (d / "summary.json").write_text(json.dumps(
        {**json.loads((d / "summary.json").read_text()),
         "metrics": json.loads((d / "summary.json").read_text())["metrics"][:1]})), "1 metric records"),
}


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_damaged_candidate_folders_name_the_file(case, folder, tmp_path, capsys):
    damage, says = DAMAGE[case]
    d = _damaged(folder, tmp_path, "copy", damage)
    before = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in d.iterdir() if p.is_file()}
    for args in (["rank", str(d)], ["export", str(d), "--scene", "0", "--format", "glb", "--out", str(tmp_path)]):
        assert _exit_code(args) == 2, args
        err = capsys.readouterr().err
        assert says in " ".join(err.split()), err  # (rich wraps long lines)
    assert before == {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in d.iterdir() if p.is_file()}


def test_a_broken_timing_file_does_not_block_ranking(folder, tmp_path, capsys):
    d = _damaged(folder, tmp_path, "copy", lambda d: (d / "timing.json").write_text("not json"))
    assert main(["rank", str(d), "--top", "2", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["top"]) == 2


def test_one_candidate_is_ranked(tmp_path, capsys):
    out = tmp_path / "one"
    assert main(["generate", GREETING, "-n", "1", "--samples", "200", "--workers", "1", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["rank", str(out), "--json"]) == 0
    record = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert [t["index"] for t in record["top"]] == [0]


def test_generating_again_removes_the_rankings_of_the_earlier_candidates(folder, tmp_path):
    d = _damaged(folder, tmp_path, "copy", lambda d: None)
    assert main(["rank", str(d), "--top", "2"]) == 0
    assert (d / "ranking.png").exists() and (d / "rank_divrank.json").exists()
    assert main(["generate", GREETING, "-n", "2", "--samples", "200", "--workers", "1", "--out", str(d)]) == 0
    assert not (d / "ranking.png").exists() and not list(d.glob("rank_*.json"))


def test_earlier_top_folders_are_cleared_unless_they_hold_other_files(tmp_path):
    ours, theirs = tmp_path / "top1", tmp_path / "top2"
    for d in (ours, theirs):
        d.mkdir()
        (d / "scene_0009.glb").write_bytes(b"glb")
        (d / "scene_0009_Anna.bvh").write_text("bvh")
    (theirs / "notes.txt").write_text("mine")
    assert _clear_outputs([ours, theirs, tmp_path / "top3"]) == [theirs]
    assert not ours.exists()
    assert sorted(p.name for p in theirs.iterdir()) == ["notes.txt", "scene_0009.glb", "scene_0009_Anna.bvh"]


@pytest.mark.parametrize("weights, says", [
    ("collision=1,collision=9", "collision is given twice"),
    ("preference=1", "names among"),  # preferences come with the ranking API only
    ("spatial_energy=0,temporal_energy=0,residual_spatial=0,residual_temporal=0,collision=0,diversity=0",
     "every weight is 0"),
])
def test_weights_that_cannot_mean_what_they_say_are_refused(weights, says, tmp_path, capsys):
    assert _exit_code(["rank", str(tmp_path), "--weights", weights]) == 2
    assert says in capsys.readouterr().err


@pytest.mark.parametrize("args", [["db", "info", "--cache", ""], ["db", "info", "--data", ""],
                                  ["generate", GREETING, "--out", ""], ["main", "--out", ""], ["rank", ""]])
def test_empty_paths_are_refused_not_taken_for_the_defaults(args, capsys):
    # --cache '' fell back to the project's own cache (and pruned it), --out '' to the current folder
    assert _exit_code(args) == 2
    assert "an empty path" in capsys.readouterr().err


def test_huge_weights_are_refused(tmp_path, capsys):
    assert _exit_code(["rank", str(tmp_path), "--weights", "collision=1e300"]) == 2
    assert "from 0 to 1e+06" in capsys.readouterr().err


def test_a_metric_that_cannot_be_ranked_names_the_summary(folder, tmp_path, capsys):
    def nan(d):
        rec = json.loads((d / "summary.json").read_text())
        rec["metrics"][1]["spatial_energy"] = float("nan")
        (d / "summary.json").write_text(json.dumps(rec))
    d = _damaged(folder, tmp_path, "copy", nan)
    assert _exit_code(["rank", str(d)]) == 2
    assert "summary.json: its metrics cannot be ranked" in " ".join(capsys.readouterr().err.split())
