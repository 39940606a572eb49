"""Previews are valid GIF/MP4/PNG files of the promised size and frame count, showing what happens.

The real four-character scene of test_export.py (a captured handshake beside a composed punch
pair, three events) is rendered; pixel checks find the characters' colours where their
events are and the timeline cursor moving with time.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from choreo import preview
from choreo.export import character_colours, export_scene
from choreo.preview import (
    FFmpegNotFoundError, PreviewStyle, export_contact_sheet, export_gif, export_mp4, frame_indices, preview_frames,
    sheet_grid,
)
from test_export import demo_scene, tpose_scene  # the shared scenes (same folder; no package)

FFPROBE = shutil.which("ffprobe")


@pytest.fixture(scope="module")
def scene():
    from choreo import config
    from choreo.database import load_or_build
    data = config.data_path()
    if not data.is_dir():
        pytest.skip(f"motion data not found at {data}")
    return demo_scene(load_or_build(data, config.cache_path())[0])


@pytest.fixture(scope="module")
def gif(scene, tmp_path_factory):
    return export_gif(scene, tmp_path_factory.mktemp("gif") / "demo.gif")


def rgb(colour: str) -> np.ndarray:
    return np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])


def near(img: np.ndarray, colour: str, tol: int = 40) -> np.ndarray:
    """Pixels ``(H, W)`` within ``tol`` of ``colour`` on every channel."""
    return np.all(np.abs(img.astype(int) - rgb(colour)) < tol, axis=-1)


def test_frame_indices_sample_the_scene_clock():
    np.testing.assert_array_equal(frame_indices(180, 30, 15), np.arange(0, 180, 2))
    np.testing.assert_array_equal(frame_indices(181, 30, 15), np.arange(0, 181, 2))
    np.testing.assert_array_equal(frame_indices(5, 30, 30), np.arange(5))
    # 24 fps on a 30 fps clock: times k/24 up to (31-1)/30 = 1 s, frames round(k * 1.25).
    np.testing.assert_array_equal(frame_indices(31, 30, 24), np.rint(np.arange(25) * 1.25).astype(int))
    with pytest.raises(ValueError, match="at most the scene's 30"):
        frame_indices(10, 30, 60)


def test_the_camera_keeps_every_joint_of_everybody_in_view(scene):
    style = PreviewStyle()
    view = preview._View(scene, style)
    stage_h = style.height - round(style.height * style.timeline_height)
    centre, half = view.framing(style.width / stage_h, scene.fps)
    off = np.abs(view.screen - centre[None, :, None]) - half[None, :, None]  # (C, F, J, 2), <= 0 inside
    assert off.max() <= -style.margin + 1e-9
    np.testing.assert_allclose(half[:, 0] / half[:, 1], style.width / stage_h)
    # The framing moves smoothly: no jump of more than 5 cm a frame on this 6 s scene.
    assert np.abs(np.diff(centre, axis=0)).max() < 0.05 and np.abs(np.diff(half, axis=0)).max() < 0.05


def test_gif_has_a_frame_per_preview_time_of_the_promised_size(scene, gif):
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.size == (640, 480)
        assert im.n_frames == math.ceil(scene.n_frames / 2) == 90
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
        meta = json.loads(im.info["comment"])
    assert sum(durations) == pytest.approx(90 / 15 * 1000, abs=10)
    assert meta["spec"] == scene.metadata["spec"] and meta["database_key"] == scene.metadata["database_key"]
    assert meta["preview_fps"] == 15 and [e["id"] for e in meta["events"]] == ["e1", "e2", "e3"]


def test_gif_at_30_fps_shows_every_scene_frame(tmp_path):
    scene = tpose_scene(turn_deg=np.linspace(0, 90, 12))
    path = export_gif(scene, tmp_path / "t.gif", fps=30, style=PreviewStyle(width=320, height=240))
    with Image.open(path) as im:
        assert im.n_frames == 12 and im.size == (320, 240)


def test_frames_show_the_characters_and_a_cursor_that_moves_with_time(scene):
    style = PreviewStyle()
    frames = list(preview_frames(scene, 15, style))
    assert len(frames) == 90 and frames[0].shape == (480, 640, 3) and frames[0].dtype == np.uint8
    colours = character_colours(4)
    strip = round(480 * style.timeline_height)
    for k in (0, 45, 89):
        stage = frames[k][: 480 - strip]
        for c in colours:  # every character is on the stage at every time
            assert near(stage, c).sum() > 150, (k, c)
    # The cursor: the timeline's column of pure cursor red moves right as time goes on.
    xs = [np.flatnonzero(near(f[480 - strip:], style.cursor_colour, 8).sum(axis=0) > 10).mean() for f in frames]
    assert np.all(np.diff(xs) > 0)


def test_mp4_has_every_scene_frame(scene, tmp_path):
    if preview.ffmpeg_path() is None or FFPROBE is None:
        pytest.skip("ffmpeg/ffprobe not installed (Debian: apt-get install ffmpeg); MP4 export needs them")
    path = export_mp4(scene, tmp_path / "demo.mp4")
    out = subprocess.run([FFPROBE, "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                          "stream=nb_read_frames,width,height,codec_name:format_tags=comment", "-of", "json",
                          str(path)], capture_output=True, text=True, check=True)
    info = json.loads(out.stdout)
    stream = info["streams"][0]
    assert int(stream["nb_read_frames"]) == scene.n_frames == 180
    assert (stream["width"], stream["height"]) == (640, 480)
    assert json.loads(info["format"]["tags"]["comment"])["database_key"] == scene.metadata["database_key"]


def test_mp4_without_ffmpeg_says_how_to_get_it(monkeypatch, tmp_path):
    monkeypatch.setattr(preview, "ffmpeg_path", lambda: None)
    with pytest.raises(FFmpegNotFoundError, match="apt-get install ffmpeg"):
        export_mp4(tpose_scene(), tmp_path / "t.mp4")
    assert not (tmp_path / "t.mp4").exists()


def test_contact_sheet_has_one_panel_per_event_with_its_participants(scene, tmp_path):
    style = PreviewStyle()
    path = export_contact_sheet(scene, tmp_path / "sheet.png", style=style)
    rows, cols = sheet_grid(3, style)
    assert (rows, cols) == (1, 3)
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.size == (round(cols * style.panel_width * style.dpi), round(rows * style.panel_height * style.dpi))
        meta = json.loads(im.info["Description"])
        img = np.asarray(im.convert("RGB"))
    assert [e["id"] for e in meta["events"]] == ["e1", "e2", "e3"]
    colours = dict(zip(scene.characters, character_colours(4)))
    w = img.shape[1] // cols
    for i, ev in enumerate(scene.events):
        panel = img[:, i * w:(i + 1) * w]
        for name in scene.characters:
            seen = near(panel, colours[name], 30).sum()
            if name in ev["characters"]:
                assert seen > 300, (ev["id"], name, seen)  # drawn in full colour
            else:
                assert seen < 60, (ev["id"], name, seen)  # only pale, if at all


def test_contact_sheet_of_a_scene_without_events_is_refused(tmp_path):
    with pytest.raises(ValueError, match="no scripted events"):
        export_contact_sheet(tpose_scene(), tmp_path / "s.png")


def test_export_scene_writes_the_pictures(tmp_path):
    scene = tpose_scene(turn_deg=np.linspace(0, 90, 12))
    scene = type(scene)(scene.name, scene.characters, scene.motions,
                        [{"id": "e1", "verb": "turn", "characters": ["T"], "start_frame": 0, "stop_frame": 12,
                          "contact_frame": None}], scene.metadata)
    assert export_scene(scene, "png", tmp_path)[0].name == "tpose.png"
    gif = export_scene(scene, "gif", tmp_path / "p.gif")[0]
    with Image.open(gif) as im:
        assert im.n_frames == 6  # 12 frames at 30 fps shown at 15 fps


def test_labels_say_who_does_it_to_whom():
    punch = {"id": "jab", "verb": "punch", "characters": ["Mike", "John"], "objects": ["John"]}
    assert preview._who(punch) == "Mike -> John"
    assert (preview._tag(punch, "Mike"), preview._tag(punch, "John")) == ("punch", "hit")
    throw = {"id": "t", "verb": "throw", "characters": ["Ann", "Ben"], "objects": ["Ben"]}
    assert preview._tag(throw, "Ben") == "catch"
    bow = {"id": "b", "verb": "bow", "characters": ["Ann", "Ben"], "objects": []}
    assert preview._who(bow) == "Ann, Ben" and preview._tag(bow, "Ben") == "bow"


def test_labels_that_would_overlap_are_lifted_apart():
    x, y = np.array([0.0, 5.0, 100.0, 2.0]), np.array([10.0, 11.0, 10.0, 10.5])
    w, h = np.full(4, 40.0), np.full(4, 12.0)
    lift = preview._lift_apart(x, y, w, h)
    assert lift[0] == 0 and lift[2] == 0  # the lowest of a crowd stays; one far away stays
    bottoms = y + lift
    for i in range(4):
        for j in range(i + 1, 4):
            overlap_x = abs(x[i] - x[j]) < (w[i] + w[j]) / 2
            overlap_y = bottoms[i] < bottoms[j] + h[j] and bottoms[j] < bottoms[i] + h[i]
            assert not (overlap_x and overlap_y), (i, j)
