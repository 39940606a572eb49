"""Interaction pairs that were not captured together (paper §6, Partner Changing).

The paper pairs an active clip with a responsive clip captured separately and constrains the
new pair by the inter-personal transform ``T^ar`` at the frames where they interact.  Here
most attacks were captured alone and no reaction was captured at all, so every attack clip
gets *synthesized* responsive clips (:mod:`choreo.reactions`, one per strength) made on real
standing frames of the database, and each is placed against its attacker so that, at the
contact frame, the striking part (a fist, a foot) meets the part hit (head, stomach ...) on
the floor plane, the responder facing the way the verb implies.  Captured pairs (the
annotations name each other) are recorded too, with their placement measured from the data.

Frames and units
----------------
World positions ``(F, J, 3)`` in metres, Y up, on the canonical skeleton; floor frames and
2-D transforms follow :mod:`choreo.ground`: ``(x, z, heading)``, heading about +Y from +Z
towards +X, a floor point ``(x, z)`` is the complex ``z + i x``.  A *placement* is the 2-D
rigid transform applied to the responsive clip's world coordinates (rotation about +Y by
``heading`` about the world origin, then the offset ``(x, z)``) that puts it into the active
clip's world; ``T^ar`` is the responder's ground frame seen from the attacker's ground frame
at the contact frame (:func:`choreo.ground.relative`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from . import ground
from .annotations import STRENGTHS, VERBS, part_positions
from .reactions import ReactionConfig, loop_pingpong, synthesize_reaction, world_positions
from .retarget import CANONICAL
from .rotations import qmul
from .skeleton import Motion

__all__ = [
    "FACING", "STRIKER", "TARGET", "Placement", "ComposeConfig", "SynthesizedClip", "ComposedPair",
    "Composition", "place_partner", "facing_offset", "heading_of", "standing_windows", "place_motion",
    "hit_direction", "compose_pairs",
]


#: How the responder faces the active character, per pair verb: ``toward`` (face to face,
#: headings differ by 180 degrees), ``same`` (side by side or one behind the other, same
#: heading), ``left`` / ``right`` (the active character stands on the responder's left/right).
FACING: Mapping[str, str] = {
    "punch": "toward",
    "kick": "toward",
    "slash": "toward",
    "shake_hands": "toward",
    "throw": "toward",
    "comfort": "toward",
    "hold_hands": "same",
    "link_arms": "same",
}

#: Default striking part of an attack verb when its clip names none.
STRIKER: Mapping[str, str] = {"punch": "right_hand", "kick": "right_foot", "slash": "right_hand"}
#: Default part hit when the attack clip's contact names no partner part.
TARGET: Mapping[str, str] = {"punch": "head", "kick": "stomach", "slash": "chest"}

_FACING_OFFSET = {"toward": np.pi, "away": 0.0, "same": 0.0, "left": np.pi / 2, "right": -np.pi / 2}


def facing_offset(facing: str | float) -> float:
    """Responder heading minus active heading (radians) for a facing name or an explicit angle.

    ``toward``: pi (face to face).  ``away`` / ``same``: 0 (the responder turned away from an
    attacker behind it, or side by side).  ``left`` / ``right``: +-pi/2 -- for an active
    character facing the responder, the active then stands on the responder's left / right.
    """
    if isinstance(facing, str):
        try:
            return float(_FACING_OFFSET[facing])
        except KeyError:
            raise ValueError(f"facing must be one of {', '.join(_FACING_OFFSET)} or an angle in radians, got {facing!r}") from None
    f = float(facing)
    if not np.isfinite(f):
        raise ValueError(f"facing angle must be finite, got {facing}")
    return f


def heading_of(positions: np.ndarray, names: Sequence[str] = CANONICAL.names) -> np.ndarray:
    """Headings ``(...)`` (radians, :mod:`choreo.ground` convention) from joint positions ``(..., J, 3)``.

    The facing direction is ``left x up`` with ``left`` the hip-to-hip vector
    (RightUpLeg -> LeftUpLeg), the same axis the canonical Hips frame and
    :func:`choreo.ground.ground_frames` use.
    """
    positions = np.asarray(positions, dtype=float)
    index = {n: i for i, n in enumerate(names)}
    left = positions[..., index["LeftUpLeg"], :] - positions[..., index["RightUpLeg"], :]
    # left x up = (-left_z, 0, left_x); heading = atan2(facing_x, facing_z)
    return np.arctan2(-left[..., 2], left[..., 0])


class Placement(NamedTuple):
    """Where the responsive clip goes: apply ``(x, z, heading)`` to its world coordinates.

    ``x, z`` metres and ``heading`` radians (a rotation about +Y by ``heading`` about the world
    origin, then the offset).  ``vertical_gap`` (m): striking point height minus target point
    height at the contact frame (placement only works on the floor plane);
    ``horizontal_gap`` (m): what is left horizontally between the two points (the standoff).
    """

    x: float
    z: float
    heading: float
    vertical_gap: float
    horizontal_gap: float

    @property
    def transform(self) -> ground.Transform2D:
        return ground.Transform2D(np.exp(1j * self.heading), self.z + 1j * self.x)


def place_partner(
    active_pos: np.ndarray,
    active_contact_frame: int,
    active_part: str,
    responsive_pos: np.ndarray,
    responsive_contact_frame: int,
    target_part: str,
    facing: str | float = "toward",
    *,
    standoff: float = 0.0,
    approach: np.ndarray | None = None,
    active_heading: float | None = None,
    names: Sequence[str] = CANONICAL.names,
) -> Placement:
    """The 2-D transform putting the responsive clip where the active clip's contact lands.

    ``active_pos (F_a, J, 3)`` and ``responsive_pos (F_r, J, 3)`` world joint positions, each
    in its own clip's world; at ``active_contact_frame`` / ``responsive_contact_frame`` (frame
    indices into those arrays) the active character's ``active_part`` must meet the
    responder's ``target_part`` (:data:`choreo.annotations.BODY_PARTS` names).  The responder's
    heading becomes the active's plus :func:`facing_offset` ``(facing)``; then the offset is
    solved so the two part points coincide on the floor plane -- or, with ``standoff`` (m), so
    the striking point stops that far short of the target point along ``approach`` (the
    horizontal direction the strike travels, active world; default: from the active's hips to
    its striking point), which stands for the target's surface.  ``active_heading`` (radians)
    replaces the active character's hips heading as the reference of ``facing`` -- for a strike,
    the heading from the hips to the striking point: a boxer stands bladed, hips turned 45-90
    degrees from where the fist goes, and the opponent stands where the fist lands.  Time
    alignment is the caller's: the two contact frames are the frames that coincide.
    """
    a = np.asarray(active_pos, dtype=float)
    r = np.asarray(responsive_pos, dtype=float)
    for what, arr, f in (("active_pos", a, active_contact_frame), ("responsive_pos", r, responsive_contact_frame)):
        if arr.ndim != 3 or arr.shape[1:] != (len(names), 3):
            raise ValueError(f"{what} must be (F, {len(names)}, 3) world positions, got {arr.shape}")
        if not 0 <= f < arr.shape[0]:
            raise ValueError(f"{what}: contact frame {f} outside its {arr.shape[0]} frames")
    if standoff < 0 or not np.isfinite(standoff):
        raise ValueError(f"standoff must be a non-negative distance in metres, got {standoff}")
    pa, pr = a[active_contact_frame], r[responsive_contact_frame]
    strike = part_positions(pa, names, active_part)
    target = part_positions(pr, names, target_part)
    h_a = float(heading_of(pa, names)) if active_heading is None else float(active_heading)
    h_r = float(heading_of(pr, names))
    turn = float(ground.wrap_angle(h_a + facing_offset(facing) - h_r))
    if approach is None:
        approach = strike - pa[list(names).index("Hips")]
    u = np.asarray(approach, dtype=float) * np.array([1.0, 0.0, 1.0])
    n = np.linalg.norm(u)
    u = u / n if n > 1e-9 else np.zeros(3)
    rot = np.exp(1j * turn)
    c_target = rot * (target[2] + 1j * target[0])
    c_goal = (strike[2] + 1j * strike[0]) + standoff * (u[2] + 1j * u[0])
    off = c_goal - c_target
    return Placement(float(off.imag), float(off.real), turn, float(strike[1] - target[1]), float(standoff))


def place_motion(motion: Motion, transform: ground.Transform2D) -> Motion:
    """``motion`` moved rigidly on the floor by ``transform`` (a new Motion; root only changes)."""
    r = complex(np.asarray(transform.r))
    p = complex(np.asarray(transform.p))
    theta = np.angle(r)
    q = np.array([0.0, np.sin(theta / 2), 0.0, np.cos(theta / 2)])
    rot = np.array(motion.rotations, dtype=float)
    rot[:, 0] = qmul(q, rot[:, 0])
    pos = np.array(motion.positions, dtype=float)
    root = pos[:, 0]
    c = r * (root[:, 2] + 1j * root[:, 0]) + p
    pos[:, 0, 0], pos[:, 0, 2] = c.imag, c.real
    return Motion(motion.skeleton, rot, pos, motion.fps)


def standing_windows(
    positions: np.ndarray,
    fps: float,
    *,
    min_seconds: float = 1.0,
    max_root_speed: float = 0.15,
    max_joint_speed: float = 0.35,
    min_hips_height: float = 0.8,
    max_lean_deg: float = 20.0,
    hands_below_chest: bool = True,
    names: Sequence[str] = CANONICAL.names,
) -> list[tuple[int, int]]:
    """Frame ranges ``[start, stop)`` where the character stands still, upright.

    ``positions (F, J, 3)`` world, metres.  A frame stands when the hips move horizontally
    slower than ``max_root_speed`` (m/s), the 90th percentile of the joint speeds is below
    ``max_joint_speed`` (m/s), no joint moves faster than three times that (a wave is not
    standing), the hips are at least ``min_hips_height`` (m) above the floor, the torso
    (hips -> neck) leans less than ``max_lean_deg`` and, with ``hands_below_chest``, both hand
    tips are below the Chest joint (arms down; off for a boxer's guard).  Speeds are averaged
    over 5 frames.  Runs of at least ``min_seconds`` are returned.
    """
    p = np.asarray(positions, dtype=float)
    F = p.shape[0]
    if F < 2:
        return []
    index = {n: i for i, n in enumerate(names)}
    v = np.linalg.norm(np.diff(p, axis=0), axis=-1) * fps  # (F-1, J)
    v = np.concatenate([v[:1], v], axis=0)
    kernel = np.ones(5) / 5.0
    smooth = lambda x: np.convolve(np.pad(x, 2, mode="edge"), kernel, mode="valid")  # noqa: E731
    root_v = np.linalg.norm(np.diff(p[:, index["Hips"], [0, 2]], axis=0), axis=-1) * fps
    root_v = smooth(np.concatenate([root_v[:1], root_v]))
    joint_v = smooth(np.percentile(v, 90, axis=1))
    fastest = smooth(v.max(axis=1))
    torso = p[:, index["Neck"]] - p[:, index["Hips"]]
    lean = np.degrees(np.arccos(np.clip(torso[:, 1] / np.linalg.norm(torso, axis=-1), -1, 1)))
    ok = (root_v < max_root_speed) & (joint_v < max_joint_speed) & (fastest < 3.0 * max_joint_speed)
    ok &= (p[:, index["Hips"], 1] > min_hips_height) & (lean < max_lean_deg)
    if hands_below_chest:
        chest = p[:, index["Chest"], 1]
        ok &= (p[:, index["LeftHand_End"], 1] < chest) & (p[:, index["RightHand_End"], 1] < chest)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
    runs = edges.reshape(-1, 2)
    need = int(np.ceil(min_seconds * fps))
    return [(int(a), int(b)) for a, b in runs if b - a >= need]


def hit_direction(positions: np.ndarray, frame: int, part: str, fps: float, *, window: int = 4,
                  names: Sequence[str] = CANONICAL.names) -> np.ndarray:
    """Unit direction ``(3,)`` the striking ``part`` travels at ``frame`` (world of ``positions (F, J, 3)``).

    The mean velocity over the ``window`` frames before contact (about 0.13 s: at the contact
    frame a straight punch is at full reach and nearly stopped, after it it retracts).  A part moving slower than 0.3 m/s is taken to push straight
    out from the hips, horizontally.
    """
    p = np.asarray(positions, dtype=float)
    pts = part_positions(p[max(frame - window, 0): frame + 1], names, part)
    v = (pts[-1] - pts[0]) * fps / max(len(pts) - 1, 1)
    if np.linalg.norm(v) < 0.3:
        v = (pts[-1] - p[frame, list(names).index("Hips")]) * np.array([1.0, 0.0, 1.0])
    n = np.linalg.norm(v)
    if n < 1e-9:
        raise ValueError(f"cannot tell a hit direction at frame {frame}: part {part!r} neither moves nor leaves the hips")
    return v / n


@dataclass(frozen=True)
class ComposeConfig:
    """Choices of :func:`compose_pairs`."""

    strengths: tuple[str, ...] = STRENGTHS  # one synthesized reaction per attack clip and strength
    standoff_m: float = 0.0  # striking point this far short of the target point (0: points meet)
    # A weapon held in the striking hand lands this much further out, along the reach: the
    # Bandai slashes are two-handed swings of an uncaptured sword or stick (the labels name the
    # faster hand); 0.6 m is a short blade.  The responder stands that much further away.
    weapon_reach_m: tuple[tuple[str, float], ...] = (("slash", 0.6),)
    # Around the contact (frames before, after) every joint centre of the responder stays at
    # least clearance_m from the attacker's (striking limb excepted): the responder is pushed
    # back along the blow by up to max_push_m (a joint centre sits ~5 cm inside the skin, so
    # 10 cm between centres is about touching).
    clearance_m: float = 0.10
    max_push_m: float = 0.08
    clearance_frames: tuple[int, int] = (10, 5)
    # Shortest upright standing window used as a responder.  The Bandai takes start their
    # action within a few frames; the still stretches before, between and after actions last
    # 0.5-1.2 s (a shorter window is played forwards-backwards, see reactions.loop_pingpong).
    stand_seconds: float = 0.6
    # The boxer's guard bounces, leans forward and never stays still for a second: looser
    # criteria for standing windows of the boxing take (see standing_windows).
    guard_seconds: float = 0.6
    guard_max_joint_speed: float = 1.0  # m/s, 90th percentile of the joints
    guard_max_root_speed: float = 0.5  # m/s
    guard_max_lean_deg: float = 40.0
    lead_in_max_s: float = 3.0  # longest stretch of standing before the hit (longer attack clips start the reaction later)
    reaction: ReactionConfig = field(default_factory=ReactionConfig)


@dataclass(frozen=True, eq=False)
class SynthesizedClip:
    """A synthesized responsive clip: its own take of ``motion.n_frames`` frames.

    ``start``/``stop`` the clip on that take (the whole of it); ``hit_frame`` the contact,
    frames of ``motion``; ``phrases`` / ``contacts`` as in the annotation format (contact frames
    in ``motion``'s frames); ``made_from`` names the standing frames (``take:start-stop``,
    canonical frames of that file) and the attack clip id; ``commercial_ok`` / ``licenses``
    follow the standing frames' take.
    """

    id: str
    verb: str
    role: str
    motion: Motion
    start: int
    stop: int
    hit_frame: int
    phrases: Mapping[str, str]
    contacts: tuple[Mapping[str, Any], ...]
    made_from: tuple[str, ...]
    commercial_ok: bool
    licenses: tuple[str, ...]
    synthetic: bool = True


@dataclass(frozen=True)
class ComposedPair:
    """An active clip and a responsive clip paired at their contact.

    ``placement``: ``T^ar`` as ``(x, z, heading)`` -- the responder's ground frame in the
    attacker's ground frame at the contact frame.  ``transform``: ``(x, z, heading)`` applied to
    the responsive clip's world coordinates to put it into the active clip's world (identity for
    captured pairs, which share one world).  ``active_contact`` / ``responsive_contact``: the
    contact frame counted from each clip's start; ``time_offset`` (frames): the responsive
    clip starts this many frames after the active one, so the contact frames coincide.
    ``contact_distance`` / ``horizontal_distance`` / ``vertical_gap`` (m): between the two
    contact part points at the contact frame, after placement.  ``clearance`` (m, composed
    pairs): the smallest distance between joint centres of the two bodies (the striking limb
    excepted) around the contact (``ComposeConfig.clearance_frames``).
    """

    active_id: str
    responsive_id: str
    verb: str
    active_part: str
    responsive_part: str
    placement: tuple[float, float, float]
    transform: tuple[float, float, float]
    active_contact: int
    responsive_contact: int
    time_offset: int
    contact_distance: float
    horizontal_distance: float
    vertical_gap: float
    captured: bool
    strength: str | None = None
    clearance: float | None = None

    def to_record(self) -> dict[str, Any]:
        """A JSON-ready dict of every field."""
        return {
            "active": self.active_id, "responsive": self.responsive_id, "verb": self.verb,
            "active_part": self.active_part, "responsive_part": self.responsive_part,
            "placement": [float(v) for v in self.placement], "transform": [float(v) for v in self.transform],
            "active_contact": int(self.active_contact), "responsive_contact": int(self.responsive_contact),
            "time_offset": int(self.time_offset), "contact_distance": float(self.contact_distance),
            "horizontal_distance": float(self.horizontal_distance), "vertical_gap": float(self.vertical_gap),
            "captured": bool(self.captured), "strength": self.strength,
            "clearance": None if self.clearance is None else float(self.clearance),
        }


@dataclass(frozen=True)
class Composition:
    """What :func:`compose_pairs` returns: synthesized clips and all pairs (captured and composed)."""

    clips: tuple[SynthesizedClip, ...]
    pairs: tuple[ComposedPair, ...]
    skipped: tuple[str, ...] = ()  # attack clips that got no reaction, with the reason


# ----------------------------------------------------------------------------- composition


class _Takes:
    """World positions per take of a database, computed once each."""

    def __init__(self, db) -> None:
        self.db = db
        self._pos: dict[int, np.ndarray] = {}

    def positions(self, take: int) -> np.ndarray:
        if take not in self._pos:
            self._pos[take] = world_positions(self.db.motion(int(self.db.take_start[take]), int(self.db.take_stop[take])))
        return self._pos[take]


def _idle_mask(db) -> np.ndarray:
    """``(N,)`` bool: idle filler frames, counting the database's own 'idle' clips as idle.

    (:mod:`choreo.database` marks short standing stretches as clips of the pseudo verb
    'idle', which is not in VERBS; their frames are filler all the same.)
    """
    idle = np.array(db.idle, dtype=bool)
    for c in db.clips:
        if c["verb"] not in VERBS and not c.get("synthetic"):
            idle[int(c["start"]):int(c["stop"])] = True
    return idle


def _stand_candidates(db, takes: _Takes, config: ComposeConfig) -> list[dict]:
    """Standing windows on idle frames of the Bandai 'normal' style takes and the boxing take.

    Falls back to idle standing frames of any real take when none of those is loaded.
    """
    idle_all = _idle_mask(db)
    def windows(preferred: bool) -> list[dict]:
        out = []
        for t, rec in enumerate(db.takes):
            if rec.get("synthetic"):
                continue
            name = rec["name"]
            wanted = rec["kind"] == "boxing_21" or (rec["kind"] == "bandai" and "_normal_" in name)
            if preferred and not wanted:
                continue
            a, b = int(db.take_start[t]), int(db.take_stop[t])
            pos = takes.positions(t)
            idle = idle_all[a:b]
            if rec["kind"] == "boxing_21":
                crit = dict(min_seconds=config.guard_seconds, max_joint_speed=config.guard_max_joint_speed,
                            max_root_speed=config.guard_max_root_speed, max_lean_deg=config.guard_max_lean_deg,
                            hands_below_chest=False)
            else:
                crit = dict(min_seconds=config.stand_seconds)
            need = int(np.ceil(crit["min_seconds"] * db.fps))
            for s, e in standing_windows(pos, db.fps, **crit):
                # Keep the longest idle run inside the standing run.
                mask = idle[s:e]
                edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]]))).reshape(-1, 2)
                if len(edges) == 0:
                    continue
                i, j = max(edges, key=lambda ab: ab[1] - ab[0])
                if j - i >= need:
                    out.append({"take": t, "start": s + int(i), "stop": s + int(j), "kind": rec["kind"],
                                "name": name, "commercial_ok": bool(rec.get("commercial_ok", False)),
                                "license": rec.get("license", "")})
        return out

    return windows(True) or windows(False)


def _direction_label(d_local: np.ndarray) -> str:
    """Side of the responder a blow comes from, ``d_local`` its travel direction in the body frame (+Z forward, +X left)."""
    x, z = -d_local[0], -d_local[2]  # where it comes from
    if abs(z) >= abs(x):
        return "front" if z > 0 else "back"
    return "left" if x > 0 else "right"


def _attack_contact(clip: Mapping[str, Any], pos: np.ndarray, base: int) -> tuple[int, str, str]:
    """Contact frame (take frames), striking part and part hit of an attack clip record."""
    verb = clip["verb"]
    for c in clip.get("contacts", ()):
        striker = c.get("part") or STRIKER[verb]
        target = c.get("partner_part") or TARGET[verb]
        return int(c["frame"]) - base, striker, target
    striker = clip.get("phrases", {}).get("body_part") or STRIKER[verb]
    a, b = int(clip["start"]) - base, int(clip["stop"]) - base
    pts = part_positions(pos[a:b], CANONICAL.names, striker)
    reach = np.linalg.norm((pts - pos[a:b, 0]) * np.array([1.0, 0.0, 1.0]), axis=-1)
    return a + int(np.argmax(reach)), striker, TARGET[verb]


def _pair_figures(a_pos, fa, part_a, r_pos, fr, part_r) -> tuple[float, float, float]:
    pa = part_positions(a_pos[fa], CANONICAL.names, part_a)
    pr = part_positions(r_pos[fr], CANONICAL.names, part_r)
    d = pa - pr
    return float(np.linalg.norm(d)), float(np.hypot(d[0], d[2])), float(d[1])


def _ground_at(pos: np.ndarray, frame: int) -> ground.Transform2D:
    g = np.array([pos[frame, 0, 0], pos[frame, 0, 2], heading_of(pos[frame])])
    return ground.from_ground(g)


def _apply_world(pos: np.ndarray, t: ground.Transform2D) -> np.ndarray:
    out = np.array(pos, dtype=float)
    xz = ground.apply_points(t, out[..., [0, 2]])
    out[..., 0], out[..., 2] = xz[..., 0], xz[..., 1]
    return out

def _strike_chain(part: str) -> tuple[str, ...]:
    """Joints of the striking limb beyond its root (left out when the bodies' clearance is measured)."""
    side = part.split("_")[0].capitalize()
    if part.endswith("_foot"):
        return tuple(f"{side}{j}" for j in ("Leg", "Foot", "Toe", "Toe_End"))
    if part.endswith(("_hand", "_lower_arm", "_upper_arm")):
        return tuple(f"{side}{j}" for j in ("ForeArm", "Hand", "Hand_End"))
    return ()


def _clearance_standoff(a_pts: np.ndarray, r_pts: np.ndarray, u: np.ndarray, clearance: float, most: float) -> float:
    """Smallest push of the responder along ``u`` (m, at most ``most``) clearing the two bodies.

    ``a_pts (F, Ia, 3)`` attacker joints without the striking limb, ``r_pts (F, Jr, 3)`` the
    placed responder, over the frames around the contact; clear means every pair of joint
    centres at least ``clearance`` apart.  Tried on a 1 cm grid, all at once; if no push
    up to ``most`` clears them, the one that separates them most.
    """
    pushes = np.linspace(0.0, most, int(round(most / 0.01)) + 1)
    diff = r_pts[:, None] - a_pts[:, :, None]  # (F, Ia, Jr, 3)
    d2 = np.einsum("fijk,fijk->fij", diff, diff).ravel()
    along = (diff @ u).ravel()
    # |diff + s u|^2 = |diff|^2 + 2 s diff.u + s^2 for every push s at once: (S, F Ia Jr).
    gap = np.sqrt(np.maximum((d2[None] + 2.0 * pushes[:, None] * along[None] + pushes[:, None] ** 2).min(axis=1), 0.0))
    ok = np.flatnonzero(gap >= clearance)
    return float(pushes[ok[0]] if len(ok) else pushes[int(np.argmax(gap))])


def _react_and_place(db, c, a_pos, fa, striker, target, d_world, reach, lead, w, strength, config):
    """One synthesized reaction to attack clip ``c`` on standing window ``w``, and its pair."""
    names = CANONICAL.names
    base = int(db.take_start[int(c["take"])])
    a_start = int(c["start"]) - base
    s0 = int(db.take_start[w["take"]])
    stand = loop_pingpong(db.motion(s0 + w["start"], s0 + w["stop"]), max(lead + 1, w["stop"] - w["start"]))
    u = np.array([np.sin(reach), 0.0, np.cos(reach)])  # horizontal, attacker's hips -> striking point
    standoff = config.standoff_m + dict(config.weapon_reach_m).get(c["verb"], 0.0)
    pl = place_partner(a_pos, fa, striker, world_positions(stand), lead, target, FACING[c["verb"]],
                       standoff=standoff, approach=u, active_heading=reach)
    # The blow in the responder's own world: undo the placement's turn.
    rot_back = np.exp(-1j * pl.heading) * (d_world[2] + 1j * d_world[0])
    d_resp = np.array([rot_back.imag, d_world[1], rot_back.real])
    motion = synthesize_reaction(stand, lead, d_resp, target, strength, config.reaction)
    r_pos = world_positions(motion)
    placed = _apply_world(r_pos, pl.transform)
    # Push the responder away from the attacker (along the reach, hips -> striking point) until
    # the bodies clear each other around the contact (the reaction's first frames included):
    # the strike then stops a few cm short.
    before = min(config.clearance_frames[0], fa, lead)
    after = min(config.clearance_frames[1], a_pos.shape[0] - 1 - fa, placed.shape[0] - 1 - lead)
    # A slash is two-handed (a sword): both hands and forearms may come close.
    limb = set(_strike_chain(striker)) | (set(_strike_chain("left_hand") + _strike_chain("right_hand")) if c["verb"] == "slash" else set())
    keep = [j for j, n in enumerate(names) if n not in limb]
    a_near = a_pos[fa - before: fa + after + 1, keep]
    push = _clearance_standoff(a_near, placed[lead - before: lead + after + 1], u, config.clearance_m, config.max_push_m)
    placed = placed + push * u
    near = placed[lead - before: lead + after + 1][:, None] - a_near[:, :, None]
    clearance = float(np.sqrt(np.einsum("fijk,fijk->fij", near, near).min()))
    transform = (pl.x + push * u[0], pl.z + push * u[2], pl.heading)
    h_r = heading_of(r_pos[lead])
    local = np.exp(-1j * h_r) * (d_resp[2] + 1j * d_resp[0])
    sid = f"{c['id']}_react_{strength}"
    clip = SynthesizedClip(
        id=sid, verb=c["verb"], role="responsive", motion=motion, start=0, stop=motion.n_frames, hit_frame=lead,
        phrases={"body_part": target, "strength": strength,
                 "direction": _direction_label(np.array([local.imag, 0.0, local.real]))},
        contacts=({"frame": lead, "part": target, "partner_part": striker},),
        made_from=(f"{w['name']}:{w['start']}-{w['stop']}", c["id"]),
        commercial_ok=w["commercial_ok"], licenses=(w["license"],),
    )
    dist, horiz, vert = _pair_figures(a_pos, fa, striker, placed, lead, target)
    tar = ground.relative(_ground_at(a_pos, fa), _ground_at(placed, lead))
    pair = ComposedPair(
        active_id=c["id"], responsive_id=sid, verb=c["verb"], active_part=striker, responsive_part=target,
        placement=tuple(ground.to_ground(tar).tolist()), transform=transform,
        active_contact=fa - a_start, responsive_contact=lead, time_offset=fa - a_start - lead,
        contact_distance=dist, horizontal_distance=horiz, vertical_gap=vert, captured=False, strength=strength,
        clearance=clearance,
    )
    return clip, pair


def compose_pairs(db, config: ComposeConfig = ComposeConfig()) -> Composition:
    """Synthesized responsive clips for every attack clip of ``db``, and all pairs.

    ``db`` is a :class:`choreo.database.Database` (real takes loaded and labelled; synthetic
    takes in it are ignored).  For each active clip of an attack verb
    (:data:`choreo.annotations.VERBS` ``attack``) and each strength of ``config.strengths``, a
    reaction is synthesized on a real standing window (:func:`standing_windows` on idle frames
    of the Bandai 'normal' style takes and the boxing take's guard; the windows are taken in turn,
    preferring the attack's own source kind so licences stay together), hit on the attack's
    target part from the direction its striking part travels at the contact frame, and placed
    against the attacker (:func:`place_partner`, facing from :data:`FACING`).  The reaction's
    standing lead-in equals the attack clip's frames before the contact (at most
    ``lead_in_max_s``), so both clips start together whenever possible.

    Captured pairs (clips whose ``partner`` is loaded) become pairs with ``captured=True``,
    their ``T^ar`` measured at the first contact with a partner part (else mid-overlap).
    Deterministic; no randomness.
    """
    takes = _Takes(db)
    fps = float(db.fps)
    clips: list[SynthesizedClip] = []
    pairs: list[ComposedPair] = []
    skipped: list[str] = []
    stands = _stand_candidates(db, takes, config)
    attacks = [c for c in db.clips if not c.get("synthetic") and c["role"] == "active"
               and c["verb"] in VERBS and VERBS[c["verb"]].attack]
    used: dict[str, int] = {}
    for c in attacks:
        t = int(c["take"])
        base = int(db.take_start[t])
        a_pos = takes.positions(t)
        if not stands:
            skipped.append(f"{c['id']}: no standing frames in the database to build a responder on")
            continue
        try:
            fa, striker, target = _attack_contact(c, a_pos, base)
            d_world = hit_direction(a_pos, fa, striker, fps)
        except ValueError as e:
            skipped.append(f"{c['id']}: {e}")
            continue
        # Facing is taken from where the strike reaches (hips -> striking point at contact):
        # the opponent stands there, whatever way the attacker's hips turn (a boxer stands
        # bladed) and whichever way the fist travels (a hook comes in from the side).
        reach_v = part_positions(a_pos[fa], CANONICAL.names, striker) - a_pos[fa, 0]
        reach = float(np.arctan2(reach_v[0], reach_v[2]))
        kind = db.takes[t]["kind"]
        own = [s for s in stands if s["kind"] == kind] or stands
        a_start = int(c["start"]) - base
        lead = int(min(fa - a_start, round(config.lead_in_max_s * fps)))
        by_take: dict[int, list[dict]] = {}
        for w in own:
            by_take.setdefault(w["take"], []).append(w)
        groups = list(by_take.values())
        i = used.get(kind, 0)  # this attack's number among the attacks of its source kind
        used[kind] = i + 1
        for si, strength in enumerate(config.strengths):
            # In turn over the takes, then over each take's windows, so the responders of one
            # attack differ and each strength meets every take.
            group = groups[(i + si) % len(groups)]
            w = group[(i // len(groups) + si) % len(group)]
            clip, pair = _react_and_place(db, c, a_pos, fa, striker, target, d_world, reach, lead, w, strength, config)
            clips.append(clip)
            pairs.append(pair)
    pairs.extend(_captured_pairs(db, takes))
    return Composition(tuple(clips), tuple(pairs), tuple(skipped))


def _captured_pairs(db, takes: _Takes) -> list[ComposedPair]:
    """Pairs of captured clips that name each other, placement measured in their shared world."""
    by_id = {c["id"]: c for c in db.clips if not c.get("synthetic") and c["verb"] in VERBS}
    out = []
    seen = set()
    for c in by_id.values():
        p = c.get("partner")
        if not p or p not in by_id or (p, c["id"]) in seen:
            continue
        seen.add((c["id"], p))
        o = by_id[p]
        if c["role"] == o["role"]:
            a, r = (c, o) if c["id"] < o["id"] else (o, c)
        else:
            a, r = (c, o) if c["role"] == "active" else (o, c)
        ta, tr = int(a["take"]), int(r["take"])
        base_a, base_r = int(db.take_start[ta]), int(db.take_start[tr])
        a_pos, r_pos = takes.positions(ta), takes.positions(tr)
        contact = next((x for x in a.get("contacts", ()) if x.get("partner_part")), None)
        if contact is not None:
            f = int(contact["frame"])  # database frame, the same instant in both takes
            part_a, part_r = contact["part"], contact["partner_part"]
        else:
            lo, hi = max(a["start"] - base_a, r["start"] - base_r), min(a["stop"] - base_a, r["stop"] - base_r)
            f = base_a + (lo + hi) // 2
            part_a = part_r = "pelvis"
        # One capture, one clock: canonical frame k of either file is the same instant.
        fa = f - base_a
        fr = min(fa, r_pos.shape[0] - 1)
        tar = ground.relative(_ground_at(a_pos, fa), _ground_at(r_pos, fr))
        dist, horiz, vert = _pair_figures(a_pos, fa, part_a, r_pos, fr, part_r)
        a_start, r_start = int(a["start"]) - base_a, int(r["start"]) - base_r
        out.append(ComposedPair(
            active_id=a["id"], responsive_id=r["id"], verb=a["verb"], active_part=part_a, responsive_part=part_r,
            placement=tuple(ground.to_ground(tar).tolist()), transform=(0.0, 0.0, 0.0),
            active_contact=fa - a_start, responsive_contact=fr - r_start, time_offset=r_start - a_start,
            contact_distance=dist, horizontal_distance=horiz, vertical_gap=vert, captured=True,
            strength=a.get("phrases", {}).get("strength"),
        ))
    return out
