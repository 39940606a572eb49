"""Interpenetration check (choreo.editing.find_interpenetrations): the pruned fast path against a
plain reference that resamples every frame and measures every capsule pair of every frame.

Bodies are made by hand: canonical T-poses with jittered joints (so that capsules point every
way), walking through and past each other on warped clocks that start at different times.
"""

from __future__ import annotations

import numpy as np
import pytest

from choreo import editing, kernels
from choreo.editing import EditConfig, Penetration, find_interpenetrations, resample_warped
from choreo.retarget import CANONICAL

FPS = 30.0
REST = CANONICAL.rest_positions() + np.array([0.0, 0.95, 0.0])


def segment_distance(p1, q1, p2, q2) -> np.ndarray:
    """Distances between segments ``p1 q1`` and ``p2 q2`` (broadcast ``(..., 3)``): the clamped
    solution of the 2 x 2 normal equations for the closest points, a degenerate segment a point."""
    p1, q1, p2, q2 = (np.moveaxis(np.asarray(v, dtype=float), -1, 0) for v in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2

    def dot(u, v):
        return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]

    a, e, f, c, b = dot(d1, d1), dot(d2, d2), dot(d2, r), dot(d1, r), dot(d1, d2)
    a_s, e_s = np.maximum(a, 1e-12), np.maximum(e, 1e-12)
    den = a * e - b * b
    s = np.where(den > 1e-12 * a_s * e_s, np.clip((b * f - c * e) / np.maximum(den, 1e-300), 0.0, 1.0), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0, np.clip(-c / a_s, 0.0, 1.0), np.where(t > 1, np.clip((b - c) / a_s, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    diff = (p1 + d1 * s) - (p2 + d2 * t)
    return np.sqrt(dot(diff, diff))


def reference_interpenetrations(positions, times, config: EditConfig, hold: bool = True) -> list[Penetration]:
    """Every clock frame of every pair, every capsule pair: depth = max(r_a + r_b - distance);
    ``hold``: every track padded to the scene's clock frames with its first and last pose."""
    caps = config.capsules
    a = np.array([CANONICAL.index(c[0]) for c in caps])
    b = np.array([CANONICAL.index(c[1]) for c in caps])
    rad = np.array([c[2] for c in caps])
    sampled = {}
    for n, (pos, t) in enumerate(zip(positions, times)):
        if pos is not None:
            clock, p = resample_warped(pos, t, config.fps)
            sampled[n] = (np.rint(clock * config.fps).astype(int), p)
    if hold and sampled:
        lo = min(f[0] for f, _ in sampled.values())
        hi = max(f[-1] for f, _ in sampled.values())
        for n, (f, p) in sampled.items():
            p = np.concatenate([np.repeat(p[:1], f[0] - lo, 0), p, np.repeat(p[-1:], hi - f[-1], 0)])
            sampled[n] = (np.arange(lo, hi + 1), p)
    out = []
    keys = sorted(sampled)
    for x, i in enumerate(keys):
        for j in keys[x + 1:]:
            (fi, pi), (fj, pj) = sampled[i], sampled[j]
            for f in sorted(set(fi.tolist()) & set(fj.tolist())):
                qi, qj = pi[f - fi[0]], pj[f - fj[0]]
                dist = segment_distance(qi[a][:, None], qi[b][:, None], qj[a][None], qj[b][None])
                depth = float((rad[:, None] + rad[None, :] - dist).max())
                if depth > config.penetration_tolerance:
                    out.append(Penetration(float(f / config.fps), i, j, depth))
    return sorted(out)


def crowd(seed: int, n: int = 4, frames: int = 90):
    """``n`` jittered figures crossing a 2 m square, each on its own warped clock."""
    rng = np.random.default_rng(seed)
    positions, times = [], []
    for c in range(n):
        start, end = rng.uniform(-1.0, 1.0, 2), rng.uniform(-1.0, 1.0, 2)
        w = np.linspace(0.0, 1.0, frames)[:, None]
        xz = start * (1 - w) + end * w
        heading = rng.uniform(-np.pi, np.pi) + np.linspace(0.0, rng.uniform(-2, 2), frames)
        local = REST[None] + rng.normal(0.0, 0.08, (frames, len(CANONICAL), 3)).cumsum(0) / np.sqrt(frames)
        rot = np.exp(1j * heading)[:, None] * (local[..., 2] + 1j * local[..., 0])
        pos = local.copy()
        pos[..., 0] = rot.imag + xz[:, 0:1]
        pos[..., 2] = rot.real + xz[:, 1:2]
        steps = rng.uniform(0.5, 2.0, frames - 1) / FPS
        t = rng.uniform(0.0, 0.5) + np.concatenate([[0.0], np.cumsum(steps)])
        positions.append(pos)
        times.append(t)
    return positions, times


@pytest.mark.parametrize("tolerance", [0.0, 0.01, 0.1])  # 0.1: boxes of the 0.03 m toes shrink
@pytest.mark.parametrize("seed", range(4))
def test_pruned_check_finds_what_every_capsule_pair_finds(seed, tolerance):
    positions, times = crowd(seed)
    config = EditConfig(penetration_tolerance=tolerance)
    fast = find_interpenetrations(positions, times, config)
    slow = reference_interpenetrations(positions, times, config)
    assert len(slow) > 20  # the figures do collide
    assert [(p.time, p.i, p.j) for p in fast] == [(p.time, p.i, p.j) for p in slow]
    np.testing.assert_allclose([p.depth for p in fast], [p.depth for p in slow], rtol=0, atol=1e-12)


def test_tracks_without_positions_or_overlap_in_time_are_skipped():
    positions, times = crowd(5, n=3)
    positions[1] = None
    times[2] = times[2] + 100.0  # never on the clock together with the others
    config = EditConfig()
    assert find_interpenetrations(positions, times, config, hold=False) == \
        reference_interpenetrations(positions, times, config, hold=False)
    assert find_interpenetrations([positions[0]], [times[0]], config) == []


@pytest.mark.parametrize("seed", range(3))
def test_held_first_and_last_poses_are_measured(seed):
    # what an exported scene shows: a character that has ended (knocked down, say) holds its
    # last pose, one that has not started its first; a walker through them collides
    positions, times = crowd(seed, n=3)
    times[1] = times[1] - times[1][0] + times[0][-1] + 0.5  # starts after track 0 has ended
    positions[2], times[2] = positions[2][:20], times[2][:20]  # ends early
    config = EditConfig()
    held = find_interpenetrations(positions, times, config)
    assert held == reference_interpenetrations(positions, times, config)
    only_running = find_interpenetrations(positions, times, config, hold=False)
    assert set(only_running) < set(held)
    assert any(p.i == 0 and p.j == 1 for p in held)  # never on the clock together, yet they meet
    assert not any(p.i == 0 and p.j == 1 for p in only_running)


def test_clock_plan_resamples_exactly_like_resample_warped():
    rng = np.random.default_rng(3)
    a_idx, b_idx = np.array([0, 2, 4]), np.array([1, 3, 0])
    A, B, body = np.empty((1, 3, 3)), np.empty((1, 3, 3)), np.empty((1, 6))
    grow = np.array([0.1, 0.2, 0.3])
    for frames in (1, 2, 17, 200):
        t = rng.uniform(0, 1) + np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 3.0, frames - 1) / FPS)])
        v = rng.normal(size=(frames, 5, 3))
        clock, want = resample_warped(v, t, FPS)
        got_frames, idx, w = editing._clock_plan(t, FPS)
        np.testing.assert_array_equal(got_frames, np.rint(clock * FPS).astype(int))
        for m in range(len(clock)):  # the kernel's bodies on the clock frames
            kernels._frame_capsules(v, 0, frames, idx[m], w[m], a_idx, b_idx, grow, A, B, body, 0)
            a, b = want[m, a_idx], want[m, b_idx]
            np.testing.assert_array_equal(A[0], a)  # bit for bit
            np.testing.assert_array_equal(B[0], b)
            np.testing.assert_array_equal(body[0], np.concatenate([(np.minimum(a, b) - grow[:, None]).min(0),
                                                                   (np.maximum(a, b) + grow[:, None]).max(0)]))


def test_capsule_boxes_meet_for_an_overlap_just_beyond_the_tolerance():
    # segments in parallel planes a distance `gap` apart, touching the line across them at their
    # first points: their distance is `gap`, a hair under r_1 + r_2 - tol; the second box grows
    # by 0.02 - 0.025 < 0, and the boxes still meet (along the axes and diagonally).  Two bodies
    # of two capsules each (joints 0-1, radius 0.05; joints 2-3, radius 0.02): body 1's first
    # capsule near body 2's second, the other two far away
    rad, tol = np.array([0.05, 0.02]), 0.05
    gap = rad.sum() - tol - 1e-12
    grow = editing._capsule_growth(rad, tol)
    a_idx, b_idx = np.array([0, 2]), np.array([1, 3])
    far = np.array([[50.0, 0, 0], [50.0, 1, 0]])
    i64 = np.int64
    for axis in ([1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.0, 0.8]):
        u = np.array(axis)
        p, q = np.zeros(3), gap * u
        p2, q2 = p + np.cross(u, [0.3, 0.5, 0.1]), q - np.cross(u, [0.2, -0.4, 0.7])
        assert segment_distance(p, p2, q, q2) == pytest.approx(gap, abs=1e-15)
        P = np.stack([np.concatenate([[p, p2], far]), np.concatenate([-far, [q, q2]])])
        f, i, j, depth = kernels.penetrations(P, np.array([0, 1], i64), np.ones(2, i64), np.zeros((2, 1), i64),
                                              np.zeros((2, 1)), np.zeros((2, 2), i64), np.zeros((2, 2), i64),
                                              a_idx, b_idx, rad, grow, tol)
        assert list(f) == [0] and list(i) == [0] and list(j) == [1]
        assert depth[0] == pytest.approx(tol + 1e-12, abs=1e-14) and depth[0] > tol  # measured, not pruned


def test_segment_distance_of_crossing_parallel_and_degenerate_segments():
    def d(*ends):
        return kernels._segment_distance(*np.concatenate(ends))

    assert d([-1.0, 0, 0], [1.0, 0, 0], [0, -1.0, 2], [0, 1.0, 2]) == 2.0
    assert d([0.0, 0, 0], [1.0, 0, 0], [3.0, 1, 0], [5.0, 1, 0]) == pytest.approx(np.hypot(2, 1))
    assert d(np.zeros(3), np.zeros(3), [1.0, 1, 0], [1.0, -1, 0]) == 1.0  # a point
    rng = np.random.default_rng(0)
    p1, q1, p2, q2 = rng.normal(size=(4, 50, 3))
    s = np.linspace(0, 1, 201)
    dense = np.linalg.norm((p1[:, None, None] + (q1 - p1)[:, None, None] * s[:, None, None])
                           - (p2[:, None, None] + (q2 - p2)[:, None, None] * s[None, :, None]), axis=-1).min(axis=(1, 2))
    got = np.array([d(*ends) for ends in zip(p1, q1, p2, q2)])
    assert np.all(got <= dense + 1e-12) and np.all(dense - got < 2e-2)  # dense: a 1/200 grid on both
    np.testing.assert_array_equal(got, segment_distance(p1, q1, p2, q2))  # the reference's arithmetic, bit for bit
