"""Laplacian multi-character motion editing and time warping (choreo.editing, paper Eq. 6-8).

Fixtures are made by hand: straight walkers, standing canonical T-poses placed on the floor;
every expected number below follows from the geometry stated next to it.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from choreo.annotations import part_positions
from choreo.editing import (
    CAPSULES, EditConfig, Interaction, Track, apply_ground_edit, edit, find_interpenetrations, resample_warped,
    residuals,
)
from choreo.ground import from_ground, relative, to_ground, wrap_angle
from choreo.retarget import CANONICAL

FPS = 30.0
REST = CANONICAL.rest_positions() + np.array([0.0, 0.95, 0.0])  # standing T-pose, feet on the floor


def walker(name: str, x: float, frames: int = 600, speed: float = 1.2, t0: float = 0.0) -> Track:
    """Walks along +Z at lateral position ``x`` (m), heading 0, ``speed`` m/s."""
    k = np.arange(frames)
    g = np.stack([np.full(frames, x), speed * k / FPS, np.zeros(frames)], -1)
    return Track(name, g, t0 + k / FPS)


def posed(ground: np.ndarray) -> np.ndarray:
    """World joint positions (F, J, 3) of the canonical T-pose placed on ground frames (F, 3)."""
    local = (REST[:, 2] + 1j * REST[:, 0])[None]
    c = local * np.exp(1j * ground[:, 2:3]) + (ground[:, 1] + 1j * ground[:, 0])[:, None]
    pos = np.repeat(REST[None], len(ground), 0)
    pos[..., 0], pos[..., 2] = c.imag, c.real
    return pos


def standing(name: str, x: float, z: float, heading: float, frames: int = 60) -> Track:
    g = np.tile([x, z, heading], (frames, 1)).astype(float)
    return Track(name, g, np.arange(frames) / FPS, posed(g))


# --------------------------------------------------------------------------- spatial


def test_interaction_pulls_both_walkers_together_smoothly_and_locally():
    # A at x = 0 and B at x = 3 walk side by side; at frame 150 the interaction wants B 2 m to
    # A's left (x = +2 in A's frame), i.e. 1 m closer.  Symmetric problem: each moves 0.5 m.
    a, b = walker("A", 0.0), walker("B", 3.0)
    res = edit([a, b], [Interaction(0, 150, 1, 150, (2.0, 0.0, 0.0))])
    assert res.before.position[0] == pytest.approx(1.0)
    assert res.after.position[0] < 0.05 * res.before.position[0]
    da, db = res.root_offsets
    assert da[150, 0] == pytest.approx(0.5, abs=0.01) and db[150, 0] == pytest.approx(-0.5, abs=0.01)
    # mirror images of each other: A veers left as much as B veers right
    np.testing.assert_allclose(da[:, [0, 2]], -db[:, [0, 2]], atol=1e-5)
    # no kink: the displacement bends over seconds; a kink would put ~0.5 m into one second difference
    for d in (da, db):
        assert np.abs(np.diff(d[:, 0], 2)).max() < 2e-3
        # each walks a little askew (a few degrees) towards the other rather than sidestepping:
        # spread over the whole walk, no step changes by more than a few cm/s
        assert 0.005 < np.abs(d[:, 2]).max() < 0.15
        assert np.abs(d[:, 1]).max() < 0.02  # hardly any change along the walk
        assert _slide(walker("A", 0.0), d).max() < 0.05
    assert res.spatial_energy > 0
    np.testing.assert_allclose(res.ground[0][:, 0], a.ground[:, 0] + da[:, 0])


def _slide(track: Track, offsets: np.ndarray) -> np.ndarray:
    """Per link, how much editing changed the root's step in the character's own frame (m/s):
    what feet planted on the floor would slide by."""
    p0 = track.ground[:, 1] + 1j * track.ground[:, 0]
    p1 = p0 + offsets[:, 1] + 1j * offsets[:, 0]
    return np.abs(np.diff(p1) - np.exp(1j * offsets[:-1, 2]) * np.diff(p0)) * FPS


def test_standing_character_does_not_slide_when_a_walker_can_take_the_change():
    # A walks past S, who stands 1.5 m to A's left; at frame 400 S should be 1 m further left of A
    # than assembled.  Either can change its path: S standing still must not glide over the floor.
    a = walker("A", 0.0)
    s = Track("S", np.tile([1.5, 6.0, 0.0], (600, 1)), np.arange(600) / FPS)
    r1 = tuple(to_ground(relative(from_ground(a.ground[100]), from_ground(s.ground[100]))))
    x, z, th = to_ground(relative(from_ground(a.ground[400]), from_ground(s.ground[400])))
    its = [Interaction(0, 100, 1, 100, r1), Interaction(0, 400, 1, 400, (x + 1.0, z, th))]
    res = edit([a, s], its)
    assert res.after.position.max() < 0.01
    da, ds = res.root_offsets
    assert _slide(s, ds).max() < 0.01 and _slide(a, da).max() < 0.05
    assert _slide(s, ds).max() < _slide(a, da).max()  # standing still weighs more than walking
    # S turns in place a little (rigidly) and drifts a few cm over the 20 s, under 1 cm/s
    assert np.ptp(ds[:, :2], axis=0).max() < 0.06
    # without the step rows the Laplacian alone lets S slide (the same change, put elsewhere)
    plain = edit([a, s], its, EditConfig(velocity=0.0))
    assert plain.after.position.max() < 0.01
    assert _slide(s, plain.root_offsets[1]).max() > 4 * _slide(s, ds).max()


def test_heading_constraint_turns_both_and_keeps_the_placement():
    # B should face 0.5 rad to A's left at frame 150 while staying 2 m to A's left.
    a, b = walker("A", 0.0, 300), walker("B", 2.0, 300)
    res = edit([a, b], [Interaction(0, 150, 1, 150, (2.0, 0.0, 0.5))])
    assert res.before.angle[0] == pytest.approx(0.5)
    assert res.before.position[0] == pytest.approx(0.0, abs=1e-12)
    assert res.after.angle[0] < 0.025
    assert res.after.position[0] < 0.01
    ta, tb = res.root_offsets[0][:, 2], res.root_offsets[1][:, 2]
    assert ta[150] < -0.05 and tb[150] > 0.05  # both turn, towards each other's demand
    assert tb[150] - ta[150] == pytest.approx(0.5, abs=0.025)
    assert np.abs(np.diff(ta, 2)).max() < 5e-3 and np.abs(np.diff(tb, 2)).max() < 5e-3
    # the result's own relative transform is the reference
    rel = to_ground(relative(from_ground(res.ground[0][150]), from_ground(res.ground[1][150])))
    np.testing.assert_allclose(rel, [2.0, 0.0, 0.5], atol=0.025)


def test_no_interactions_is_the_identity():
    a, b = walker("A", 0.0, 90), walker("B", 3.0, 90)
    res = edit([a, b], [])
    for tr, g, t in zip((a, b), res.ground, res.times):
        np.testing.assert_array_equal(g, tr.ground)
        np.testing.assert_array_equal(t, tr.times)
    assert res.spatial_energy == 0.0 and res.temporal_energy == 0.0
    assert res.interpenetrations == ()
    assert res.before.summary()["eq6_position"] == {"count": 0, "max": 0.0, "mean": 0.0}


def test_satisfied_interaction_changes_nothing():
    a, b = walker("A", 0.0, 120), walker("B", 1.5, 120, t0=0.2)
    # the reference is what the tracks already do; frames 40 (A) and 34 (B) are both at 1.333 s
    rel = tuple(to_ground(relative(from_ground(a.ground[40]), from_ground(b.ground[34]))))
    res = edit([a, b], [Interaction(0, 40, 1, 34, rel)])
    for tr, g, t in zip((a, b), res.ground, res.times):
        np.testing.assert_allclose(g, tr.ground, atol=1e-9)
        np.testing.assert_allclose(t, tr.times, atol=1e-9)


def _spatial_energy(cfg, ground0, ground, interactions, fps=FPS):
    """The spatial energy of the module docstring, written out independently (no Eq. 8)."""
    e = 0.0
    for g0, g in zip(ground0, ground):
        th0, th = np.unwrap(g0[:, 2]), np.unwrap(g[:, 2])
        th = th + 2 * np.pi * np.round((th0[0] - th[0]) / (2 * np.pi))
        p0, p = g0[:, 1] + 1j * g0[:, 0], g[:, 1] + 1j * g[:, 0]
        l0p, lp = np.diff(p0, 2), np.diff(p, 2)
        rot = np.exp(1j * (th - th0)[1:-1])
        e += cfg.laplacian * (np.sum(np.abs(lp - rot * l0p) ** 2)
                              + cfg.angle_weight * np.sum((np.diff(th, 2) - np.diff(th0, 2)) ** 2))
        # steps in the character's own frame, weighted by how still the root stands
        c = cfg.velocity * (cfg.velocity_speed / (np.abs(np.diff(p0)) * fps + cfg.velocity_speed)) ** 2
        step_rot = np.exp(1j * (th - th0)[:-1])
        e += np.sum(c * (np.abs(np.diff(p) - step_rot * np.diff(p0)) ** 2
                         + cfg.angle_weight * (np.diff(th) - np.diff(th0)) ** 2))
        e += cfg.anchor * (np.sum(np.abs(p - p0) ** 2) + cfg.angle_weight * np.sum((th - th0) ** 2))
    for it in interactions:
        gi, gj = ground[it.i][it.k], ground[it.j][it.l]
        pi, pj = gi[1] + 1j * gi[0], gj[1] + 1j * gj[0]
        tp = it.relative[1] + 1j * it.relative[0]
        e += it.weight * cfg.eq6_angle * wrap_angle(gj[2] - gi[2] - it.relative[2]) ** 2
        e += it.weight * cfg.eq6_position * abs(pj - pi - np.exp(1j * gi[2]) * tp) ** 2
    return e


def test_result_minimizes_the_documented_energy():
    # three characters, a chain of interactions with rotation and translation mismatches
    rng = np.random.default_rng(3)
    k = np.arange(200)
    tracks = []
    for c, x in enumerate((0.0, 1.2, 2.6)):
        th = 0.3 * np.sin(k / 40 + c)
        p = np.cumsum(0.04 * np.exp(1j * th)) + 1j * x
        tracks.append(Track(f"c{c}", np.stack([p.imag, p.real, th], -1), k / FPS))
    its = [Interaction(0, 60, 1, 62, (1.0, 0.2, 0.4)), Interaction(1, 140, 2, 138, (1.3, -0.1, -0.3), weight=2.0),
           Interaction(2, 100, 0, 100, (-2.5, 0.3, 0.2))]
    cfg = EditConfig()
    res = edit(tracks, its, cfg)
    g0 = [t.ground for t in tracks]
    best = _spatial_energy(cfg, g0, res.ground, its)
    assert best < 0.5 * _spatial_energy(cfg, g0, g0, its)
    # smooth, local perturbations of the result never lower the energy (to first order it is flat)
    for _ in range(20):
        c = int(rng.integers(3))
        centre, width = rng.uniform(0, 200), rng.uniform(5, 40)
        bump = np.exp(-0.5 * ((k - centre) / width) ** 2)
        d = rng.normal(size=3) * np.array([0.01, 0.01, 0.003])
        trial = [g.copy() for g in res.ground]
        trial[c] += bump[:, None] * d
        for eps in (1.0, -1.0):
            trial = [g.copy() for g in res.ground]
            trial[c] += eps * bump[:, None] * d
            assert _spatial_energy(cfg, g0, trial, its) >= best * (1 - 1e-6)


# --------------------------------------------------------------------------- linear algebra


def _dense_from_band(ab: np.ndarray) -> np.ndarray:
    n = ab.shape[1]
    a = np.zeros((n, n))
    for d in range(ab.shape[0]):
        j = np.arange(n - d)
        a[j + d, j] = a[j, j + d] = ab[d, j]
    return a


@pytest.mark.parametrize("coupled", [[], [0, 5, 39], [1, 19, 20, 21, 59]])  # incl. first / last unknowns, segment edges
def test_banded_solver_equals_the_dense_solve(coupled):
    from choreo.editing import _Banded, _BandGram, _Rows

    rng = np.random.default_rng(3)
    segments, n, bw = [(0, 20), (20, 45), (45, 60)], 60, 4
    # rows of single segments: random entries within the band, like Laplacian rows of one track
    cols = np.concatenate([a + np.sort(rng.choice(b - a, (b - a, 3)), axis=1) for a, b in segments])
    cols = cols[np.ptp(cols, axis=1) <= bw]
    vals = rng.normal(size=cols.shape)
    ab = _BandGram(cols, n, bw)(vals)
    ab[0] += 1e-3  # a weak anchor: nearly singular alone, as in editing
    r = np.zeros((cols.shape[0], n))
    np.add.at(r, (np.repeat(np.arange(len(cols)), 3), cols.ravel()), vals.ravel())
    assert np.allclose(_dense_from_band(ab), r.T @ r + 1e-3 * np.eye(n))  # the band holds R^T R
    # interaction rows: heavy, each on two coupled unknowns, and one on a single unknown
    rows, cols, vals = [], [], []
    for k, c in enumerate(coupled):
        rows += [2 * k, 2 * k, 2 * k + 1]
        cols += [c, coupled[(k + 1) % len(coupled)], c]
        vals += [10.0, -10.0, 3.0]
    u = _Rows(np.array(rows, int), np.array(cols, int), np.array(vals), 2 * len(coupled))
    dense_u = np.zeros((u.count, n))
    np.add.at(dense_u, (u.rows, u.cols), u.vals)
    full = _dense_from_band(ab) + dense_u.T @ dense_u
    b = rng.normal(size=(n, 2))
    x = _Banded(ab, u, segments).solve(b)
    assert np.allclose(full @ x, b, rtol=0, atol=1e-9 * np.abs(b).max())
    assert np.allclose(_Banded(ab, u, segments).solve(b[:, 0]), x[:, 0])
    y = b[: u.count, 0]
    assert np.allclose(u.dot(x[:, 0]), dense_u @ x[:, 0]) and np.allclose(u.tdot(y, n), dense_u.T @ y)


def test_banded_solver_refuses_a_matrix_that_is_not_positive_definite():
    from choreo.editing import _Banded

    for bad in (-1.0, np.nan):  # a NaN pivot too (LAPACK's pbtrf lets one through)
        ab = np.zeros((3, 10))
        ab[0] = 1.0
        ab[0, 4] = bad
        with pytest.raises(np.linalg.LinAlgError):
            _Banded(ab, None, [(0, 10)])


# --------------------------------------------------------------------------- temporal


def test_time_constraint_is_met_with_a_smooth_monotone_warp():
    # B's clock runs 0.3 s late; Eq. 7 wants A's frame 150 and B's frame 150 at the same time
    a, b = walker("A", 0.0, 300), walker("B", 2.0, 300, t0=0.3)
    res = edit([a, b], [Interaction(0, 150, 1, 150, (2.0, 0.0, 0.0))])
    ta, tb = res.times
    assert res.before.time[0] == pytest.approx(0.3)
    assert res.after.time[0] < 0.05 * 0.3
    assert ta[150] - a.times[150] == pytest.approx(0.15, abs=0.02)  # both warp, half each
    assert tb[150] - b.times[150] == pytest.approx(-0.15, abs=0.02)
    cfg = EditConfig()
    for t, t0 in ((ta, a.times), (tb, b.times)):
        assert np.diff(t).min() >= cfg.min_step - 1e-12
        assert np.abs(np.diff(t - t0, 2)).max() < 1e-3  # smooth: ~0.15 s spread over ~1.5 s
        assert np.abs(t - t0)[:20].max() < 0.2 * 0.15  # 4-5 s away: a small part of the warp
    assert res.temporal_energy > 0
    assert res.info["time_method"] == "unconstrained"


def _temporal_gradient(t0s, ts, pairs, cfg, rates=None):
    """Gradient (s^-1 units aside) of the temporal energy of the module docstring at times ``ts``,
    written out independently: d/dt of sum (D2 t - D2 t0)^2 + anchor + Eq. 7 terms, plus
    ``sum c_k (D1 t - D1 t0)^2`` with per-link weights ``rates[track]`` when given."""
    grads = []
    for n, (t0, t) in enumerate(zip(t0s, ts)):
        lap = np.diff(t - t0, 2)
        g = np.zeros(len(t))
        g[:-2] += lap
        g[1:-1] -= 2 * lap
        g[2:] += lap
        g = cfg.time_laplacian * g
        if rates is not None:
            r = rates[n] * np.diff(t - t0)
            g[:-1] -= r
            g[1:] += r
        grads.append(2 * g + 2 * cfg.time_anchor * (t - t0))
    flat = np.concatenate(grads)
    allt = np.concatenate(ts)
    for gi, gj in pairs:
        flat[gi] += 2 * cfg.eq7_time * (allt[gi] - allt[gj])
        flat[gj] -= 2 * cfg.eq7_time * (allt[gi] - allt[gj])
    return np.split(flat, np.cumsum([len(t) for t in ts])[:-1])


def test_large_time_shift_hits_the_monotonicity_bound_and_is_optimal():
    # 3 s of mismatch, 1.5 s each way within 2 s, would fold time; the warp must stop at
    # min_step per frame instead, and still be the constrained optimum.
    a, b = walker("A", 0.0, 120), walker("B", 2.0, 120, t0=3.0)
    its = [Interaction(0, 60, 1, 60, (2.0, 0.0, 0.0))]
    cfg = EditConfig()
    res = edit([a, b], its, cfg)
    assert res.info["time_method"] == "pdas"
    steps = [np.diff(t) for t in res.times]
    assert min(s.min() for s in steps) >= cfg.min_step - 1e-12
    active = [s < cfg.min_step + 1e-9 for s in steps]
    assert sum(m.sum() for m in active) > 10  # the bound holds on a stretch
    # KKT: in terms of a track's first time and its increments h_k >= min_step, the energy's
    # derivative is 0 for the first time and free increments and >= 0 for increments at the bound
    grads = _temporal_gradient([a.times, b.times], res.times, [(60, 120 + 60)], cfg)
    scale = max(np.abs(g).max() for g in grads)
    for g, m in zip(grads, active):
        dh = np.cumsum(g[::-1])[::-1][1:]  # d E / d h_k = sum of d E / d t_m over m > k
        assert abs(g.sum()) < 1e-6 * scale
        assert np.abs(dh[~m]).max() < 1e-6 * scale
        assert dh[m].min() > -1e-6 * scale
    # the primal active-set fallback reaches the same optimum, monotone all the way
    primal = edit([a, b], its, EditConfig(time_pdas_iterations=0))
    assert primal.info["time_method"] == "primal" and primal.info["time_converged"]
    for t, w in zip(primal.times, res.times):
        np.testing.assert_allclose(t, w, atol=1e-9)


def _waving(name: str, x: float, frames: int, busy: slice, t0: float = 0.0) -> Track:
    """A T-pose standing at ``x`` whose hands swing 0.3 m up and down at 2 Hz (up to 3.8 m/s)
    during the frames ``busy`` and hold still otherwise."""
    g = np.tile([x, 0.0, 0.0], (frames, 1)).astype(float)
    pos = posed(g)
    k = np.arange(frames)
    swing = np.where((k >= busy.start) & (k < busy.stop), 0.3 * np.sin(2 * np.pi * 2.0 * k / FPS), 0.0)
    for hand in ("LeftHand", "RightHand", "LeftHand_End", "RightHand_End"):
        pos[:, CANONICAL.index(hand), 1] += swing
    return Track(name, g, t0 + k / FPS, pos)


def test_time_warp_goes_where_the_bodies_are_calm():
    # B's clock runs 1 s late against A's at frame 200 (and both start together): 1 s of warp
    # to place within the first 200 frames.  A waves its arms fast until frame 100, B after
    # frame 100; slow motion of a fast swing is what a viewer sees, of a still pose nobody does.
    a, b = _waving("A", 0.0, 300, slice(0, 100)), _waving("B", 2.0, 300, slice(100, 300))
    its = [Interaction(0, 0, 1, 0, (2.0, 0.0, 0.0)), Interaction(0, 200, 1, 170, (2.0, 0.0, 0.0))]
    cfg = EditConfig()
    res = edit([a, b], its, cfg)
    assert res.after.time.max() < 1e-3
    rate = [np.abs(np.diff(t) * FPS - 1) for t in res.times]  # change of clock rate per frame
    busy_a, calm_a = rate[0][:100].mean(), rate[0][100:200].mean()
    calm_b, busy_b = rate[1][:100].mean(), rate[1][100:170].mean()
    assert busy_a < 0.25 * calm_a and busy_b < 0.25 * calm_b
    plain = edit([a, b], its, EditConfig(time_activity=0.0))  # the Laplacian alone warps the swings too
    r0 = [np.abs(np.diff(t) * FPS - 1) for t in plain.times]
    assert r0[0][:100].mean() > 3 * busy_a and r0[1][100:170].mean() > 3 * busy_b
    # still the optimum of the documented energy with its rate rows (KKT, as above)
    from choreo.editing import _activity, _Layout

    act = _activity([a, b], _Layout(np.array([a.n_frames, b.n_frames])))
    c = cfg.time_activity * (act / (act + cfg.activity_speed)) ** 2
    grads = _temporal_gradient([a.times, b.times], res.times, [(0, 300), (200, 300 + 170)], cfg, [c[:299], c[299:]])
    scale = 2 * cfg.eq7_time * 1.0  # the Eq. 7 gradient of the 1 s mismatch before editing
    for g, t in zip(grads, res.times):
        m = np.diff(t) < cfg.min_step + 1e-9
        dh = np.cumsum(g[::-1])[::-1][1:]
        assert abs(g.sum()) < 1e-6 * scale
        assert np.abs(dh[~m]).max() < 1e-6 * scale
        assert m.sum() == 0 or dh[m].min() > -1e-6 * scale


def test_conflicting_time_constraints_keep_time_monotone():
    # A's frame 50 must meet B's frame 70 and A's frame 70 B's frame 50: impossible without
    # running backwards; the warp compromises and stays monotone.
    a, b = walker("A", 0.0, 120), walker("B", 2.0, 120)
    its = [Interaction(0, 50, 1, 70, (2.0, 0.0, 0.0)), Interaction(0, 70, 1, 50, (2.0, 0.0, 0.0))]
    res = edit([a, b], its)
    for t in res.times:
        assert np.diff(t).min() >= EditConfig().min_step - 1e-12


# --------------------------------------------------------------------------- Eq. 8 and bodies


def test_end_effector_distance_is_reached_by_moving_roots():
    # A faces +Z at the origin, B faces A from 1 m ahead.  A's right fist (T-pose, 0.83 m to its
    # right, 1.40 m high) should be 0.5 m from B's head; only Eq. 8 acts (Eq. 6 weights 0).
    a, b = standing("A", 0.0, 0.0, 0.0), standing("B", 0.0, 1.0, np.pi)
    it = Interaction(0, 30, 1, 30, (0.0, 1.0, np.pi), parts=("right_hand", "head"), distance=0.5)
    res = edit([a, b], [it], EditConfig(eq6_position=0.0, eq6_angle=0.0))
    fist = part_positions(a.positions[30], CANONICAL.names, "right_hand")
    head = part_positions(b.positions[30], CANONICAL.names, "head")
    assert res.before.distance[0] == pytest.approx(np.linalg.norm(fist - head) - 0.5)
    assert res.after.distance[0] < 0.05 * res.before.distance[0]
    # the reported residual is the distance of the re-rooted bodies
    pa = apply_ground_edit(a.positions, a.ground, res.ground[0])
    pb = apply_ground_edit(b.positions, b.ground, res.ground[1])
    d = np.linalg.norm(part_positions(pa[30], CANONICAL.names, "right_hand")
                       - part_positions(pb[30], CANONICAL.names, "head"))
    assert abs(d - 0.5) == pytest.approx(res.after.distance[0], abs=1e-9)
    assert residuals([a, b], [it]).distance[0] == pytest.approx(res.before.distance[0])


@pytest.mark.parametrize("separation, depth", [(1.6, 0.08), (1.7, 0.04), (1.8, None), (3.0, None)])
def test_interpenetration_of_side_by_side_t_poses(separation, depth):
    # Both face +Z; B stands `separation` m to A's left.  A's left hand capsule spans x 0.73..0.83
    # (radius 0.04), B's right hand 0.73..0.83 m to the right of B: at 1.6 m they overlap in
    # line (depth 0.08 = both radii), at 1.7 m a 0.04 m gap is left (depth 0.04), at 1.8 m none.
    a, b = standing("A", 0.0, 0.0, 0.0, 5), standing("B", separation, 0.0, 0.0, 5)
    hits = find_interpenetrations([a.positions, b.positions], [a.times, b.times])
    if depth is None:
        assert hits == []
    else:
        assert [(round(h.time * FPS), h.i, h.j) for h in hits] == [(f, 0, 1) for f in range(5)]
        assert all(h.depth == pytest.approx(depth, abs=1e-9) for h in hits)


def test_interpenetration_reported_by_edit_on_the_scene_clock():
    # figures 0.3 m apart facing each other, toes overlapping, for frames 0..59; B's track starts
    # 0.5 s later, so they both run on clock frames 15..59, and B stands in its first pose
    # before (as the exported scene shows it: 0..14) and A in its last after (60..74); a third
    # figure far away never collides
    a = standing("A", 0.0, 0.0, 0.0)
    gb = np.tile([0.0, 0.3, np.pi], (60, 1))
    b = Track("B", gb, 0.5 + np.arange(60) / FPS, posed(gb))
    c = standing("C", 10.0, 0.0, 0.0)
    res = edit([a, b, c], [])
    frames = sorted({round(p.time * FPS) for p in res.interpenetrations})
    assert frames == list(range(0, 75))
    assert {(p.i, p.j) for p in res.interpenetrations} == {(0, 1)}
    # the deepest overlap is the feet: B's toe point lies on A's toe capsule (radius 0.03) and
    # inside B's own foot capsule (0.04); trunks (0.14 + 0.14 < 0.3 m) and heads stay apart
    assert all(p.depth == pytest.approx(0.07, abs=1e-9) for p in res.interpenetrations)
    assert res.metrics()["interpenetration_frames"] == 75
    running = find_interpenetrations([a.positions, b.positions, c.positions], [a.times, b.times, c.times],
                                     hold=False)
    assert sorted({round(p.time * FPS) for p in running}) == list(range(15, 60))


def test_capsule_table_names_canonical_joints():
    for a, b, r in CAPSULES:
        assert CANONICAL.index(a) >= 0 and CANONICAL.index(b) >= 0 and 0 < r < 0.2


# --------------------------------------------------------------------------- helpers


def test_apply_ground_edit_moves_each_frame_rigidly():
    old = np.array([[1.0, 2.0, 0.0], [0.0, 0.0, np.pi / 2]])
    new = np.array([[1.0, 3.0, np.pi / 2], [0.0, 0.0, np.pi / 2]])
    pos = np.array([[[1.0, 0.9, 2.5], [1.0, 1.5, 2.0]], [[0.3, 1.0, -0.4], [0.0, 0.0, 0.0]]])
    out = apply_ground_edit(pos, old, new)
    # frame 0: a point 0.5 m ahead of the root (heading 0 = +Z) ends 0.5 m along the new
    # heading pi/2 (= +X) from the new root (1, 3); the point above the root stays above it
    np.testing.assert_allclose(out[0], [[1.5, 0.9, 3.0], [1.0, 1.5, 3.0]], atol=1e-12)
    np.testing.assert_allclose(out[1], pos[1], atol=1e-12)  # same ground frame: unchanged
    # into a given array (edit writes all tracks into one): the same numbers, that array back
    into = np.full((3, 2, 3), np.nan)
    assert apply_ground_edit(pos, old, new, out=into[1:]) is not None
    np.testing.assert_array_equal(into[1:], out)
    assert np.isnan(into[0]).all()
    for bad in (np.empty((2, 2, 2)), np.empty((2, 2, 3), np.float32), np.empty((2, 2, 3), order="F"), pos):
        with pytest.raises(ValueError, match="out must be"):
            apply_ground_edit(pos, old, new, out=bad)


def test_resample_warped_onto_the_regular_clock():
    t = np.array([0.0, 0.05, 0.08, 0.2, 0.25])  # warped times, irregular
    values = np.stack([3 * t + 1, np.full(5, 2.0)], -1)  # linear in time: interpolation is exact
    clock, out = resample_warped(values, t, 30.0)
    np.testing.assert_allclose(clock, np.arange(8) / 30)
    np.testing.assert_allclose(out[:, 0], 3 * clock + 1)
    # an angle column crossing +-pi is interpolated the short way round
    ang = np.array([[3.0], [-3.0]])
    clock, out = resample_warped(ang, np.array([0.0, 1 / 15]), 30.0, angle_columns=(0,))
    assert out[1, 0] == pytest.approx(np.pi, abs=1e-9) or out[1, 0] == pytest.approx(-np.pi, abs=1e-9)
    assert np.abs(out[[0, 2], 0]).tolist() == pytest.approx([3.0, 3.0])


def test_bad_input_is_reported_with_its_place():
    a, b = walker("A", 0.0, 30), walker("B", 2.0, 30)
    rel = (2.0, 0.0, 0.0)
    cases = [
        (Interaction(0, 5, 2, 5, rel), r"interactions\[0\]\.j: track index 2 out of range"),
        (Interaction(1, 5, 1, 5, rel), r"interactions\[0\]: i and j are both track 1"),
        (Interaction(0, 30, 1, 5, rel), r"interactions\[0\]\.k: frame 30 outside track 'A'"),
        (Interaction(0, 5, 1, 5, rel, parts=("right_hand", "head")), r"parts and distance go together"),
        (Interaction(0, 5, 1, 5, rel, parts=("fist", "head"), distance=0.1), r"interactions\[0\]\.parts"),
    ]
    for it, msg in cases:
        with pytest.raises(ValueError, match=msg):
            edit([a, b], [it])
    t = b.times.copy()
    t[11:] -= 0.03  # frame 10 to 11 advances 1/30 - 0.03 s only
    with pytest.raises(ValueError, match=r"tracks\[1\] \('B'\)\.times: frame 10 to 11 advances 0.00333"):
        edit([a, Track("B", b.ground, t)], [])
    with pytest.raises(ValueError, match=r"track 'C': positions must have shape \(30, 26, 3\)"):
        Track("C", a.ground, a.times, np.zeros((30, 20, 3)))
    with pytest.raises(ValueError, match="EditConfig.anchor must be > 0"):
        EditConfig(anchor=0.0)
    with pytest.raises(ValueError, match="EditConfig.velocity must be >= 0"):
        EditConfig(velocity=float("nan"))
    with pytest.raises(ValueError, match="EditConfig.activity_speed must be > 0"):
        EditConfig(activity_speed=0.0)


# --------------------------------------------------------------------------- size


def test_eight_characters_1800_frames_100_interactions():
    """The size of a long scene: all constraints met; the time is printed (run with -s), not asserted."""
    rng = np.random.default_rng(0)
    n, frames = 8, 1800
    k = np.arange(frames)
    tracks = []
    for c in range(n):  # characters wandering in a 5 m arena, so partners are close as in a fight
        ph, fr = rng.uniform(0, 2 * np.pi, 4), rng.uniform(0.02, 0.08, 4)
        x = 1.5 * np.sin(2 * np.pi * fr[0] * k / FPS + ph[0]) + 0.5 * np.sin(6 * np.pi * fr[1] * k / FPS + ph[1])
        z = 1.5 * np.sin(2 * np.pi * fr[2] * k / FPS + ph[2]) + 0.5 * np.sin(6 * np.pi * fr[3] * k / FPS + ph[3])
        th = np.unwrap(np.arctan2(np.gradient(x), np.gradient(z)))
        tracks.append(Track(f"c{c}", np.stack([x, z, th], -1), k / FPS + rng.uniform(0, 0.2)))
    its = []
    lag = rng.integers(-3, 4, (n, n))  # partner frame offset per pair, so time constraints agree
    while len(its) < 100:
        i, j = (int(v) for v in rng.choice(n, 2, replace=False))
        f = int(rng.integers(frames))
        g = int(np.clip(f + lag[i, j], 0, frames - 1))
        rel = to_ground(relative(from_ground(tracks[i].ground[f]), from_ground(tracks[j].ground[g])))
        if np.hypot(rel[0], rel[1]) < 2.0:  # mismatches like a cycle's residuals: 0.15 m, 0.1 rad
            its.append(Interaction(i, f, j, g, tuple(rel + rng.normal(0, [0.15, 0.15, 0.1]))))
    start = time.perf_counter()
    res = edit(tracks, its)
    took = time.perf_counter() - start
    print(f"\nedit: 8 characters x 1800 frames x 100 interactions: {took:.3f} s ({res.info})")
    before, after = res.before.summary(), res.after.summary()
    assert after["eq6_position"]["max"] < 0.01 * before["eq6_position"]["max"]
    assert after["eq6_angle"]["max"] < 0.01 * before["eq6_angle"]["max"]
    assert after["eq7_time"]["max"] < 0.01 * before["eq7_time"]["max"]
    assert all(np.diff(t).min() >= EditConfig().min_step - 1e-12 for t in res.times)  # up to rounding


def test_foot_slide_measures_planted_feet():
    from choreo.editing import SLIDING_SPEED, foot_slide

    s = standing("S", 0.0, 0.0, 0.3, frames=61)  # a T-pose standing still: every foot is planted
    t = s.times
    shifted = s.ground + np.array([0.4, -0.2, 0.1])  # one rigid move of the whole stretch: no slide
    assert foot_slide([s], [apply_ground_edit(s.positions, s.ground, shifted)], [t]) == (0.0, 0.0)
    glide = s.ground.copy()
    glide[:, 0] += 0.5 * t  # drifts sideways at 0.5 m/s
    mean, share = foot_slide([s], [apply_ground_edit(s.positions, s.ground, glide)], [t])
    assert mean == pytest.approx(0.5) and share == 1.0
    # the same drift in twice the time (a time warp to half speed) slides half as fast
    mean, share = foot_slide([s], [apply_ground_edit(s.positions, s.ground, glide)], [2 * t])
    assert mean == pytest.approx(0.25) and share == 0.0 and 0.25 < SLIDING_SPEED
    # walking feet are not planted where they swing: a T-pose carried along at 1.2 m/s has no planted foot
    w = walker("W", 0.0, frames=61)
    w = Track("W", w.ground, w.times, posed(w.ground))
    assert foot_slide([w], [w.positions], [w.times]) == (0.0, 0.0)
    assert foot_slide([walker("V", 0.0)], [None], [walker("V", 0.0).times]) == (0.0, 0.0)  # no body: nothing


def test_edit_reports_how_far_planted_feet_slide():
    # two standing people who should stand 0.6 m further apart: both shift rigidly, feet stay put
    a, b = standing("A", 0.0, 0.0, 0.0, frames=90), standing("B", 0.0, 1.0, np.pi, frames=90)
    rel = tuple(to_ground(relative(from_ground(a.ground[45]), from_ground(b.ground[45]))))
    res = edit([a, b], [Interaction(0, 45, 1, 45, (rel[0], rel[1] + 0.6, rel[2]))])
    assert res.after.position[0] < 0.01
    assert res.foot_slide < 0.01 and res.foot_slide_share == 0.0
    assert res.metrics()["foot_slide"] == res.foot_slide


def test_tracks_too_short_for_a_second_difference_are_edited():
    # one- and two-frame tracks have no interior frame (no Laplacian row at all): still edited
    a = Track("a", np.array([[0.0, 0.0, 0.0]]), np.array([0.0]))
    b = Track("b", np.array([[1.0, 0.0, 0.0]]), np.array([0.0]))
    res = edit([a, b], [Interaction(0, 0, 1, 0, (2.0, 0.0, 0.0))])
    assert res.after.position[0] < 1e-6
    np.testing.assert_allclose([res.ground[0][0, 0], res.ground[1][0, 0]], [-0.5, 1.5], atol=1e-6)
    c, d = walker("c", 0.0, 2, t0=0.5), walker("d", 1.0, 2)
    res = edit([c, d], [Interaction(0, 1, 1, 1, (1.0, 0.0, 0.0))])
    assert res.after.time[0] < 1e-6
    assert all(np.diff(t).min() >= EditConfig().min_step - 1e-12 for t in res.times)


def test_unwrap_segments_is_numpys_unwrap_of_each_segment():
    """The editor unwraps every track's headings in one compiled pass (kernels.unwrap_segments):
    bit for bit numpy.unwrap of each track, on random walks, wrapped angles, jumps of exactly
    +-pi and 2 pi and their neighbours, huge values, tiny steps, one-frame tracks."""
    from choreo import kernels

    rng = np.random.default_rng(11)
    near = [np.pi, -np.pi, 2 * np.pi, np.nextafter(np.pi, 4), np.nextafter(np.pi, 0), 3 * np.pi]
    for trial in range(600):
        n = int(rng.integers(1, 200))
        a = [np.cumsum(rng.normal(0, 2.0, n)), np.angle(np.exp(1j * np.cumsum(rng.normal(0, 0.3, n)))),
             rng.choice([-np.pi, np.pi, 0.0, np.pi / 2, -3 * np.pi, 3 * np.pi], n), np.cumsum(rng.choice(near, n)),
             rng.normal(0, 1e6, n), np.cumsum(rng.normal(0, 1e-3, n))][trial % 6]
        cuts = np.sort(rng.choice(np.arange(1, n), size=min(3, n - 1), replace=False)) if n > 3 else []
        starts = np.concatenate([[0], cuts, [n]]).astype(np.int64)
        want = np.concatenate([np.unwrap(x) for x in np.split(a, starts[1:-1])])
        got = np.empty(n)
        kernels.unwrap_segments(a, starts, got)
        assert want.view(np.int64).tolist() == got.view(np.int64).tolist()
