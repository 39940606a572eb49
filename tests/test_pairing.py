"""Partner placement and composed pairs (choreo.pairing), on hand-made poses and the real data."""

from __future__ import annotations

import time

import numpy as np
import pytest

from choreo import database, ground
from choreo.annotations import BODY_PARTS, DIRECTIONS, STRENGTHS, VERBS, load_annotations, part_positions
from choreo.config import data_path
from choreo.pairing import (
    FACING,
    ComposeConfig,
    compose_pairs,
    facing_offset,
    heading_of,
    hit_direction,
    place_motion,
    place_partner,
    standing_windows,
)
from choreo.reactions import loop_pingpong, world_positions
from choreo.retarget import CANONICAL
from choreo.skeleton import Motion
from choreo.sources import discover

NAMES = CANONICAL.names
J = {n: i for i, n in enumerate(NAMES)}
Y = np.array([0.0, 1.0, 0.0])


def _rest_pose(heading: float, x: float, z: float, frames: int = 3) -> Motion:
    """The canonical T-pose turned by ``heading`` about +Y, hips at ``(x, hip height, z)``."""
    rot = np.tile([0.0, 0.0, 0.0, 1.0], (frames, len(NAMES), 1))
    rot[:, 0] = [0.0, np.sin(heading / 2), 0.0, np.cos(heading / 2)]
    root = np.tile([x, CANONICAL.offsets[0, 1], z], (frames, 1))
    return Motion.from_root(CANONICAL, rot, root, 30.0)


# ----------------------------------------------------------------------------- hand-checkable


def test_heading_of_follows_the_ground_convention():
    for h in (0.0, 0.7, -2.0, np.pi):
        m = _rest_pose(h, 0.3, -1.0)
        assert float(ground.wrap_angle(heading_of(world_positions(m))[0] - h)) == pytest.approx(0.0, abs=1e-12)
        diff = ground.wrap_angle(ground.ground_frames_of(m)[:, 2] - heading_of(world_positions(m)))
        np.testing.assert_allclose(diff, 0.0, atol=1e-12)


def test_place_partner_on_t_poses():
    """Active at the origin facing +Z; its right hand tip is at x = -(0.03+0.16+0.29+0.25+0.10) = -0.83."""
    active = world_positions(_rest_pose(0.0, 0.0, 0.0))
    resp = world_positions(_rest_pose(1.0, 4.0, 2.0))
    pl = place_partner(active, 1, "right_hand", resp, 2, "head", "toward")
    assert pl.heading == pytest.approx(np.pi - 1.0)
    placed = place_motion(_rest_pose(1.0, 4.0, 2.0), pl.transform)
    p = world_positions(placed)
    strike = active[1, J["RightHand_End"]]
    head = part_positions(p[2], NAMES, "head")
    assert strike[0] == pytest.approx(-0.83)
    np.testing.assert_allclose(head[[0, 2]], strike[[0, 2]], atol=1e-12)
    assert float(heading_of(p[2])) == pytest.approx(np.pi)  # faces -Z, back at the active
    # Heights by hand: hand tip at hips 0.95 + 0.10 + 0.15 + 0.20 = 1.40; head point = mean of
    # Head (1.45 + 0.10 = 1.55) and Head_End (1.75) = 1.65.
    assert pl.vertical_gap == pytest.approx(1.40 - 1.65)
    # A standoff leaves that much between the points, along the approach.
    pl = place_partner(active, 1, "right_hand", resp, 2, "head", "toward", standoff=0.07, approach=np.array([0.0, 0.0, 1.0]))
    head = part_positions(world_positions(place_motion(_rest_pose(1.0, 4.0, 2.0), pl.transform))[2], NAMES, "head")
    np.testing.assert_allclose(head[[0, 2]] - strike[[0, 2]], [0.0, 0.07], atol=1e-12)
    # Side by side: same heading; an explicit reference heading replaces the active's hips.
    assert place_partner(active, 1, "right_hand", resp, 2, "left_hand", "same").heading == pytest.approx(-1.0)
    assert place_partner(active, 1, "right_hand", resp, 2, "head", "toward", active_heading=0.5).heading == pytest.approx(np.pi + 0.5 - 1.0)


def test_facing_offsets_and_errors():
    assert facing_offset("toward") == pytest.approx(np.pi)
    assert facing_offset("same") == facing_offset("away") == 0.0
    assert facing_offset("left") == pytest.approx(np.pi / 2) and facing_offset(0.25) == 0.25
    with pytest.raises(ValueError, match="facing must be one of"):
        facing_offset("sideways")
    a = world_positions(_rest_pose(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="contact frame 5 outside"):
        place_partner(a, 5, "right_hand", a, 0, "head")
    with pytest.raises(ValueError, match=r"must be \(F, 26, 3\)"):
        place_partner(a[:, :5], 0, "right_hand", a, 0, "head")
    with pytest.raises(KeyError, match="unknown body part"):
        place_partner(a, 0, "fist", a, 0, "head")
    assert set(FACING) == {v for v, info in VERBS.items() if info.pair}


def test_hit_direction_is_the_strike_velocity_before_contact():
    pos = world_positions(_rest_pose(0.0, 0.0, 0.0, frames=10))
    fist = J["RightHand_End"]
    pos[:, fist] += np.arange(10)[:, None] * np.array([0.0, 0.01, 0.05])  # 1.5 m/s forward, 0.3 m/s up
    pos[6:, fist] = pos[5, fist]  # stopped at full reach from frame 5 on
    np.testing.assert_allclose(hit_direction(pos, 5, "right_hand", 30.0), np.array([0.0, 1.0, 5.0]) / np.sqrt(26))
    # Barely moving: straight out from the hips, horizontally (the hand is at x = -0.83).
    out = np.array([-0.83, 0.0, 0.25]) / np.hypot(0.83, 0.25)  # hips (0, 0.95, 0) -> hand (-0.83, 1.40, 0.25)
    np.testing.assert_allclose(hit_direction(pos, 9, "right_hand", 30.0), out, atol=1e-12)
    assert hit_direction(pos, 9, "right_hand", 30.0)[1] == 0.0


def test_standing_windows_split_at_movement():
    m = _rest_pose(0.0, 0.0, 0.0, frames=90)
    pos = world_positions(m)
    pos[:, :, 0] += np.where(np.arange(90) >= 40, 0.5, 0.0)[:, None]  # a jump aside at frame 40
    pos[:, J["LeftHand_End"], 1] -= 0.8  # arms down: hands below the chest
    pos[:, J["RightHand_End"], 1] -= 0.8
    w = standing_windows(pos, 30.0, min_seconds=0.5)
    assert len(w) == 2 and w[0][0] == 0 and w[1][1] == 90
    assert 36 <= w[0][1] <= 40 and 40 <= w[1][0] <= 44  # only the frames around the jump are lost
    pos[:, J["LeftHand_End"], 1] += 0.8  # a raised hand is not standing ...
    assert standing_windows(pos, 30.0, min_seconds=0.5) == []
    assert len(standing_windows(pos, 30.0, min_seconds=0.5, hands_below_chest=False)) == 2  # ... unless a guard


# ----------------------------------------------------------------------------- real data


@pytest.fixture(scope="module")
def db():
    """A database of the annotated files, the Bandai 'normal' takes and the boxing take."""
    ann = load_annotations()
    wanted = set(ann.files)
    files = [f for f in discover(data_path())
             if not f.error and (f.rel_path in wanted or "_normal_" in f.rel_path or f.kind == "boxing_21")]
    if not files:
        pytest.skip(f"no motion data under {data_path()}")
    return database.build(files, database.BuildOptions(synthesize_reactions=False), annotations=ann)


@pytest.fixture(scope="module")
def composed(db):
    t = time.perf_counter()
    comp = compose_pairs(db)
    return comp, time.perf_counter() - t


def _attacks(db):
    return [c for c in db.clips if c["verb"] in VERBS and VERBS[c["verb"]].attack and c["role"] == "active"]


def test_every_attack_verb_gets_responsive_clips(db, composed):
    comp, _ = composed
    attacks = _attacks(db)
    assert {c["verb"] for c in attacks} == {v for v, i in VERBS.items() if i.attack}, "annotations lack attack clips"
    assert not comp.skipped, comp.skipped
    for verb in {c["verb"] for c in attacks}:
        clips = [s for s in comp.clips if s.verb == verb]
        assert {s.phrases["strength"] for s in clips} == set(STRENGTHS), verb
    assert len(comp.clips) == len(attacks) * len(ComposeConfig().strengths)


def test_synthetic_clips_are_flagged_and_labelled(db, composed):
    comp, _ = composed
    by_id = {c["id"]: c for c in db.clips}
    takes = {t["name"] for t in db.takes}
    for s in comp.clips:
        assert s.synthetic is True and s.role == "responsive"
        stand, attack = s.made_from
        assert stand.rsplit(":", 1)[0] in takes and attack in by_id
        assert s.verb == by_id[attack]["verb"]
        assert s.phrases["body_part"] in BODY_PARTS and s.phrases["strength"] in STRENGTHS
        assert s.phrases["direction"] in DIRECTIONS
        (contact,) = s.contacts
        assert contact["frame"] == s.hit_frame and contact["part"] == s.phrases["body_part"]
        assert contact["partner_part"] in BODY_PARTS
        assert s.start == 0 and s.stop == s.motion.n_frames > s.hit_frame
        # The frames up to the hit are the real standing frames the clip names.
        take = next(t for t in db.takes if t["name"] == stand.rsplit(":", 1)[0])
        a = take["start"] + int(stand.rsplit(":", 1)[1].split("-")[0])
        k = min(s.hit_frame + 1, int(stand.rsplit("-", 1)[1]) - int(stand.rsplit(":", 1)[1].split("-")[0]))
        np.testing.assert_allclose(s.motion.root_positions[:k], db.root_positions[a:a + k], atol=1e-12)


def _placed_pair(db, comp, pair):
    """Attacker world positions and the placed, time-aligned responder over the same frames."""
    act = next(c for c in db.clips if c["id"] == pair.active_id)
    t = act["take"]
    a_pos = world_positions(db.motion(int(db.take_start[t]), int(db.take_stop[t])))
    clip = next(s for s in comp.clips if s.id == pair.responsive_id)
    x, z, h = pair.transform
    placed = place_motion(clip.motion, ground.Transform2D(np.exp(1j * h), z + 1j * x))
    fa = act["start"] - int(db.take_start[t]) + pair.active_contact
    fr = pair.responsive_contact
    assert pair.active_contact - pair.responsive_contact == pair.time_offset
    return a_pos, fa, placed, fr


def test_composed_pairs_meet_at_the_contact_frame(db, composed):
    """Striking part on the target on the floor plane, the responder facing the attacker."""
    comp, _ = composed
    pairs = [p for p in comp.pairs if not p.captured]
    assert pairs
    cfg = ComposeConfig()
    horiz, facing, in_front, apart, hips_turn, clear, pushed = [], [], [], [], [], [], []
    for p in pairs:
        a_pos, fa, placed, fr = _placed_pair(db, comp, p)
        r_pos = world_positions(placed)
        strike = part_positions(a_pos[fa], NAMES, p.active_part)
        target = part_positions(r_pos[fr], NAMES, p.responsive_part)
        horiz.append(np.hypot(*(strike - target)[[0, 2]]))
        assert p.horizontal_distance == pytest.approx(horiz[-1], abs=1e-9)
        assert p.vertical_gap == pytest.approx(strike[1] - target[1], abs=1e-9)
        # Where the attacker reaches (hips -> striking point) against where the responder faces.
        reach = strike - a_pos[fa, J["Hips"]]
        h_r = float(heading_of(r_pos[fr]))
        facing.append(abs(float(ground.wrap_angle(h_r - np.arctan2(reach[0], reach[2])))))
        hips_turn.append(abs(float(ground.wrap_angle(p.placement[2]))))
        trunk = [J[n] for n in ("Hips", "Spine", "Chest", "Neck", "Head")]
        apart.append(np.linalg.norm(a_pos[fa, trunk][:, None] - r_pos[fr, trunk][None], axis=-1).min())
        # Clearance of the two bodies (the striking limb beyond its root excepted) around the contact.
        limb = {"hand": ("ForeArm", "Hand", "Hand_End"), "foot": ("Leg", "Foot", "Toe", "Toe_End")}[p.active_part.split("_")[1]]
        sides = ("Left", "Right") if p.verb == "slash" else (p.active_part.split("_")[0].capitalize(),)  # a sword: two hands
        keep = [j for j, n in enumerate(NAMES) if n not in {side + x for side in sides for x in limb}]
        lo, hi = cfg.clearance_frames
        b, e = min(lo, fa, fr), min(hi, a_pos.shape[0] - 1 - fa, r_pos.shape[0] - 1 - fr)
        gap = np.linalg.norm(a_pos[fa - b: fa + e + 1, keep][:, :, None] - r_pos[fr - b: fr + e + 1][:, None], axis=-1).min()
        clear.append(gap)
        assert p.clearance == pytest.approx(gap, abs=1e-9)
        pushed.append(horiz[-1] - dict(cfg.weapon_reach_m).get(p.verb, 0.0))
        to_attacker = a_pos[fa, J["Hips"]] - r_pos[fr, J["Hips"]]
        in_front.append(abs(float(ground.wrap_angle(np.arctan2(to_attacker[0], to_attacker[2]) - h_r))))
        # T^ar is the responder's ground frame in the attacker's, both from choreo.ground.
        act = next(c for c in db.clips if c["id"] == p.active_id)
        g_a = ground.from_ground(db.ground[act["start"] + p.active_contact])
        g_r = ground.from_ground(ground.ground_frames_of(placed.slice(fr, fr + 1))[0])
        np.testing.assert_allclose(ground.to_ground(ground.relative(g_a, g_r)), p.placement, atol=1e-9)
    horiz, facing, in_front, apart, hips_turn, clear, pushed = map(np.array, (horiz, facing, in_front, apart, hips_turn, clear, pushed))
    short = clear < cfg.clearance_m - 1e-9  # no push up to max_push_m clears these
    weapon = np.array([dict(cfg.weapon_reach_m).get(p.verb, 0.0) for p in pairs])
    print(f"\n{len(pairs)} composed pairs: horizontal strike-target distance max {horiz[weapon == 0].max() * 100:.2f} cm "
          f"(slashes: at most {(horiz - weapon)[weapon > 0].max() * 100:.1f} cm beyond the weapon's reach); "
          f"responder heading vs the attacker's reach {np.degrees(facing).min():.0f}-{np.degrees(facing).max():.0f} deg; "
          f"attacker's hips off the responder's facing by at most {np.degrees(in_front).max():.0f} deg; "
          f"trunks at least {apart.min():.2f} m apart; T^ar hips heading {np.degrees(hips_turn).min():.0f}-"
          f"{np.degrees(hips_turn).max():.0f} deg (median {np.degrees(np.median(hips_turn)):.0f}); "
          f"pushed back {np.count_nonzero(pushed > 1e-6)} pairs (median {np.median(pushed) * 100:.1f} cm); "
          f"{np.count_nonzero(short)} pairs with joints closer than {cfg.clearance_m} m, down to {clear.min():.3f} m")
    assert np.all(horiz - weapon <= cfg.max_push_m + 1e-9) and cfg.max_push_m < 0.10
    assert np.all(horiz[weapon == 0] < 0.10)
    assert clear.min() > 0.03  # no joint of one body inside the other's
    assert np.all(np.abs(np.degrees(facing) - 180.0) <= 30.0)
    assert np.degrees(in_front).max() < 30.0  # the responder faces the attacker
    assert apart.min() > 0.3  # trunk joint centres: the placement puts no body inside the other


def test_the_responder_is_pushed_along_the_blow(db, composed):
    """Against its own standing frames, the responder's head gives way along the blow."""
    comp, _ = composed
    moved = []
    for p in (p for p in comp.pairs if not p.captured):
        a_pos, fa, placed, fr = _placed_pair(db, comp, p)
        clip = next(s for s in comp.clips if s.id == p.responsive_id)
        name, frames = clip.made_from[0].rsplit(":", 1)
        t = next(i for i, rec in enumerate(db.takes) if rec["name"] == name)
        a, b = (int(int(db.take_start[t]) + int(v)) for v in frames.split("-"))
        stand = place_motion(loop_pingpong(db.motion(a, b), clip.motion.n_frames), ground.Transform2D(
            np.exp(1j * p.transform[2]), p.transform[1] + 1j * p.transform[0]))
        blow = hit_direction(a_pos, fa, p.active_part, db.fps) * [1.0, 0.0, 1.0]
        blow /= np.linalg.norm(blow)
        k = fr + 4  # the bend's peak is ~0.12 s after the hit
        moved.append(float((world_positions(placed)[k, J["Head"]] - world_positions(stand)[k, J["Head"]]) @ blow))
    print(f"\nhead pushed along the blow 4 frames after the hit: {min(moved) * 100:.1f}-{max(moved) * 100:.1f} cm")
    assert min(moved) > 0.02


def test_captured_pairs_are_measured_in_their_shared_world(db, composed):
    comp, _ = composed
    captured = [p for p in comp.pairs if p.captured]
    expected = {tuple(sorted((c["id"], c["partner"]))) for c in db.clips if c.get("partner")}
    assert {tuple(sorted((p.active_id, p.responsive_id))) for p in captured} == expected
    by_id = {c["id"]: c for c in db.clips}
    for p in captured:
        assert p.transform == (0.0, 0.0, 0.0)
        a, r = by_id[p.active_id], by_id[p.responsive_id]
        fa, fr = a["start"] + p.active_contact, r["start"] + p.responsive_contact  # database frames
        # One capture, one clock: the contact is the same canonical frame of both files.
        assert fa - int(db.take_start[a["take"]]) == fr - int(db.take_start[r["take"]])
        tar = ground.relative(ground.from_ground(db.ground[fa]), ground.from_ground(db.ground[fr]))
        np.testing.assert_allclose(ground.to_ground(tar)[:2], p.placement[:2], atol=1e-9)
        assert float(ground.wrap_angle(ground.to_ground(tar)[2] - p.placement[2])) == pytest.approx(0.0, abs=1e-9)
    hs = next(p for p in captured if p.verb == "shake_hands")
    assert hs.contact_distance < 0.25  # the hands meet, as labelled (0.10-0.15 m between hand points)
    assert abs(float(ground.wrap_angle(hs.placement[2] - np.pi))) < np.radians(30)  # face to face


def test_composition_is_deterministic(db, composed):
    comp, seconds = composed
    again = compose_pairs(db)
    assert [p.to_record() for p in again.pairs] == [p.to_record() for p in comp.pairs]
    for a, b in zip(comp.clips, again.clips):
        np.testing.assert_array_equal(a.motion.rotations, b.motion.rotations)
    print(f"\ncompose_pairs: {len(_attacks(db))} attack clips -> {len(comp.clips)} reactions in {seconds:.2f} s")
