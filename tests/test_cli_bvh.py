"""`choreo bvh info FILE [--json] [--lenient]`, in-process (choreo.cli.main) and as a command."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from choreo.bvh import read_bvh
from choreo.cli import main
from choreo.config import data_path

FIXTURES = Path(__file__).parent / "fixtures"
DATA = data_path()
PAIR = DATA / "cmu" / "mb" / "018" / "18_01.bvh"
BOXING = DATA / "assimp" / "Boxing_Toes.bvh"
needs_data = pytest.mark.skipif(not PAIR.exists(), reason=f"no motion data at {DATA}")

#: A BVH whose OFFSET on line 4 has two numbers.
BROKEN = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0\n"


def manifest_row(path: Path) -> dict:
    rel = path.relative_to(DATA).as_posix()
    with open(DATA / "MANIFEST.tsv", newline="") as f:
        return next(r for r in csv.DictReader(f, delimiter="\t") if r["path"] == rel)


def choreo_command() -> list[str]:
    """The installed ``choreo`` script beside this Python, else ``python -m choreo.cli``."""
    script = Path(sys.executable).with_name("choreo")
    return [str(script)] if script.exists() else [sys.executable, "-m", "choreo.cli"]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(choreo_command() + list(args), capture_output=True, text=True, timeout=120)


@needs_data
def test_info_json_on_a_real_file(capsys):
    assert main(["bvh", "info", str(PAIR), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    row = manifest_row(PAIR)
    assert len(info["joints"]) == int(row["joints"]) == 31
    assert info["joints"][:3] == ["Hips", "LHipJoint", "LeftUpLeg"] and "RThumb" in info["joints"]
    assert info["frames"] == int(row["frames"]) == 304
    assert info["channels"] == int(row["channels"]) and info["end_sites"] == 7
    assert info["frame_time"] == float(row["frame_time"])
    assert info["fps"] == pytest.approx(1 / float(row["frame_time"]), abs=1e-3)
    assert info["duration_s"] == pytest.approx(float(row["duration_s"]), abs=0.005)
    assert info["warnings"] == []


@needs_data
def test_info_text_on_a_real_file(capsys):
    assert main(["bvh", "info", str(PAIR)]) == 0
    out = capsys.readouterr().out
    b = read_bvh(PAIR)
    rows = {line.split("│")[1].strip(): line for line in out.splitlines() if line.count("│") >= 3}
    assert f"{sum(1 for c in b.channels if c)}:" in rows["joints"]
    assert all(n in out for n in b.skeleton.names if not n.endswith("_End"))
    assert str(b.n_frames) in rows["frames"]
    assert f"{round(b.fps, 4):g}" in rows["fps"] and "0.0083333" in rows["fps"]
    assert f"{b.n_frames * b.frame_time:.3f} s" in rows["duration"]


def test_info_on_the_hand_fixture(capsys):
    assert main(["bvh", "info", str(FIXTURES / "three_joints_turn.bvh"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["joints"], info["end_sites"], info["frames"], info["fps"], info["duration_s"]) == (
        ["Base", "Arm"], 1, 5, 4.0, 1.25)


def test_info_on_a_malformed_file(tmp_path, capsys):
    p = tmp_path / "broken.bvh"
    p.write_text(BROKEN)
    assert main(["bvh", "info", str(p)]) != 0
    captured = capsys.readouterr()
    assert f"{p}:4: OFFSET of Hips needs 3 numbers, found 2" in " ".join(captured.err.split())
    assert captured.out == ""
    assert main(["bvh", "info", str(p), "--json"]) != 0
    err = json.loads(capsys.readouterr().out)
    assert err["line"] == 4 and err["file"] == str(p) and "OFFSET of Hips needs 3 numbers" in err["error"]


def test_info_on_a_missing_file(tmp_path, capsys):
    assert main(["bvh", "info", str(tmp_path / "nope.bvh"), "--json"]) != 0
    err = json.loads(capsys.readouterr().out)
    assert "cannot read the file" in err["error"] and err["line"] is None


@needs_data
def test_lenient_flag_on_the_boxing_take(capsys):
    assert main(["bvh", "info", str(BOXING), "--json"]) != 0
    err = json.loads(capsys.readouterr().out)
    assert "Frames: 3069" in err["error"] and "3070 rows" in err["error"] and "--lenient" in err["error"]
    assert main(["bvh", "info", str(BOXING), "--json", "--lenient"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["frames"] == 3070 and info["fps"] == 100.0 and len(info["joints"]) == 21
    assert len(info["warnings"]) == 1 and "3069" in info["warnings"][0]


@needs_data
def test_info_as_a_command(tmp_path):
    ok = run("bvh", "info", str(PAIR), "--json")
    assert ok.returncode == 0, ok.stderr
    info = json.loads(ok.stdout)
    assert (len(info["joints"]), info["frames"]) == (31, 304)
    text = run("bvh", "info", str(PAIR))
    assert text.returncode == 0 and "304" in text.stdout and "2.533 s" in text.stdout
    p = tmp_path / "broken.bvh"
    p.write_text(BROKEN)
    bad = run("bvh", "info", str(p))
    assert bad.returncode != 0 and bad.stdout == ""
    assert f"{p}:4:" in bad.stderr and "needs 3 numbers" in bad.stderr
    assert "Traceback" not in bad.stderr



def test_names_and_messages_that_look_like_markup_are_printed_as_text(tmp_path, capsys):
    p = tmp_path / "markup.bvh"
    p.write_text(BROKEN.replace("Hips", "[/x]"))
    assert main(["bvh", "info", str(p)]) != 0
    assert "OFFSET of [/x] needs 3 numbers" in capsys.readouterr().err
    p.write_text(BROKEN.replace("OFFSET 0 0", "OFFSET 0 0 0\nCHANNELS 1 Xposition").replace("Hips", "[/x]"))
    assert main(["bvh", "info", str(p)]) == 0
    assert "[/x]" in capsys.readouterr().out


def test_a_joint_without_channels_is_listed_but_end_sites_are_not(capsys):
    # tests/fixtures/channels0.bvh: Root -> Mid (CHANNELS 0) -> Arm -> End Site
    assert main(["bvh", "info", str(FIXTURES / "channels0.bvh"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["joints"] == ["Root", "Mid", "Arm"] and info["end_sites"] == 1
