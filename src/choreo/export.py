"""Scenes as files other tools open: one BVH per character (plus a JSON sidecar) and one GLB.

A :class:`SceneMotion` is what every export takes: the characters' canonical motions on one
scene clock, the scripted events as they happen, and the metadata that says where the scene
came from.  The picture exports (GIF, MP4, PNG contact sheet) live in :mod:`choreo.preview`;
:func:`export_scene` dispatches to all of them by format name.

Frames and units (every format)
-------------------------------
World positions in metres, Y up, right-handed; a character faces +Z in its rest pose and its
left is +X (the canonical skeleton, :data:`choreo.retarget.CANONICAL`), 30 frames per second,
scene frame ``k`` at ``k / 30`` s.  These are glTF's own conventions (metres, +Y up, front
+Z), so the GLB needs no axis conversion.

BVH conventions, and what was checked against Blender's and three.js' importers
-------------------------------------------------------------------------------
The files are written by :func:`choreo.bvh.format_bvh`; what matters for other readers:

* one ``ROOT`` per file (three.js' ``BVHLoader`` reads exactly one root; Blender's importer
  makes one armature per file and does not handle several roots), so a scene is one file
  per character;
* the root's ``OFFSET`` is ``0 0 0`` and its ``Xposition Yposition Zposition`` channels are
  its world position in metres.  Readers disagree about position channels: Blender's
  importer (``location = channels - rest_head_local``) and choreo's parser let them
  *replace* the OFFSET, three.js' ``BVHLoader`` *adds* the OFFSET to them
  (``frame.position + bone.offset``); with a zero root offset both readings give the same
  world position (the canonical root offset, the 0.95 m hip height, would lift every
  character by 0.95 m in three.js).  Other joints have 3 rotation channels and their OFFSET
  is the canonical bone (they never translate);
* rotations are intrinsic Euler angles in degrees in the channel order written, the same
  order on every joint (:data:`BVH_ROTATION_ORDER`): three.js multiplies per-channel
  axis-angle quaternions in written order, Blender reads each joint's order from its
  CHANNELS line, choreo's parser does the former -- all the same rotation.  The order
  ``XZY`` is measured, not habit: over every joint-frame of the database (every 3rd frame,
  non-leaf joints) it puts the fewest near gimbal lock (middle angle beyond 85 degrees:
  0.013 %, against 0.27 % for ``ZYX`` and 0.074 % for ``ZXY``), and never the root, whose
  heading sweeps all angles.  Angles are unwrapped along time (no 360-degree jumps between
  frames), which changes no rotation but keeps Euler curves continuous for tools that
  interpolate or filter them;
* the canonical leaves ``Head_End``, ``LeftHand_End`` ... are ``End Site`` blocks (no name,
  no channels, only the OFFSET), which both importers and choreo's parser turn into leaf
  joints (choreo names them ``<parent>_End`` again, so the file reads back to the canonical
  joint names);
* ``HIERARCHY``/``ROOT``/``JOINT``/``End Site``/``OFFSET`` then ``CHANNELS``/``MOTION``/
  ``Frames: N``/``Frame Time: 0.0333333333`` are written exactly in the spelling and line
  order three.js' strict line parser requires (it checks the first tokens of each line) and
  Blender's importer assumes (``{`` on the line after the joint name, OFFSET on the next,
  CHANNELS on the one after).  Blender warns about a zero-length Hips bone (its children's
  mean offset is 0) and lengthens it for display; that changes no motion.

Checked by running the loaders themselves where a test can: ``tests/test_export.py`` loads the
BVH files with three.js' ``BVHLoader`` and the GLB with three.js' ``GLTFLoader``
(``tools/threejs_sample.mjs``), plays the clips and compares every joint of every frame with
choreo's forward kinematics; Blender's importer (``io_anim_bvh/import_bvh.py``) was read,
not run (no Blender here).  Blender imports Y-up files with its default axis setting
(forward -Z, up Y).

BVH has no place for metadata (comments are not part of the format and some readers reject
them), so :func:`export_bvh` writes ``<scene>.json`` beside the files: spec, seed, database
key, choreo version, units and axes, fps, the events and which file is which character.

GLB layout
----------
One node tree per character: a group node ``<name>`` holding the joint nodes ``<name>_<joint>``
(the canonical hierarchy; translation = the bone's rest offset, the root's animated;
rotation animated on every joint).  Each joint node carries the visible body as children
that the animation never touches: an ellipsoid per bone (child mesh node rotated onto the
bone and scaled to its length and thickness) and a sphere at the joint.  The unit ellipsoid
and sphere geometry is stored once and shared by every bone of every character; each
character has its own two meshes only to hold its material (colour).  One animation
(``<scene>``) holds, per character, a translation channel for the root and a rotation channel
for every joint, sampled at every scene frame, LINEAR interpolation, unit quaternions in
glTF's ``(x, y, z, w)`` order (choreo's order too), made sign-continuous along time so
interpolation between samples takes the short way.  Metadata goes in ``asset.extras`` and the
scene's ``extras``.  No skin: nodes animate directly, which every glTF viewer plays; tools
that want an armature can take the BVH.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .bvh import format_bvh, parse_bvh
from .retarget import CANONICAL, CANONICAL_FPS
from .rotations import qbetween, qcontinuous
from .skeleton import Motion, Skeleton

__all__ = [
    "SceneMotion", "REQUIRED_METADATA", "BVH_ROTATION_ORDER", "FORMATS", "CHARACTER_COLOURS",
    "character_colours", "scene_metadata", "export_bvh", "bvh_text", "export_glb", "glb_bytes",
    "export_scene",
]

#: Metadata every scene must carry (values may be ``None`` when they do not apply, e.g. no seed
#: for a scene cut from captured takes); exports add ``choreo_version``, units and axes.
REQUIRED_METADATA = ("spec", "seed", "database_key")

#: Euler channel order of exported BVH files (see the module docstring for why).
BVH_ROTATION_ORDER = "XZY"

#: Formats :func:`export_scene` writes, with their file suffix.
FORMATS = {"bvh": ".bvh", "glb": ".glb", "gif": ".gif", "mp4": ".mp4", "png": ".png"}
#: Suffixes of files choreo does not write, refused as export paths rather than made into folders.
_OTHER_FILE_SUFFIXES = (".gltf", ".fbx", ".obj", ".usd", ".usdz", ".dae", ".jpg", ".jpeg", ".webp", ".svg",
                        ".pdf", ".webm", ".mov", ".avi", ".mkv", ".json", ".txt")

#: One colour per character, in order (then repeated): distinct, readable on white.
CHARACTER_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
                     "#8c564b", "#e377c2", "#bcbd22", "#7f7f7f")

UNITS_AND_AXES = {
    "units": "metres",
    "up": "+Y",
    "forward": "+Z (a character faces +Z in its rest pose)",
    "left": "+X",
    "handedness": "right",
    "fps": CANONICAL_FPS,
    "time": "scene frame k is at k / fps seconds",
}

_EVENT_KEYS = ("id", "verb", "characters", "start_frame", "stop_frame", "contact_frame")


def character_colours(n: int) -> list[str]:
    """``n`` hex colours, one per character, the same in every export of a scene."""
    return [CHARACTER_COLOURS[i % len(CHARACTER_COLOURS)] for i in range(n)]


@dataclass(frozen=True, eq=False)
class SceneMotion:
    """A scene ready to export: every character's motion on one scene clock, events, metadata.

    ``name``: the scene's name (file names are made from it).  ``characters``: unique names,
    one per motion.  ``motions[c]``: a :class:`~choreo.skeleton.Motion` on the canonical
    skeleton at 30 fps -- local rotations ``(F, J, 4)`` ``(x, y, z, w)``, root positions in
    world metres, Y up -- all of one length ``F``, frame 0 at scene time 0.  ``events``: the
    scripted events as they happen, dicts ``{id, verb, characters: [names],
    start_frame, stop_frame, contact_frame}`` with frames on the scene clock, ``[start, stop)``
    within ``[0, F]`` and ``contact_frame`` ``None`` or inside the event.  ``metadata``: JSON-able
    dict with at least :data:`REQUIRED_METADATA` (``spec`` text, ``seed``, ``database_key``);
    candidate id, ranking figures and the like go in too and are copied into every export.

    ``ValueError`` naming the field for anything else.
    """

    name: str
    characters: list[str]
    motions: list[Motion]
    events: list[dict]
    metadata: dict

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"SceneMotion.name must be a non-empty string, got {self.name!r}")
        names = [str(c) for c in self.characters]
        if not names:
            raise ValueError(f"scene {self.name!r}: SceneMotion.characters is empty; a scene needs a character")
        if len(set(names)) != len(names):
            raise ValueError(f"scene {self.name!r}: character names must be unique, got {names}")
        if len(self.motions) != len(names):
            raise ValueError(f"scene {self.name!r}: {len(names)} characters but {len(self.motions)} motions")
        lengths = set()
        for name, m in zip(names, self.motions):
            if not isinstance(m, Motion):
                raise ValueError(f"scene {self.name!r}: the motion of {name!r} is a {type(m).__name__}, "
                                 "not a choreo.skeleton.Motion")
            if not m.skeleton.same_as(CANONICAL, atol=1e-6) and not _same_but_root(m.skeleton):
                raise ValueError(f"scene {self.name!r}: the motion of {name!r} is not on the canonical "
                                 "skeleton (choreo.retarget.CANONICAL); retarget it first")
            if abs(m.fps - CANONICAL_FPS) > 1e-9:
                raise ValueError(f"scene {self.name!r}: the motion of {name!r} is at {m.fps:g} fps; "
                                 f"resample it to {CANONICAL_FPS:g} (choreo.retarget.resample)")
            if m.n_frames == 0:
                raise ValueError(f"scene {self.name!r}: the motion of {name!r} has no frames")
            if not (np.all(np.isfinite(m.rotations)) and np.all(np.isfinite(m.positions))):
                raise ValueError(f"scene {self.name!r}: the motion of {name!r} contains NaN or infinity")
            lengths.add(m.n_frames)
        if len(lengths) != 1:
            per = {n: m.n_frames for n, m in zip(names, self.motions)}
            raise ValueError(f"scene {self.name!r}: every character needs the same number of frames on the "
                             f"scene clock, got {per}; hold the first/last pose to pad the short ones")
        F = lengths.pop()
        for i, ev in enumerate(self.events):
            _check_event(self.name, i, ev, names, F)
        ids = [ev["id"] for ev in self.events]
        if len(set(ids)) != len(ids):
            raise ValueError(f"scene {self.name!r}: event ids must be unique, got {ids}")
        if not isinstance(self.metadata, Mapping):
            raise ValueError(f"scene {self.name!r}: metadata must be a dict, got {type(self.metadata).__name__}")
        missing = [k for k in REQUIRED_METADATA if k not in self.metadata]
        if missing:
            raise ValueError(f"scene {self.name!r}: metadata lacks {missing}; every export records "
                             f"{list(REQUIRED_METADATA)} (use None where one does not apply)")
        object.__setattr__(self, "characters", names)

    @property
    def n_frames(self) -> int:
        return self.motions[0].n_frames

    @property
    def fps(self) -> float:
        return float(self.motions[0].fps)

    @property
    def duration(self) -> float:
        """Seconds covered by the frames, ``n_frames / fps``."""
        return self.n_frames / self.fps

    def world_positions(self) -> np.ndarray:
        """Joint positions ``(C, F, J, 3)``, world metres, Y up (forward kinematics)."""
        return np.stack([m.global_positions() for m in self.motions])


def _same_but_root(sk: Skeleton) -> bool:
    """The canonical skeleton except for the root offset (which a motion's root translation replaces)."""
    if sk.names != CANONICAL.names or not np.array_equal(sk.parents, CANONICAL.parents):
        return False
    return bool(np.allclose(sk.offsets[1:], CANONICAL.offsets[1:], atol=1e-6))


def _check_event(scene: str, i: int, ev: Any, names: list[str], F: int) -> None:
    where = f"scene {scene!r}: events[{i}]"
    if not isinstance(ev, Mapping):
        raise ValueError(f"{where} must be a dict with keys {list(_EVENT_KEYS)}, got {type(ev).__name__}")
    missing = [k for k in _EVENT_KEYS if k not in ev]
    if missing:
        raise ValueError(f"{where} ({ev.get('id', '?')}) lacks {missing}")
    who = list(ev["characters"])
    unknown = [c for c in who if c not in names]
    if not who or unknown:
        raise ValueError(f"{where} ({ev['id']}): characters {who} must be a non-empty list of the scene's "
                         f"characters {names}" + (f"; unknown: {unknown}" if unknown else ""))
    s, e, k = ev["start_frame"], ev["stop_frame"], ev["contact_frame"]
    for field_name, v in (("start_frame", s), ("stop_frame", e)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool):
            raise ValueError(f"{where} ({ev['id']}): {field_name} must be a whole frame number, got {v!r}")
    if not 0 <= s < e <= F:
        raise ValueError(f"{where} ({ev['id']}): frames [{s}, {e}) must satisfy 0 <= start < stop <= {F} "
                         "(the scene's frame count)")
    if k is not None and (not isinstance(k, (int, np.integer)) or not s <= k < e):
        raise ValueError(f"{where} ({ev['id']}): contact_frame {k!r} must be None or a frame in [{s}, {e})")


def _jsonable(x: Any, where: str) -> Any:
    """``x`` with numpy scalars/arrays and tuples turned into JSON types; ``TypeError`` naming ``where``."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v, f"{where}.{k}") for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist(), where)
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if x is None or isinstance(x, (str, int, float, bool)):
        return x
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    raise TypeError(f"{where} is a {type(x).__name__}, which cannot be written as JSON metadata")


def _events_json(scene: SceneMotion) -> list[dict]:
    out = []
    for i, ev in enumerate(scene.events):
        e = _jsonable(dict(ev), f"events[{i}]")
        fr = e["contact_frame"] if e["contact_frame"] is not None else (e["start_frame"] + e["stop_frame"]) // 2
        e["start_s"] = round(e["start_frame"] / scene.fps, 4)
        e["stop_s"] = round(e["stop_frame"] / scene.fps, 4)
        e["contact_s"] = None if e["contact_frame"] is None else round(e["contact_frame"] / scene.fps, 4)
        e["key_frame"] = fr
        out.append(e)
    return out


def scene_metadata(scene: SceneMotion) -> dict:
    """What every export records: the scene's metadata plus version, units, axes, timing, events.

    Keys: ``scene``, ``choreo_version``, the scene's own metadata (``spec``, ``seed``,
    ``database_key``, ...), ``units_and_axes``, ``frames``, ``duration_s``, ``characters``
    (name and colour), ``events`` (as given, plus times in seconds).
    """
    meta = _jsonable(dict(scene.metadata), "metadata")
    return {
        "scene": scene.name,
        "choreo_version": meta.pop("choreo_version", __version__),
        **meta,
        "units_and_axes": dict(UNITS_AND_AXES),
        "frames": scene.n_frames,
        "duration_s": round(scene.duration, 4),
        "characters": [{"name": n, "colour": c}
                       for n, c in zip(scene.characters, character_colours(len(scene.characters)))],
        "events": _events_json(scene),
    }


def _file_part(text: str) -> str:
    """``text`` made safe as part of a file name: letters, digits, ``.``, ``_``, ``-``."""
    out = re.sub(r"[^A-Za-z0-9._-]+", "_", text.strip()).strip("._")
    return out or "scene"


def _write_atomic(path: Path, data: bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # nothing half-written is left behind
        raise
    return path


# --------------------------------------------------------------------------- BVH


def bvh_text(motion: Motion, rotation_order: str = BVH_ROTATION_ORDER, decimals: int = 6) -> str:
    """BVH text of one canonical character: root OFFSET 0, world root motion, unwrapped angles.

    ``motion``: canonical, metres.  The root's position channels are its world position;
    rotation channels are in ``rotation_order`` on every joint, in degrees, unwrapped along
    time.  See the module docstring for the conventions.
    """
    sk = motion.skeleton
    offsets = np.array(sk.offsets)
    offsets[0] = 0.0
    zeroed = Motion(Skeleton(sk.names, sk.parents, offsets), motion.rotations, motion.positions, motion.fps)
    text = format_bvh(zeroed, rotation_order, decimals)
    # Unwrap every rotation channel along time: read the table back (format_bvh decides the
    # channel layout), add whole turns where a channel jumps by more than 180 degrees.
    parsed = parse_bvh(text, "<export>")
    rot_cols = np.array([c.endswith("rotation") for chans in parsed.channels for c in chans])
    table = np.array(parsed.data)
    table[:, rot_cols] = np.unwrap(table[:, rot_cols], period=360.0, axis=0)
    head_end = text.index("\nFrame Time:")
    head_end = text.index("\n", head_end + 1) + 1
    row = " ".join([f"%.{decimals}f"] * table.shape[1])
    return text[:head_end] + "\n".join(row % tuple(r) for r in table.tolist()) + "\n"


def export_bvh(scene: SceneMotion, directory: str | os.PathLike, *,
               rotation_order: str = BVH_ROTATION_ORDER, decimals: int = 6) -> list[Path]:
    """Write ``<directory>/<scene>_<character>.bvh`` per character and ``<scene>.json`` beside them.

    Returns the written paths: the BVH files in character order, then the JSON sidecar
    (:func:`scene_metadata` plus each character's file name and the BVH conventions).
    Files are written atomically (temporary file, then rename).
    """
    directory = Path(directory)
    stem = _file_part(scene.name)
    files = [f"{stem}_{_file_part(c)}.bvh" for c in scene.characters]
    if len(set(f.lower() for f in files)) != len(files):
        raise ValueError(f"scene {scene.name!r}: character names {scene.characters} give clashing file names "
                         f"{files}; rename the characters")
    meta = scene_metadata(scene)
    for entry, f in zip(meta["characters"], files):
        entry["bvh"] = f
    meta["bvh"] = {
        "skeleton": f"choreo canonical, {len(CANONICAL)} joints (End Sites included), one ROOT per file",
        "rotation_order": rotation_order.upper(),
        "rotation_convention": "intrinsic Euler angles in degrees, applied in the channel order written",
        "root": "OFFSET 0 0 0; its position channels are the world position in metres",
        "frame_time_s": 1.0 / scene.fps,
    }
    paths = []
    for f, motion in zip(files, scene.motions):
        paths.append(_write_atomic(directory / f, bvh_text(motion, rotation_order, decimals).encode("utf-8")))
    sidecar = json.dumps(meta, indent=2, ensure_ascii=False) + "\n"
    paths.append(_write_atomic(directory / f"{stem}.json", sidecar.encode("utf-8")))
    return paths


# --------------------------------------------------------------------------- GLB

#: Bone thickness (ellipsoid radius across the bone, metres) by canonical joint at the bone's
#: far end; the default for anything else.  Roughly an adult's limb radii.
BONE_RADIUS = {
    "Spine": 0.11, "Chest": 0.12, "Neck": 0.10, "Head": 0.05, "Head_End": 0.10,
    "LeftShoulder": 0.05, "RightShoulder": 0.05, "LeftArm": 0.06, "RightArm": 0.06,
    "LeftForeArm": 0.05, "RightForeArm": 0.05, "LeftHand": 0.04, "RightHand": 0.04,
    "LeftHand_End": 0.04, "RightHand_End": 0.04, "LeftUpLeg": 0.08, "RightUpLeg": 0.08,
    "LeftLeg": 0.07, "RightLeg": 0.07, "LeftFoot": 0.055, "RightFoot": 0.055,
    "LeftToe": 0.045, "RightToe": 0.045, "LeftToe_End": 0.035, "RightToe_End": 0.035,
}
DEFAULT_BONE_RADIUS = 0.045
JOINT_RADIUS = 0.045  # metres, the sphere at every joint that has a child

# glTF constants
_FLOAT, _USHORT = 5126, 5123
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_TRIANGLES = 4


def _sphere(rings: int = 8, segments: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A UV sphere of radius 1 at the origin: positions ``(V, 3)``, normals ``(V, 3)``, indices ``(T*3,)``."""
    theta = np.linspace(0.0, np.pi, rings + 1)  # from +Y down to -Y
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")  # (rings+1, segments+1)
    n = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], axis=-1).reshape(-1, 3)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    i, j = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    a = i * (segments + 1) + j
    b = a + segments + 1
    # Counter-clockwise seen from outside; drop the degenerate triangles at the poles.
    tri = np.concatenate([
        np.stack([a, b, a + 1], axis=-1)[1:],  # not at the top pole
        np.stack([a + 1, b, b + 1], axis=-1)[:-1],  # not at the bottom pole
    ]).reshape(-1, 3)
    return n.copy(), n, tri.reshape(-1).astype(np.uint16)


def _bone_geometry() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unit bone: an ellipsoid from y=0 to y=1, radius 1 across (scaled per bone by its node)."""
    pos, nrm, idx = _sphere()
    pos = pos * np.array([1.0, 0.5, 1.0]) + np.array([0.0, 0.5, 0.0])
    # Normals of the unscaled shape: the renderer applies the node's inverse-transpose itself.
    nrm = nrm / np.array([1.0, 0.5, 1.0])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return pos, nrm, idx


class _Blob:
    """The GLB's one binary buffer, built from 4-byte aligned buffer views."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.size = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, data: np.ndarray, target: int | None = None) -> int:
        raw = np.ascontiguousarray(data).tobytes()
        pad = (-self.size) % 4
        if pad:
            self.parts.append(b"\0" * pad)
            self.size += pad
        v = {"buffer": 0, "byteOffset": self.size, "byteLength": len(raw)}
        if target is not None:
            v["target"] = target
        self.parts.append(raw)
        self.size += len(raw)
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, view: int, offset: int, component: int, count: int, kind: str,
                 lo: Sequence[float] | None = None, hi: Sequence[float] | None = None) -> int:
        a = {"bufferView": view, "byteOffset": offset, "componentType": component, "count": count, "type": kind}
        if lo is not None:
            a["min"], a["max"] = [float(v) for v in lo], [float(v) for v in hi]
        self.accessors.append(a)
        return len(self.accessors) - 1

    def data(self) -> bytes:
        pad = (-self.size) % 4
        return b"".join(self.parts) + b"\0" * pad


def _geometry_accessors(blob: _Blob, pos: np.ndarray, nrm: np.ndarray, idx: np.ndarray) -> dict:
    p32, n32 = pos.astype(np.float32), nrm.astype(np.float32)
    vp = blob.view(p32, _ARRAY_BUFFER)
    vn = blob.view(n32, _ARRAY_BUFFER)
    vi = blob.view(idx.astype(np.uint16), _ELEMENT_ARRAY_BUFFER)
    return {
        "POSITION": blob.accessor(vp, 0, _FLOAT, len(p32), "VEC3", p32.min(axis=0), p32.max(axis=0)),
        "NORMAL": blob.accessor(vn, 0, _FLOAT, len(n32), "VEC3"),
        "indices": blob.accessor(vi, 0, _USHORT, len(idx), "SCALAR"),
    }


def _rgba(colour: str) -> list[float]:
    h = colour.lstrip("#")
    return [int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4)] + [1.0]


def glb_bytes(scene: SceneMotion) -> bytes:
    """The scene as a binary glTF 2.0 file (see the module docstring for the layout)."""
    import pygltflib as g  # imported here: only GLB export needs it

    meta = scene_metadata(scene)
    F = scene.n_frames
    blob = _Blob()
    bone_geo = _geometry_accessors(blob, *_bone_geometry())
    sphere_geo = _geometry_accessors(blob, *_sphere())

    times = (np.arange(F) / scene.fps).astype(np.float32)
    if F > 1 and not np.all(np.diff(times) > 0):
        raise ValueError(f"scene {scene.name!r}: {F} frames are too many for float32 key times")
    t_acc = blob.accessor(blob.view(times), 0, _FLOAT, F, "SCALAR", [times[0]], [times[-1]])

    nodes: list[g.Node] = []
    meshes: list[g.Mesh] = []
    materials: list[g.Material] = []
    samplers: list[g.AnimationSampler] = []
    channels: list[g.AnimationChannel] = []
    roots: list[int] = []

    def add_node(**kw) -> int:
        nodes.append(g.Node(**kw))
        return len(nodes) - 1

    for c, (name, motion, colour) in enumerate(zip(scene.characters, scene.motions,
                                                 character_colours(len(scene.characters)))):
        sk = motion.skeleton
        J = len(sk)
        materials.append(g.Material(
            name=f"{name}_body",
            pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=_rgba(colour), metallicFactor=0.0,
                                                        roughnessFactor=0.7),
        ))
        mat = len(materials) - 1
        meshes.append(g.Mesh(name=f"{name}_bone", primitives=[g.Primitive(
            attributes=g.Attributes(POSITION=bone_geo["POSITION"], NORMAL=bone_geo["NORMAL"]),
            indices=bone_geo["indices"], material=mat, mode=_TRIANGLES)]))
        bone_mesh = len(meshes) - 1
        meshes.append(g.Mesh(name=f"{name}_joint", primitives=[g.Primitive(
            attributes=g.Attributes(POSITION=sphere_geo["POSITION"], NORMAL=sphere_geo["NORMAL"]),
            indices=sphere_geo["indices"], material=mat, mode=_TRIANGLES)]))
        joint_mesh = len(meshes) - 1

        rot = qcontinuous(motion.rotations, axis=0)
        rot = (rot / np.linalg.norm(rot, axis=-1, keepdims=True)).astype(np.float32)  # (F, J, 4)
        root = motion.root_positions.astype(np.float32)  # (F, 3) world metres

        # Joint nodes first (indices known before children lists are filled).
        joint_node = [add_node(name=f"{name}_{sk.names[j]}") for j in range(J)]
        group = add_node(name=name, children=[joint_node[0]], extras={"character": name, "colour": colour})
        roots.append(group)
        kids: list[list[int]] = [[] for _ in range(J)]
        for j in range(1, J):
            kids[sk.parents[j]].append(joint_node[j])
        for j in range(J):
            nd = nodes[joint_node[j]]
            nd.translation = root[0].tolist() if j == 0 else sk.offsets[j].tolist()
            nd.rotation = rot[0, j].tolist()
            body = []
            for k in sk.children(j):
                off = np.asarray(sk.offsets[k], float)
                length = float(np.linalg.norm(off))
                if length < 1e-3:
                    continue
                r = BONE_RADIUS.get(sk.names[k], DEFAULT_BONE_RADIUS)
                q = qbetween(np.array([0.0, 1.0, 0.0]), off)
                body.append(add_node(name=f"{name}_{sk.names[j]}_to_{sk.names[k]}", mesh=bone_mesh,
                                     rotation=q.tolist(), scale=[r, length, r],
                                     extras={"character": name, "bone": [sk.names[j], sk.names[k]]}))
            if sk.children(j):
                body.append(add_node(name=f"{name}_{sk.names[j]}_ball", mesh=joint_mesh,
                                     scale=[JOINT_RADIUS] * 3))
            nodes[joint_node[j]].children = kids[j] + body

        # Animation: root translation and every joint's rotation, all on the shared time accessor.
        v_root = blob.view(root)
        a_root = blob.accessor(v_root, 0, _FLOAT, F, "VEC3")
        samplers.append(g.AnimationSampler(input=t_acc, output=a_root, interpolation="LINEAR"))
        channels.append(g.AnimationChannel(sampler=len(samplers) - 1,
                                           target=g.AnimationChannelTarget(node=joint_node[0], path="translation")))
        v_rot = blob.view(np.ascontiguousarray(rot.transpose(1, 0, 2)))  # (J, F, 4): one block per joint
        for j in range(J):
            a = blob.accessor(v_rot, j * F * 16, _FLOAT, F, "VEC4")
            samplers.append(g.AnimationSampler(input=t_acc, output=a, interpolation="LINEAR"))
            channels.append(g.AnimationChannel(sampler=len(samplers) - 1,
                                               target=g.AnimationChannelTarget(node=joint_node[j], path="rotation")))

    data = blob.data()
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator=f"choreo {meta['choreo_version']}", extras=meta),
        scene=0,
        scenes=[g.Scene(name=scene.name, nodes=roots, extras=meta)],
        nodes=nodes,
        meshes=meshes,
        materials=materials,
        animations=[g.Animation(name=scene.name, samplers=samplers, channels=channels)],
        accessors=[g.Accessor(**a) for a in blob.accessors],
        bufferViews=[g.BufferView(**v) for v in blob.views],
        buffers=[g.Buffer(byteLength=len(data))],
    )
    gltf.set_binary_blob(data)
    return b"".join(gltf.save_to_bytes())


def export_glb(scene: SceneMotion, path: str | os.PathLike) -> Path:
    """Write the scene as one GLB file at ``path`` (atomically); returns the path."""
    return _write_atomic(Path(path), glb_bytes(scene))


# --------------------------------------------------------------------------- dispatch


def export_scene(scene: SceneMotion, fmt: str, out: str | os.PathLike) -> list[Path]:
    """Export ``scene`` as ``fmt`` (a key of :data:`FORMATS`); returns every written path.

    ``out`` is a folder (files named after the scene: ``<scene>.glb``, ``<scene>_<character>.bvh``
    ...) or, for the single-file formats, a file path ending in the format's suffix.  The
    picture formats use :mod:`choreo.preview` with its defaults (GIF at 15 fps, MP4 at 30).
    """
    fmt = fmt.lower()
    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; choose one of {', '.join(FORMATS)}")
    out = Path(out)
    suffix = out.suffix.lower()
    if fmt == "bvh" and suffix == ".bvh":
        raise ValueError(f"{out}: BVH export writes one file per character; give a folder, not a .bvh path")
    if suffix in (*FORMATS.values(), *_OTHER_FILE_SUFFIXES) and suffix != FORMATS[fmt] and not out.is_dir():
        raise ValueError(f"{out}: a {suffix} path for a {fmt.upper()} export; give a {FORMATS[fmt]} path or a folder")
    folder = out.parent if fmt != "bvh" and suffix == FORMATS[fmt] else out
    for d in (folder, *folder.parents):  # checked before the (slow) rendering
        if d.exists():
            if not d.is_dir():
                raise ValueError(f"{out}: {d} is a file, not a folder")
            break
    if fmt == "bvh":
        return export_bvh(scene, out)
    path = out if suffix == FORMATS[fmt] else out / f"{_file_part(scene.name)}{FORMATS[fmt]}"
    if path.is_dir():
        raise ValueError(f"{path} is a folder; give a file path ending in {FORMATS[fmt]} or that folder's parent")
    if fmt == "glb":
        return [export_glb(scene, path)]
    # The preview module pulls in matplotlib; imported here so BVH/GLB exports stay light and
    # preview (which builds on this module) is not a circular import.
    from . import preview
    writer = {"gif": preview.export_gif, "mp4": preview.export_mp4, "png": preview.export_contact_sheet}[fmt]
    return [writer(scene, path)]
