"""Motion selection per cycle (choreo.synthesis._sample_cycle) against a plain reference.

The reference below is the sampler written straightforwardly: each step's CSR recomputed from
the current masks, every path gathered from the whole transition table's packs, every node
row gathered on its own, the samples' walks composed with numpy (products rounded term by term,
:func:`cmul`), every sample scored in numpy (:func:`sample_scores`), the winner's closure with
numpy scalars.  The fast sampler must consume the same
random numbers and make the same choices, sample for sample: on real scenes, select_motions
gives the same Selection with either.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from collections import defaultdict

import numpy as np
import pytest

from choreo import synthesis as syn
from choreo.synthesis import SynthesisConfig, pruned_cascade, select_motions

from test_synthesis import SCENES, _scene


def cmul(a, b):
    """Complex64 products ``a * b`` from their real and imaginary parts, each product and sum
    rounded on its own (numpy's vectorized complex multiply fuses them on CPUs that can, the
    compiled sampler does not)."""
    a, b = np.broadcast_arrays(np.asarray(a, np.complex64), np.asarray(b, np.complex64))
    out = np.empty(a.shape, np.complex64)
    out.real = a.real * b.real - a.imag * b.imag
    out.imag = a.real * b.imag + a.imag * b.real
    return out


_LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
_LIBM.atan2f.restype, _LIBM.atan2f.argtypes = ctypes.c_float, (ctypes.c_float, ctypes.c_float)
_atan2f = np.vectorize(_LIBM.atan2f, otypes=[np.float32])


def sample_scores(config, r, p, t):
    """Eq. 3 of float32 walks as numpy computes it, with the C library's ``atan2f`` for the angle:
    numpy's float32 ``arctan2`` is ``atan2f`` except on CPUs where it has a vector version of its
    own (AVX-512), whose last bits differ; the sampler calls ``atan2f``."""
    r = np.asarray(r, np.complex64)
    angle = _atan2f(r.imag, r.real).astype(np.float32)
    return np.abs(np.asarray(p, np.complex64)) + config.w_angle * np.abs(angle) + config.w_time * np.abs(t)


def reference_walk_closure(cascade, walk, choice, path, config):
    Rr, Rp, dt = 1.0 + 0j, 0j, 0.0
    for st in walk.steps:
        r, p, d = syn._step_transform(cascade, st.edge, st.forward, int(choice[st.node_from]),
                                      int(choice[st.node_to]), int(path[st.edge]))
        Rp = Rp + Rr * p
        Rr = Rr * r
        dt = dt + d
    return np.array([float(syn._score(config, Rr, Rp, dt)), abs(Rp), abs(np.angle(Rr)), abs(dt)])


def reference_entries(cascade, x, y, e, forward, masks):
    """CSR of constraint(x, y) & masks[y]: row starts, row lengths, columns, and per entry the
    first path and number of paths of edge e between the two candidates' clips."""
    indptr, indices = syn._csr(cascade.constraint(x, y) & masks[y][None, :])
    rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    ka, kb = (rows, indices) if forward else (indices, rows)
    ci = cascade.f_clip[cascade.edge_from_base[e] + ka]
    cj = cascade.f_clip[cascade.edge_to_base[e] + kb]
    lo = cascade.pair_ptr[ci * cascade.n_clips + cj]
    return indptr[:-1], np.diff(indptr), indices, lo, cascade.pair_ptr[ci * cascade.n_clips + cj + 1] - lo


def reference_sample_cycle(cascade, ci, choice, path, masks, rng, N, config, timing):
    cyc = cascade.order.cycles[ci]
    steps = cyc.walk.steps
    free_edges = set(cyc.free_edges)
    first, node_rows = syn._cycle_tables(cascade, ci)
    k, valid, chosen_p = {}, None, {}
    start = cyc.walk.start
    drawn = [y for y in (st.node_to for st in steps) if choice[y] < 0 and y != start]
    u = iter(rng.random((len(drawn) + len(free_edges), N)))
    if choice[start] >= 0:
        k[start] = int(choice[start])
    else:
        alive = np.flatnonzero(masks[start])
        k[start] = alive[rng.integers(0, len(alive), size=N)]
    ks = k[start]
    Rr = np.broadcast_to(first[0][ks], (N,)).astype(np.complex64)
    Rp = np.broadcast_to(first[1][ks], (N,)).astype(np.complex64)
    Rt = np.broadcast_to(first[2][ks], (N,)).astype(np.float32)
    for i, st in enumerate(steps):
        x, y, e = st.node_from, st.node_to, st.edge
        free_e = e in free_edges
        if y not in k and choice[y] < 0:
            row_lo, row_cnt, indices, lo_e, cnt_e = reference_entries(cascade, x, y, e, st.forward, masks)
            if len(indices) == 0:
                raise syn._Failed(ci)
            entry = np.take(row_lo, k[x]) + (next(u) * np.take(row_cnt, k[x])).astype(np.int64)
            k[y] = indices[entry]
            if free_e:
                chosen_p[e] = lo_e[entry] + (next(u) * cnt_e[entry]).astype(np.int64)
        else:
            k.setdefault(y, int(choice[y]))
            if free_e:
                ka, kb = (k[x], k[y]) if st.forward else (k[y], k[x])
                p, ok = syn._path_of(cascade, e, ka, kb, next(u))
                valid = ok if valid is None else valid & ok
                chosen_p[e] = p
        if not free_e:
            chosen_p[e] = int(path[e])
        pe = np.clip(np.asarray(chosen_p[e]), 0, len(cascade.path_steps) - 1)  # like np.take(..., mode="clip")
        P = cascade.path_rows(pe.reshape(-1), st.forward).reshape(pe.shape + (3,))
        Rp = Rp + cmul(Rr, P[..., 1])
        Rr = cmul(Rr, P[..., 0])
        Rt = Rt + P[..., 2].real
        nr, npp, nt = node_rows[i]
        Rp = Rp + cmul(Rr, np.take(npp, k[y]))
        Rr = cmul(Rr, np.take(nr, k[y]))
        Rt = Rt + np.take(nt, k[y])
    xi = sample_scores(config, Rr, Rp, Rt)
    n_valid = N
    if valid is not None:
        xi = np.where(valid, xi, np.inf)
        n_valid = int(np.sum(np.broadcast_to(valid, xi.shape)))  # a scalar check (a decided pair) holds for all N
    if n_valid == 0:
        raise syn._Failed(ci)
    best = int(np.argmin(xi))
    for n, v in k.items():
        choice[n] = int(v if np.ndim(v) == 0 else v[best])
    for e in cyc.free_edges:
        v = chosen_p[e]
        path[e] = int(v if np.ndim(v) == 0 else v[best])
    return reference_walk_closure(cascade, cyc.walk, choice, path, config), n_valid


@pytest.mark.parametrize("name", ["three_people", "three_playable", "tournament"])
def test_sampler_makes_the_reference_choices(real_database, monkeypatch, name):
    db, _, paths = real_database
    config = SynthesisConfig()
    _, cas = pruned_cascade(_scene(real_database, SCENES[name]), db, paths, config)
    runs = defaultdict(list)
    for label, sampler in (("fast", syn._sample_cycle), ("reference", reference_sample_cycle)):
        monkeypatch.setattr(syn, "_sample_cycle", sampler)
        for seed in range(6):
            rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
            runs[label].append((select_motions(cas, rng, config), rng.random()))
    for (a, ra), (b, rb) in zip(runs["fast"], runs["reference"]):
        np.testing.assert_array_equal(a.node_choice, b.node_choice)
        np.testing.assert_array_equal(a.path, b.path)
        np.testing.assert_array_equal(a.closure, b.closure)  # bit for bit, also the double-precision closure
        np.testing.assert_array_equal(a.valid, b.valid)
        assert a.attempts == b.attempts and ra == rb  # and the same random numbers consumed


def test_step_entries_are_the_csr_of_the_current_masks(real_database):
    db, _, paths = real_database
    _, cas = pruned_cascade(_scene(real_database, SCENES["three_people"]), db, paths, SynthesisConfig())
    rng = np.random.default_rng(0)
    for ci, cyc in enumerate(cas.order.cycles):
        for i, st in enumerate(cyc.walk.steps):
            x, y = st.node_from, st.node_to
            narrowed = list(cas.masks)
            narrowed[y] = cas.masks[y] & (rng.random(len(cas.masks[y])) < 0.6)
            for masks in (list(cas.masks), narrowed):
                row_lo, row_cnt, indices, lo, cnt = reference_entries(cas, x, y, st.edge, st.forward, masks)
                rows, entries, elo = syn._step_within(cas, ci, i, masks, np.flatnonzero(cas.masks[x]))
                for kx in np.flatnonzero(cas.masks[x]):
                    want = slice(row_lo[kx], row_lo[kx] + row_cnt[kx])
                    got = slice(int(rows["lo"][kx]), int(rows["lo"][kx] + rows["cnt"][kx]))
                    np.testing.assert_array_equal(entries["k"][got], indices[want])
                    np.testing.assert_array_equal(entries["cnt"][got], cnt[want])
                    np.testing.assert_array_equal(elo[got], lo[want])
                    _, one, one_lo = syn._step_within(cas, ci, i, masks, int(kx))  # a decided x: its row
                    np.testing.assert_array_equal(one, entries[got])
                    np.testing.assert_array_equal(one_lo, lo[want])
                # each entry's paths in the edge's compact rows are the table's
                er = syn._edge_rows(cas, st.edge, st.forward)
                pick = rng.integers(0, len(entries), 50)
                off = (rng.random(50) * entries["cnt"][pick]).astype(np.int64)
                g = elo[pick] + off  # global path indices
                dx, dz, dth = cas.path_transform[g].astype(float).T
                r, q, t = np.exp(1j * dth), dz + 1j * dx, cas.path_steps[g] / cas.fps  # T = (r, q), duration t
                if not st.forward:
                    r, q, t = np.conj(r), -np.conj(r) * q, -t
                np.testing.assert_allclose(er.rows["r"][entries["clo"][pick] + off], r, atol=1e-6)
                np.testing.assert_allclose(er.rows["p"][entries["clo"][pick] + off], q, atol=1e-5)
                np.testing.assert_allclose(er.rows["t"][entries["clo"][pick] + off], t, atol=1e-6)


def test_path_rows_are_the_paths_transforms_in_single_precision(real_database):
    # numpy in float32, each product and sum rounded on its own: the compiled rows bit for bit
    db, _, paths = real_database
    _, cas = pruned_cascade(_scene(real_database, SCENES["three_people"]), db, paths, SynthesisConfig())
    idx = np.random.default_rng(5).integers(0, len(cas.path_steps), 20000)
    dx, dz, th = (np.asarray(cas.path_transform[idx, k], np.float32) for k in range(3))
    c, s = np.exp(1j * th).real, np.exp(1j * th).imag  # complex64 exp: float32 cos and sin
    d = cas.path_steps[idx].astype(np.float32) / np.float32(cas.fps)
    back_re, back_im = dz * -c - dx * s, dz * s + dx * -c  # (dz + i dx) * -conj(r)
    for forward, want in ((True, (c, s, dz, dx, d)), (False, (c, -s, back_re, back_im, -d))):
        got = cas.path_rows(idx, forward)
        assert got.dtype == np.complex64 and got.shape == (len(idx), 3)
        for col, w in zip((got[:, 0].real, got[:, 0].imag, got[:, 1].real, got[:, 1].imag, got[:, 2].real), want):
            np.testing.assert_array_equal(col, w)
        assert not got[:, 2].imag.any()
        rec = cas.path_rows(idx, forward, out=np.zeros(len(idx), syn._XFORM))
        np.testing.assert_array_equal(rec["r"], got[:, 0])
        np.testing.assert_array_equal(rec["p"], got[:, 1])
        np.testing.assert_array_equal(rec["t"], got[:, 2].real)
    with pytest.raises(ValueError, match="transform records"):
        cas.path_rows(idx, True, out=np.zeros(len(idx) - 1, syn._XFORM))


@pytest.mark.parametrize("name", ["three_people", "tournament"])
def test_prepare_selection_builds_every_table_selection_reads(real_database, name):
    # generate builds them before forking, so that workers share them: selection must then build none
    db, _, paths = real_database
    _, cas = pruned_cascade(_scene(real_database, SCENES[name]), db, paths, SynthesisConfig())
    syn.prepare_selection(cas)
    caches = ("_sampler_cache", "_cycle_cache", "_csr_cache")
    before = {c: set(getattr(cas, c)) for c in caches}
    assert before["_sampler_cache"]
    for seed in range(4):
        select_motions(cas, np.random.default_rng(seed), SynthesisConfig(samples_per_cycle=500))
    assert {c: set(getattr(cas, c)) - before[c] for c in caches} == {c: set() for c in caches}


def test_best_sample_is_numpys_argmin_of_the_score():
    """kernels.best_sample skips the arctangent of samples whose lower bound rules them out; it
    must still return numpy's argmin of the float32 score, ties to the first, on walks of every
    kind: near ties, exact ties, rotations past +-pi/2, zero and tiny rotations, invalid samples,
    all invalid, non-finite values."""
    from choreo import kernels

    config = SynthesisConfig()
    wa, wt = np.float32(config.w_angle), np.float32(config.w_time)
    rng = np.random.default_rng(7)

    def check(r, p, t, valid):
        r, p, t = r.astype(np.complex64), p.astype(np.complex64), t.astype(np.float32)
        xi = sample_scores(config, r, p, t)
        assert xi.dtype == np.float32
        if valid is not None:
            xi = np.where(valid, xi, np.inf)
        flags = np.ones(1, bool) if valid is None else np.reshape(valid, -1)
        assert kernels.best_sample(r, np.abs(p), t, flags, wa, wt) == int(np.argmin(xi))

    N = 5000
    for trial in range(200):
        spread = 10.0 ** rng.uniform(-7, 0.5)
        theta = rng.normal(0, spread, N) + (np.pi if trial % 5 == 0 else 0)  # some walks turned around
        r = np.exp(1j * theta) * (1 + rng.normal(0, 1e-6, N))
        p = (rng.normal(0, spread, N) + 1j * rng.normal(0, spread, N)) * (trial % 3 > 0)
        t = rng.normal(0, spread, N) * (trial % 4 > 0)
        if trial % 7 == 0:  # exact ties: repeated samples
            pick = rng.integers(0, 50, N)
            r, p, t = r[pick], p[pick], t[pick]
        valid = None if trial % 2 else rng.random(N) < 0.3
        check(r, p, t, valid)
    z = np.zeros(N)
    for trial in range(50):  # near ties between turned walks (where the bound is loose) and straight ones
        theta = np.where(np.arange(N) % 2, rng.uniform(0.2, 2.5), 0.0) + rng.normal(0, 1e-7, N)
        target = 3.0 + rng.normal(0, 1e-6, N)  # every score within a few float32 steps of 3
        p = target - config.w_angle * np.abs(theta)
        check(np.exp(1j * theta), p + 0j, z, None if trial % 2 else rng.random(N) < 0.5)
    check(np.ones(N), z, z, None)  # all equal: the first
    check(np.ones(N), z, z, np.zeros(N, bool))  # all invalid: the first
    check(np.ones(N), z, z, np.array(True))  # one check for all samples
    tiny = np.full(N, 1e-42)
    check(np.exp(1j * np.float32(1e-40) * np.arange(N)), tiny * np.arange(N)[::-1], z, None)
    for bad in (np.nan, np.inf):
        r = np.exp(1j * rng.normal(0, 0.1, N))
        p = rng.normal(0, 0.1, N) + 0j
        p[N // 2] = bad
        check(r, p, z, None)
        r[N // 3] = bad
        check(r, p, z, None)


def test_uniform_is_the_generators_own_stream():
    """kernels.uniform draws the sampler's random numbers four PCG64 states at a time: the same
    doubles as Generator.random, bit for bit, and the generator left in the same state, so that
    every later draw (integers, the next cycle's numbers) is the same too; other bit generators
    go through Generator.random."""
    from choreo import kernels

    for seed in range(12):
        for shape in [(3, 10000), (1,), (2,), (3,), (5, 3), (0,), (2, 9999), 7]:
            a = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(seed,)))
            b = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(seed,)))
            a.random(seed)  # mid-stream, and (odd seeds) half of a 64-bit draw buffered for 32-bit integers
            b.random(seed)
            a.integers(0, 10, seed % 2)
            b.integers(0, 10, seed % 2)
            x, y = a.random(shape), kernels.uniform(b, shape)
            assert x.shape == y.shape and x.dtype == y.dtype
            assert (x.view(np.uint64) == y.view(np.uint64)).all()
            assert a.bit_generator.state == b.bit_generator.state
            assert (a.integers(0, 10, 5) == b.integers(0, 10, 5)).all()
    a, b = np.random.Generator(np.random.SFC64(3)), np.random.Generator(np.random.SFC64(3))
    assert (a.random(100) == kernels.uniform(b, 100)).all()
