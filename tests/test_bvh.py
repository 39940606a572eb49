"""BVH parser and writer: hand-checked fixtures, every malformed-input rule, real files.

World positions in the fixture tests are worked out on paper (see each test's comments);
the real-data tests read ../shared/mocap through choreo.config.data_path().
"""

from __future__ import annotations

import csv
import inspect
import math
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from choreo import bvh as bvh_module
from choreo.bvh import BVHError, format_bvh, parse_bvh, read_bvh, write_bvh
from choreo.config import data_path
from choreo.rotations import qfrom_euler
from choreo.skeleton import Motion, Skeleton

# Any warning (numpy overflow, scipy gimbal lock, ...) escaping the parser is a failure.
pytestmark = pytest.mark.filterwarnings("error")

FIXTURES = Path(__file__).parent / "fixtures"
HAND = (FIXTURES / "three_joints_turn.bvh").read_text()
YXZ = (FIXTURES / "yxz_order_joint_positions.bvh").read_text()
DATA = data_path()
ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]

#: metres per file unit of each source kind (../shared/mocap/README.md, "Skeletons, units").
UNIT_M = {
    "cmu/mb": 0.0254 / 0.45,
    "cmu/amc2bvh_raw": 0.0254 / 0.45,
    "cmu/daz": 0.01,
    "bandai_namco_nc": 0.01,
    "assimp": 0.01,
}
needs_data = pytest.mark.skipif(not (DATA / "MANIFEST.tsv").exists(), reason=f"no motion data at {DATA}")


def edit(text: str, line: int, new: str | None = None, insert: bool = False) -> str:
    """``text`` with 1-based ``line`` replaced by ``new`` (deleted if None) or ``new`` inserted before it."""
    lines = text.split("\n")
    if insert:
        lines.insert(line - 1, new)
    elif new is None:
        del lines[line - 1]
    else:
        lines[line - 1] = new
    return "\n".join(lines)


def kind_of(rel: str) -> str:
    return next(k for k in UNIT_M if rel.startswith(k + "/"))


def positions_by_name(motion: Motion) -> dict[str, np.ndarray]:
    g = motion.global_positions()
    return {n: g[:, j] for j, n in enumerate(motion.skeleton.names)}


# --------------------------------------------------------------------------- hand-checked fixtures


def test_three_joint_fixture_world_positions_by_hand():
    b = parse_bvh(HAND, "three_joints_turn.bvh")
    assert b.skeleton.names == ("Base", "Arm", "Arm_End")
    assert b.skeleton.parents.tolist() == [-1, 0, 1]
    assert b.channels[1] == ("Zrotation", "Xrotation", "Yrotation") and b.channels[2] == ()
    assert b.frame_time == 0.25 and b.fps == 4.0 and b.data.shape == (5, 9)
    m = b.to_motion()
    assert m.rotations.shape == (5, 3, 4) and m.positions.shape == (5, 3, 3) and m.duration == 1.25
    g = m.global_positions()
    h = math.sqrt(3) / 2
    # Base slides along +X (0, 1, 2, 3, 3); Arm sits 2 above it; the End Site is 1 along the
    # Arm's local +X, which turns about Z by 0, 30, 60, 90 degrees: (cos a, sin a, 0).
    # Frame 4: the root turns 90 degrees about Y instead, taking local +X to world -Z.
    expected = np.array([
        [[0, 0, 0], [0, 2, 0], [1, 2, 0]],
        [[1, 0, 0], [1, 2, 0], [1 + h, 2.5, 0]],
        [[2, 0, 0], [2, 2, 0], [2.5, 2 + h, 0]],
        [[3, 0, 0], [3, 2, 0], [3, 3, 0]],
        [[3, 0, 0], [3, 2, 0], [3, 2, -1]],
    ])
    np.testing.assert_allclose(g, expected, atol=1e-12)


def test_yxz_order_and_position_channels_on_a_non_root_joint_by_hand():
    b = parse_bvh(YXZ, "yxz.bvh")
    assert b.skeleton.names == ("Pelvis", "Slider", "Slider_End")
    assert b.channels[1] == ("Xposition", "Yposition", "Zposition", "Yrotation", "Xrotation", "Zrotation")
    g = b.to_motion().global_positions()
    # The Slider's position channels *replace* its OFFSET (0 1 0): frame 0 -> (0, 1, 0), not (0, 2, 0).
    # Frame 1: R = Ry(90) Rx(90); Rx(90) takes the End Site's (0, 0, 1) to (0, -1, 0), Ry(90) keeps it.
    #          (the other order, Rx Ry, would give (1, 0, 0)).
    # Frame 2: R = Ry(90) Rz(90); Rz keeps (0, 0, 1), Ry(90) takes it to (1, 0, 0).
    expected = np.array([
        [[0, 0, 0], [0, 1, 0], [0, 1, 1]],
        [[0, 0, 5], [0.5, 1, 5], [0.5, 0, 5]],
        [[1, 0, 0], [1, 3, 0], [2, 3, 0]],
    ])
    np.testing.assert_allclose(g, expected, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_channel_rotations_are_intrinsic_in_file_order(order):
    rng = np.random.default_rng(7)
    angles = rng.uniform(-180, 180, size=(6, 3))
    text = (f"HIERARCHY\nROOT R\n{{\nOFFSET 0 0 0\nCHANNELS 3 {' '.join(a + 'rotation' for a in order)}\n"
            "End Site\n{\nOFFSET 0 0 1\n}\n}\nMOTION\nFrames: 6\nFrame Time: 0.1\n"
            + "\n".join(" ".join(f"{v:.9f}" for v in row) for row in angles) + "\n")
    q = parse_bvh(text).to_motion().rotations[:, 0]
    expected = Rotation.from_euler(order, np.round(angles, 9), degrees=True)  # upper case = intrinsic
    assert np.allclose(Rotation.from_quat(q).as_matrix(), expected.as_matrix(), atol=1e-12)
    assert np.allclose(np.abs(np.sum(q * qfrom_euler(order, np.round(angles, 9)), axis=-1)), 1.0)


def test_one_and_two_rotation_axes_per_joint():
    # Knee-like joints with a single axis and a two-axis joint: R = Rz(a) and R = Rx(b) Ry(c).
    text = ("HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\nJOINT K\n{\nOFFSET 1 0 0\n"
            "CHANNELS 2 Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 0 1\n}\n}\n}\n"
            "MOTION\nFrames: 2\nFrame Time: 0.1\n90 0 0\n0 90 90\n")
    g = parse_bvh(text).to_motion().global_positions()
    # Frame 0: Rz(90) takes K's offset (1,0,0) to (0,1,0); the End Site (0,0,1) is unchanged.
    # Frame 1: K's R = Rx(90) Ry(90): Ry(90) takes (0,0,1) to (1,0,0), Rx keeps it: End at (2,0,0).
    np.testing.assert_allclose(g, [[[0, 0, 0], [0, 1, 0], [0, 1, 1]], [[0, 0, 0], [1, 0, 0], [2, 0, 0]]],
                               atol=1e-12)


def test_arrays_are_read_only_and_shapes_agree():
    b = parse_bvh(HAND)
    with pytest.raises(ValueError):
        b.data[0, 0] = 1.0
    assert b.data.shape[1] == sum(len(c) for c in b.channels)
    assert len(b.channels) == len(b.skeleton)


# --------------------------------------------------------------------------- text variants that must parse


def same_bvh(a, b) -> bool:
    return (a.skeleton.same_as(b.skeleton, atol=0) and a.channels == b.channels and a.frame_time == b.frame_time
            and np.array_equal(a.data, b.data) and a.warnings == b.warnings)


@pytest.mark.parametrize("variant", [
    pytest.param(lambda t: t.replace("\n", "\r\n"), id="crlf"),
    pytest.param(lambda t: t.replace("\n", "\r"), id="cr-only"),
    pytest.param(lambda t: "\ufeff" + t, id="bom"),
    pytest.param(lambda t: "\ufeff" + t.replace("\n", "\r\n"), id="bom+crlf"),
    pytest.param(lambda t: t.replace("  ", "\t").replace(" ", "\t"), id="tabs"),
    pytest.param(lambda t: t.replace(" ", "   \t "), id="mixed-whitespace"),
    pytest.param(lambda t: t.replace("\n", "  \n"), id="trailing-spaces"),
    pytest.param(lambda t: t.replace("\n", "\n\n"), id="blank-lines"),
    pytest.param(lambda t: t.rstrip("\n"), id="no-final-newline"),
    pytest.param(lambda t: t.lower().replace("base", "Base").replace("arm", "Arm"), id="lower-case-keywords"),
    pytest.param(lambda t: t.replace("ROOT Base\n{", "ROOT Base {").replace("JOINT Arm\n  {", "JOINT Arm {")
                 .replace("End Site\n    {", "End Site {"), id="brace-on-name-line"),
    pytest.param(lambda t: t.replace("Frames: 5", "Frames:5").replace("Frame Time: ", "Frame  Time :\t"),
                 id="header-spacing"),
])
def test_text_variants_parse_the_same(variant):
    ref = parse_bvh(HAND, "f.bvh")
    text = variant(HAND)
    assert same_bvh(ref, parse_bvh(text, "f.bvh"))
    assert same_bvh(ref, parse_bvh(text.encode("utf-8"), "f.bvh"))


def test_crlf_and_bom_keep_error_line_numbers():
    bad = edit(HAND, 21, "2.0 0.0 0.0 0.0 0.0 0.0 60.0 0.0")
    for text in (bad, bad.replace("\n", "\r\n"), "\ufeff" + bad.replace("\n", "\r\n")):
        with pytest.raises(BVHError) as e:
            parse_bvh(text.encode("utf-8"), "f.bvh")
        assert e.value.line == 21 and "8 values on this row" in e.value.message


@needs_data
@pytest.mark.parametrize("rel", ["bandai_namco_nc/dataset-1/dataset-1_bow_active_001.bvh", "cmu/mb/018/18_01.bvh"])
def test_real_file_with_crlf_and_bom_parses_the_same(rel):
    raw = (DATA / rel).read_bytes()
    ref = parse_bvh(raw, rel)
    assert same_bvh(ref, parse_bvh(b"\xef\xbb\xbf" + raw.replace(b"\n", b"\r\n"), rel))


def test_joint_names_with_odd_characters_and_spaces():
    text = HAND.replace("JOINT Arm", "JOINT  mixamorig:Left\tArm|1 é日本-(x)").replace("ROOT Base", "ROOT Ba$e.0")
    b = parse_bvh(text)
    assert b.skeleton.names == ("Ba$e.0", "mixamorig:Left Arm|1 é日本-(x)", "mixamorig:Left Arm|1 é日本-(x)_End")
    again = parse_bvh(format_bvh(b.to_motion()))
    assert again.skeleton.names == b.skeleton.names


def star(children: list[tuple[str, int]]) -> str:
    """A root with one child joint per ``(name, number of End Sites)``, one frame of zeros."""
    out = ["HIERARCHY", "ROOT Base", "{", "  OFFSET 0 0 0", "  CHANNELS 3 Xposition Yposition Zposition"]
    for name, ends in children:
        out += [f"  JOINT {name}", "  {", "    OFFSET 0 1 0", "    CHANNELS 1 Zrotation"]
        out += ["    End Site", "    {", "      OFFSET 1 0 0", "    }"] * ends + ["  }"]
    n_ch = 3 + len(children)
    return "\n".join(out + ["}", "MOTION", "Frames: 1", "Frame Time: 0.1", " ".join(["0"] * n_ch)]) + "\n"


def test_duplicate_joint_names_get_a_suffix_and_a_warning():
    # Two joints named Arm under Base (the second one renamed Arm_2), and two End Sites under
    # one joint (Arm_2_End, then Arm_2_End_2).  Joint blocks start on lines 6, 15.
    b = parse_bvh(star([("Arm", 1), ("Arm", 2)]), "dup.bvh")
    assert b.skeleton.names == ("Base", "Arm", "Arm_End", "Arm_2", "Arm_2_End", "Arm_2_End_2")
    assert b.warnings == ("line 15: duplicate joint name 'Arm' renamed 'Arm_2'",
                          "line 23: duplicate joint name 'Arm_2_End' renamed 'Arm_2_End_2'")
    # The renamed skeleton writes and reads back under the same names, without warnings.
    again = parse_bvh(format_bvh(b.to_motion()))
    assert again.skeleton.names == b.skeleton.names and again.warnings == ()
    # A joint really called Arm_2 makes the duplicate take the next free suffix.
    names = parse_bvh(star([("Arm", 0), ("Arm_2", 0), ("Arm", 0), ("Arm", 0)])).skeleton.names
    assert names == ("Base", "Arm", "Arm_2", "Arm_3", "Arm_4")


# --------------------------------------------------------------------------- malformed input: one error type

# (id, text transform, strict, expected line, substring of the message)
MALFORMED = [
    ("missing-hierarchy", lambda t: edit(t, 1), 1, "expected HIERARCHY at the start of the file, found 'ROOT'"),
    ("missing-motion", lambda t: edit(t, 16), 16, "expected MOTION after the ROOT block (closed), found 'Frames:'"),
    ("motion-section-absent", lambda t: "\n".join(t.split("\n")[:15]), 15, "the MOTION section is missing"),
    ("hierarchy-only-keyword", lambda t: "HIERARCHY\n", 1, "the file ends before any ROOT joint"),
    ("motion-without-root", lambda t: "HIERARCHY\nMOTION\nFrames: 1\nFrame Time: 1\n1\n", 2,
     "MOTION before any ROOT joint"),
    ("missing-frames", lambda t: edit(t, 17), 17, "expected 'Frames: <value>', found 'Frame Time: 0.25'"),
    ("missing-frame-time", lambda t: edit(t, 18), 18, "expected 'Frame Time: <value>', found '0.0 0.0 0.0 0.0 0.0 0"),
    ("ends-before-frame-time", lambda t: "\n".join(t.split("\n")[:17]), 17,
     "the file ends where 'Frame Time:' was expected"),
    ("extra-close-brace", lambda t: edit(t, 16, "}", insert=True), 16,
     "unbalanced braces: '}' with no open joint block"),
    ("missing-close-brace", lambda t: edit(t, 14), 15,
     "unbalanced braces: MOTION while 1 joint block(s) are open (innermost: Base, opened on line 2)"),
    ("missing-close-brace-at-eof", lambda t: "\n".join(t.split("\n")[:14]), 14,
     "the file ends inside the block of Base (opened on line 2)"),
    ("missing-open-brace", lambda t: edit(t, 7), 7, "expected '{' to open JOINT Arm, found 'OFFSET'"),
    ("stray-open-brace", lambda t: edit(t, 9, "{", insert=True), 9, "unexpected '{'"),
    ("channels-after-child-joint", lambda t: edit(edit(t, 9), 13, "    CHANNELS 3 Zrotation Xrotation Yrotation",
                                                  insert=True), 13, "CHANNELS of Arm come after one of its child"),
    ("offset-after-child-joint", lambda t: edit(edit(t, 8), 13, "    OFFSET 0 2 0", insert=True), 13,
     "OFFSET of Arm comes after its child joints"),
    ("channel-count-vs-names", lambda t: edit(t, 9, "CHANNELS 4 Zrotation Xrotation Yrotation"), 9,
     "CHANNELS of Arm says 4 channels but lists 3"),
    ("channels-vs-row-length", lambda t: edit(t, 9, "CHANNELS 2 Zrotation Xrotation"), 19,
     "9 values on this row, but the CHANNELS lines declare 8"),
    ("short-data-row", lambda t: edit(t, 21, "2.0 0.0 0.0 0.0 0.0 0.0 60.0 0.0"), 21,
     "8 values on this row, but the CHANNELS lines declare 9"),
    ("long-data-row", lambda t: edit(t, 23, "3 0 0 0 0 90 0 0 0 7"), 23, "10 values on this row"),
    ("unknown-channel", lambda t: edit(t, 9, "CHANNELS 3 Zrotation Xrotation Wrotation"), 9,
     "unknown channel 'Wrotation' for Arm"),
    ("repeated-channel", lambda t: edit(t, 9, "CHANNELS 3 Zrotation Xrotation Zrotation"), 9,
     "a channel repeated in CHANNELS of Arm"),
    ("seven-channels", lambda t: edit(t, 9, "CHANNELS 7 Xposition Yposition Zposition Xrotation Yrotation "
                                      "Zrotation Xrotation"), 9, "lists 7 channels; a joint has at most 6"),
    ("channel-count-not-a-number", lambda t: edit(t, 9, "CHANNELS three Zrotation"), 9,
     "CHANNELS count 'three' of Arm is not a small whole number"),
    ("channel-count-huge", lambda t: edit(t, 9, "CHANNELS " + "9" * 5000), 9, "is not a small whole number"),
    ("channels-without-count", lambda t: edit(t, 9, "CHANNELS"), 9, "CHANNELS of Arm without a count"),
    ("second-channels", lambda t: edit(t, 9, "CHANNELS 0", insert=True), 10, "a second CHANNELS line for Arm"),
    ("second-offset", lambda t: edit(t, 8, "OFFSET 0 0 0", insert=True), 9, "a second OFFSET for Arm"),
    ("channels-in-end-site", lambda t: edit(t, 13, "CHANNELS 3 Zrotation Xrotation Yrotation", insert=True), 13,
     "CHANNELS inside an End Site"),
    ("joint-in-end-site", lambda t: edit(t, 13, "JOINT X", insert=True), 13, "JOINT inside an End Site"),
    ("end-site-without-offset", lambda t: edit(t, 12), 12, "Arm_End (opened on line 10) has no OFFSET"),
    ("end-without-site", lambda t: edit(t, 10, "End Sight"), 10, "expected 'End Site', found 'End Sight'"),
    ("text-after-end-site", lambda t: edit(t, 10, "End Site Tip"), 10, "unexpected 'Tip' after End Site"),
    ("offset-two-numbers", lambda t: edit(t, 8, "OFFSET 0.0 2.0"), 8, "OFFSET of Arm needs 3 numbers, found 2"),
    ("offset-not-a-number", lambda t: edit(t, 8, "OFFSET 0.0 two 0.0"), 8, "OFFSET of Arm: 'two' is not a number"),
    ("offset-nan", lambda t: edit(t, 8, "OFFSET 0.0 nan 0.0"), 8, "OFFSET of Arm: 'nan' is not a finite number"),
    ("offset-inf", lambda t: edit(t, 8, "OFFSET -inf 2 0"), 8, "OFFSET of Arm: '-inf' is not a finite number"),
    ("offset-overflow", lambda t: edit(t, 8, "OFFSET 1e999 2 0"), 8, "'1e999' is beyond the 1e+09 limit"),
    ("offset-huge", lambda t: edit(t, 12, "OFFSET 1e10 0 0"), 12, "OFFSET of Arm_End: '1e10' is beyond"),
    ("joint-without-name", lambda t: edit(t, 6, "JOINT"), 6, "JOINT without a name"),
    ("root-without-name", lambda t: edit(t, 2, "ROOT {"), 2, "ROOT without a name"),
    ("brace-inside-name", lambda t: edit(t, 6, "JOINT a } b"), 6, "a brace inside the name of JOINT 'a } b'"),
    ("joint-before-root", lambda t: edit(t, 2, "JOINT Base"), 2, "JOINT before ROOT"),
    ("second-root", lambda t: edit(t, 16, "ROOT Other\n{\nOFFSET 0 0 0\n}", insert=True), 16,
     "a second ROOT; choreo reads one skeleton per file"),
    ("joint-after-root-closed", lambda t: edit(t, 16, "JOINT Other", insert=True), 16,
     "JOINT outside the ROOT block"),
    ("offset-outside-joint", lambda t: edit(t, 2, "OFFSET 0 0 0", insert=True), 2, "OFFSET outside any joint block"),
    ("unknown-keyword", lambda t: edit(t, 6, "  JIONT Arm"), 6, "unexpected 'JIONT' in HIERARCHY"),
    ("second-hierarchy", lambda t: edit(t, 2, "HIERARCHY", insert=True), 2, "a second HIERARCHY section"),
    ("text-after-motion", lambda t: edit(t, 16, "MOTION now"), 16, "unexpected text after MOTION"),
    ("frames-absurd", lambda t: edit(t, 17, "Frames: 1000000000000"), 17, "is more than the 10000000-frame limit"),
    ("frames-astronomical", lambda t: edit(t, 17, "Frames: " + "9" * 40), 17, "-frame limit"),
    ("frames-too-many-strict", lambda t: edit(t, 17, "Frames: 6"), 17,
     "Frames: 6 (line 17) but the file has 5 rows of motion data (lines 19-23); 'choreo bvh info --lenient'"),
    ("frames-too-few-strict", lambda t: edit(t, 17, "Frames: 4"), 17, "Frames: 4 (line 17) but the file has 5 rows"),
    ("frames-zero", lambda t: edit(t, 17, "Frames: 0"), 17, "Frames: 0; a motion needs at least one frame"),
    ("frames-negative", lambda t: edit(t, 17, "Frames: -5"), 17, "Frames: '-5' is not a whole number"),
    ("frames-fraction", lambda t: edit(t, 17, "Frames: 5.0"), 17, "Frames: '5.0' is not a whole number"),
    ("frames-empty", lambda t: edit(t, 17, "Frames:"), 17, "Frames: '' is not a whole number"),
    ("no-rows", lambda t: "\n".join(t.split("\n")[:18]), 17, "Frames: 5 (line 17) but the file has 0 rows"),
    ("frame-time-zero", lambda t: edit(t, 18, "Frame Time: 0"), 18, "Frame Time 0 must be a positive number"),
    ("frame-time-negative", lambda t: edit(t, 18, "Frame Time: -0.25"), 18, "Frame Time -0.25 must be a positive"),
    ("frame-time-tiny", lambda t: edit(t, 18, "Frame Time: 1e-300"), 18, "must be a positive number of seconds"),
    ("frame-time-huge", lambda t: edit(t, 18, "Frame Time: 5e9"), 18, "between 1e-06 and 10000"),
    ("frame-time-text", lambda t: edit(t, 18, "Frame Time: fast"), 18, "Frame Time: 'fast' is not a number"),
    ("frame-time-unit", lambda t: edit(t, 18, "Frame Time: 0.25 s"), 18, "Frame Time: '0.25 s' is not a number"),
    ("frame-time-nan", lambda t: edit(t, 18, "Frame Time: NaN"), 18, "'NaN' is not a finite number"),
    ("data-nan", lambda t: edit(t, 20, "1.0 0.0 0.0 0.0 0.0 0.0 nan 0.0 0.0"), 20,
     "motion data: 'nan' is not a finite number (NaN or infinity)"),
    ("data-inf", lambda t: edit(t, 22, "3 0 0 0 0 0 -Infinity 0 0"), 22, "'-Infinity' is not a finite number"),
    ("data-overflow", lambda t: edit(t, 22, "3 0 0 0 0 0 1e999 0 0"), 22,
     "value 7 of the row: a number too large to represent"),
    ("data-huge", lambda t: edit(t, 23, "3 0 0 0 0 9e9 0 0 0"), 23, "value 6 of the row: 9e+09 is beyond"),
    ("data-word", lambda t: edit(t, 19, "0 0 0 0 0 0 zero 0 0"), 19, "motion data: 'zero' is not a number"),
    ("data-malformed-number", lambda t: edit(t, 19, "0 0 0 0 0 0 1.2.3 0 0"), 19, "'1.2.3' is not a number"),
    ("data-underscore", lambda t: edit(t, 19, "0 0 0 0 0 0 1_0 0 0"), 19, "'1_0' is not a number"),
    ("data-arabic-digit", lambda t: edit(t, 19, "0 0 0 0 0 0 \u0663 0 0"), 19, "is not a number"),
    ("data-comma-decimal", lambda t: edit(t, 19, "0 0 0 0 0 0 0,5 0 0"), 19, "'0,5' is not a number"),
    ("data-vertical-tab", lambda t: edit(t, 19, "0 0 0 0 0 0 0\x0b0 0"), 19, "character '\\x0b' in the motion"),
    ("data-control-byte", lambda t: edit(t, 19, "0 0 0 0 0 0 0 0 \x01"), 19, "binary data (byte 0x01) in the motion"),
    ("nul-in-name", lambda t: edit(t, 6, "JOINT A\x00rm"), 6, "binary data (byte 0x00) in a text format"),
    ("control-in-hierarchy", lambda t: edit(t, 4, "OFFSET 0 0 0 \x1b[2J"), 4, "binary data (byte 0x1b)"),
    ("lone-surrogate", lambda t: edit(t, 6, "JOINT A\ud800"), 6, "lone surrogate"),
]


@pytest.mark.parametrize("transform,line,message", [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_malformed_input_names_file_line_and_problem(transform, line, message):
    text = transform(HAND)
    with pytest.raises(BVHError) as e:
        parse_bvh(text, "bad.bvh")
    err = e.value
    assert (err.path, err.line) == ("bad.bvh", line), err
    assert message in err.message, err
    assert str(err) == f"bad.bvh:{line}: {err.message}"
    assert isinstance(err, ValueError)


# Problems that do not depend on the Frames: count are errors in lenient mode too.
@pytest.mark.parametrize("transform,line,message",
                         [m[1:] for m in MALFORMED if not m[0].startswith("frames-too")],
                         ids=[m[0] for m in MALFORMED if not m[0].startswith("frames-too")])
def test_malformed_input_is_also_an_error_when_lenient(transform, line, message):
    with pytest.raises(BVHError) as e:
        parse_bvh(transform(HAND), "bad.bvh", strict=False)
    assert e.value.line == line and message in e.value.message


@pytest.mark.parametrize("frames", [4, 6, 1, 1000])
def test_lenient_reads_every_row_and_says_so(frames):
    b = parse_bvh(edit(HAND, 17, f"Frames: {frames}"), "f.bvh", strict=False)
    assert np.array_equal(b.data, parse_bvh(HAND).data) and b.n_frames == 5
    assert b.warnings == (f"Frames: {frames} (line 17) but the file has 5 rows of motion data (lines 19-23); "
                          "read all 5",)


def test_absurd_frame_count_allocates_nothing():
    absurd = edit(HAND, 17, "Frames: 1000000000000")
    near_limit = edit(HAND, 17, "Frames: 9999999")  # under the limit: only compared with the 5 rows present
    tracemalloc.start()
    try:
        for text, strict in ((absurd, True), (absurd, False), (near_limit, True)):
            with pytest.raises(BVHError) as e:
                parse_bvh(text, "f.bvh", strict=strict)
            assert e.value.line == 17
        assert parse_bvh(near_limit, strict=False).n_frames == 5
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000, f"parsing a 500-byte file peaked at {peak} bytes"


@pytest.mark.parametrize("raw,line,message", [
    (b"", None, "the file is empty"),
    (b"   \n\t\r\n  ", None, "the file contains only whitespace"),
    (b"\xef\xbb\xbf", None, "the file is empty"),
    (b"\xef\xbb\xbf \n", None, "contains only whitespace"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", 1, "byte 0x89 is not UTF-8 text"),
    (b"HIERARCHY\nROOT a\n{\n\xff\xfe\n", 4, "byte 0xff is not UTF-8 text"),
    (b"HIERARCHY\r\nROOT a\r\n\xc3\x28", 3, "byte 0xc3 is not UTF-8 text"),
    ("HIERARCHY\nROOT a".encode("utf-16"), 1, "UTF-16 text; save it as UTF-8"),
    (b"PK\x03\x04\x14\x00\x06\x00", 1, "binary data (byte 0x03) in a text format"),
    (b"\x7fELF\x02\x01\x01", 1, "binary data (byte 0x7f)"),
])
def test_binary_junk_empty_and_whitespace(raw, line, message):
    with pytest.raises(BVHError) as e:
        parse_bvh(raw, "junk.bvh")
    assert e.value.line == line and message in e.value.message


def test_random_binary_junk_is_rejected():
    rng = np.random.default_rng(2024)
    for n in (1, 7, 100, 5000):
        for _ in range(25):
            with pytest.raises(BVHError):
                parse_bvh(rng.integers(0, 256, n, dtype=np.uint8).tobytes(), "junk.bvh")


def test_not_text_or_bytes_is_a_type_error():
    with pytest.raises(TypeError, match="str or bytes"):
        parse_bvh(10**12)  # bytes(10**12) would allocate a terabyte


def test_every_truncation_either_parses_whole_rows_or_raises():
    raw = HAND.encode()
    full = parse_bvh(raw)
    last_row = raw.rindex(b"\n", 0, len(raw) - 1) + 1
    for cut in range(len(raw)):
        try:
            b = parse_bvh(raw[:cut], "cut.bvh")
        except BVHError as e:
            assert e.path == "cut.bvh" and (e.line is None or 1 <= e.line <= 23)
            continue
        # Only a cut inside the last row's last number (or its trailing spaces) still reads.
        assert cut > last_row and b.data.shape == full.data.shape
        assert np.array_equal(b.data[:-1], full.data[:-1])


@needs_data
def test_real_file_truncated_at_random_points():
    rel = "bandai_namco_nc/dataset-1/dataset-1_bow_active_001.bvh"
    raw = (DATA / rel).read_bytes()
    rng = np.random.default_rng(11)
    n_lines = raw.count(b"\n")
    last_row = raw.rindex(b"\n", 0, len(raw) - 1) + 1
    for cut in rng.integers(0, last_row, 60):  # a cut inside the last number may still read
        with pytest.raises(BVHError) as e:
            parse_bvh(raw[:cut], rel)
        assert e.value.path == rel and 1 <= e.value.line <= n_lines


# --------------------------------------------------------------------------- limits, depth, recursion


def nested_joints(n: int) -> str:
    """``n`` JOINTs each inside the previous one: a chain of unit offsets along +X."""
    head = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    for k in range(1, n):
        head += [f"JOINT J{k}", "{", "OFFSET 1 0 0", "CHANNELS 1 Zrotation"]
    return "\n".join(head + ["}"] * n) + "\n"


def test_100000_nested_joints_give_a_clean_error():
    text = nested_joints(100_000)
    with pytest.raises(BVHError) as e:
        parse_bvh(text, "deep.bvh")
    # joint k (0-based) opens on line 2 + 4k: joint 4096 is the first one over the limit.
    assert e.value.line == 2 + 4 * bvh_module.MAX_JOINTS
    assert "more than 4096 joints" in e.value.message


def test_100000_open_braces_give_a_clean_error():
    with pytest.raises(BVHError) as e:
        parse_bvh("HIERARCHY\nROOT a\n" + "{\n" * 100_000, "braces.bvh")
    assert e.value.line == 4 and "unexpected '{'" in e.value.message


def test_deep_legal_chain_of_3000_joints_parses_writes_and_does_fk():
    n = 3000
    theta = 360.0 / n
    rows = "\n".join(" ".join([f"{theta * f:.12f}", "0", "0"] + [f"{theta:.12f}"] * (n - 1)) for f in range(2))
    text = nested_joints(n) + f"MOTION\nFrames: 2\nFrame Time: 0.5\n{rows}\n"
    old_limit = sys.getrecursionlimit()
    sys.setrecursionlimit(len(inspect.stack()) + 60)  # far below the chain's depth: no recursion allowed
    try:
        b = parse_bvh(text, "chain.bvh")
        m = b.to_motion()
        g = m.global_positions()
        written = format_bvh(m)
        again = parse_bvh(written, "chain2.bvh").to_motion().global_positions()
    finally:
        sys.setrecursionlimit(old_limit)
    assert len(b.skeleton) == n and b.skeleton.parents[-1] == n - 2
    # Every joint turns theta more than its parent, so the unit bones form a regular n-gon:
    # joint k is at sum_{i=0..k-1} (cos(i t + t0), sin(i t + t0)) with t0 the root's extra turn.
    t = np.radians(theta)
    for f, t0 in ((0, 0.0), (1, t)):
        i = np.arange(0, n - 1)[:, None]
        expected = np.concatenate([[[0, 0]], np.cumsum(np.hstack([np.cos(i * t + t0), np.sin(i * t + t0)]), 0)])
        np.testing.assert_allclose(g[f, :, :2], expected, atol=1e-6)
        # a regular polygon closes: the chain's far end is one bone away from its root
        assert abs(np.linalg.norm(g[f, -1]) - 1.0) < 1e-6
    np.testing.assert_allclose(again, g, atol=1e-5)
    assert len(written) < 40 * len(text)  # indentation is capped, so the text stays linear in depth


def test_joint_frame_limit(monkeypatch):
    monkeypatch.setattr(bvh_module, "MAX_FRAME_JOINTS", 14)  # 5 frames x 3 joints = 15
    with pytest.raises(BVHError) as e:
        parse_bvh(HAND, "f.bvh")
    assert e.value.line == 17 and "5 frames x 3 joints is more than the 14 joint-frames limit" in e.value.message


def test_file_size_limit(monkeypatch, tmp_path):
    monkeypatch.setattr(bvh_module, "MAX_FILE_BYTES", 100)
    p = tmp_path / "big.bvh"
    p.write_text(HAND)
    with pytest.raises(BVHError, match="more than the 100-byte limit") as e:
        read_bvh(p)
    assert e.value.path == str(p) and e.value.line is None
    with pytest.raises(BVHError, match="100-byte limit"):
        parse_bvh(HAND.encode(), "f.bvh")
    with pytest.raises(BVHError, match="100-byte limit"):
        parse_bvh(HAND, "f.bvh")


def test_read_bvh_errors_name_the_path(tmp_path):
    for p in (tmp_path / "missing.bvh", tmp_path):
        with pytest.raises(BVHError, match="cannot read the file") as e:
            read_bvh(p)
        assert e.value.path == str(p)
    with pytest.raises(BVHError, match="cannot read the file"):
        read_bvh("bad\x00name.bvh")
    p = tmp_path / "ok.bvh"
    p.write_bytes(HAND.encode())
    assert same_bvh(read_bvh(p), parse_bvh(HAND, str(p))) and read_bvh(p).path == str(p)


# --------------------------------------------------------------------------- writer: round trips


def canonical_like(rng: np.random.Generator, order: str, F: int = 40) -> Motion:
    """The agreed 26-joint canonical tree (metres, Y up, +Z forward) with random rotations.

    Every joint gets a random rotation each frame; for frames 0-5 the Euler angles in
    ``order`` sit exactly at gimbal lock (middle angle +-90 degrees); the Spine translates.
    """
    tree = [("Hips", -1, (0, 0, 0)), ("Spine", 0, (0, 0.1, 0)), ("Chest", 1, (0, 0.2, 0)),
            ("Neck", 2, (0, 0.25, 0)), ("Head", 3, (0, 0.1, 0.02)), ("Head_End", 4, (0, 0.2, 0))]
    for side, s in (("Left", 1), ("Right", -1)):
        tree += [(f"{side}Shoulder", 2, (s * 0.05, 0.2, 0)), (f"{side}Arm", None, (s * 0.12, 0, 0)),
                 (f"{side}ForeArm", None, (s * 0.28, 0, 0)), (f"{side}Hand", None, (s * 0.25, 0, 0)),
                 (f"{side}Hand_End", None, (s * 0.1, 0, 0))]
    for side, s in (("Left", 1), ("Right", -1)):
        tree += [(f"{side}UpLeg", 0, (s * 0.09, -0.05, 0)), (f"{side}Leg", None, (0, -0.42, 0)),
                 (f"{side}Foot", None, (0, -0.42, 0)), (f"{side}Toe", None, (0, -0.05, 0.13)),
                 (f"{side}Toe_End", None, (0, 0, 0.06))]
    names = [t[0] for t in tree]
    parents = [len_ - 1 if p is None else p for len_, (_, p, _) in enumerate(tree)]
    offsets = np.array([t[2] for t in tree], float)
    sk = Skeleton(tuple(names), np.array(parents), offsets)
    J = len(sk)
    q = rng.normal(size=(F, J, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    lock = rng.uniform(-180, 180, size=(6, J, 3))
    lock[:, :, 1] = np.where(np.arange(6)[:, None] % 2 == 0, 90.0, -90.0)
    q[:6] = qfrom_euler(order, lock)
    pos = np.broadcast_to(offsets, (F, J, 3)).copy()
    pos[:, 0] = np.cumsum(rng.normal(scale=0.02, size=(F, 3)), axis=0) + [0, 0.95, 0]
    pos[:, 1] += rng.normal(scale=0.03, size=(F, 3))
    return Motion(sk, q, pos, 30.0)


@pytest.mark.parametrize("order", ORDERS)
def test_canonical_like_round_trip_every_rotation_order(order):
    m = canonical_like(np.random.default_rng(ORDERS.index(order)), order)
    text = format_bvh(m, rotation_order=order.lower())
    b = parse_bvh(text, "rt.bvh")
    assert b.skeleton.names == m.skeleton.names
    assert np.array_equal(b.skeleton.parents, m.skeleton.parents)
    assert b.channels[0] == ("Xposition", "Yposition", "Zposition") + tuple(f"{a}rotation" for a in order)
    assert len(b.channels[1]) == 6 and len(b.channels[2]) == 3  # the translating Spine keeps position channels
    r = b.to_motion()
    assert r.fps == pytest.approx(30.0, rel=1e-9)
    err = np.abs(r.global_positions() - m.global_positions()).max()
    assert err <= 1e-4, f"{order}: joint positions differ by {err} m"
    inner = ~m.skeleton.leaves
    dot = np.abs(np.sum(r.rotations[:, inner] * m.rotations[:, inner], axis=-1))
    assert np.degrees(2 * np.arccos(np.clip(dot, 0, 1))).max() < 1e-4  # degrees, gimbal-lock frames included


def test_writer_keeps_leaf_names_and_moving_leaves():
    # A leaf not named <parent>_End, and an End-Site-named leaf that translates, both stay JOINTs.
    m = canonical_like(np.random.default_rng(5), "ZYX", F=8)
    names = list(m.skeleton.names)
    names[5] = "Crown"
    sk = Skeleton(tuple(names), m.skeleton.parents, m.skeleton.offsets)
    pos = m.positions.copy()
    pos[:, 10] += [[0.01, 0, 0]]  # LeftHand_End slides
    m2 = Motion(sk, m.rotations, pos, 30.0)
    b = parse_bvh(format_bvh(m2))
    assert b.skeleton.names == m2.skeleton.names
    assert len(b.channels[5]) == 3 and len(b.channels[10]) == 6 and b.channels[15] == ()
    assert np.abs(b.to_motion().global_positions() - m2.global_positions()).max() < 1e-5


def test_writer_on_hand_fixture_and_write_bvh(tmp_path):
    m = parse_bvh(HAND).to_motion()
    p = write_bvh(tmp_path / "out.bvh", m, "ZXY", decimals=8)
    assert p == tmp_path / "out.bvh" and [q.name for q in tmp_path.iterdir()] == ["out.bvh"]
    assert p.read_text() == format_bvh(m, "ZXY", 8)
    r = read_bvh(p).to_motion()
    np.testing.assert_allclose(r.global_positions(), m.global_positions(), atol=1e-7)
    assert r.fps == 4.0


def test_writer_rejects_what_would_not_read_back():
    m = parse_bvh(HAND).to_motion()
    sk = m.skeleton
    bad_names = [("Base", "Left  Arm", "x"), ("Base", " Arm", "x"), ("Base", "a { b", "x"), ("Base", "A\tB", "x")]
    for names in bad_names:
        with pytest.raises(ValueError, match="would not read back"):
            format_bvh(Motion(Skeleton(names, sk.parents, sk.offsets), m.rotations, m.positions, m.fps))
    nan = m.positions.copy()
    nan[2, 1, 0] = np.nan
    with pytest.raises(ValueError, match="positions contain NaN"):
        format_bvh(Motion(sk, m.rotations, nan, m.fps))
    with pytest.raises(ValueError, match="no frames"):
        format_bvh(m.slice(0, 0))
    with pytest.raises(ValueError, match="permutation of XYZ"):
        format_bvh(m, "XXY")
    with pytest.raises(ValueError, match="decimals"):
        format_bvh(m, decimals=0)


# --------------------------------------------------------------------------- real files


def manifest() -> list[dict]:
    with open(DATA / "MANIFEST.tsv", newline="") as f:
        return list(csv.DictReader(f, delimiter="\t"))


@needs_data
def test_every_real_file_parses_as_the_manifest_says():
    rows = manifest()
    assert len(rows) == len(list(DATA.rglob("*.bvh")))
    kinds = set()
    for row in rows:
        rel = row["path"]
        kinds.add(kind_of(rel))
        if rel == "assimp/Boxing_Toes.bvh":  # says Frames: 3069 but has 3070 rows
            with pytest.raises(BVHError, match="Frames: 3069 .* has 3070 rows"):
                read_bvh(DATA / rel)
            b = read_bvh(DATA / rel, strict=False)
            assert b.n_frames == 3070 and len(b.warnings) == 1
        else:
            b = read_bvh(DATA / rel)
            assert b.n_frames == int(row["frames"]) and b.warnings == (), rel
        assert sum(1 for c in b.channels if c) == int(row["joints"]), rel
        assert b.data.shape[1] == int(row["channels"]), rel
        assert b.frame_time == float(row["frame_time"]), rel
        # End Sites are exactly the joints without channels, all leaves
        assert all(bool(c) != (leaf and n.endswith("_End"))
                   for c, leaf, n in zip(b.channels, b.skeleton.leaves, b.skeleton.names)), rel
    assert kinds == set(UNIT_M)


def real_samples() -> list[str]:
    """The first and last file of every source kind (both performers' files for CMU mb)."""
    if not (DATA / "MANIFEST.tsv").exists():
        return []
    by_kind: dict[str, list[str]] = {}
    for row in manifest():
        by_kind.setdefault(kind_of(row["path"]), []).append(row["path"])
    return sorted({p for paths in by_kind.values() for p in (sorted(paths)[0], sorted(paths)[-1])})


@needs_data
@pytest.mark.parametrize("rel", real_samples())
def test_real_file_round_trip_within_a_tenth_of_a_millimetre(rel):
    src = read_bvh(DATA / rel, strict=False)
    m = src.to_motion()
    g = m.global_positions()
    own = "".join(c[0] for c in src.channels[1] if c.endswith("rotation"))
    unit = UNIT_M[kind_of(rel)]
    for order in sorted({own, "XYZ"}):
        b = parse_bvh(format_bvh(m, order), rel + ".rt")
        assert b.skeleton.names == src.skeleton.names and np.array_equal(b.skeleton.parents, src.skeleton.parents)
        r = b.to_motion()
        err_m = np.abs(r.global_positions() - g).max() * unit
        assert err_m <= 1e-4, f"{rel} ({order}): joint positions differ by {err_m:.2e} m"
        assert r.n_frames == m.n_frames and r.fps == pytest.approx(m.fps, rel=1e-8)


def test_a_pipe_is_refused_instead_of_read_forever(tmp_path):
    import os

    fifo = tmp_path / "pipe.bvh"
    os.mkfifo(fifo)
    with pytest.raises(BVHError, match="not a regular file"):
        read_bvh(fifo)
