"""From a generated candidate to a :class:`choreo.export.SceneMotion` that can be exported.

:func:`choreo.synthesis.rebuild_candidate` gives every character's edited motion on its own
regular 30 fps clock, starting at its own scene time.  Here they are put on one scene clock:
frame 0 is the earliest character start, every character is padded to the common length by
holding its first and last poses, and each scripted event is located on that clock from the
frames its clips were assembled at (warped times), with the annotated contact frame when the
clip has one.
"""

from __future__ import annotations

import numpy as np

from . import __version__
from .export import SceneMotion
from .skeleton import Motion


def _pad(motion: Motion, before: int, total: int) -> Motion:
    """Hold the first pose ``before`` frames and the last pose up to ``total`` frames."""
    after = total - before - motion.n_frames
    rot = np.concatenate([np.repeat(motion.rotations[:1], before, 0), motion.rotations,
                          np.repeat(motion.rotations[-1:], max(after, 0), 0)])[:total]
    pos = np.concatenate([np.repeat(motion.positions[:1], before, 0), motion.positions,
                          np.repeat(motion.positions[-1:], max(after, 0), 0)])[:total]
    return Motion(motion.skeleton, rot, pos, motion.fps)


def scene_motion(result, index: int, db, paths, spec_text: str = "", extra: dict | None = None) -> SceneMotion:
    """Candidate ``index`` of ``result`` (a :class:`choreo.synthesis.GenerateResult`) as a scene."""
    from .synthesis import rebuild_candidate

    chars = rebuild_candidate(result, index, db, paths)
    fps = float(result.fps)
    t0 = min(rc.start_time for rc in chars.values())
    starts = {name: int(round((rc.start_time - t0) * fps)) for name, rc in chars.items()}
    total = max(starts[n] + rc.motion.n_frames for n, rc in chars.items())
    names = [c for c in result.scene.characters if c in chars]
    motions = [_pad(chars[n].motion, starts[n], total) for n in names]

    where: dict[str, dict] = {}
    for name in names:
        rc = chars[name]
        for eid, clip, first in rc.clips:
            c = db.clips[int(clip)]
            n = int(c["stop"] - c["start"])
            last = min(int(first) + n - 1, len(rc.times) - 1)
            a = int(round((rc.times[int(first)] - t0) * fps))
            b = int(round((rc.times[last] - t0) * fps)) + 1
            contact = None
            if c.get("contacts"):
                k = int(c["contacts"][0]["frame"]) - int(c["start"])
                k = min(max(int(first) + k, 0), len(rc.times) - 1)
                contact = int(round((rc.times[k] - t0) * fps))
            w = where.setdefault(eid, {"start": a, "stop": b, "contact": contact, "who": []})
            w["start"], w["stop"] = min(w["start"], a), max(w["stop"], b)
            if w["contact"] is None:
                w["contact"] = contact
            w["who"].append(name)
    events = []
    for ev in result.scene.events:
        if ev.id not in where or getattr(ev, "pseudo", False):
            continue
        w = where[ev.id]
        start, stop = max(0, w["start"]), min(total, max(w["stop"], w["start"] + 1))
        contact = w["contact"] if w["contact"] is not None and start <= w["contact"] < stop else None
        events.append({"id": ev.id, "verb": ev.verb, "characters": list(ev.participants), "objects": list(ev.objects),
                       "start_frame": int(start), "stop_frame": int(stop), "contact_frame": contact})
    metadata = {
        "spec": spec_text, "seed": int(result.seed), "database_key": result.database_key,
        "candidate": int(index), "choreo_version": __version__,
        "units": "metres, seconds; Y up; 30 fps; quaternions (x, y, z, w)",
    }
    metadata.update(extra or {})
    return SceneMotion(f"{result.scene.name}_{index:04d}", names, motions, events, metadata)
