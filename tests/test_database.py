"""The default database built from the real capture in ../shared/mocap."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from choreo import cache, config
from choreo.cli import main
from choreo.database import BuildOptions, load_or_build
from choreo.ground import ground_frames
from choreo.sources import discover

DATA = config.data_path()
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"motion data not found at {DATA}")


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("dbcache")


@pytest.fixture(scope="module")
def built(cache_dir):
    return load_or_build(DATA, cache_dir)


def test_every_file_is_loaded_or_listed_with_a_reason(built):
    db, report = built
    assert report["status"] == "built"
    info = db.info()
    loaded = {t["name"] for t in db.takes if not t["synthetic"]}
    failed = {e["file"] for e in info["errors"] if e["file"] != "annotations"}
    on_disk = {sf.rel_path for sf in discover(DATA)}
    assert loaded | failed == on_disk
    assert not loaded & failed
    assert all(e["reason"] for e in info["errors"])
    assert info["files"] == len(loaded)


def test_info_reports_the_issue_figures(built):
    db, _ = built
    info = json.loads(json.dumps(db.info()))  # JSON-clean
    for key in ("files", "frames", "fps", "seconds", "skeleton", "sources", "verbs", "pairs",
                "synthetic", "idle_seconds", "errors", "licences"):
        assert key in info, key
    assert info["fps"] == 30.0
    assert info["frames"] == db.n_frames == sum(t["stop"] - t["start"] for t in db.takes)
    assert abs(info["seconds"] - info["frames"] / 30.0) < 0.01
    assert info["skeleton"] == list(db.skeleton.names)
    assert set(info["sources"]) >= {"cmu_mb", "cmu_daz", "bandai", "boxing_21"}
    real_frames = sum(t["stop"] - t["start"] for t in db.takes if not t["synthetic"])
    assert sum(info["sources"].values()) == real_frames
    assert len(info["verbs"]) >= 12
    assert info["pairs"]["captured"] >= 7  # the seven staged CMU pairs
    assert info["idle_seconds"] > 60
    assert any("NON-COMMERCIAL" in lic.upper() or "NC" in lic for lic in info["licences"])


def test_every_attack_verb_has_responsive_clips(built):
    db, _ = built
    info = db.info()
    for verb in ("punch", "kick", "slash"):
        if verb in info["verbs"]:
            assert info["verbs"][verb].get("active", 0) > 0
            assert info["verbs"][verb].get("responsive", 0) > 0, verb
    synthetic = [c for c in db.clips if c["synthetic"]]
    assert synthetic and info["synthetic"]["clips"] == len(synthetic)
    assert info["pairs"]["composed"] > 0
    for c in synthetic:
        assert db.takes[c["take"]]["synthetic"]


def test_arrays_are_consistent(built):
    db, _ = built
    N = db.n_frames
    assert db.rotations.shape == (N, len(db.skeleton), 4)
    np.testing.assert_allclose(np.linalg.norm(db.rotations, axis=-1), 1.0, atol=1e-5)
    assert np.all(np.isfinite(db.root_positions))
    assert np.all(db.take_stop[:-1] == db.take_start[1:])
    assert np.all((db.clip_start >= db.take_start[db.clip_take]) & (db.clip_stop <= db.take_stop[db.clip_take]))
    for i, c in enumerate(db.clips):
        assert not db.idle[c["start"]:c["stop"]].any()
        j = db.clip_partner[i]
        if j >= 0:
            assert db.clip_partner[j] == i
    # the stored ground frame is what the ground module computes from the stored motion
    t = next(t for t in db.takes if t["kind"] == "cmu_mb")
    grot, gpos = db.motion(t["start"], t["stop"]).global_transforms()
    np.testing.assert_allclose(db.ground[t["start"]:t["stop"]], ground_frames(grot, gpos), atol=1e-6)


def test_second_build_loads_from_cache(built, cache_dir):
    db, _ = built
    again, report = load_or_build(DATA, cache_dir)
    assert report["status"] == "loaded"
    assert again.key == db.key
    np.testing.assert_allclose(again.rotations, db.rotations, atol=1e-6)
    np.testing.assert_array_equal(again.clip_start, db.clip_start)
    assert again.clips == db.clips


def test_corrupted_cache_is_reported_and_rebuilt(built, tmp_path):
    db, _ = built
    local = tmp_path / "c"
    shutil.copytree(cache.entry_dir(built[1]["cache_dir"], "database", db.key),
                    cache.entry_dir(local, "database", db.key))
    npz = cache.entry_dir(local, "database", db.key) / "arrays.npz"
    raw = bytearray(npz.read_bytes())
    raw[len(raw) // 3] ^= 0x55
    npz.write_bytes(bytes(raw))
    again, report = load_or_build(DATA, local)
    assert report["status"] == "built"
    assert "checksum" in report["cache_problem"]
    np.testing.assert_allclose(again.rotations, db.rotations, atol=1e-6)
    _, report = load_or_build(DATA, local)
    assert report["status"] == "loaded"


def test_noncommercial_data_can_be_left_out(tmp_path):
    db, _ = load_or_build(DATA, tmp_path, BuildOptions(include_noncommercial=False, synthesize_reactions=False))
    info = db.info()
    assert "bandai" not in info["sources"]
    assert not info["noncommercial_included"]
    assert all("NON-COMMERCIAL" not in lic.upper() for lic in info["licences"])
    assert all(t["commercial_ok"] for t in db.takes)


def test_cli_db_info_json(built, cache_dir, capsys):
    assert main(["db", "info", "--json", "--cache", str(cache_dir)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["frames"] == built[0].n_frames
    assert info["key"] == built[0].key


def test_cli_reports_a_missing_data_folder(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["db", "info", "--data", str(tmp_path / "nowhere"), "--cache", str(tmp_path)])
    assert e.value.code == 2
    assert "nowhere" in capsys.readouterr().err


def test_a_file_shorter_than_its_labels_loses_those_clips_and_absent_files_are_one_warning(tmp_path):
    # a user's folder with part of the default data, one file cut short: clips past its end
    # are left out (they ran into the next take), labels of files not there are one warning
    import shutil

    from choreo.annotations import load_annotations

    rel = "cmu/mb/018/18_01.bvh"
    labels = load_annotations().files[rel]
    lines = (DATA / rel).read_text().splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time")) + 1
    keep = 200  # source frames at 120 fps: 50 canonical frames
    lines[at - 2] = f"Frames: {keep}"
    (tmp_path / "data" / "cmu" / "mb" / "018").mkdir(parents=True)
    (tmp_path / "data" / rel).write_text("\n".join(lines[:at + keep]) + "\n")
    shutil.copy(DATA / "MANIFEST.tsv", tmp_path / "data" / "MANIFEST.tsv")
    db, _ = load_or_build(tmp_path / "data", tmp_path / "cache",
                          BuildOptions(synthesize_reactions=False, idle_clips=False))
    n = db.n_frames
    assert 0 < n < max(c.stop for c in labels.clips)
    assert all(c["stop"] <= n for c in db.clips)
    assert len(db.clips) == sum(c.stop <= n for c in labels.clips)
    assert any("runs past the last frame" in e["reason"] for e in db.errors)
    assert not any("no such file" in e["reason"] for e in db.errors)
    assert sum("labelled file(s) are not in this data folder" in w for w in db.warnings) == 1


@pytest.mark.parametrize("case, says", [
    ("empty", "it holds no .bvh files"), ("file", "is a file; pass --data"), ("cache", "cannot use the cache folder"),
])
def test_cli_data_and_cache_folders_that_cannot_work(case, says, tmp_path, capsys):
    data, cache_dir = tmp_path / "data", tmp_path / "cache"
    data.mkdir()
    if case == "file":
        data.rmdir()
        data.write_text("not a folder")
    if case == "cache":
        (data / "x.bvh").write_text("HIERARCHY\n")
        cache_dir.write_text("not a folder")
    with pytest.raises(SystemExit) as e:
        main(["db", "info", "--no-preprocess", "--data", str(data), "--cache", str(cache_dir)])
    assert e.value.code == 2
    assert says in capsys.readouterr().err
