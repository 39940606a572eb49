"""The motion database: every usable frame of the capture on one canonical frame axis.

Layout (N frames, J canonical joints, T takes, C clips), in the spirit of a struct of arrays:

=======================  ===============  ==================================================
``rotations``            ``(N, J, 4)``    local joint rotations, quaternions ``(x, y, z, w)``
``root_positions``       ``(N, 3)``       Hips position, metres, the take's world frame, Y up
``ground``               ``(N, 3)``       ground frame per frame: ``x, z`` (m), heading (rad)
                                          about +Y from +Z towards +X (:mod:`choreo.ground`)
``take_start/stop``      ``(T,)``         frame ranges ``[start, stop)`` of each take
``clip_start/stop``      ``(C,)``         event clips on the same axis, ``[start, stop)``
``clip_take``            ``(C,)``         the take a clip lies in
``clip_partner``         ``(C,)``         index of the partner clip, ``-1`` for none
``idle``                 ``(N,)`` bool    frames that are idle filler (no clip, not excluded)
=======================  ===============  ==================================================

A *take* is one source file (after the T-pose drop, retargeted, resampled to 30 fps) or
one synthesized clip.  Frames never cross a take boundary.  Per-take and per-clip records
that are not numbers (names, verbs, phrases, contacts, licences) are small lists of dicts.

:func:`build` makes a database from a data folder and the shipped annotations and caches it
(:mod:`choreo.cache`); :func:`load_or_build` returns the cached one when nothing it depends
on has changed.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from . import __version__, cache
from .annotations import Annotations, check_against_frames, load_annotations
from .bvh import BVHError
from .ground import ground_frames
from .retarget import CANONICAL
from .skeleton import Motion, Skeleton, forward_kinematics
from .sources import SourceFile, discover, load_canonical

FORMAT_VERSION = 1
FPS = 30.0

#: ``progress(done, total, label)``, called as the build advances; the CLI draws a bar.
Progress = Callable[[int, int, str], None]


@dataclass(frozen=True)
class BuildOptions:
    """What a build depends on besides the files themselves."""

    include_noncommercial: bool = True  # Bandai Namco data, CC BY-NC 4.0
    synthesize_reactions: bool = True  # issue 2 item 6: responsive clips for every attack
    idle_clips: bool = True  # standing windows as 'idle' clips, for idle and pseudo event nodes
    idle_clip_seconds: float = 0.8
    max_idle_clips: int = 40


@dataclass(frozen=True, eq=False)
class Database:
    """Arrays on one frame axis plus take and clip records; see the module docstring."""

    skeleton: Skeleton
    fps: float
    rotations: np.ndarray
    root_positions: np.ndarray
    ground: np.ndarray
    take_start: np.ndarray
    take_stop: np.ndarray
    clip_start: np.ndarray
    clip_stop: np.ndarray
    clip_take: np.ndarray
    clip_partner: np.ndarray
    idle: np.ndarray
    takes: list[dict]
    clips: list[dict]
    pairs: list[dict]
    errors: list[dict]
    warnings: list[str] = field(default_factory=list)
    key: str = ""
    options: BuildOptions = field(default_factory=BuildOptions)

    @property
    def n_frames(self) -> int:
        return int(self.rotations.shape[0])

    def positions(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """World joint positions ``(n, J, 3)`` in metres for frames ``[start, stop)``."""
        stop = self.n_frames if stop is None else stop
        rot = self.rotations[start:stop]
        pos = np.broadcast_to(self.skeleton.offsets, rot.shape[:2] + (3,)).copy()
        pos[:, 0] = self.root_positions[start:stop]
        return forward_kinematics(self.skeleton.parents, rot, pos)[1]

    def motion(self, start: int, stop: int) -> Motion:
        """Frames ``[start, stop)`` as a canonical :class:`Motion`."""
        return Motion.from_root(self.skeleton, self.rotations[start:stop], self.root_positions[start:stop], self.fps)

    def take_of(self, frame: int) -> int:
        return int(np.searchsorted(self.take_stop, frame, side="right"))

    def clip_index(self, clip_id: str) -> int:
        for i, c in enumerate(self.clips):
            if c["id"] == clip_id:
                return i
        raise KeyError(f"no clip {clip_id!r} in the database")

    # ------------------------------------------------------------------ summary
    def info(self) -> dict[str, Any]:
        """The figures ``choreo db info`` prints."""
        real = [t for t in self.takes if not t["synthetic"]]
        sources: Counter = Counter()
        for t in real:
            sources[t["kind"]] += t["stop"] - t["start"]
        verbs: dict[str, dict[str, int]] = {}
        for c in self.clips:
            verbs.setdefault(c["verb"], Counter())[c["role"]] += 1
        licences = sorted({t["license"] for t in real})
        synthetic_frames = sum(t["stop"] - t["start"] for t in self.takes if t["synthetic"])
        return {
            "key": self.key,
            "files": len(real),
            "frames": self.n_frames,
            "fps": self.fps,
            "seconds": round(self.n_frames / self.fps, 2),
            "skeleton": list(self.skeleton.names),
            "sources": dict(sorted(sources.items())),
            "verbs": {v: dict(sorted(r.items())) for v, r in sorted(verbs.items())},
            "pairs": {
                # a captured pair is two clips that name each other (counted once)
                "captured": int(np.sum((self.clip_partner >= 0) & (self.clip_partner > np.arange(len(self.clips))))),
                "composed": sum(1 for p in self.pairs if not p["captured"]),
            },
            "synthetic": {
                "clips": sum(1 for c in self.clips if c["synthetic"]),
                "frames": synthetic_frames,
            },
            "idle_seconds": round(float(self.idle.sum()) / self.fps, 2),
            "licences": licences,
            "noncommercial_included": self.options.include_noncommercial,
            "errors": self.errors,
            "warnings": self.warnings,
        }

    # ------------------------------------------------------------------ storage
    def _arrays(self) -> dict[str, np.ndarray]:
        return {
            "rotations": self.rotations.astype(np.float32),
            "root_positions": self.root_positions,
            "ground": self.ground,
            "take_start": self.take_start,
            "take_stop": self.take_stop,
            "clip_start": self.clip_start,
            "clip_stop": self.clip_stop,
            "clip_take": self.clip_take,
            "clip_partner": self.clip_partner,
            "idle": self.idle,
        }


_REQUIRED = ("rotations", "root_positions", "ground", "take_start", "take_stop", "clip_start",
             "clip_stop", "clip_take", "clip_partner", "idle")


def _from_cache(arrays: dict[str, np.ndarray], meta: dict, key: str) -> Database:
    opts = BuildOptions(**meta["options"])
    rot = arrays["rotations"].astype(np.float64)
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    db = Database(CANONICAL, meta["fps"], rot, arrays["root_positions"], arrays["ground"],
                  arrays["take_start"], arrays["take_stop"], arrays["clip_start"], arrays["clip_stop"],
                  arrays["clip_take"], arrays["clip_partner"], arrays["idle"].astype(bool),
                  meta["takes"], meta["clips"], meta["pairs"], meta["errors"], meta["warnings"], key, opts)
    _check_consistent(db)
    return db


def _check_consistent(db: Database) -> None:
    """Structural checks on a loaded database (shapes, ranges); raises CacheError."""
    N, J = db.rotations.shape[:2]
    problems = []
    if J != len(db.skeleton):
        problems.append(f"{J} joints, canonical skeleton has {len(db.skeleton)}")
    if db.root_positions.shape != (N, 3) or db.ground.shape != (N, 3) or db.idle.shape != (N,):
        problems.append("per-frame arrays disagree in length")
    if len(db.takes) != len(db.take_start) or len(db.clips) != len(db.clip_start):
        problems.append("records and arrays disagree in count")
    if len(db.take_stop) and (db.take_stop[-1] != N or np.any(db.take_start >= db.take_stop)):
        problems.append("take ranges do not tile the frame axis")
    if len(db.clip_start) and (np.any(db.clip_start < 0) or np.any(db.clip_stop > N)):
        problems.append("clip ranges outside the frame axis")
    if not np.all(np.isfinite(db.rotations)) or not np.all(np.isfinite(db.root_positions)):
        problems.append("non-finite values")
    if problems:
        raise cache.CacheError("database cache is inconsistent: " + "; ".join(problems))


def dependency_key(data_dir: Path, options: BuildOptions, annotation_dir: Path | None = None) -> tuple[str, list[SourceFile]]:
    """Hash of everything a build depends on, and the discovered source files."""
    files = discover(data_dir)
    if not options.include_noncommercial:
        files = [f for f in files if f.commercial_ok]
    ann_dir = annotation_dir or _default_annotation_dir()
    ann_files = sorted(ann_dir.glob("*.yaml"))
    key = cache.digest(
        FORMAT_VERSION,
        __version__,
        cache.file_digest([f.path for f in files]),
        [f.rel_path for f in files],
        cache.file_digest(ann_files),
        [p.name for p in ann_files],
        options.__dict__,
    )
    return key, files


def _default_annotation_dir() -> Path:
    from .config import PACKAGE_DATA

    return PACKAGE_DATA / "annotations"


def load_or_build(data_dir: Path, cache_dir: Path, options: BuildOptions = BuildOptions(),
                  progress: Progress | None = None, rebuild: bool = False) -> tuple[Database, dict]:
    """The cached database if valid, else a fresh build (then cached).

    Returns ``(database, report)``; ``report`` says ``"loaded"`` / ``"built"`` and, when a
    cache entry was found but could not be trusted, why (``"cache_problem"``).
    """
    key, files = dependency_key(data_dir, options)
    report: dict[str, Any] = {"key": key, "cache_dir": str(cache_dir)}
    if not rebuild:
        try:
            arrays, meta = cache.load(cache_dir, "database", key, FORMAT_VERSION, _REQUIRED)
            db = _from_cache(arrays, meta, key)
            report["status"] = "loaded"
            return db, report
        except FileNotFoundError:
            pass
        except (cache.CacheError, KeyError, TypeError, ValueError) as e:
            report["cache_problem"] = str(e)
    db = build(files, options, progress=progress, key=key)
    cache.save(cache_dir, "database", key, FORMAT_VERSION, db._arrays(), {
        "fps": db.fps, "takes": db.takes, "clips": db.clips, "pairs": db.pairs,
        "errors": db.errors, "warnings": db.warnings, "options": options.__dict__, "skeleton": list(db.skeleton.names),
    })
    cache.prune(cache_dir, "database", key)
    report["status"] = "built"
    return db, report


def build(files: list[SourceFile], options: BuildOptions = BuildOptions(),
          annotations: Annotations | None = None, progress: Progress | None = None, key: str = "") -> Database:
    """Load, retarget and label every file; synthesize reactions; concatenate."""
    annotations = annotations if annotations is not None else load_annotations()
    motions: list[tuple[SourceFile, Motion]] = []
    errors: list[dict] = []
    warnings: list[str] = []
    total = len(files) + (1 if options.synthesize_reactions else 0)
    for i, sf in enumerate(files):
        if progress:
            progress(i, total, sf.rel_path)
        try:
            m = load_canonical(sf)
        except (BVHError, ValueError) as e:
            errors.append({"file": sf.rel_path, "reason": str(e)})
            continue
        motions.append((sf, m))
        warnings.extend(f"{sf.rel_path}: {w}" for w in sf.warnings)

    n_frames = {sf.rel_path: m.n_frames for sf, m in motions}
    in_folder = {sf.rel_path for sf in files}
    absent = sorted(rel for rel in annotations.files if rel not in in_folder)
    if absent:  # a data folder with part of the default data: those labels simply have no file here
        warnings.append(f"annotations: {len(absent)} labelled file(s) are not in this data folder, so their labels "
                        f"are not used (e.g. {', '.join(absent[:3])})")
    # labels of the files loaded (those that failed to load have their own error)
    here = Annotations({rel: fa for rel, fa in annotations.files.items() if rel in n_frames}, annotations.origin)
    for p in check_against_frames(here, n_frames):
        errors.append({"file": "annotations", "reason": p})
    loaded = set(n_frames)

    rotations, roots, takes, starts = [], [], [], []
    cursor = 0
    take_of_file: dict[str, int] = {}
    for sf, m in motions:
        take_of_file[sf.rel_path] = len(takes)
        takes.append({
            "name": sf.rel_path, "kind": sf.kind, "license": sf.license, "synthetic": False,
            "commercial_ok": sf.commercial_ok, "description": sf.description,
            "pair": sf.pair_key, "performer": sf.performer,
            "start": cursor, "stop": cursor + m.n_frames,
        })
        rotations.append(m.rotations)
        roots.append(m.root_positions)
        starts.append(cursor)
        cursor += m.n_frames

    clips: list[dict] = []
    excluded_ranges: list[tuple[int, int]] = []
    for rel, entry in annotations.files.items():
        if rel not in loaded:
            continue
        base = takes[take_of_file[rel]]["start"]
        n = n_frames[rel]
        for a, b in entry.exclude:
            excluded_ranges.append((base + min(a, n), base + min(b, n)))
        for c in entry.clips:
            if c.stop > n:  # reported above: the file is shorter than its labels (another version of it?)
                continue
            clips.append(_clip_record(c, take_of_file[rel], base))

    pairs: list[dict] = []
    if options.synthesize_reactions:
        if progress:
            progress(len(files), total, "synthesizing hit reactions")
        from .pairing import compose_pairs  # heavy; only when asked

        db_partial = _assemble(rotations, roots, takes, clips, excluded_ranges, [], errors, [], key, options)
        synth = compose_pairs(db_partial)
        for sc in synth.clips:
            t = len(takes)
            takes.append({
                "name": f"synthetic/{sc.id}", "kind": "synthetic",
                "license": "; ".join(sc.licenses) + " (synthesized from it)",
                "synthetic": True, "commercial_ok": bool(sc.commercial_ok), "description": "synthesized hit reaction",
                "pair": None, "performer": None, "start": cursor, "stop": cursor + sc.motion.n_frames,
                "made_from": list(sc.made_from),
            })
            rotations.append(sc.motion.rotations)
            roots.append(sc.motion.root_positions)
            clips.append({
                "id": sc.id, "verb": sc.verb, "role": sc.role, "take": t,
                "start": cursor + sc.start, "stop": cursor + sc.stop, "partner": None,
                "phrases": dict(sc.phrases), "contacts": [dict(x, frame=x["frame"] + cursor) for x in sc.contacts],
                "synthetic": True, "verified": False, "made_from": list(sc.made_from),
            })
            cursor += sc.motion.n_frames
        pairs = [p.to_record() for p in synth.pairs]
        warnings.extend(f"no reaction synthesized for {s}" for s in synth.skipped)
    db = _assemble(rotations, roots, takes, clips, excluded_ranges, pairs, errors, warnings, key, options)
    if options.idle_clips:
        clips = clips + _idle_clips(db, options)
        db = _assemble(rotations, roots, takes, clips, excluded_ranges, pairs, errors, warnings, key, options)
    if progress:
        progress(total, total, "done")
    return db


def _idle_clips(db: "Database", options: BuildOptions) -> list[dict]:
    """Short standing windows of real idle frames, as clips of the verb ``idle``.

    They are the motion of idle events and of the pseudo event nodes the event graph inserts
    (paper §4: "the character idles for a short while"): like any event clip they get
    connecting paths in and out.  At most one window per take, taken round-robin over source
    kinds so every source contributes, ``options.idle_clip_seconds`` long, from the middle of
    the take's longest upright standing stretch of idle frames (``pairing.standing_windows``,
    arms free).
    """
    from .pairing import standing_windows

    n = int(round(options.idle_clip_seconds * db.fps))
    by_kind: dict[str, list[dict]] = {}
    for t, take in enumerate(db.takes):
        if take["synthetic"]:
            continue
        a, b = take["start"], take["stop"]
        # arms free (a guard or folded arms is still idle standing), a little sway allowed
        runs = standing_windows(db.positions(a, b), db.fps, min_seconds=options.idle_clip_seconds,
                                max_joint_speed=0.5, hands_below_chest=False)
        best = None
        for s, e in runs:
            ok = db.idle[a + s:a + e]
            # longest stretch of the run that is idle throughout
            edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]]))).reshape(-1, 2)
            for u, v in edges:
                if v - u >= n and (best is None or v - u > best[1] - best[0]):
                    best = (int(a + s + u), int(a + s + v))
        if best is None:
            continue
        mid = (best[0] + best[1] - n) // 2
        by_kind.setdefault(take["kind"], []).append({
            "id": f"idle_{t:03d}_{mid - a}", "verb": "idle", "role": "single", "take": t,
            "start": mid, "stop": mid + n, "partner": None, "phrases": {}, "contacts": [],
            "synthetic": False, "verified": False, "auto": True, "made_from": [],
        })
    out: list[dict] = []
    queues = [by_kind[k] for k in sorted(by_kind)]
    while len(out) < options.max_idle_clips and any(queues):
        for q in queues:
            if q and len(out) < options.max_idle_clips:
                out.append(q.pop(0))
    return sorted(out, key=lambda c: c["start"])


def _clip_record(c, take: int, base: int) -> dict:
    return {
        "id": c.id, "verb": c.verb, "role": c.role, "take": take,
        "start": base + c.start, "stop": base + c.stop, "partner": c.partner,
        "phrases": c.phrases.model_dump(exclude_none=True) if c.phrases else {},
        "contacts": [
            {"frame": base + x.frame, "part": x.part, "partner_part": x.partner_part} for x in c.contacts
        ],
        "synthetic": False, "verified": bool(c.verified), "made_from": [],
    }


def _assemble(rotations, roots, takes, clips, excluded_ranges, pairs, errors, warnings, key, options) -> Database:
    rot = np.concatenate(rotations) if rotations else np.zeros((0, len(CANONICAL), 4))
    root = np.concatenate(roots) if roots else np.zeros((0, 3))
    N = rot.shape[0]
    take_start = np.array([t["start"] for t in takes], dtype=np.int64)
    take_stop = np.array([t["stop"] for t in takes], dtype=np.int64)
    ground = np.zeros((N, 3))
    for t in takes:  # per take: the ground frame never looks across a take boundary
        a, b = t["start"], t["stop"]
        pos = np.broadcast_to(CANONICAL.offsets, (b - a, len(CANONICAL), 3)).copy()
        pos[:, 0] = root[a:b]
        grot, gpos = forward_kinematics(CANONICAL.parents, rot[a:b], pos)
        ground[a:b] = ground_frames(grot, gpos)
    ids = {c["id"]: i for i, c in enumerate(clips)}
    clip_start = np.array([c["start"] for c in clips], dtype=np.int64)
    clip_stop = np.array([c["stop"] for c in clips], dtype=np.int64)
    clip_take = np.array([c["take"] for c in clips], dtype=np.int64)
    clip_partner = np.array([ids.get(c["partner"], -1) if c["partner"] else -1 for c in clips], dtype=np.int64)
    idle = np.ones(N, bool)
    for s, e in zip(clip_start, clip_stop):
        idle[s:e] = False
    for s, e in excluded_ranges:
        idle[s:e] = False
    for t in takes:
        if t["synthetic"]:
            idle[t["start"]:t["stop"]] = False
    return Database(CANONICAL, FPS, rot, root, ground, take_start, take_stop, clip_start, clip_stop,
                    clip_take, clip_partner, idle, takes, clips, pairs, errors, warnings, key, options)


def info_json(db: Database) -> str:
    return json.dumps(db.info(), indent=2)
