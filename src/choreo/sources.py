"""The source motion files: finding them, describing them, loading them.

:func:`discover` lists every ``*.bvh`` below the data folder (see
:func:`choreo.config.data_path`), joined with the folder's ``MANIFEST.tsv`` where a row
exists, and describes each file as a :class:`SourceFile`: skeleton kind, licence, true frame
rate, units, T-pose frames, CMU trial and two-person pairing.  Nothing is hard-coded per
file; facts are per skeleton *kind*, and the kind is read from the file's joint names
(:func:`choreo.retarget.detect_kind`), wherever the file lies.

Facts per kind (checked on the staged data, see ``tests/test_sources.py``):

=============  ==================  ======================================================
kind           metres per unit     evidence
=============  ==================  ======================================================
cmu_mb         0.0254 / 0.45       CMU ASF length unit (1/0.45 inch); hips ~17.9 u = 1.01 m
cmu_amc_raw    0.0254 / 0.45       same ASF skeleton, same numbers as cmu_mb (18_01)
cmu_daz        0.01 (cm)           offsets are ASF values x 2.54 / 0.45 (e.g. 0.48768 =
                                   0.192 in x 2.54); hips ~85 = 0.85 m
bandai         0.01 (cm)           hips ~94 = 0.94 m, head top ~1.6 m
boxing_21      0.01 (cm)           hips ~92 = 0.92 m, head top ~1.7 m
=============  ==================  ======================================================

Frame rate: for CMU files named ``NN_TT.bvh`` the rate listed for trial ``NN_TT`` in
``cmu/cmu-index-with-framerates.csv`` (the raw amc2bvh header's 0.033333 s is amc2bvh's
default, not the capture rate); otherwise the header's ``1 / Frame Time``, rounded to the
nearest integer rate when within 0.1 % of it (0.0083333 s -> 120 fps).

T-pose: cgspeed's converters (kinds ``cmu_mb`` and ``cmu_daz``) put a T-pose in frame 0; it
is dropped when frame 0 really is one (both arms within 20 degrees of horizontal and pointing
apart, both legs within 20 degrees of vertical), so a file without it loses nothing.  The Daz
files then blend out of the T-pose over about four frames (bones turning ~25 degrees per
frame at 120 fps, where capture turns them 2-8); those frames are dropped too, as are frames
before a root teleport in that lead-in.  :func:`load_source` refuses (:class:`SourceError`)
motion no person performs -- a bone turning faster than 4,000 deg/s on 1 % of the frames, or
the root jumping faster than 12 m/s (one staged Daz file, 09_10, is scrambled), and the
files listed in :data:`REFUSED` after inspection (Daz 07_12).

Duplicates: the same CMU trial converted twice (``cmu/amc2bvh_raw/018/18_01`` and
``cmu/mb/018/18_01``) is one take; all but the first of the preferred kinds (mb, Daz, raw)
get ``duplicate_of`` naming the file to keep.

Two-person pairs: the CMU index text marks subjects "(2 subjects - subject A)" and, right
after, "(... subject B)"; trial ``TT`` of subject A and trial ``TT`` of subject B are one
capture in one world frame.  Files of such trials get ``partner_trial`` and ``performer``,
and ``pair_key`` (``"18_01+19_01"``) when both files are present with the same skeleton kind.
"""

from __future__ import annotations

import csv
import hashlib
import re
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from .bvh import BVH, BVHError, parse_bvh, read_bvh
from .retarget import (
    CANONICAL, CANONICAL_FPS, JOINT_MAPS, PRIMARY_BONES, UnknownSkeletonError, _anchor_points, detect_kind,
    resample, retarget,
)
from .skeleton import Motion

__all__ = ["SourceFile", "SourceError", "METRES_PER_UNIT", "REFUSED", "discover", "describe",
           "load_source", "load_canonical", "cmu_pairs", "tpose_frame_mask"]

#: Metres per source unit, by skeleton kind (see the module docstring for the evidence).
METRES_PER_UNIT: dict[str, float] = {
    "cmu_mb": 0.0254 / 0.45,
    "cmu_amc_raw": 0.0254 / 0.45,
    "cmu_daz": 0.01,
    "bandai": 0.01,
    "boxing_21": 0.01,
}

#: Kinds whose converter adds a T-pose as frame 0.
_CONVERTER_TPOSE = frozenset({"cmu_mb", "cmu_daz"})
_CMU_KINDS = frozenset({"cmu_mb", "cmu_daz", "cmu_amc_raw"})
#: Which conversion of a CMU trial stands for it when several are present.
_KIND_PREFERENCE = ("cmu_mb", "cmu_daz", "cmu_amc_raw")
_TRIAL = re.compile(r"^(\d{1,3})_(\d{1,3})$")
_CMU_FRAMERATES = "cmu/cmu-index-with-framerates.csv"
_CMU_INDEX = "cmu/cmu-mocap-index-text.txt"
#: CMU's usual capture rate, for a raw amc2bvh file whose trial the index does not list.
_CMU_DEFAULT_FPS = 120.0


#: Longest capture one file may hold (s): resampled to 30 fps, a file claiming more (a wrong
#: 'Frame Time') would take gigabytes of memory.
MAX_SOURCE_SECONDS = 3 * 3600.0
#: Slowest frame rate a file may have (frames a second): resampling a few rows at 'Frame Time:
#: 70' to 30 fps made hundreds of thousands of frames out of nothing.
MIN_SOURCE_FPS = 5.0
#: Fastest (frames a second): optical capture tops out near 1000; more is a wrong Frame Time.
MAX_SOURCE_FPS = 2000.0


class SourceError(ValueError):
    """A source file that cannot be used; the message names the file and what is wrong."""


@dataclass(frozen=True)
class SourceFile:
    """One source BVH file and what is known about it.

    ``rel_path`` is relative to the data folder with ``/`` separators; ``path`` absolute.
    ``fps`` is the true capture rate (``fps_from`` says where it came from: ``"cmu index"``,
    ``"header"`` or ``"cmu default"``), ``header_fps`` what the file says.  ``n_frames``
    counts the file's rows, ``tpose_frames`` the leading rows :func:`load_source` drops (the
    converter's T-pose, and for Daz its blend out of it).  ``duplicate_of`` names another file
    holding the same CMU trial (a different conversion of the same take).
    ``error`` is set (and ``kind`` is ``"unknown"``) when the file cannot be used;
    :func:`load_source` then raises :class:`SourceError` with it.
    """

    rel_path: str
    path: Path
    kind: str
    license: str
    commercial_ok: bool
    description: str = ""
    notes: str = ""
    in_manifest: bool = False
    trial: str | None = None
    partner_trial: str | None = None
    pair_key: str | None = None
    performer: str | None = None
    fps: float = 0.0
    fps_from: str = ""
    header_fps: float = 0.0
    metres_per_unit: float = 0.0
    tpose_frames: int = 0
    n_frames: int = 0
    n_joints: int = 0
    warnings: tuple[str, ...] = ()
    error: str | None = None
    duplicate_of: str | None = None

    @property
    def n_kept(self) -> int:
        """Source frames after the T-pose is dropped."""
        return self.n_frames - self.tpose_frames

    @property
    def duration(self) -> float:
        """Seconds of real motion (after the T-pose)."""
        return max(self.n_kept - 1, 0) / self.fps if self.fps else 0.0


# --------------------------------------------------------------------------- tables in the data folder


def _read_table(path: Path, read):
    """``read(file)`` of a table in the data folder; a file that cannot be read as UTF-8 CSV text
    is a :class:`SourceError` naming it."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            return read(fh)
    except UnicodeDecodeError as e:
        raise SourceError(f"{path}: not UTF-8 text (byte {e.object[e.start]:#04x} at position {e.start}); "
                          "save it as UTF-8") from None
    except csv.Error as e:
        raise SourceError(f"{path}: not a readable table ({e})") from None
    except OSError as e:
        raise SourceError(f"{path}: cannot read it ({e.strerror or e})") from None


def _read_manifest(data_dir: Path) -> dict[str, dict[str, str]]:
    path = data_dir / "MANIFEST.tsv"
    if not path.exists():
        return {}
    rows = _read_table(path, lambda fh: list(csv.reader(fh, delimiter="\t")))
    if not rows or "path" not in rows[0]:
        raise SourceError(f"{path}:1: expected a header row with a 'path' column (tab separated)")
    head = rows[0]
    out = {}
    for n, row in enumerate(rows[1:], start=2):
        if not any(row):
            continue
        if len(row) != len(head):
            raise SourceError(f"{path}:{n}: {len(row)} tab-separated fields, the header has {len(head)}")
        rec = dict(zip(head, row))
        out[rec["path"].strip().replace("\\", "/")] = rec
    return out


@lru_cache(maxsize=8)
def _cmu_framerates(path: Path, mtime: float) -> dict[str, float]:
    out: dict[str, float] = {}
    for n, rec in enumerate(_read_table(path, lambda fh: list(csv.DictReader(fh))), start=2):
        try:
            s, t, r = int(rec["Subject"]), int(rec["Trial #"]), float(rec["framerate"])
        except (KeyError, TypeError, ValueError):
            raise SourceError(
                f"{path}:{n}: expected integer 'Subject', 'Trial #' and a numeric 'framerate'"
            ) from None
        if not MIN_SOURCE_FPS <= r <= MAX_SOURCE_FPS:  # (NaN fails too)
            raise SourceError(f"{path}:{n}: framerate {r:g} is not a capture rate ({MIN_SOURCE_FPS:g} to "
                              f"{MAX_SOURCE_FPS:g} frames a second)")
        out[f"{s:02d}_{t:02d}"] = r
    return out


@lru_cache(maxsize=8)
def _cmu_index(path: Path, mtime: float) -> tuple[dict[str, str], dict[int, str]]:
    """Trial descriptions ``{"18_01": "walk, shake hands ..."}`` and subject headers."""
    trials: dict[str, str] = {}
    subjects: dict[int, str] = {}
    head = re.compile(r"^Subject #(\d+)\s*\((.*)\)\s*$")
    row = re.compile(r"^(\d+)_(\d+)\t(.*)$")
    try:  # descriptions only: a stray byte is replaced, not fatal
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise SourceError(f"{path}: cannot read it ({e.strerror or e})") from None
    for line in text.splitlines():
        if m := head.match(line):
            subjects[int(m.group(1))] = m.group(2)
        elif m := row.match(line):
            trials[f"{int(m.group(1)):02d}_{int(m.group(2)):02d}"] = m.group(3).strip()
    return trials, subjects


def cmu_pairs(index_text: Path) -> dict[str, tuple[str, str]]:
    """Two-person CMU trials from the index text: see :func:`_cmu_pairs`."""
    return dict(_cmu_pairs(index_text, index_text.stat().st_mtime))


@lru_cache(maxsize=8)
def _cmu_pairs(index_text: Path, mtime: float) -> dict[str, tuple[str, str]]:
    """Two-person CMU trials from the index text: ``{trial: (partner trial, "A" or "B")}``.

    Subject ``N`` whose header says "subject A" and subject ``N + 1`` whose header says
    "subject B" performed together; their trials with equal numbers are one capture.
    """
    trials, subjects = _cmu_index(index_text, mtime)
    out: dict[str, tuple[str, str]] = {}
    for n, text in subjects.items():
        if "subject a" not in text.lower() or "subject b" not in subjects.get(n + 1, "").lower():
            continue
        for t in trials:
            s, k = t.split("_")
            if int(s) != n:
                continue
            partner = f"{n + 1:02d}_{k}"
            if partner in trials:
                out[t] = (partner, "A")
                out[partner] = (t, "B")
    return out


# --------------------------------------------------------------------------- describing one file


def _header_fps(frame_time: float) -> float:
    fps = 1.0 / frame_time
    r = round(fps)
    return float(r) if r > 0 and abs(fps - r) <= 1e-3 * r else fps


def tpose_frame_mask(points: np.ndarray, max_deg: float = 20.0) -> np.ndarray:
    """Which frames are a T-pose: ``(F,)`` bool from canonical-order points ``(F, 26, 3)``.

    Both arms (shoulder joint to wrist) within ``max_deg`` of horizontal and pointing apart
    (more than 180 - 2 ``max_deg`` degrees between them), both legs (hip joint to ankle)
    within ``max_deg`` of straight down.  Y is up; units do not matter.
    """
    ix = CANONICAL.index

    def unit(a, b):
        v = points[:, ix(b)] - points[:, ix(a)]
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    la, ra = unit("LeftArm", "LeftHand"), unit("RightArm", "RightHand")
    ll, rl = unit("LeftUpLeg", "LeftFoot"), unit("RightUpLeg", "RightFoot")
    s = np.sin(np.radians(max_deg))
    c = np.cos(np.radians(max_deg))
    arms = (np.abs(la[:, 1]) < s) & (np.abs(ra[:, 1]) < s) & (np.sum(la * ra, -1) < -np.cos(np.radians(2 * max_deg)))
    legs = (-ll[:, 1] > c) & (-rl[:, 1] > c)
    return arms & legs


#: Daz lead-in: at most this many frames after the T-pose are examined.
_LEAD_MAX = 12
#: A frame-to-frame change of a bone direction above this (degrees per frame at 120 fps,
#: 1200 deg/s) right after the T-pose is the converter's blend out of it, not capture: on
#: the Daz files the first four changes are ~25, 27, 24, 17 degrees, later ones 2-8.
_LEAD_DEG = 10.0
#: A root speed above this (m/s) is a teleport, not a person moving.
_TELEPORT_MPS = 12.0


def _bone_directions(points: np.ndarray) -> np.ndarray:
    """Unit directions ``(F, B, 3)`` of the canonical primary bones from canonical-order points."""
    ix = CANONICAL.index
    d = np.stack([points[:, ix(c)] - points[:, ix(j)] for j, c in PRIMARY_BONES], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):  # a bone of length 0 has no direction: NaN
        return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _bone_turn_deg(points: np.ndarray) -> np.ndarray:
    """Largest bone-direction change between consecutive frames, degrees ``(F - 1,)``."""
    d = _bone_directions(points)
    return np.degrees(np.arccos(np.clip(np.sum(d[1:] * d[:-1], axis=-1), -1.0, 1.0))).max(axis=1)


def _lead_in_frames(bvh: BVH, kind: str, fps: float, mpu: float) -> int:
    """Leading rows that are converter output, not capture (see :class:`SourceFile`).

    Frame 0 of a cgspeed file when it is a T-pose; for Daz files also the frames after it
    that still blend out of the T-pose (a bone turning faster than ``_LEAD_DEG`` per frame)
    and any frame before a root teleport among the first ``_LEAD_MAX`` frames.
    """
    if kind not in _CONVERTER_TPOSE or bvh.n_frames < 2:
        return 0
    m = replace(bvh, data=bvh.data[: _LEAD_MAX + 2]).to_motion()
    grot, gpos = m.global_transforms()
    pts = _anchor_points(JOINT_MAPS[kind], m.skeleton, grot, gpos)
    if not tpose_frame_mask(pts[:1])[0]:
        return 0
    n = 1
    if kind == "cmu_daz":
        turn = _bone_turn_deg(pts) * (120.0 / fps)
        while n < min(_LEAD_MAX, len(turn)) and turn[n] > _LEAD_DEG:
            n += 1
        speed = np.linalg.norm(np.diff(pts[:, 0], axis=0), axis=-1) * mpu * fps
        jumps = np.flatnonzero(speed[1:] > _TELEPORT_MPS) + 1  # jump from frame i to i + 1
        if len(jumps):
            n = max(n, int(jumps[-1]) + 1)
    return min(n, bvh.n_frames - 1)


#: Wordings of a licence that rules out commercial use (on the text upper-cased, words split
#: by single spaces): 'CC BY-NC 4.0', 'Attribution-NonCommercial', 'not for commercial use',
#: 'commercial use prohibited', 'research only' ...
_NON_COMMERCIAL = re.compile(
    r"\bNC\b|\bBY NC\b|\bNON ?COMMERCIAL|\bNOT (?:FOR |TO BE USED FOR )?(?:ANY )?COMMERCIAL|\bNO COMMERCIAL"
    r"|COMMERCIAL (?:USE |PURPOSES )?(?:IS |ARE )?(?:PROHIBITED|FORBIDDEN|NOT (?:ALLOWED|PERMITTED))"
    r"|\b(?:RESEARCH|ACADEMIC|EDUCATIONAL|PERSONAL|NON PROFIT)(?: USE| PURPOSES)? ONLY\b"
    r"|\bONLY FOR (?:RESEARCH|ACADEMIC|EDUCATIONAL|PERSONAL)")


def _non_commercial(licence: str) -> bool:
    """Whether a licence text restricts use to non-commercial purposes, however it is spelled
    (:data:`_NON_COMMERCIAL`)."""
    return bool(_NON_COMMERCIAL.search(" ".join(re.findall(r"[A-Z0-9]+", licence.upper()))))


def _license(kind: str, row: dict | None) -> tuple[str, bool]:
    if row is not None and row.get("license", "").strip():
        lic = row["license"].strip()
        return lic, not _non_commercial(lic)
    if kind == "bandai":
        return ("CC BY-NC 4.0 (Bandai Namco Research Inc.) - NON-COMMERCIAL only "
                "(by skeleton kind; not in MANIFEST.tsv)"), False
    return "unknown (not listed in MANIFEST.tsv)", False


def describe(path: Path, data_dir: Path, manifest: dict[str, dict[str, str]] | None = None) -> SourceFile:
    """A :class:`SourceFile` for ``path`` (inside ``data_dir``); problems go to ``error``."""
    path = Path(path).resolve()
    data_dir = Path(data_dir).resolve()
    try:
        rel = path.relative_to(data_dir).as_posix()
    except ValueError:
        raise SourceError(f"{path}: not inside the data folder {data_dir} (a link out of it?)") from None
    manifest = _read_manifest(data_dir) if manifest is None else manifest
    row = manifest.get(rel)
    base = dict(rel_path=rel, path=path, in_manifest=row is not None,
                description=(row or {}).get("description", "").strip(), notes=(row or {}).get("notes", "").strip())
    try:
        bvh = read_bvh(path, strict=False)
        kind = detect_kind(bvh.skeleton, str(path))
    except (BVHError, UnknownSkeletonError) as e:
        lic, ok = _license("unknown", row)
        return SourceFile(kind="unknown", license=lic, commercial_ok=ok, error=str(e), **base)

    lic, ok = _license(kind, row)
    header_fps = _header_fps(bvh.frame_time)
    fps, fps_from = header_fps, "header"
    trial = partner = performer = None
    if kind in _CMU_KINDS and (m := _TRIAL.match(path.stem)):
        trial = f"{int(m.group(1)):02d}_{int(m.group(2)):02d}"
        rates_csv = data_dir / _CMU_FRAMERATES
        rates = _cmu_framerates(rates_csv, rates_csv.stat().st_mtime) if rates_csv.exists() else {}
        if trial in rates:
            fps, fps_from = rates[trial], "cmu index"
        elif kind == "cmu_amc_raw":  # amc2bvh writes 0.033333 whatever the capture rate was
            fps, fps_from = _CMU_DEFAULT_FPS, "cmu default"
        index = data_dir / _CMU_INDEX
        if index.exists():
            pairs = _cmu_pairs(index, index.stat().st_mtime)
            if trial in pairs:
                partner, performer = pairs[trial]
            if not base["description"]:
                base["description"] = _cmu_index(index, index.stat().st_mtime)[0].get(trial, "")
    rate = None  # a wrong Frame Time would make far too many (or too few) frames at 30 fps
    if not MIN_SOURCE_FPS <= fps <= MAX_SOURCE_FPS:
        rate = (f"{fps:g} frames a second ({fps_from}: 'Frame Time' {bvh.frame_time:g} s) is no capture rate "
                f"({MIN_SOURCE_FPS:g} to {MAX_SOURCE_FPS:g} here)")
    elif bvh.n_frames / fps > MAX_SOURCE_SECONDS:
        rate = (f"{bvh.n_frames} frames at {fps:g} frames a second ({fps_from}) last {bvh.n_frames / fps / 3600:.1f} "
                f"h, more than {MAX_SOURCE_SECONDS / 3600:g} h of capture in one file")
    if rate:
        return SourceFile(kind=kind, license=lic, commercial_ok=ok, error=(
            f"{path}: {rate}: its Frame Time is wrong (capture runs at 24-240 frames a second); fix it or leave "
            "the file out"), **base)
    return SourceFile(
        kind=kind, license=lic, commercial_ok=ok, trial=trial, partner_trial=partner, performer=performer,
        fps=float(fps), fps_from=fps_from, header_fps=header_fps, metres_per_unit=METRES_PER_UNIT[kind],
        tpose_frames=_lead_in_frames(bvh, kind, fps, METRES_PER_UNIT[kind]), n_frames=bvh.n_frames,
        n_joints=len(bvh.skeleton),
        warnings=tuple(bvh.warnings), **base,
    )


# --------------------------------------------------------------------------- the folder


def discover(data_dir: Path) -> list[SourceFile]:
    """Every ``*.bvh`` under ``data_dir`` (sorted by relative path), described.

    Files that cannot be used are included with ``error`` set; two-person files get their
    ``pair_key`` when the partner file of the same kind is present too.
    """
    data_dir = Path(data_dir).resolve()
    if not data_dir.is_dir():
        raise SourceError(f"{data_dir}: no such data folder; pass --data or set CHOREO_DATA")
    manifest = _read_manifest(data_dir)
    paths = sorted((p for p in data_dir.rglob("*") if p.suffix.lower() == ".bvh" and (p.is_file() or p.is_symlink())),
                   key=lambda p: p.relative_to(data_dir).as_posix())
    real = {p.resolve() for p in paths if p.resolve() == p.absolute()}  # reached without a link
    files = []
    for p in paths:
        rel = p.relative_to(data_dir).as_posix()
        target = p.resolve()
        why = None
        if p.is_symlink() and not target.is_file():
            why = f"a link to {target}, which is not a file"
        elif not target.is_relative_to(data_dir):
            why = f"a link to {target}, outside the data folder {data_dir}: copy the file into the folder instead"
        elif target != p.absolute() and target in real:  # a linked file, or one in a linked folder
            why = f"a link to {target.relative_to(data_dir).as_posix()}, which is loaded already"
        if why:
            files.append(SourceFile(rel_path=rel, path=p, in_manifest=rel in manifest, kind="unknown",
                                    license=_license("unknown", manifest.get(rel))[0], commercial_ok=False,
                                    error=f"{p}: {why}"))
            continue
        files.append(describe(p, data_dir, manifest))
    present = {(f.kind, f.trial) for f in files if f.trial and not f.error}
    keep: dict[str, str] = {}  # trial -> the file that stands for it
    for f in sorted((f for f in files if f.trial and not f.error), key=lambda f: _KIND_PREFERENCE.index(f.kind)):
        keep.setdefault(f.trial, f.rel_path)
    out = []
    for f in files:
        if f.partner_trial and (f.kind, f.partner_trial) in present:
            a, b = (f.trial, f.partner_trial) if f.performer == "A" else (f.partner_trial, f.trial)
            f = replace(f, pair_key=f"{a}+{b}")
        if f.trial and not f.error and keep[f.trial] != f.rel_path:
            f = replace(f, duplicate_of=keep[f.trial])
        out.append(f)
    return out


# --------------------------------------------------------------------------- loading


def load_source(sf: SourceFile) -> Motion:
    """The file's motion on its own skeleton and units, T-pose dropped, at the true fps."""
    if sf.error:
        raise SourceError(sf.error)
    raw = _read_bytes(sf.path)
    reason = REFUSED.get(hashlib.sha256(raw).hexdigest())
    if reason:
        raise SourceError(f"{sf.path}: refused after inspection: {reason}")
    bvh = parse_bvh(raw, str(sf.path), strict=False)
    m = bvh.to_motion(fps=sf.fps)
    if bvh.n_frames - sf.tpose_frames < 1:
        raise SourceError(f"{sf.path}: no frames left after dropping {sf.tpose_frames} T-pose frame(s)")
    m = m.slice(sf.tpose_frames, bvh.n_frames)
    _check_plausible(m, sf)
    return m


#: Files looked at and refused, by SHA-256 of their bytes (so a renamed or moved copy is
#: refused too), with the reason.  What the generic checks below do not catch.
REFUSED: dict[str, str] = {
    "d65518c512f58ee8b612b0a8bb57ddd7161d5a775d85c6e2af4199e19dc7029f": (
        "CMU Daz 07_12 'brisk walk' is corrupt: on a contact sheet the legs swing up to the "
        "horizontal, forwards and backwards, at every step, and the root sits 0.8 m below the floor "
        "(its first frames 2.4 m away); leave it out"
    ),
}


def _read_bytes(path: Path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as e:
        raise SourceError(f"{path}: cannot read the file: {e.strerror or e}") from None


#: Bones of a person do not keep turning faster than this (deg/s) on 1 % of the frames; the
#: staged data peaks at ~2,200 (Bandai waving and dashing), a scrambled file at ~6,500.
_MAX_TURN_P99 = 4000.0


def _check_plausible(m: Motion, sf: SourceFile) -> None:
    """:class:`SourceError` for motion no person performs (scrambled or teleporting data)."""
    if m.n_frames < 2:
        return
    grot, gpos = m.global_transforms()
    pts = _anchor_points(JOINT_MAPS[sf.kind], m.skeleton, grot, gpos)
    turn = np.percentile(_bone_turn_deg(pts), 99) * m.fps
    if turn > _MAX_TURN_P99:
        raise SourceError(
            f"{sf.path}: implausible motion: on 1 % of the frames a bone turns faster than {turn:.0f} deg/s "
            f"(limit {_MAX_TURN_P99:.0f}); the file's rotation channels look scrambled, or its Frame Time is too "
            f"short ({m.fps:g} frames a second, from the {sf.fps_from}) -- fix it or leave the file out"
        )
    speed = np.linalg.norm(np.diff(pts[:, 0], axis=0), axis=-1) * sf.metres_per_unit * m.fps
    if speed.max() > _TELEPORT_MPS:
        k = int(np.argmax(speed))
        raise SourceError(
            f"{sf.path}: the root jumps {speed[k] / m.fps:.2f} m between kept frames {k} and {k + 1} "
            f"({speed[k]:.0f} m/s, limit {_TELEPORT_MPS:.0f}); the root channels are broken there"
        )


def load_canonical(sf: SourceFile, fps: float = CANONICAL_FPS) -> Motion:
    """The file's motion on :data:`~choreo.retarget.CANONICAL`, metres, resampled to ``fps``.

    Canonical frame ``k`` is source time ``k / fps`` after the first kept source frame.
    """
    return resample(retarget(load_source(sf), sf.kind, sf.metres_per_unit), fps)
