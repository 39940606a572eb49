"""Motion graph (choreo.graph): a small synthetic database whose structure is known, then the
real default database (random walk continuity, pruning invariants, caching)."""

from __future__ import annotations

import functools
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from choreo import cache
from choreo.database import BuildOptions, Database
from choreo.graph import (
    GraphConfig, MotionGraph, assemble, build_graph, frame_features, graph_key, load_or_build_graph,
    pose_jump, successor_ground,
)
from choreo.ground import ground_frames
from choreo.retarget import CANONICAL
from choreo.skeleton import forward_kinematics

FPS = 30.0


# ---------------------------------------------------------------------------- synthetic database
def _take_motion(n: int, kind: str, seed: float, clip: tuple[int, int, str] | None = None,
                 x0: float = 0.0, z0: float = 0.0, heading0: float = 0.0):
    """Rotations (n, J, 4) and hips positions (n, 3) of a procedural take on CANONICAL.

    ``kind``: ``"stand"`` (slow weight shift, period 3 s, arms hanging and breathing) or
    ``"walk"`` (1 Hz gait at 1.2 m/s).  ``clip = (start, stop, what)`` adds a smooth bump (zero
    at both ends) over those frames: ``"punch"`` (right arm forward) or ``"bend"`` (torso bow).
    ``seed`` shifts the phase, so two takes of one kind are similar at matching phases only.
    """
    J = len(CANONICAL)
    idx = {n_: i for i, n_ in enumerate(CANONICAL.names)}
    t = np.arange(n) / FPS
    rv = np.zeros((n, J, 3))
    # arms hang down from the T-pose
    rv[:, idx["LeftArm"], 2] = -1.2
    rv[:, idx["RightArm"], 2] = 1.2
    root = np.zeros((n, 3))
    if kind == "stand":
        ph = 2 * np.pi * t / 3.0 + seed
        rv[:, idx["Hips"], 2] = 0.05 * np.sin(ph)
        rv[:, idx["Spine"], 2] = -0.04 * np.sin(ph)
        rv[:, idx["LeftArm"], 0] = 0.08 * np.sin(ph + 0.5)
        rv[:, idx["RightArm"], 0] = -0.08 * np.sin(ph + 0.5)
        rv[:, idx["Head"], 1] = 0.2 * np.sin(0.5 * ph)
        heading = np.full(n, heading0)
        root[:, 0] = x0 + 0.04 * np.sin(ph) * np.cos(heading0)
        root[:, 2] = z0 - 0.04 * np.sin(ph) * np.sin(heading0)
        root[:, 1] = 0.95
    else:
        ph = 2 * np.pi * 1.0 * t + seed
        rv[:, idx["LeftUpLeg"], 0] = -0.45 * np.sin(ph)
        rv[:, idx["RightUpLeg"], 0] = 0.45 * np.sin(ph)
        rv[:, idx["LeftLeg"], 0] = 0.5 * (1 - np.cos(ph)) / 2
        rv[:, idx["RightLeg"], 0] = 0.5 * (1 + np.cos(ph)) / 2
        rv[:, idx["LeftArm"], 0] = 0.3 * np.sin(ph)
        rv[:, idx["RightArm"], 0] = -0.3 * np.sin(ph)
        heading = heading0 + 0.2 * np.sin(0.3 * t)
        speed = 1.2
        step = speed / FPS
        root[:, 0] = x0 + np.concatenate([[0], np.cumsum(step * np.sin(heading[:-1]))])
        root[:, 2] = z0 + np.concatenate([[0], np.cumsum(step * np.cos(heading[:-1]))])
        root[:, 1] = 0.93 + 0.02 * np.cos(2 * ph)
    if clip is not None:
        s, e, what = clip
        bump = np.zeros(n)
        u = (np.arange(s, e) - s) / max(e - s - 1, 1)
        bump[s:e] = np.sin(np.pi * u) ** 2
        if what == "punch":
            rv[:, idx["RightArm"], 2] += -1.2 * bump
            rv[:, idx["RightArm"], 1] += 1.3 * bump
            rv[:, idx["RightForeArm"], 1] += 0.8 * bump
        else:
            rv[:, idx["Spine"], 0] += 0.6 * bump
            rv[:, idx["Chest"], 0] += 0.3 * bump
    rot = Rotation.from_rotvec(rv.reshape(-1, 3)).as_quat().reshape(n, J, 4)
    yaw = Rotation.from_rotvec(np.stack([np.zeros(n), heading, np.zeros(n)], axis=-1))
    rot[:, 0] = (yaw * Rotation.from_quat(rot[:, 0])).as_quat()
    return rot, root


def synthetic_db() -> Database:
    """Five takes on one frame axis (frames at 30 fps):

    0 stand 240 frames, idle; 1 stand 200 frames (other phase) with a 'punch' clip 80..110;
    2 walk 150 frames (cannot blend with standing: a separate component, pruned);
    3 stand 150 frames with a 'punch' clip 30..60 and another 'bend' clip 100..130;
    4 synthetic take = one 'bend' clip of 36 frames, starting and ending in a standing pose.
    """
    specs = [
        (240, "stand", 0.0, None, 0.0, 0.0, 0.0),
        (200, "stand", 1.3, (80, 110, "punch"), 3.0, 1.0, 0.7),
        (150, "walk", 0.0, None, -4.0, 0.0, 0.0),
        (150, "stand", 2.1, (30, 60, "punch"), 0.0, 5.0, -1.0),
        (36, "stand", 0.4, (0, 36, "bend"), 1.0, -2.0, 2.0),
    ]
    extra_clips = {3: (100, 130, "bend")}
    rots, roots, takes, clips = [], [], [], []
    cursor = 0
    for ti, (n, kind, seed, clip, x0, z0, h0) in enumerate(specs):
        rot, root = _take_motion(n, kind, seed, clip, x0, z0, h0)
        if ti in extra_clips:
            r2, _ = _take_motion(n, kind, seed, extra_clips[ti], x0, z0, h0)
            s, e, _w = extra_clips[ti]
            rot[s:e] = r2[s:e]
        synthetic = ti == 4
        takes.append({"name": f"take{ti}", "kind": "synthetic" if synthetic else "test", "license": "test",
                      "synthetic": synthetic, "start": cursor, "stop": cursor + n, "pair": None, "performer": None})
        for c in [clip, extra_clips.get(ti)]:
            if c is None:
                continue
            clips.append({"id": f"t{ti}_{c[2]}_{c[0]}", "verb": c[2], "role": "single", "take": ti,
                          "start": cursor + c[0], "stop": cursor + c[1], "partner": None, "phrases": {},
                          "contacts": [], "synthetic": synthetic})
        rots.append(rot)
        roots.append(root)
        cursor += n
    rot = np.concatenate(rots)
    root = np.concatenate(roots)
    N = len(rot)
    pos = np.broadcast_to(CANONICAL.offsets, (N, len(CANONICAL), 3)).copy()
    pos[:, 0] = root
    grot, gpos = forward_kinematics(CANONICAL.parents, rot, pos)
    ground = np.zeros((N, 3))
    for t in takes:
        ground[t["start"]:t["stop"]] = ground_frames(grot[t["start"]:t["stop"]], gpos[t["start"]:t["stop"]])
    idle = np.ones(N, bool)
    for c in clips:
        idle[c["start"]:c["stop"]] = False
    for t in takes:
        if t["synthetic"]:
            idle[t["start"]:t["stop"]] = False
    arr = lambda k, rec: np.array([r[k] for r in rec], dtype=np.int64)  # noqa: E731
    return Database(CANONICAL, FPS, rot, root, ground, arr("start", takes), arr("stop", takes),
                    arr("start", clips), arr("stop", clips), arr("take", clips), np.full(len(clips), -1),
                    idle, takes, clips, [], [], "synthetic-test-db", BuildOptions())


@functools.lru_cache(maxsize=1)
def synthetic_db_and_graph() -> tuple[Database, MotionGraph]:
    """The synthetic database and its graph (default configuration), built once per session."""
    db = synthetic_db()
    return db, build_graph(db)


@pytest.fixture(scope="module")
def syn():
    return synthetic_db_and_graph()


# ---------------------------------------------------------------------------- synthetic tests
def test_features_are_in_each_frames_ground_frame():
    """Turning and moving a whole take on the floor leaves the per-frame features unchanged."""
    db = synthetic_db()
    F = frame_features(db)
    t = db.takes[0]
    rot, root = _take_motion(t["stop"] - t["start"], "stand", 0.0, None, 7.0, -3.0, 2.5)
    moved = np.array(db.rotations)
    moved_root = np.array(db.root_positions)
    moved[t["start"]:t["stop"]] = rot
    moved_root[t["start"]:t["stop"]] = root
    pos = np.broadcast_to(CANONICAL.offsets, (len(rot), len(CANONICAL), 3)).copy()
    pos[:, 0] = root
    grot, gpos = forward_kinematics(CANONICAL.parents, rot, pos)
    ground = np.array(db.ground)
    ground[t["start"]:t["stop"]] = ground_frames(grot, gpos)
    db2 = Database(db.skeleton, db.fps, moved, moved_root, ground, db.take_start, db.take_stop, db.clip_start,
                   db.clip_stop, db.clip_take, db.clip_partner, db.idle, db.takes, db.clips, [], [], "moved")
    F2 = frame_features(db2)
    np.testing.assert_allclose(F2, F, atol=1e-9)


def test_transitions_respect_clip_rules(syn):
    db, g = syn
    assert g.n_transitions > 0
    first = np.zeros(db.n_frames, bool)
    last = np.zeros(db.n_frames, bool)
    first[db.clip_start] = True
    last[db.clip_stop - 1] = True
    assert np.all(db.idle[g.src] | last[g.src]), "a transition leaves from the middle of a clip"
    assert np.all(db.idle[g.dst] | first[g.dst]), "a transition lands in the middle of a clip"
    endpoint = first[g.dst] | last[g.src]
    assert np.all(g.cost[~endpoint] <= GraphConfig().threshold + 1e-12)
    cfg = GraphConfig()
    assert np.all(g.cost[endpoint] <= max(cfg.endpoint_threshold, cfg.rescue_threshold) + 1e-12)
    take = np.repeat(np.arange(len(db.take_start)), db.take_stop - db.take_start)
    same = take[g.src] == take[g.dst]
    assert np.all(np.abs(g.dst[same] - (g.src[same] + 1)) >= GraphConfig().min_jump)
    # transitions are local minima at least min_gap apart when they share source and destination runs
    for k in range(g.n_transitions):
        near = (np.abs(g.src - g.src[k]) <= GraphConfig().min_gap) & (np.abs(g.dst - g.dst[k]) <= GraphConfig().min_gap)
        near &= db.idle[g.src] & db.idle[g.dst] & db.idle[g.src[k]] & db.idle[g.dst[k]]
        near &= (take[g.src] == take[g.src[k]]) & (take[g.dst] == take[g.dst[k]])
        assert near.sum() <= 1


def test_pruning_keeps_the_standing_core_and_its_clips(syn):
    db, g = syn
    walk = slice(db.takes[2]["start"], db.takes[2]["stop"])
    assert not g.alive[walk].any(), "the walking take cannot reach the standing ones and must be pruned"
    assert g.clip_alive.all(), f"every clip should enter and leave the standing core: {g.clip_alive}"
    syn_take = db.takes[4]
    assert g.alive[syn_take["start"]:syn_take["stop"]].all()
    # dead-end free: every alive frame has a successor inside the graph
    for f in np.flatnonzero(g.alive):
        succ = g.successors(int(f))
        assert len(succ) and g.alive[succ].all()
    # clip interiors are reached only from the previous clip frame
    for s, e in zip(db.clip_start, db.clip_stop):
        inner = np.zeros(db.n_frames, bool)
        inner[s + 1:e] = True
        assert not inner[g.dst].any()
        assert g.natural[s:e - 1].all()
    s = g.summary()
    assert s["scc_frames"] == int(g.alive.sum()) and s["transitions"] == g.n_transitions
    in_clip = np.zeros(db.n_frames, bool)
    for a, b in zip(db.clip_start, db.clip_stop):
        in_clip[a:b] = True
    assert s["nodes"] == int((db.idle | in_clip).sum())
    assert s["idle_core_frames"] == int((g.alive & db.idle).sum())


def test_pose_jump_is_bounded_by_the_threshold(syn):
    db, g = syn
    jumps = pose_jump(db, g.src, g.dst)
    assert np.all(jumps <= GraphConfig().max_pose_jump + 1e-9)
    assert np.all(pose_jump(db, np.arange(10), np.arange(1, 11)) == 0)
    # a far-off pose is a big jump
    walk = np.arange(db.takes[2]["start"], db.takes[2]["start"] + 30)
    idle_bound = GraphConfig().threshold * np.sqrt(GraphConfig().window)
    assert pose_jump(db, np.full(30, db.takes[0]["start"] + 5), walk).max() > idle_bound


def test_synthetic_take_ends_use_an_extrapolated_successor(syn):
    db, _ = syn
    t = db.takes[4]
    succ = successor_ground(db.ground, db.take_start, db.take_stop)
    last = t["stop"] - 1
    # stand-still clip end: the ground barely moves, so the extrapolated step is tiny
    np.testing.assert_allclose(succ[last], db.ground[last], atol=0.01)
    np.testing.assert_allclose(succ[t["start"]], db.ground[t["start"] + 1])


def test_random_walk_follows_edges(syn):
    db, g = syn
    frames = g.random_walk(np.random.default_rng(1), 600)
    assert len(frames) == 600 and g.alive[frames].all()
    steps = np.stack([frames[:-1], frames[1:]], axis=1)
    natural = steps[:, 1] == steps[:, 0] + 1
    assert np.all(g.natural[steps[natural, 0]])
    pairs = set(zip(g.src.tolist(), g.dst.tolist()))
    assert all((int(a), int(b)) in pairs for a, b in steps[~natural])
    assert (~natural).sum() > 3, "a 20 s walk in this graph should branch several times"


def test_assemble_continues_the_ground_and_blends_the_pose(syn):
    db, g = syn
    k = int(np.argmax(g.cost))
    a, b = int(g.src[k]), int(g.dst[k])
    frames = np.concatenate([np.arange(a - 5, a + 1), np.arange(b, b + 12)])
    raw, gr = assemble(db, frames)
    blended, gb = assemble(db, frames, blend_frames=8)
    np.testing.assert_allclose(gr, gb)
    # the first 6 frames are the database frames themselves
    np.testing.assert_allclose(raw.root_positions[:6], db.root_positions[a - 5:a + 1], atol=1e-9)
    succ = successor_ground(db.ground, db.take_start, db.take_stop)[a]
    np.testing.assert_allclose(gr[6], succ, atol=1e-9)
    # after blending the jump at the junction is smaller than without
    def jump_at(m, k):
        p = m.global_positions()
        return np.abs((p[k] - p[k - 1]) - (p[k - 1] - p[k - 2])).max()
    assert jump_at(blended, 6) < jump_at(raw, 6) or jump_at(raw, 6) < 1e-3
    # the blend is gone after blend_frames
    np.testing.assert_allclose(blended.rotations[6 + 8:], raw.rotations[6 + 8:], atol=1e-9)


def test_arrays_round_trip_and_cache(tmp_path, syn):
    db, g = syn
    g2 = MotionGraph.from_arrays(g.to_arrays())
    for k in MotionGraph._ARRAYS:
        np.testing.assert_array_equal(getattr(g2, k), getattr(g, k))
    assert g2.summary() == g.summary()
    g3, rep = load_or_build_graph(db, tmp_path)
    assert rep["status"] == "built"
    g4, rep = load_or_build_graph(db, tmp_path)
    assert rep["status"] == "loaded"
    np.testing.assert_array_equal(g4.src, g3.src)
    # corrupt the entry: detected, reported, rebuilt
    npz = cache.entry_dir(tmp_path, "graph", graph_key(db)) / "arrays.npz"
    data = bytearray(npz.read_bytes())
    data[len(data) // 2] ^= 0xFF
    npz.write_bytes(bytes(data))
    g5, rep = load_or_build_graph(db, tmp_path)
    assert rep["status"] == "built" and "checksum" in rep["cache_problem"]
    np.testing.assert_array_equal(g5.dst, g3.dst)
    with pytest.raises(ValueError, match="missing"):
        MotionGraph.from_arrays({"src": g.src})
    # another configuration is another entry: never served the old one
    g6, rep = load_or_build_graph(db, tmp_path, GraphConfig(threshold=0.05))
    assert rep["status"] == "built" and g6.threshold == 0.05


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="threshold"):
        GraphConfig(threshold=0)
    with pytest.raises(ValueError, match="no weight"):
        GraphConfig(joint_weights=(("Hips", 1.0),)).weights(CANONICAL.names)


# ---------------------------------------------------------------------------- the real database
@pytest.fixture(scope="module")
def real(real_database):
    db, g, _ = real_database
    return db, g


def test_real_random_walk_has_no_pose_jump_beyond_the_threshold(real):
    db, g = real
    rng = np.random.default_rng(2014)
    frames = g.random_walk(rng, int(60 * db.fps))
    assert len(frames) == 1800
    jumps = np.flatnonzero(frames[1:] != frames[:-1] + 1)
    assert len(jumps) >= 10, "a 60 s walk in the default graph should take many transitions"
    pj = pose_jump(db, frames[:-1], frames[1:])
    assert pj.max() <= GraphConfig().max_pose_jump, f"pose jump {pj.max():.3f} m"
    # transitions between idle frames obey the tighter idle threshold
    first = np.zeros(db.n_frames, bool)
    last = np.zeros(db.n_frames, bool)
    first[db.clip_start] = True
    last[db.clip_stop - 1] = True
    idle_step = ~(last[frames[:-1]] | first[frames[1:]])
    idle_bound = GraphConfig().threshold * np.sqrt(GraphConfig().window)
    assert pj[idle_step].max() <= idle_bound, f"idle pose jump {pj[idle_step].max():.3f} m"
    assert np.all(pj[frames[1:] == frames[:-1] + 1] == 0)
    # every step is an edge of the pruned graph
    nat = frames[1:] == frames[:-1] + 1
    assert g.natural[frames[:-1][nat]].all()
    edges = set(zip(g.src.tolist(), g.dst.tolist()))
    assert all((int(a), int(b)) in edges for a, b in zip(frames[:-1][~nat], frames[1:][~nat]))
    # blending makes the assembled motion smoother where it jumps
    raw, _ = assemble(db, frames)
    blended, _ = assemble(db, frames, blend_frames=g.blend_frames)

    def kink(m):
        p = m.global_positions()
        acc = p[2:] - 2 * p[1:-1] + p[:-2]  # (n-2, J, 3)
        return np.linalg.norm(acc, axis=-1).max(axis=1)[jumps]  # at each jump (frame jumps + 1)
    assert kink(blended).sum() < kink(raw).sum()


def test_real_graph_structure(real):
    db, g = real
    s = g.summary()
    assert s["scc_frames"] > 0.3 * db.idle.sum(), s
    assert s["clips_alive"] >= 20, s
    first = np.zeros(db.n_frames, bool)
    last = np.zeros(db.n_frames, bool)
    first[db.clip_start] = True
    last[db.clip_stop - 1] = True
    assert np.all(db.idle[g.src] | last[g.src]) and np.all(db.idle[g.dst] | first[g.dst])
    assert np.all(g.alive[g.src] & g.alive[g.dst])
    # dead-end free: every alive frame has an alive natural successor or a transition
    has_out = np.zeros(db.n_frames, bool)
    has_out[g.src] = True
    walkable = g.alive & ~g.terminal_frames  # terminal clips (falls) are entered, never left
    assert np.all(has_out[walkable] | g.natural[walkable])
    nat_next_alive = np.zeros(db.n_frames, bool)
    nat_next_alive[:-1] = g.alive[1:]
    assert np.all(nat_next_alive[g.natural])
    # synthetic takes are played whole or not at all
    for t in db.takes:
        if t["synthetic"]:
            a = g.alive[t["start"]:t["stop"]]
            assert a.all() or not a.any()


def test_real_graph_connects_every_attack_and_every_reaction_that_stays_up(real):
    """Every event clip whose frames no other clip shares is in the graph; hit reactions that
    end on the floor are entered and never left (terminal).  Before the rescue pass 45 of the 243
    clips were out: two of the three kicks, every upward slash, most low and medium reactions."""
    db, g = real
    cfg = GraphConfig()
    owner = np.zeros(db.n_frames, int)
    for c in range(len(db.clips)):
        owner[db.clip_start[c]:db.clip_stop[c]] += 1
    for c, rec in enumerate(db.clips):
        if rec["verb"] == "idle" or db.clip_stop[c] <= db.clip_start[c]:
            continue
        shared = owner[db.clip_start[c]:db.clip_stop[c]].max() > 1
        lying = db.root_positions[db.clip_stop[c] - 1, 1] < cfg.lying_hips_height
        if lying:
            assert g.clip_terminal[c] and not g.clip_alive[c], rec["id"]
        elif not shared:
            assert g.clip_alive[c], f"{rec['id']} is not connected to the motion graph"
    for verb in ("punch", "kick", "slash"):
        for role in ("active", "responsive"):
            n = sum(1 for c, r in enumerate(db.clips) if r["verb"] == verb and r["role"] == role and g.clip_alive[c])
            assert n >= 1, f"no {role} {verb} clip can be entered and left"
    # rescue transitions stay under their bound; the idle ones under the idle threshold
    assert g.cost.max() <= cfg.rescue_threshold + 1e-9


def _blend_one_jump_at_a_time(db, frames, jpos, hips, rot, K0, take, keep=()):
    """Reference for graph._blend: the jumps in order, each carrying the previous offset; a jump
    fewer than K0 frames before a kept frame fades out just before it."""
    from choreo.graph import _local_poses

    def blend_weights(k, K):
        return np.where(k < K, 0.5 * (1.0 + np.cos(np.pi * np.clip(k, 0, K) / max(K, 1))), 0.0)
    from choreo.rotations import IDENTITY, qconj, qmul, qslerp

    n = len(frames)
    out_h, out_r = hips.copy(), rot.copy()
    ends = np.append(jpos[1:], n)
    prev = None
    for k, stop in zip(jpos, ends):
        later = [x for x in keep if x >= k]
        K = min(K0, later[0] - k) if later else K0
        a = int(frames[k - 1])
        if a + 1 < db.take_stop[take[a]]:
            sh, sr = (x[0] for x in _local_poses(db, np.array([a + 1])))
        else:
            h0, r0 = (x[0] for x in _local_poses(db, np.array([a])))
            h1, r1 = (x[0] for x in _local_poses(db, np.array([max(a - 1, int(db.take_start[take[a]]))])))
            sh, sr = 2 * h0 - h1, qmul(r0, qmul(qconj(r1), r0))
        if prev is not None:
            dp, dr, st, K_prev = prev
            w = blend_weights(np.array([k - st]), K_prev)[0]
            sh = sh + w * dp
            sr = qmul(qslerp(np.broadcast_to(IDENTITY, dr.shape), dr, np.full(len(dr), w)), sr)
        dp, dr = sh - hips[k], qmul(sr, qconj(rot[k]))
        span = np.arange(k, min(stop, k + K))
        w = blend_weights(span - k, K)
        out_h[span] = hips[span] + w[:, None] * dp
        d = qslerp(np.broadcast_to(IDENTITY, (len(span),) + dr.shape), np.broadcast_to(dr, (len(span),) + dr.shape),
                   np.broadcast_to(w[:, None], (len(span), dr.shape[0])))
        out_r[span] = qmul(d, rot[span])
        prev = (dp, dr, int(k), K)
    return out_h, out_r


def test_vectorized_blend_matches_one_jump_at_a_time(real):
    """Jumps close together (offsets chained), jumps off a take's end (extrapolated successor)."""
    from choreo.graph import _blend, _local_poses, take_index

    db, g = real
    rng = np.random.default_rng(3)
    walk = g.random_walk(rng, 900)
    ends = db.take_stop[:40] - 1  # jumps off take ends and jumps 1-3 frames apart
    frames = np.concatenate([walk[:300], ends[:10], walk[300:320], rng.integers(0, db.n_frames, 30), walk[320:]])
    take = take_index(db)
    jump = np.zeros(len(frames), bool)
    jump[1:] = (frames[1:] != frames[:-1] + 1) | (take[frames[1:]] != take[frames[:-1]])
    jpos = np.flatnonzero(jump)
    assert (np.diff(jpos) < 8).sum() > 10
    hips, rot = _local_poses(db, frames)
    f, blend_h, blend_r = _blend(db, frames, jpos, take[frames], 8)
    # _blend returns the frames it touches: the first 8 after each jump, up to the next jump
    owner = np.searchsorted(jpos, np.arange(len(frames)), side="right") - 1
    touched = np.flatnonzero((owner >= 0) & (np.arange(len(frames)) - jpos[np.maximum(owner, 0)] < 8))
    np.testing.assert_array_equal(f, touched)
    got_h, got_r = hips.copy(), rot.copy()
    got_h[f], got_r[f] = blend_h, blend_r
    ref_h, ref_r = _blend_one_jump_at_a_time(db, frames, jpos, hips, rot, 8, take)
    np.testing.assert_allclose(got_h, ref_h, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(got_r * ref_r, -1)), 1.0, atol=1e-12)
    # kept frames (contacts): 0-7 frames after a jump, on a jump, between chained jumps
    keep = np.unique(np.concatenate([jpos[::3] + rng.integers(0, 8, len(jpos[::3])), jpos[1::7]]))
    keep = keep[keep < len(frames)]
    f, blend_h, blend_r = _blend(db, frames, jpos, take[frames], 8, keep=keep)
    assert not np.isin(keep, f).any()  # no blend touches them: their poses are the database's own
    got_h, got_r = hips.copy(), rot.copy()
    got_h[f], got_r[f] = blend_h, blend_r
    ref_h, ref_r = _blend_one_jump_at_a_time(db, frames, jpos, hips, rot, 8, take, keep.tolist())
    np.testing.assert_allclose(got_h, ref_h, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(got_r * ref_r, -1)), 1.0, atol=1e-12)
    assert (f >= 0).all() and len(f) < len(touched)


def test_assemble_positions_are_the_assembled_motions_forward_kinematics(real):
    """Several sequences at once (one per character, as synthesis assembles a candidate): for each,
    the world joint positions are those of assemble's motion and the ground frames are assemble's."""
    from choreo.graph import assemble_ground, assemble_positions

    db, g = real
    rng = np.random.default_rng(5)
    ends = db.take_stop[:40] - 1  # jumps off take ends (extrapolated successors) and jumps 1-3 frames apart
    walks = [g.random_walk(rng, 400), g.random_walk(rng, 300)]
    sequences = [np.concatenate([walks[0][:150], ends[:6], walks[0][150:]]), walks[1], walks[1][:1],
                 np.concatenate([ends[10:20], rng.integers(0, db.n_frames, 10), walks[0][:100]])]
    origins = [np.array([1.0, -2.0, 0.5]), None, np.array([0.0, 0.0, 3.0]), np.array([-4.0, 1.0, -2.0])]
    # exact frames: blended ones (just after a jump), plain ones, the first, the last, repeats
    exact = [np.array([0, 150, 151, 152, 160, 40, 40, -1]), np.array([5, 299]), np.array([0]), np.arange(0, 120, 7)]
    for K in (0, 3, g.blend_frames):
        out = assemble_positions(db, sequences, blend_frames=K, origins=origins, exact=exact)
        assert len(out) == len(sequences)
        for frames, origin, ex, (pos, ground) in zip(sequences, origins, exact, out):
            motion, ref_ground = assemble(db, frames, blend_frames=K, origin=origin)
            ref = motion.global_positions()
            np.testing.assert_array_equal(ground, ref_ground)
            np.testing.assert_array_equal(assemble_ground(db, frames, origin), ref_ground)
            assert pos.shape == (len(frames), len(CANONICAL), 3)
            np.testing.assert_allclose(pos, ref, rtol=0, atol=1e-12)
            np.testing.assert_array_equal(pos[ex], ref[ex])  # bit for bit where asked
    keep = [np.array([151, 153]), np.array([0, 3]), np.array([0]), np.array([12, 15, 40])]
    out = assemble_positions(db, sequences, blend_frames=g.blend_frames, origins=origins, exact=exact, keep=keep)
    for frames, origin, ex, kp, (pos, _) in zip(sequences, origins, exact, keep, out):
        motion = assemble(db, frames, blend_frames=g.blend_frames, origin=origin, keep=kp)[0]
        ref = motion.global_positions()
        np.testing.assert_allclose(pos, ref, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(pos[ex], ref[ex])
        plain = assemble(db, frames, blend_frames=0, origin=origin)[0].global_positions()
        np.testing.assert_allclose(ref[kp], plain[kp], rtol=0, atol=1e-12)  # kept frames: unblended
    assert assemble_positions(db, []) == []
    with pytest.raises(ValueError, match="origins"):
        assemble_positions(db, sequences, origins=origins[:2])


def test_assembled_ground_is_the_alignments_composed_frame_by_frame(real):
    # the reference: the alignment A composed jump by jump with numpy transforms; A o g(f) per frame
    from choreo.graph import assemble_ground
    from choreo.ground import compose, from_ground, inverse, to_ground

    db, g = real
    succ = successor_ground(db.ground, db.take_start, db.take_stop)
    rng = np.random.default_rng(11)
    ends = db.take_stop[:30] - 1
    for trial in range(20):
        pieces = [np.arange(a, min(a + int(rng.integers(1, 40)), db.n_frames))
                  for a in rng.integers(0, db.n_frames - 40, int(rng.integers(1, 6)))]
        if trial % 2:
            pieces.insert(1, ends[trial:trial + 3])  # off take ends: extrapolated successors
        frames = np.concatenate(pieces)
        origin = None if trial % 3 == 0 else rng.uniform(-3, 3, 3)
        A = (from_ground(np.zeros(3)) if origin is None
             else compose(from_ground(origin), inverse(from_ground(db.ground[frames[0]]))))
        want = []
        for k, f in enumerate(frames):
            take = np.searchsorted(db.take_stop, [frames[k - 1], f], side="right") if k else None
            if k and (f != frames[k - 1] + 1 or take[0] != take[1]):
                A = compose(A, compose(from_ground(succ[frames[k - 1]]), inverse(from_ground(db.ground[f]))))
            want.append(to_ground(compose(A, from_ground(db.ground[f]))))
        got = assemble_ground(db, frames, origin)
        want = np.array(want)
        np.testing.assert_allclose(got[:, :2], want[:, :2], rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.angle(np.exp(1j * (got[:, 2] - want[:, 2]))), 0, atol=1e-12)
