"""Pictures of a scene: an animated GIF or MP4 preview, and a PNG contact sheet of its events.

The preview shows every character as a coloured stick figure with its name over its head,
seen by an orthographic 3/4 camera that keeps everybody in view, over a floor grid with
the figures' shadows; a timeline strip at the bottom has one lane per character with the
scripted events as bars (contacts as diamonds), the time cursor, and the events happening now
highlighted and named above the picture.  The contact sheet has one panel per event at its
contact frame (or its middle frame when it has none), framed on the event's participants.

Camera
------
A fixed view direction for the whole scene (so the floor grid never turns): horizontal
screen axis along the direction the characters' roots spread most
(:func:`choreo.render.side_axis`, so two people facing each other are seen side by side),
turned by ``azimuth_deg`` for a 3/4 view and flipped, if needed, so that the characters face
the camera more than they turn their backs, then tilted down by ``elevation_deg``.  Only
the framing moves: its centre follows the bounding box of every joint of every character,
smoothed over ``follow_seconds``; its size is the running maximum of what that smoothed
centre needs, smoothed again with a window no longer than the maximum's, so nobody ever
leaves the picture.

Inputs are :class:`choreo.export.SceneMotion` scenes (world metres, Y up, 30 fps).  Drawing
uses a private :class:`matplotlib.figure.Figure` on the Agg canvas, one figure for all
frames (artists updated with ``set_data``), never pyplot, so it works without a display.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from .export import SceneMotion, character_colours, scene_metadata
from .render import side_axis
from .rotations import qrot

__all__ = [
    "PreviewStyle", "Camera", "FFmpegNotFoundError", "fit_camera", "frame_indices", "preview_frames",
    "export_gif", "export_mp4", "export_contact_sheet", "sheet_grid", "ffmpeg_path",
]

_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PreviewStyle:
    """Sizes and colours of the previews.

    ``width``/``height`` in pixels (even numbers: H.264 needs them); ``timeline_height`` the
    fraction of the height given to the timeline strip; ``margin`` (m) kept around the
    characters; ``min_height`` (m) the smallest height of world shown, so a single still
    character is not blown up; ``follow_seconds`` the camera's smoothing time.  Contact sheet
    panels are ``panel_width`` x ``panel_height`` inches at ``dpi``, ``columns`` per row.
    """

    width: int = 640
    height: int = 480
    dpi: int = 100
    elevation_deg: float = 20.0
    azimuth_deg: float = 30.0
    margin: float = 0.35
    min_height: float = 2.3
    follow_seconds: float = 1.0
    timeline_height: float = 0.25
    line_width: float = 2.4
    head_size: float = 8.0  # points, the head's disc
    font_size: float = 8.0
    background: str = "white"
    floor_colour: str = "#dcdcdc"
    shadow_colour: str = "#c8c8c8"
    cursor_colour: str = "#d62728"
    text_colour: str = "#222222"
    faded_alpha: float = 0.25  # characters not taking part in a contact sheet panel's event
    panel_width: float = 3.2
    panel_height: float = 3.0
    columns: int = 3


class Camera(NamedTuple):
    """An orthographic camera: unit world vectors ``(3,)`` for screen x, screen y and depth."""

    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray

    def project(self, p: np.ndarray) -> np.ndarray:
        """Screen coordinates ``(..., 2)`` in metres of world points ``(..., 3)``."""
        return np.stack([p @ self.right, p @ self.up], axis=-1)

    def depth(self, p: np.ndarray) -> np.ndarray:
        """Distance ``(...)`` in metres along the view direction (larger is farther)."""
        return p @ self.forward


class FFmpegNotFoundError(RuntimeError):
    """MP4 export needs the ``ffmpeg`` program, which is not on the PATH."""


def ffmpeg_path() -> str | None:
    """The ``ffmpeg`` executable on the PATH, or ``None``."""
    return shutil.which("ffmpeg")


def fit_camera(scene: SceneMotion, positions: np.ndarray | None = None, style: PreviewStyle = PreviewStyle(),
               characters: Sequence[int] | None = None, frames: slice = slice(None)) -> Camera:
    """The camera for ``characters`` (indices, default all) over scene ``frames`` (module docstring).

    ``positions (C, F, J, 3)`` world metres when already computed.  When the roots hardly
    spread (under 0.1 m standard deviation along their main axis: one character standing),
    the side axis is the characters' mean left-right axis, so the 3/4 view is of their front.
    """
    pos = scene.world_positions() if positions is None else positions
    chars = list(range(len(scene.characters))) if characters is None else list(characters)
    parents = scene.motions[0].skeleton.parents
    fronts = np.concatenate([qrot(scene.motions[c].rotations[frames, 0], _Z) for c in chars])  # (n, 3)
    front = fronts.sum(axis=0) * np.array([1.0, 0.0, 1.0])
    ground = np.concatenate([pos[c, frames, 0][:, [0, 2]] for c in chars])
    spread = np.linalg.svd(ground - ground.mean(axis=0), compute_uv=False)[0] / math.sqrt(len(ground))
    if spread >= 0.1 or np.linalg.norm(front) < 1e-9:
        h = side_axis([(pos[c, frames], parents, "k", scene.characters[c]) for c in chars])
    else:
        h = np.cross(-front / np.linalg.norm(front), _Y)  # looking at their front, their left on the right
    a = math.radians(style.azimuth_deg)
    right = np.array([h[0] * math.cos(a) + h[2] * math.sin(a), 0.0, -h[0] * math.sin(a) + h[2] * math.cos(a)])
    look = np.cross(_Y, right)  # horizontal view direction: camera at -look, looking along +look
    if front @ look > 0:  # more backs than faces: look from the other side
        right, look = -right, -look
    e = math.radians(style.elevation_deg)
    forward = math.cos(e) * look - math.sin(e) * _Y
    up = math.cos(e) * _Y + math.sin(e) * look
    return Camera(right, up, forward)


def frame_indices(n_frames: int, scene_fps: float, fps: float) -> np.ndarray:
    """Scene frames ``(K,)`` shown by a preview at ``fps``: times ``k / fps`` up to the last frame.

    ``K = floor((n_frames - 1) * fps / scene_fps) + 1``; frame ``k`` of the preview shows the
    scene frame nearest to ``k / fps`` seconds.
    """
    if not (math.isfinite(fps) and 0 < fps <= scene_fps):
        raise ValueError(f"preview fps must be more than 0 and at most the scene's {scene_fps:g}, got {fps}")
    k = int(math.floor((n_frames - 1) * fps / scene_fps + 1e-9))
    return np.minimum(np.rint(np.arange(k + 1) * scene_fps / fps).astype(int), n_frames - 1)


# --------------------------------------------------------------------------- scene geometry


class _View:
    """Everything about a scene that does not change between pictures, projected once."""

    def __init__(self, scene: SceneMotion, style: PreviewStyle, positions: np.ndarray | None = None,
                 camera: Camera | None = None):
        self.scene = scene
        self.style = style
        self.colours = character_colours(len(scene.characters))
        pos = scene.world_positions() if positions is None else positions  # (C, F, J, 3)
        self.positions = pos
        self.camera = cam = fit_camera(scene, pos, style) if camera is None else camera
        sk = scene.motions[0].skeleton
        names = sk.names
        head, head_end = sk.index("Head"), sk.index("Head_End")
        # Bones as polyline pieces separated by NaN; the head is a disc, not a bone.
        bones = [(int(sk.parents[j]), j) for j in range(1, len(sk)) if j != head_end]
        idx = np.array([[p, j, -1] for p, j in bones]).ravel()  # (3B,)
        screen = cam.project(pos)  # (C, F, J, 2)
        ground = pos * np.array([1.0, 0.0, 1.0])
        shadow = cam.project(ground)
        self.body = self._pieces(screen, idx)  # (C, F, 3B, 2)
        self.shadow = self._pieces(shadow, idx)
        self.head = (screen[:, :, head] + screen[:, :, head_end]) / 2  # (C, F, 2)
        top = pos[:, :, head_end] + np.array([0.0, 0.12, 0.0])
        self.label = cam.project(top)  # (C, F, 2), names go above the heads
        self.depth = cam.depth(pos[:, :, 0])  # (C, F)
        self.screen = screen
        self.names = names
        # Floor grid: 1 m lines over the ground the scene covers, plus room around it.
        lo = np.floor(ground.reshape(-1, 3).min(axis=0) - 3.0)
        hi = np.ceil(ground.reshape(-1, 3).max(axis=0) + 3.0)
        xs, zs = np.arange(lo[0], hi[0] + 1), np.arange(lo[2], hi[2] + 1)
        seg = [[(x, 0.0, lo[2]), (x, 0.0, hi[2])] for x in xs] + [[(lo[0], 0.0, z), (hi[0], 0.0, z)] for z in zs]
        self.grid = cam.project(np.array(seg))  # (L, 2, 2)

    @staticmethod
    def _pieces(xy: np.ndarray, idx: np.ndarray) -> np.ndarray:
        out = xy[:, :, np.where(idx < 0, 0, idx)]
        out[:, :, idx < 0] = np.nan
        return out

    def box(self, chars: Sequence[int], frame: int) -> tuple[np.ndarray, np.ndarray]:
        """Screen box ``(lo (2,), hi (2,))`` of the characters' joints and name labels at ``frame``."""
        pts = np.concatenate([self.screen[list(chars), frame].reshape(-1, 2),
                              self.label[list(chars), frame].reshape(-1, 2)])
        return pts.min(axis=0), pts.max(axis=0)

    def label_fraction(self, width_px: float, longest: int) -> float:
        """Half the width of a ``longest``-character name label over half the picture width.

        Bold sans-serif glyphs average about 0.62 em; labels are centred on their character,
        so a view whose half width is ``need / (1 - fraction)`` keeps them inside.
        """
        half_px = 0.5 * 0.62 * self.style.font_size * longest * self.style.dpi / 72.0
        return min(0.45, half_px / (width_px / 2.0))

    def framing(self, aspect: float, fps: float, label_fraction: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Per scene frame the view's centre ``(F, 2)`` and half size ``(F, 2)`` in metres.

        ``aspect`` = picture width / height.  Centre: the box of every joint (and name label)
        smoothed over ``follow_seconds``; half size: what that centre needs plus the margin
        (widened by ``1 / (1 - label_fraction)`` for the labels' width, :meth:`label_fraction`),
        as a running maximum over ``6 sigma`` smoothed with ``sigma`` (truncated at 3 sigma), so
        the smoothed size never falls below the need at any frame.
        """
        st = self.style
        pts = np.concatenate([self.screen, self.label[:, :, None]], axis=2)  # (C, F, J+1, 2)
        lo = pts.min(axis=(0, 2))
        hi = pts.max(axis=(0, 2))  # (F, 2)
        sigma = max(st.follow_seconds * fps / 2.0, 1e-6)
        centre = gaussian_filter1d((lo + hi) / 2, sigma, axis=0, mode="nearest", truncate=3.0)
        need = np.maximum(hi - centre, centre - lo) + st.margin  # (F, 2)
        need[:, 0] /= 1.0 - label_fraction
        half_h = np.maximum(need[:, 1], need[:, 0] / aspect)
        half_h = maximum_filter1d(half_h, size=int(6 * sigma) + 1, mode="nearest")
        half_h = gaussian_filter1d(half_h, sigma, mode="nearest", truncate=3.0)
        half_h = np.maximum(half_h, st.min_height / 2)
        return centre, np.stack([half_h * aspect, half_h], axis=-1)


class _Stage:
    """The stick figures of a scene drawn on one axes; :meth:`show` moves them to a frame."""

    def __init__(self, ax, view: _View):
        st = view.style
        self.ax, self.view = ax, view
        ax.set_axis_off()
        ax.set_facecolor(st.background)
        ax.add_collection(LineCollection(view.grid, colors=st.floor_colour, linewidths=0.8, zorder=0))
        self.shadows, self.bodies, self.heads, self.labels = [], [], [], []
        for c, (name, colour) in enumerate(zip(view.scene.characters, view.colours)):
            (sh,) = ax.plot([], [], color=st.shadow_colour, lw=st.line_width * 0.8, solid_capstyle="round",
                            zorder=1)
            (bd,) = ax.plot([], [], color=colour, lw=st.line_width, solid_capstyle="round",
                            solid_joinstyle="round", zorder=3)
            (hd,) = ax.plot([], [], "o", color=colour, ms=st.head_size, zorder=3)
            lb = ax.annotate(name, (0.0, 0.0), xytext=(0, 3), textcoords="offset points", ha="center",
                             va="bottom", color=colour, fontsize=st.font_size, fontweight="bold", zorder=6,
                             annotation_clip=False, clip_on=True)
            self.shadows.append(sh)
            self.bodies.append(bd)
            self.heads.append(hd)
            self.labels.append(lb)

    def show(self, frame: int, faded: Sequence[int] = (), tags: Sequence[str] | None = None) -> None:
        """Pose every character at scene ``frame``; ``faded`` ones drawn pale, ``tags`` after names."""
        v, st = self.view, self.view.style
        order = np.argsort(-v.depth[:, frame], kind="stable")  # far first
        for rank, c in enumerate(order):
            alpha = st.faded_alpha if c in faded else 1.0
            self.shadows[c].set_data(v.shadow[c, frame, :, 0], v.shadow[c, frame, :, 1])
            self.shadows[c].set_alpha(alpha)
            z = 3 + rank * 0.01
            for artist, data in ((self.bodies[c], v.body[c, frame]), (self.heads[c], v.head[c, frame][None])):
                artist.set_data(data[:, 0], data[:, 1])
                artist.set_zorder(z)
                artist.set_alpha(alpha)
            lb = self.labels[c]
            lb.xy = tuple(v.label[c, frame])
            name = v.scene.characters[c]
            lb.set_text(f"{name}: {tags[c]}" if tags is not None and tags[c] else name)
            lb.set_alpha(alpha)

    def frame_to(self, centre: np.ndarray, half: np.ndarray) -> None:
        self.ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
        self.ax.set_ylim(centre[1] - half[1], centre[1] + half[1])

    def spread_labels(self, renderer, which: Sequence[int]) -> None:
        """Raise the labels ``which`` that would overlap (:func:`_lift_apart`), after :meth:`frame_to`."""
        if len(which) < 2:
            return
        for lb in self.labels:
            lb.xyann = (0, 3)
        boxes = [self.labels[c].get_window_extent(renderer) for c in which]
        x = np.array([(b.x0 + b.x1) / 2 for b in boxes])
        y = np.array([b.y0 for b in boxes])
        w = np.array([b.width for b in boxes])
        h = np.array([b.height for b in boxes])
        lift = _lift_apart(x, y, w, h) * 72.0 / self.ax.figure.dpi  # display pixels -> points
        for c, dy in zip(which, lift):
            self.labels[c].xyann = (0, 3 + dy)


def _lift_apart(x: np.ndarray, y: np.ndarray, w: np.ndarray, h: np.ndarray) -> np.ndarray:
    """How far to raise each label (same units as ``h``) so that no two overlap: labels centred at
    ``x`` with their bottoms at ``y`` (y up), ``w`` wide and ``h`` tall; the lowest stays, each
    next one goes up until it clears those already placed.  Two people side by side in a group
    bow had their names written over each other."""
    lift = np.zeros(len(x))
    placed: list[int] = []
    for i in np.argsort(y, kind="stable"):
        bottom = y[i]
        moved = True
        while moved:
            moved = False
            for j in placed:
                jb = y[j] + lift[j]
                if abs(x[i] - x[j]) < (w[i] + w[j]) / 2 and bottom < jb + h[j] and jb < bottom + h[i]:
                    bottom = jb + h[j] + 1e-9
                    moved = True
        lift[i] = bottom - y[i]
        placed.append(int(i))
    return lift


def _event_frame(ev: dict) -> int:
    """The frame that shows an event: its contact, else its middle."""
    if ev["contact_frame"] is not None:
        return int(ev["contact_frame"])
    return (int(ev["start_frame"]) + int(ev["stop_frame"]) - 1) // 2


def _who(ev: dict) -> str:
    """The event's participants, ``Mike -> John`` when it has objects (who does it to whom)."""
    objects = list(ev.get("objects") or ())
    if not objects:
        return ", ".join(ev["characters"])
    return ", ".join(c for c in ev["characters"] if c not in objects) + " -> " + ", ".join(objects)


#: What an event's object does, as its panel tag says it (the subjects' tag is the verb).
_OBJECT_TAGS = {"punch": "hit", "kick": "hit", "slash": "hit", "throw": "catch", "comfort": "comforted"}


def _tag(ev: dict, name: str) -> str:
    return _OBJECT_TAGS.get(ev["verb"], ev["verb"]) if name in (ev.get("objects") or ()) else ev["verb"]


class _Timeline:
    """One lane per character with the events as bars, contacts as diamonds, and a time cursor."""

    def __init__(self, ax, view: _View):
        st, scene = view.style, view.scene
        self.ax, self.fps = ax, scene.fps
        C = len(scene.characters)
        lane = {n: C - 1 - c for c, n in enumerate(scene.characters)}  # first character on top
        ax.set_xlim(0.0, max(scene.duration, 1.0 / scene.fps))
        ax.set_ylim(-0.6, C - 0.4)
        ax.set_yticks(range(C))
        ax.set_yticklabels(list(reversed(scene.characters)), fontsize=st.font_size * 0.9)
        for tick, colour in zip(ax.get_yticklabels(), reversed(view.colours)):
            tick.set_color(colour)
            tick.set_fontweight("bold")
        ax.tick_params(axis="x", labelsize=st.font_size * 0.85, length=2, pad=1)
        ax.tick_params(axis="y", length=0, pad=2)
        ax.set_xlabel("seconds", fontsize=st.font_size * 0.85, labelpad=1)
        for side in ("top", "right", "left"):
            ax.spines[side].set_visible(False)
        ax.grid(axis="x", color="#eeeeee", lw=0.6)
        ax.set_axisbelow(True)
        self.bars: list[list[Rectangle]] = []
        self.events = scene.events
        for ev in scene.events:
            s, e = ev["start_frame"] / scene.fps, ev["stop_frame"] / scene.fps
            rects = []
            for name in ev["characters"]:
                y = lane[name]
                colour = view.colours[scene.characters.index(name)]
                r = Rectangle((s, y - 0.32), e - s, 0.64, facecolor=colour, edgecolor="black", lw=0.0,
                              alpha=0.35, zorder=2)
                ax.add_patch(r)
                t = ax.text(s + 0.03, y, f"{ev['id']} {ev['verb']}", fontsize=st.font_size * 0.8, va="center",
                            ha="left", color=st.text_colour, zorder=4, clip_on=True)
                t.set_clip_path(r)
                rects.append(r)
                if ev["contact_frame"] is not None:
                    ax.plot([ev["contact_frame"] / scene.fps], [y], "D", color="black", ms=3.5, zorder=5)
            ys = [lane[n] for n in ev["characters"]]
            if ev["contact_frame"] is not None and len(ys) > 1:
                k = ev["contact_frame"] / scene.fps
                ax.plot([k, k], [min(ys), max(ys)], color="black", lw=0.7, zorder=3)
            self.bars.append(rects)
        self.active = np.zeros(len(scene.events), bool)

    def show(self, active: np.ndarray) -> None:
        """Highlight the ``active`` events ``(E,)`` bool."""
        for i in np.flatnonzero(active != self.active):
            for r in self.bars[i]:
                r.set_alpha(0.8 if active[i] else 0.35)
                r.set_linewidth(1.2 if active[i] else 0.0)
        self.active = active.copy()


class _TimelinePicture:
    """The timeline strip as pixels: one rendering per set of active events, the cursor drawn in.

    Only the cursor moves every frame and the set of active events changes only at event
    boundaries, so the strip (whose tick labels are most of a full redraw's cost) is drawn
    once per set and the cursor is painted into a copy as a 2-pixel column.
    """

    def __init__(self, view: _View, width: int, height: int):
        st = view.style
        self.fig = Figure(figsize=(width / st.dpi, height / st.dpi), dpi=st.dpi, facecolor=st.background)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0.1, 0.3, 0.87, 0.62))
        self.strip = _Timeline(ax, view)
        self.ax, self.size = ax, (height, width)
        self.cache: dict[bytes, np.ndarray] = {}
        self.colour = np.rint(np.array(to_rgb(st.cursor_colour)) * 255).astype(np.uint8)
        self.fps = view.scene.fps

    def picture(self, frame: int, active: np.ndarray) -> np.ndarray:
        key = np.packbits(active).tobytes() if active.size else b""
        if key not in self.cache:
            self.strip.show(active)
            self.cache[key] = _draw(self.canvas, self.size)
            self.lo, self.hi = self.ax.transData.transform([(0.0, self.ax.get_ylim()[0]),
                                                            (0.0, self.ax.get_ylim()[1])])[:, 1]
        img = self.cache[key].copy()
        x = int(round(self.ax.transData.transform((frame / self.fps, 0.0))[0]))
        H = self.size[0]
        r0, r1 = H - int(round(self.hi)), H - int(round(self.lo))
        img[max(r0, 0):min(r1, H), max(x - 1, 0):x + 1] = self.colour
        return img


def _draw(canvas: FigureCanvasAgg, size: tuple[int, int]) -> np.ndarray:
    """Render ``canvas`` and return its pixels ``(H, W, 3)`` uint8 (read-only), checking the size."""
    from PIL import Image

    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    if rgba.shape[:2] != size:
        raise RuntimeError(f"the canvas is {rgba.shape[1]} x {rgba.shape[0]} pixels, not the {size[1]} x "
                           f"{size[0]} asked for; use sizes that are whole multiples of 1/dpi inch")
    # Pillow drops the alpha channel in one pass; numpy's copy of the strided RGB view went
    # element by element (1.8 ms for a 960 x 460 stage, a sixth of a GIF frame's time)
    return np.asarray(Image.frombuffer("RGBA", (size[1], size[0]), rgba, "raw", "RGBA", 0, 1).convert("RGB"))


# --------------------------------------------------------------------------- animated previews


def _status(scene: SceneMotion, frame: int, active: np.ndarray) -> str:
    parts = []
    for i in np.flatnonzero(active):
        ev = scene.events[i]
        k = ev["contact_frame"]
        hit = k is not None and abs(frame - k) <= 2
        parts.append(f"{ev['id']} {ev['verb']}: {_who(ev)}" + ("  -- contact" if hit else ""))
    return "   |   ".join(parts)


class _Lettering:
    """Text painted onto rendered pixels with Pillow, in matplotlib's own fonts (DejaVu).

    Every animated frame has a clock, a status line and a label per character; drawn by
    matplotlib they were half of a GIF's time (its glyphs are rasterized again at every draw),
    with Pillow a few hundredths of that.
    """

    def __init__(self, style: PreviewStyle):
        from matplotlib.font_manager import FontProperties, findfont
        from PIL import ImageFont

        px = max(1, int(round(style.font_size * style.dpi / 72.0)))
        self.bold = ImageFont.truetype(findfont(FontProperties(weight="bold")), px)
        self.mono = ImageFont.truetype(findfont(FontProperties(family="monospace")), px)
        self.points = style.dpi / 72.0  # pixels per typographic point

    def paint(self, pixels: np.ndarray, texts: Sequence[tuple[str, tuple[float, float], str, object, str]]
              ) -> np.ndarray:
        """``pixels`` ``(H, W, 3)`` with ``texts`` ``(text, (x, y) pixels from the top left,
        colour, font, Pillow anchor)`` drawn in order; returns a new array."""
        from PIL import Image, ImageDraw

        img = Image.fromarray(pixels)
        draw = ImageDraw.Draw(img)
        for text, xy, colour, font, anchor in texts:
            if text:
                draw.text(xy, text, fill=colour, font=font, anchor=anchor)
        return np.asarray(img)


def preview_frames(scene: SceneMotion, fps: float = 15.0, style: PreviewStyle = PreviewStyle()
                   ) -> Iterator[np.ndarray]:
    """The preview's pictures, ``(height, width, 3)`` uint8 RGB, one per :func:`frame_indices` entry.

    The picture is the stage (one figure, its artists moved with ``set_data`` every frame; its
    texts painted by :class:`_Lettering`) above the timeline strip (:class:`_TimelinePicture`);
    each picture is a fresh array.
    """
    idx = frame_indices(scene.n_frames, scene.fps, fps)
    if style.width % 2 or style.height % 2 or style.width < 64 or style.height < 64:
        raise ValueError(f"preview size must be even and at least 64 x 64 pixels, got {style.width} x {style.height}")
    view = _View(scene, style)
    strip_h = int(round(style.height * style.timeline_height))
    stage_h = style.height - strip_h
    fig = Figure(figsize=(style.width / style.dpi, stage_h / style.dpi), dpi=style.dpi, facecolor=style.background)
    canvas = FigureCanvasAgg(fig)
    main = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    stage = _Stage(main, view)
    for lb in stage.labels:  # painted afterwards, with the clock and the status line
        lb.set_visible(False)
    strip = _TimelinePicture(view, style.width, strip_h)
    letters = _Lettering(style)
    lift = 3 * letters.points  # labels sit 3 points above the head
    clock_xy = (0.01 * style.width, (1 - 0.985) * stage_h)
    status_xy = (0.01 * style.width, (1 - 0.935) * stage_h)
    longest = max(len(n) for n in scene.characters) + 2 + max(
        [len(_tag(e, n)) for e in scene.events for n in e["characters"]], default=0)
    centre, half = view.framing(style.width / stage_h, scene.fps, view.label_fraction(style.width, longest))
    starts = np.array([e["start_frame"] for e in scene.events], dtype=int)
    stops = np.array([e["stop_frame"] for e in scene.events], dtype=int)
    members = [[scene.characters.index(n) for n in e["characters"]] for e in scene.events]
    for f in idx:
        f = int(f)
        active = (starts <= f) & (f < stops)
        tags = [""] * len(scene.characters)
        for i in np.flatnonzero(active):
            for c in members[i]:
                t = _tag(scene.events[i], scene.characters[c])
                tags[c] = f"{tags[c]}, {t}" if tags[c] else t
        stage.show(f, tags=tags)
        stage.frame_to(centre[f], half[f])
        pixels = _draw(canvas, (stage_h, style.width))
        at = main.transData.transform(view.label[:, f])  # (C, 2) display pixels, y up
        words = [lb.get_text() for lb in stage.labels]
        size = np.array([letters.bold.getbbox(t)[2:] if t else (0, 0) for t in words], float)
        up = _lift_apart(at[:, 0], at[:, 1] + lift, size[:, 0], size[:, 1] + 2)
        texts = [(t, (x, stage_h - y - lift - u), colour, letters.bold, "md")
                 for t, (x, y), u, colour in zip(words, at, up, view.colours)]
        texts += [(f"{scene.name}   t = {f / scene.fps:6.2f} s / {scene.duration:.2f} s   frame {f}", clock_xy,
                   style.text_colour, letters.mono, "la"),
                  (_status(scene, f, active), status_xy, style.cursor_colour, letters.bold, "la")]
        yield np.concatenate([letters.paint(pixels, texts), strip.picture(f, active)])


def _palette_image(style: PreviewStyle, colours: Sequence[str]):
    """A 256-colour palette: every colour the preview draws, blended with the background in steps.

    Anti-aliased edges are blends of a line's colour with what is behind it, which is mostly the
    background; a fixed palette also keeps colours from flickering between GIF frames.
    """
    from PIL import Image

    base = [style.text_colour, "#000000", style.floor_colour, style.shadow_colour, style.cursor_colour,
            "#888888", "#eeeeee", *colours]
    rgb = np.unique(np.array([to_rgb(c) for c in base]), axis=0)  # (B, 3) in 0..1
    bg = np.array(to_rgb(style.background))
    steps = 256 // len(rgb)
    t = np.linspace(0.0, 1.0, steps)[:, None, None]
    ramp = ((1 - t) * rgb[None] + t * bg).reshape(-1, 3)  # (steps * B, 3)
    pal = np.zeros((256, 3))
    pal[: len(ramp)] = ramp
    pal[len(ramp):] = bg
    img = Image.new("P", (1, 1))
    img.putpalette(np.rint(pal * 255).astype(np.uint8).ravel().tolist())
    return img


def _gif_durations(n: int, fps: float) -> list[int]:
    """Per-frame delays in ms, multiples of 10 (GIF's unit), whose running sum tracks ``k / fps``."""
    ends = np.rint(np.arange(1, n + 1) * 100.0 / fps).astype(int) * 10
    return np.diff(np.concatenate([[0], ends])).tolist()


def _metadata_text(scene: SceneMotion, **extra) -> str:
    meta = scene_metadata(scene)
    meta.update(extra)
    return json.dumps(meta, ensure_ascii=False, separators=(",", ":"))


def export_gif(scene: SceneMotion, path: str | os.PathLike, *, fps: float = 15.0,
               style: PreviewStyle = PreviewStyle()) -> Path:
    """Write the animated preview as a GIF (looping) at ``fps`` (15 by default, at most 30).

    ``len(frame_indices(...))`` frames of ``style.width x style.height`` pixels, delays that
    add up to the scene's duration (10 ms steps), a fixed 256-colour palette; the scene's
    metadata (:func:`choreo.export.scene_metadata`) as JSON in the GIF comment.  Every frame
    differs from the one before (the clock text changes), so no frames are merged.
    """
    from PIL import Image

    pal = _palette_image(style, character_colours(len(scene.characters)))
    frames = [Image.fromarray(rgb).quantize(palette=pal, dither=Image.Dither.NONE)
              for rgb in preview_frames(scene, fps, style)]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], loop=0,
                   duration=_gif_durations(len(frames), fps), disposal=1, optimize=False,
                   comment=_metadata_text(scene, preview_fps=fps).encode("utf-8"))
    os.replace(tmp, path)
    return path


def _encoder(ffmpeg: str) -> list[str]:
    """H.264 when this ffmpeg has it, else its built-in MPEG-4 Part 2 encoder."""
    out = subprocess.run([ffmpeg, "-hide_banner", "-encoders"], capture_output=True, text=True, check=False)
    if " libx264 " in out.stdout:
        return ["-c:v", "libx264", "-preset", "medium", "-crf", "20", "-pix_fmt", "yuv420p"]
    return ["-c:v", "mpeg4", "-q:v", "3", "-pix_fmt", "yuv420p"]


def export_mp4(scene: SceneMotion, path: str | os.PathLike, *, fps: float = 30.0,
               style: PreviewStyle = PreviewStyle()) -> Path:
    """Write the animated preview as an MP4 video at ``fps`` (30 by default) with ffmpeg.

    Raw RGB frames are piped to ``ffmpeg -f rawvideo``; H.264 (yuv420p, CRF 20) when
    available; the scene's metadata as JSON in the ``comment`` tag.  Raises
    :class:`FFmpegNotFoundError` when ffmpeg is not installed, ``RuntimeError`` with
    ffmpeg's message when encoding fails.
    """
    ffmpeg = ffmpeg_path()
    if ffmpeg is None:
        raise FFmpegNotFoundError("MP4 export needs ffmpeg, which is not on the PATH: install it "
                                  "(Debian/Ubuntu: apt-get install ffmpeg) or export a GIF instead")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    cmd = [ffmpeg, "-hide_banner", "-loglevel", "error", "-y",
           "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{style.width}x{style.height}", "-r", f"{fps:g}",
           "-i", "-", "-an", *_encoder(ffmpeg), "-r", f"{fps:g}", "-movflags", "+faststart",
           "-metadata", f"title={scene.name}", "-metadata", f"comment={_metadata_text(scene, preview_fps=fps)}",
           "-f", "mp4", str(tmp)]
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=err)
        try:
            for rgb in preview_frames(scene, fps, style):
                proc.stdin.write(rgb.tobytes())
        except BrokenPipeError:
            pass  # ffmpeg stopped early; its message is read below
        except BaseException:
            proc.kill()
            proc.wait()
            tmp.unlink(missing_ok=True)
            raise
        finally:
            if proc.stdin and not proc.stdin.closed:
                try:
                    proc.stdin.close()
                except BrokenPipeError:
                    pass
        code = proc.wait()
        if code != 0:
            err.seek(0)
            message = err.read().decode("utf-8", "replace").strip()
            tmp.unlink(missing_ok=True)
            raise RuntimeError(f"ffmpeg failed (exit status {code}) writing {path}: {message or 'no message'}")
    os.replace(tmp, path)
    return path


# --------------------------------------------------------------------------- contact sheet


def sheet_grid(n_events: int, style: PreviewStyle = PreviewStyle()) -> tuple[int, int]:
    """``(rows, columns)`` of a contact sheet with one panel per event."""
    if n_events < 1:
        raise ValueError("a contact sheet needs at least one event")
    cols = min(n_events, max(1, style.columns))
    return -(-n_events // cols), cols


def export_contact_sheet(scene: SceneMotion, path: str | os.PathLike, *,
                         style: PreviewStyle = PreviewStyle()) -> Path:
    """Write a PNG with one panel per scripted event, at its contact frame (else its middle frame).

    Panels (``panel_width x panel_height`` inches at ``dpi``, in :func:`sheet_grid` rows and
    columns, events in the order their shown frames come) show every character from the scene's camera, framed on
    the event's participants; the others are drawn pale.  Each panel is labelled with the
    event's id, verb, participants, time and frame.  The scene's metadata is stored as JSON in
    the PNG's ``Description`` text chunk.  ``ValueError`` for a scene without events.
    """
    if not scene.events:
        raise ValueError(f"scene {scene.name!r} has no scripted events; a contact sheet shows one panel per event")
    rows, cols = sheet_grid(len(scene.events), style)
    positions = scene.world_positions()
    fig = Figure(figsize=(cols * style.panel_width, rows * style.panel_height), dpi=style.dpi,
                 facecolor=style.background)
    FigureCanvasAgg(fig)
    title_in = 0.55  # inches of each panel kept for its three label lines
    for i, ev in enumerate(sorted(scene.events, key=_event_frame)):  # (a stable sort: ties in scene order)
        r, c = divmod(i, cols)
        x0, y0 = c / cols, 1.0 - (r + 1) / rows
        w, h = 1.0 / cols, 1.0 / rows
        label_h = title_in / (rows * style.panel_height)
        ax = fig.add_axes((x0 + 0.02 * w, y0 + 0.02 * h, 0.96 * w, h - label_h - 0.02 * h))
        frame = _event_frame(ev)
        who = [scene.characters.index(n) for n in ev["characters"]]
        # Each panel its own camera, fitted to the event's participants over the event.
        camera = fit_camera(scene, positions, style, who, slice(ev["start_frame"], ev["stop_frame"]))
        view = _View(scene, style, positions, camera)
        stage = _Stage(ax, view)
        stage.show(frame, faded=[k for k in range(len(scene.characters)) if k not in who],
                   tags=[_tag(ev, scene.characters[k]) if k in who else "" for k in range(len(scene.characters))])
        lo, hi = view.box(who, frame)
        lo, hi = lo - style.margin, hi + style.margin
        bbox = ax.get_position()
        aspect = (bbox.width * cols * style.panel_width) / (bbox.height * rows * style.panel_height)
        longest = max(len(scene.characters[k]) + 2 + len(_tag(ev, scene.characters[k])) for k in who)
        frac = view.label_fraction(bbox.width * cols * style.panel_width * style.dpi, longest)
        half_h = max((hi[1] - lo[1]) / 2, (hi[0] - lo[0]) / 2 / aspect / (1.0 - frac), style.min_height / 2)
        stage.frame_to((lo + hi) / 2, np.array([half_h * aspect, half_h]))
        stage.spread_labels(fig.canvas.get_renderer(), [k for k in range(len(scene.characters)) if k in who])
        k = "contact" if ev["contact_frame"] is not None else "middle"
        fig.text(x0 + 0.5 * w, y0 + h - 0.08 * label_h, f"{ev['id']}  {ev['verb']}", ha="center", va="top",
                 fontsize=style.font_size + 1, fontweight="bold", color=style.text_colour)
        fig.text(x0 + 0.5 * w, y0 + h - 0.55 * label_h,
                 f"{_who(ev)}   t = {frame / scene.fps:.2f} s (frame {frame}, {k})", ha="center", va="top",
                 fontsize=style.font_size, color=style.text_colour)
        # A thin frame around the panel so panels read as separate pictures.
        fig.add_artist(Rectangle((x0 + 0.005 * w, y0 + 0.005 * h), 0.99 * w, 0.99 * h, transform=fig.transFigure,
                                 fill=False, edgecolor="#999999", lw=0.8))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, format="png", facecolor=style.background,
                metadata={"Description": _metadata_text(scene), "Software": f"choreo {scene_metadata(scene)['choreo_version']}"})
    os.replace(tmp, path)
    return path
