"""Discovering and describing the source files; loading them (T-pose, fps, units)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from choreo.config import data_path
from choreo.retarget import CANONICAL, source_points
from choreo.sources import (
    METRES_PER_UNIT, SourceError, cmu_pairs, describe, discover, load_source, tpose_frame_mask,
)

DATA = data_path()
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"motion data folder {DATA} not found")

#: Where each kind is staged (the code reads the kind from joint names, never from folders).
STAGED = {"cmu/mb/": "cmu_mb", "cmu/daz/": "cmu_daz", "cmu/amc2bvh_raw/": "cmu_amc_raw",
          "bandai_namco_nc/": "bandai", "assimp/": "boxing_21"}
IX = CANONICAL.index

TINY_BVH = """HIERARCHY
ROOT Root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 1 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 1 0 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
0 1 0 0 0 0 0 0 0
0 1 0 0 0 0 10 0 0
"""


@pytest.fixture(scope="module")
def files():
    return discover(DATA)


def _all_bvh(folder: Path) -> set[str]:
    out = set()
    for root, _, names in os.walk(folder):
        for n in names:
            if n.lower().endswith(".bvh"):
                out.add((Path(root) / n).relative_to(folder).as_posix())
    return out


def test_discover_finds_every_bvh_sorted_and_joins_the_manifest(files):
    rels = [f.rel_path for f in files]
    assert rels == sorted(rels)
    assert set(rels) == _all_bvh(DATA)
    manifest = (DATA / "MANIFEST.tsv").read_text(encoding="utf-8").splitlines()
    listed = {line.split("\t")[0] for line in manifest[1:] if line.strip()}
    for f in files:
        assert f.in_manifest == (f.rel_path in listed)
        assert f.path == DATA / f.rel_path
        if f.in_manifest:
            assert f.license and f.description


def test_every_staged_file_has_a_detected_kind(files):
    for f in files:
        assert f.error is None, (f.rel_path, f.error)
        expected = next(k for prefix, k in STAGED.items() if f.rel_path.startswith(prefix))
        assert f.kind == expected, f.rel_path
        assert f.metres_per_unit == METRES_PER_UNIT[f.kind]


def test_true_frame_rates(files):
    for f in files:
        if f.kind == "cmu_amc_raw":
            # The header states amc2bvh's default 0.033333 s; the CMU index says 120 fps.
            assert f.header_fps == 30.0 and f.fps == 120.0 and f.fps_from == "cmu index", f.rel_path
        elif f.kind in ("cmu_mb", "cmu_daz"):
            assert f.header_fps == 120.0 and f.fps == 120.0 and f.fps_from == "cmu index", f.rel_path
        elif f.kind == "bandai":
            assert f.fps == 30.0 and f.fps_from == "header"
        elif f.kind == "boxing_21":
            assert f.fps == 100.0 and f.fps_from == "header"
        assert f.trial is None or f.kind.startswith("cmu")
    assert load_source(next(f for f in files if f.kind == "cmu_amc_raw")).fps == 120.0


def test_licences(files):
    for f in files:
        assert f.commercial_ok == (f.kind != "bandai"), (f.rel_path, f.license)
        if f.kind == "bandai":
            assert "NC" in f.license


def test_converter_tpose_is_dropped_and_nothing_else(files):
    for f in files:
        m = load_source(f) if f.rel_path not in BROKEN else None
        if f.kind == "cmu_mb":
            assert f.tpose_frames == 1, f.rel_path
        elif f.kind == "cmu_daz":
            # T-pose plus the converter's blend out of it (bones turning ~25 deg per frame).
            assert 2 <= f.tpose_frames <= 6, (f.rel_path, f.tpose_frames)
        else:
            assert f.tpose_frames == 0, f.rel_path
        if m is None:
            continue
        assert m.n_frames == f.n_frames - f.tpose_frames
        pts = source_points(m, f.kind)
        assert not tpose_frame_mask(pts[:1])[0], f.rel_path
        if f.tpose_frames:
            from choreo.bvh import read_bvh

            raw = read_bvh(f.path, strict=False).to_motion()
            assert tpose_frame_mask(source_points(raw.slice(0, 1), f.kind))[0], f.rel_path


def test_units_give_human_sizes(files):
    """Hips above the feet (the standing leg) and head above the hips, in metres, per kind."""
    seen = set()
    for f in files:
        if f.kind in seen or f.rel_path in BROKEN:
            continue
        seen.add(f.kind)
        pts = source_points(load_source(f), f.kind) * f.metres_per_unit
        feet = [IX(n) for n in ("LeftFoot", "LeftToe", "RightFoot", "RightToe")]
        leg = np.median(pts[:, 0, 1] - pts[:, feet, 1].min(axis=1))
        trunk = np.median(pts[:, IX("Head_End"), 1] - pts[:, 0, 1])
        assert 0.75 <= leg <= 1.1, (f.kind, leg)
        assert 0.5 <= trunk <= 0.9, (f.kind, trunk)
    assert seen == set(STAGED.values())


def test_two_person_pairs_from_the_cmu_index(files):
    pairs = cmu_pairs(DATA / "cmu" / "cmu-mocap-index-text.txt")
    assert pairs["18_01"] == ("19_01", "A") and pairs["19_01"] == ("18_01", "B")
    assert pairs["33_02"] == ("34_02", "A") and "35_01" not in pairs
    keyed = {}
    for f in files:
        if f.pair_key:
            keyed.setdefault(f.pair_key, []).append(f)
    assert sorted(keyed) == ["18_01+19_01", "20_02+21_02", "22_07+23_07", "22_08+23_08",
                             "22_23+23_23", "22_24+23_24", "22_25+23_25"]
    for key, fs in keyed.items():
        assert sorted(f.performer for f in fs) == ["A", "B"]
        assert {f.kind for f in fs} == {"cmu_mb"}
    raw = next(f for f in files if f.rel_path == "cmu/amc2bvh_raw/018/18_01.bvh")
    assert raw.partner_trial == "19_01" and raw.performer == "A" and raw.pair_key is None  # partner not staged raw
    assert raw.duplicate_of == "cmu/mb/018/18_01.bvh"
    assert [f.rel_path for f in files if f.duplicate_of] == [raw.rel_path]


BROKEN = ("cmu/daz/009/09_10.bvh", "cmu/daz/007/07_12.bvh")


def test_broken_files_are_refused_with_their_names(files, tmp_path):
    by_path = {f.rel_path: f for f in files}
    with pytest.raises(SourceError, match="09_10.bvh: implausible motion"):
        load_source(by_path["cmu/daz/009/09_10.bvh"])  # caught by the generic check
    with pytest.raises(SourceError, match="07_12.bvh: refused after inspection"):
        load_source(by_path["cmu/daz/007/07_12.bvh"])
    shutil.copy(by_path["cmu/daz/007/07_12.bvh"].path, tmp_path / "renamed.bvh")  # by content
    with pytest.raises(SourceError, match="renamed.bvh: refused"):
        load_source(describe(tmp_path / "renamed.bvh", tmp_path))


def test_unknown_skeleton_and_broken_files_are_reported(tmp_path):
    (tmp_path / "odd").mkdir()
    (tmp_path / "odd" / "tiny.bvh").write_text(TINY_BVH)
    (tmp_path / "broken.bvh").write_text("HIERARCHY\nROOT x\n{\n")
    found = {f.rel_path: f for f in discover(tmp_path)}
    assert sorted(found) == ["broken.bvh", "odd/tiny.bvh"]
    tiny = found["odd/tiny.bvh"]
    assert tiny.kind == "unknown" and not tiny.commercial_ok and "not listed in MANIFEST" in tiny.license
    assert str(tmp_path / "odd" / "tiny.bvh") in tiny.error
    assert "Root, Arm, Arm_End" in tiny.error  # the joints it has
    assert "cmu_mb" in tiny.error and "LeftUpLeg" in tiny.error and "UpperArm_L" in tiny.error  # expected
    with pytest.raises(SourceError, match="unknown skeleton"):
        load_source(tiny)
    broken = found["broken.bvh"]
    assert broken.kind == "unknown" and "broken.bvh" in broken.error
    with pytest.raises(SourceError):
        load_source(broken)


def test_a_known_skeleton_works_wherever_it_lies(tmp_path, files):
    src = next(f for f in files if f.rel_path == "cmu/mb/018/18_01.bvh")
    (tmp_path / "new" / "place").mkdir(parents=True)
    shutil.copy(src.path, tmp_path / "new" / "place" / "handshake.bvh")
    f = describe(tmp_path / "new" / "place" / "handshake.bvh", tmp_path)
    assert f.kind == "cmu_mb" and f.error is None
    assert f.trial is None and f.fps == 120.0 and f.fps_from == "header"  # 0.0083333 s rounded
    assert f.tpose_frames == 1 and not f.in_manifest and not f.commercial_ok
    np.testing.assert_array_equal(load_source(f).rotations, load_source(src).rotations)


def test_no_data_folder_is_a_clear_error(tmp_path):
    with pytest.raises(SourceError, match="no such data folder"):
        discover(tmp_path / "missing")


@pytest.mark.parametrize("licence, commercial", [
    ("CC BY-NC 4.0", False), ("Attribution-NonCommercial 4.0 International", False),
    ("noncommercial research only", False), ("CC BY-NC-SA 4.0", False), ("non-commercial", False),
    ("not for commercial use", False), ("commercial use prohibited", False), ("research only", False),
    ("for research purposes only", False), ("no commercial use", False),
    ("CC BY 4.0", True), ("BSD-3-clause", True), ("free for all uses, no restrictions", True),
    ("CMU: free for research and commercial use; do not resell raw data", True),
])
def test_non_commercial_licences_are_recognised_however_spelled(licence, commercial):
    from choreo.sources import _license

    assert _license("cmu_mb", {"license": licence}) == (licence, commercial)


def _with_frame_time(files, folder: Path, frame_time: str) -> Path:
    """A copy of the real CMU take 18_01 in ``folder`` whose header says ``Frame Time: frame_time``."""
    text = next(f for f in files if f.rel_path == "cmu/mb/018/18_01.bvh").path.read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("Frame Time"))
    out = folder / "slow.bvh"
    out.write_text(text.replace(line, f"Frame Time: {frame_time}"))
    return out


def test_a_file_whose_frame_time_makes_it_last_hours_is_refused_before_loading(tmp_path, files, monkeypatch):
    # a 'Frame Time: 5000' would be resampled to ~20 million frames (16 GB): refused, named
    from choreo import sources

    src = next(f for f in files if f.rel_path == "cmu/mb/018/18_01.bvh")
    f = describe(_with_frame_time(files, tmp_path, "5000"), tmp_path)
    assert "slow.bvh" in f.error and "Frame Time" in f.error and "no capture rate" in f.error
    with pytest.raises(SourceError, match="Frame Time"):
        load_source(f)
    monkeypatch.setattr(sources, "MAX_SOURCE_SECONDS", 1.0)  # a real rate, but longer than the limit
    f = describe(src.path, DATA)
    assert "h of capture in one file" in f.error


def test_a_frame_rate_no_capture_has_is_refused(tmp_path, files):
    # 'Frame Time: 70' on a 137-row take: under the 3 h cap, but 288k frames at 30 fps (2.2 GB)
    f = describe(_with_frame_time(files, tmp_path, "70"), tmp_path)
    assert f.error and "no capture rate" in f.error and "Frame Time" in f.error
    fast = _with_frame_time(files, tmp_path, "0.00001")  # 100,000 frames a second
    assert "no capture rate" in describe(fast, tmp_path).error


def test_links_out_of_the_data_folder_are_listed_not_fatal(tmp_path, files):
    src = next(f for f in files if f.rel_path == "cmu/mb/018/18_01.bvh")
    (tmp_path / "data").mkdir()
    shutil.copy(src.path, tmp_path / "data" / "own.bvh")
    os.symlink(src.path, tmp_path / "data" / "linked.bvh")
    os.symlink(tmp_path / "data" / "own.bvh", tmp_path / "data" / "again.bvh")  # inside: the same take
    (tmp_path / "data" / "sub").mkdir()
    os.symlink(tmp_path / "data" / "sub", tmp_path / "data" / "loop")  # a linked folder
    shutil.copy(src.path, tmp_path / "data" / "sub" / "deep.bvh")
    os.symlink(tmp_path / "gone.bvh", tmp_path / "data" / "dangling.bvh")
    found = {f.rel_path: f for f in discover(tmp_path / "data")}
    assert found["own.bvh"].error is None and found["sub/deep.bvh"].error is None
    assert "outside the data folder" in found["linked.bvh"].error
    assert "loaded already" in found["again.bvh"].error
    assert all("loaded already" in f.error for r, f in found.items() if r.startswith("loop/"))
    assert "not a file" in found["dangling.bvh"].error


@pytest.mark.parametrize("manifest, says", [
    (b"path\tlicense\nx.bvh\n", "MANIFEST.tsv:2: 1 tab-separated fields"),
    (b"path\tlicense\nx.bvh\t\xff\xfe\n", "MANIFEST.tsv: not UTF-8 text"),
    (b"path\tlicense\nx.bvh\t" + b"a" * 200_000 + b"\n", "MANIFEST.tsv: not a readable table"),
    (None, "MANIFEST.tsv: cannot read it"),  # a folder of that name
])
def test_a_broken_manifest_is_a_source_error_naming_it(manifest, says, tmp_path):
    if manifest is None:
        (tmp_path / "MANIFEST.tsv").mkdir()
    else:
        (tmp_path / "MANIFEST.tsv").write_bytes(manifest)
    with pytest.raises(SourceError, match=says):
        discover(tmp_path)
