"""Compiled loops (numba) for the per-candidate hot spots of scene synthesis.

A candidate of the three-person example is sampled, assembled and edited in 12-18 ms here; at
that size most of numpy's time goes to the calls themselves (a gather, a multiply, a comparison,
each its own pass over arrays of a few thousand entries, with temporaries).  The loops here fuse
such chains.  numba compiles them without fast-math (no reassociation, no fused multiply-adds),
so where a loop keeps the order of its numpy original it gives the same bits: forward
kinematics, quaternion products, band Gram matrices, the time warp's reduced bands, activity,
the selection draws and the interpenetration depths (tests compare them with plain numpy
references).  Others differ in rounding only: complex products (numpy's vectorized complex
multiply uses fused multiply-adds on CPUs that have them; edited and world positions move by
<= 1e-15 m), foot slide's floor speeds (``sqrt`` for ``hypot``: 6e-17 m/s) and loops that sum in
another order (the editor's single-track rows, band factorizations and solves; with the same
Gauss-Newton stopping rule, edits agree with the all-numpy editor to 1.1e-10 m).

* :func:`draw_entries`, :func:`draw_paths`, :func:`compose_step`: motion selection's draws,
  gathers and compositions, one walk step for all samples (:func:`choreo.synthesis._sample_cycle`);
  :func:`uniform` (:func:`pcg64_doubles`), its random numbers; :func:`best_sample`, the sample
  of least closure error (numpy's score and argmin, few arctangents);
  :func:`path_rows`, the rows of connecting paths they gather from; :func:`walk_transform`, the
  winner's walk in double precision; :func:`arc_consistency`, the re-pruning after each cycle
  (:func:`choreo.synthesis._fix`).
* :func:`band_gram`, :func:`group_band`, :func:`band_factor`, :func:`interface_solve`,
  :func:`band_solve`: band Gram matrices, and the block Cholesky factorization of the editor's
  banded systems with its solves (:class:`choreo.editing._BandGram`,
  :class:`choreo.editing._BandFactor`, :class:`choreo.editing._Banded`): band Cholesky and
  triangular solves with the pivots' reciprocals (faster here than LAPACK's ``pbtrf`` and
  ``tbtrs``, whose per-column calls dominate at a band of 2-6).
* :func:`spatial_within`, :func:`rotations`: the editor's spatial energy over the rows of single
  tracks, with its gradient and Gauss-Newton band (:meth:`choreo.editing._Spatial.residual`).
* :func:`forward_positions`, :func:`qmul`, :func:`fade`, :func:`place_poses`: forward kinematics,
  the offset blending and the world positions of assembly (:mod:`choreo.skeleton`,
  :mod:`choreo.graph`).
* :func:`ground_edit`, :func:`part_speeds`, :func:`planted_slides`: per-frame passes over joint
  positions (edited positions, the time warp's activity, foot slide); :func:`ground_transforms`,
  ground frames as floor transforms (:func:`choreo.ground.from_ground`); :func:`assembled_ground`,
  the ground frames of assembled motion (:func:`choreo.graph.assemble`); :func:`path_frames`, the
  frames of a connecting path (:meth:`choreo.paths.PathTable.expand`); :func:`unwrap_segments`,
  numpy's ``unwrap`` of every track's headings (:class:`choreo.editing._Spatial`).
* :func:`penetrations`: the interpenetration test, every pair of bodies frame by frame on the
  scene clock (:func:`choreo.editing.find_interpenetrations`).

Compiled code is cached on disk next to this file (``cache=True``; numba falls back to a user
cache folder where that is not writable), so only the first run after an install compiles
(about 20 s here); :func:`warm_up` compiles or loads everything up front, as
:func:`choreo.synthesis.generate` does before it forks workers.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# --------------------------------------------------------------------------- motion selection

#: Record layouts of the sampler's gather tables, 16 or 32 bytes each: numpy's ``take`` has tight
#: copy loops for those item sizes (a 24-byte row goes through a generic copy per item and, on
#: tables larger than the caches, overlaps several times fewer memory reads).
XFORM = np.dtype({"names": ["r", "p", "t"], "formats": [np.complex64, np.complex64, np.float32],
                  "offsets": [0, 8, 16], "itemsize": 32})  # a transform and a time (complex64, float32)
ROW = np.dtype([("lo", np.int64), ("cnt", np.float64)])  # a CSR row: first entry, number of entries
#: A CSR entry ``(k_x, k_y)`` of one walk step: the candidate ``k`` (= ``k_y``), the number ``cnt``
#: of the step's edge's paths between the two candidates' clips and the first of them, ``clo``, in
#: the edge's :class:`choreo.synthesis._EdgeRows`; 16 bytes (the node row of ``k`` is gathered from
#: :func:`choreo.synthesis._node_rows`, a table small enough for the caches).  Counts are floats:
#: ``u * cnt`` is then one multiply, as exact as by the integer (which numpy converts to float64
#: first).
ENTRY = np.dtype([("k", np.int32), ("cnt", np.float32), ("clo", np.int32), ("_", np.int32)])
#: A clip pair of an edge: first path in the transition table, number of paths, first row in the
#: edge's :class:`choreo.synthesis._EdgeRows`.
PAIR = np.dtype([("lo", np.int64), ("cnt", np.float64), ("clo", np.int64), ("_", np.int64)])


@intrinsic
def _muladd128(typingctx, ahi, alo, bhi, blo, chi, clo):
    """``a * b + c`` mod 2**128 of unsigned 128-bit integers given as (high, low) 64-bit halves;
    LLVM's own 128-bit arithmetic (numba has no 128-bit integer type)."""
    u64 = types.uint64
    sig = types.UniTuple(u64, 2)(u64, u64, u64, u64, u64, u64)

    def codegen(context, builder, signature, args):
        i128, i64 = ir.IntType(128), ir.IntType(64)
        shift = ir.Constant(i128, 64)

        def join(hi, lo):
            return builder.or_(builder.shl(builder.zext(hi, i128), shift), builder.zext(lo, i128))

        r = builder.add(builder.mul(join(args[0], args[1]), join(args[2], args[3])), join(args[4], args[5]))
        hi, lo = builder.trunc(builder.lshr(r, shift), i64), builder.trunc(r, i64)
        return context.make_tuple(builder, signature.return_type, (hi, lo))

    return sig, codegen


@intrinsic
def _prefetch(typingctx, arr, i):
    """Ask for the cache line of ``arr[i]`` (1-D) to be loaded (LLVM's ``prefetch``: a read, kept
    in all cache levels); no effect on results."""
    sig = types.void(arr, i)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            "llvm.prefetch.p0i8")
        ptr = builder.bitcast(builder.gep(ary.data, [args[1]]), i8p)
        builder.call(fn, [ptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


#: How many samples ahead the draws ask for the table rows they will gather: the tables of all
#: edges (~40 MB for three_people) do not fit the caches together, so most gathers go to memory,
#: and the out-of-order window alone keeps too few of them in flight (16-32 measured best here).
_AHEAD = 24


#: Lanes of :func:`pcg64_doubles` (written out for four): consecutive states of one stream, each
#: lane stepping four states at a time (the steps of one lane are a chain of 128-bit multiplies;
#: interleaved lanes overlap them).  Not a tuning knob: :func:`uniform` and the kernel agree on it.
LANES = 4


@njit(cache=True, nogil=True, inline="always")
def _pcg64_double(hi, lo):
    """The double of a PCG64 state: XSL-RR output ``>> 11`` times ``2**-53``, as numpy's."""
    x = hi ^ lo
    rot = hi >> np.uint64(58)
    x = (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))
    return np.float64(x >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, nogil=True)
def pcg64_doubles(lanes, jump, out):
    """numpy's ``PCG64`` doubles, the same stream as ``Generator.random`` gives: ``out[n]`` from
    the stream's state after ``n + 1`` steps.  ``lanes`` ``(LANES, 2)`` uint64: the (high, low)
    halves of the states after 1 .. LANES steps; ``jump`` ``(4,)`` uint64: the multiplier and
    increment (high, low) of LANES steps at once.  numpy draws one double after the other
    through a function pointer, every step waiting for the last one's 128-bit multiply; here four
    lanes at a time, in registers."""
    ahi, alo, chi, clo = jump[0], jump[1], jump[2], jump[3]
    h0, l0, h1, l1 = lanes[0, 0], lanes[0, 1], lanes[1, 0], lanes[1, 1]
    h2, l2, h3, l3 = lanes[2, 0], lanes[2, 1], lanes[3, 0], lanes[3, 1]
    N = len(out)
    n = 0
    while n + 4 <= N:
        out[n] = _pcg64_double(h0, l0)
        out[n + 1] = _pcg64_double(h1, l1)
        out[n + 2] = _pcg64_double(h2, l2)
        out[n + 3] = _pcg64_double(h3, l3)
        h0, l0 = _muladd128(h0, l0, ahi, alo, chi, clo)
        h1, l1 = _muladd128(h1, l1, ahi, alo, chi, clo)
        h2, l2 = _muladd128(h2, l2, ahi, alo, chi, clo)
        h3, l3 = _muladd128(h3, l3, ahi, alo, chi, clo)
        n += 4
    if n < N:
        out[n] = _pcg64_double(h0, l0)
    if n + 1 < N:
        out[n + 1] = _pcg64_double(h1, l1)
    if n + 2 < N:
        out[n + 2] = _pcg64_double(h2, l2)


_PCG64_MULTIPLIER = (0x2360ED051FC65DA4 << 64) | 0x4385DF649FCCF645  # numpy's (PCG's default)
_U128, _U64 = (1 << 128) - 1, (1 << 64) - 1


def uniform(rng: np.random.Generator, shape) -> np.ndarray:
    """``rng.random(shape)``, the same numbers and the same state after, by :func:`pcg64_doubles`
    where ``rng`` runs on numpy's ``PCG64`` (``default_rng``'s; others: ``rng.random``)."""
    bg = rng.bit_generator
    if type(bg) is not np.random.PCG64:
        return rng.random(shape)
    state = bg.state
    s, inc = int(state["state"]["state"]), int(state["state"]["inc"])
    lanes = np.empty((LANES, 2), np.uint64)
    a, c = 1, 0
    for q in range(LANES):
        s = (s * _PCG64_MULTIPLIER + inc) & _U128
        lanes[q] = s >> 64, s & _U64
        a, c = (a * _PCG64_MULTIPLIER) & _U128, (c * _PCG64_MULTIPLIER + inc) & _U128
    out = np.empty(shape)
    pcg64_doubles(lanes, np.array([a >> 64, a & _U64, c >> 64, c & _U64], np.uint64), out.reshape(-1))
    bg.advance(out.size)
    if state["has_uint32"]:  # advance dropped the half draw buffered for 32-bit integers: put it back
        after = bg.state
        after["has_uint32"], after["uinteger"] = state["has_uint32"], state["uinteger"]
        bg.state = after
    return out


@njit(cache=True, nogil=True)
def draw_entries(kx, rows, entries, nodes, u_node, u_edge, edge_rows, k, nd_r, nd_p, nd_t, g_r, g_p, g_t, idx, j):
    """The draws of one walk step of motion selection (:func:`choreo.synthesis._sample_cycle`)
    onto a node still to choose, for every sample ``n``: the entry ``idx[n] = lo + trunc(u_node[n]
    * cnt)`` of the sample's row ``rows[kx[n]]`` (a CSR row of the step's constraint), its
    candidate ``k[n]`` and node transform ``nd_*[n] = nodes[k[n]]``; with ``edge_rows``
    (non-empty: the edge's path is free too) the path offset ``j[n] = trunc(u_edge[n] * cnt)``
    and the path's transform ``g_*[n]`` from row ``clo + j[n]``.  Indices are clipped as numpy's
    ``take(..., mode="clip")`` clips them; the outputs are plain arrays, so that numpy composes
    them at full speed.  Gathers in separate passes (a pass issues many independent reads: the
    tables are larger than the caches), each asking for its rows :data:`_AHEAD` samples ahead.
    No arithmetic but the products ``u * cnt``, so the same numbers as numpy's."""
    nr, ne, ng, N = len(rows), len(entries), len(edge_rows), len(kx)
    for n in range(N):
        row = rows[min(max(kx[n], 0), nr - 1)]
        idx[n] = min(max(np.int64(u_node[n] * row.cnt) + row.lo, 0), ne - 1)
    at = np.empty(N if ng else 0, np.int64)  # the edge row of each sample
    for n in range(N):  # (the node table is small: its gather rides along)
        if n + _AHEAD < N:
            _prefetch(entries, idx[n + _AHEAD])
        e = entries[idx[n]]
        k[n] = e.k
        nd = nodes[e.k]
        nd_r[n], nd_p[n], nd_t[n] = nd.r, nd.p, nd.t
        if ng:
            j[n] = np.int64(u_edge[n] * np.float64(e.cnt))
            at[n] = min(max(np.int64(e.clo) + j[n], 0), ng - 1)
    for n in range(len(at)):
        if n + _AHEAD < len(at):
            _prefetch(edge_rows, at[n + _AHEAD])
        g = edge_rows[at[n]]
        g_r[n], g_p[n], g_t[n] = g.r, g.p, g.t


@njit(cache=True, nogil=True)
def draw_paths(pairs, u, edge_rows, g_r, g_p, g_t, j):
    """A free edge's path between known candidates, for every sample ``n``: ``j[n] = trunc(u[n] *
    pairs[n].cnt)`` past the clip pair's first, the transform ``g_*[n]`` of row ``clo + j[n]``
    of ``edge_rows`` (clipped, as numpy's ``take`` clips); one pair for all samples where
    ``pairs`` has length 1."""
    ng, N, one = len(edge_rows), len(u), len(pairs) == 1
    at = np.empty(N, np.int64)
    for n in range(N):
        pr = pairs[0] if one else pairs[n]
        j[n] = np.int64(u[n] * pr.cnt)
        at[n] = min(max(pr.clo + j[n], 0), ng - 1)
    for n in range(N):
        if n + _AHEAD < N:
            _prefetch(edge_rows, at[n + _AHEAD])
        g = edge_rows[at[n]]
        g_r[n], g_p[n], g_t[n] = g.r, g.p, g.t


@njit(cache=True, nogil=True)
def path_rows(transform, steps, idx, fps, forward, out):
    """The sampler's rows of connecting paths ``idx`` (:meth:`choreo.synthesis.Cascade.path_rows`)
    into ``out``, float32 ``(len(idx), >= 5)``: rotation ``exp(i dtheta)`` (re, im), offset
    ``dz + i dx`` (re, im) and duration ``steps / fps`` of each path's transform ``(dx, dz,
    dtheta)``; walked backwards (not ``forward``) the inverse: ``conj(r)``, ``-conj(r) p`` and
    ``-d``.  Other columns are not written.  Real arithmetic in float32, a product and a sum
    each rounded (numpy's complex multiply fuses them on some CPUs, so its inverse offsets
    differed in the last bit from machine to machine)."""
    f = np.float32(fps)
    for n in range(len(idx)):
        i = idx[n]
        th = transform[i, 2]
        c, s = np.cos(th), np.sin(th)
        x, z = transform[i, 0], transform[i, 1]
        d = np.float32(steps[i]) / f
        if forward:
            out[n, 0], out[n, 1], out[n, 2], out[n, 3], out[n, 4] = c, s, z, x, d
        else:  # (z + i x)(-c + i s)
            out[n, 0], out[n, 1] = c, -s
            out[n, 2] = z * -c - x * s
            out[n, 3] = z * s + x * -c
            out[n, 4] = -d


@njit(cache=True, nogil=True)
def walk_transform(edge, forward, node_from, node_to, choice, path, from_base, to_base, E_r, E_p, Sinv_r, Sinv_p,
                   S_r, S_p, Einv_r, Einv_p, e, s, transform, steps, fps):
    """One closed walk's transform in double precision (:func:`choreo.synthesis._walk_closure`):
    per step ``k`` (edge ``edge[k]`` walked ``forward[k]`` from ``node_from[k]`` to ``node_to[k]``,
    their candidates ``choice[...]``, the edge's path ``path[edge[k]]``) forwards ``E o P o S^-1``
    and ``e + d - s``, backwards ``S o P^-1 o E^-1`` and ``-(e + d - s)``, composed in walk order.
    Returns ``(rotation, offset, time)``.  The operations of the Python original, in its order."""
    Rr, Rp, dt = 1.0 + 0j, 0j, 0.0
    for k in range(len(edge)):
        q = path[edge[k]]
        th = np.float64(transform[q, 2])
        tr = complex(math.cos(th), math.sin(th))
        tp = complex(np.float64(transform[q, 1]), np.float64(transform[q, 0]))
        d = np.float64(steps[q]) / fps
        fb, tb = from_base[edge[k]], to_base[edge[k]]
        kx, ky = choice[node_from[k]], choice[node_to[k]]
        if forward[k]:
            a, b = fb + kx, tb + ky
            A0, A1, B0, B1 = E_r[a], E_p[a], tr, tp
            C0, C1 = Sinv_r[b], Sinv_p[b]
            sd = e[a] + d - s[b]
        else:
            a, b = tb + kx, fb + ky
            rc = tr.conjugate()
            A0, A1, B0, B1 = S_r[a], S_p[a], rc, -rc * tp
            C0, C1 = Einv_r[b], Einv_p[b]
            sd = -(e[b] + d - s[a])
        r = A0 * B0
        pp = A1 + A0 * (B1 + B0 * C1)
        Rp = Rp + Rr * pp
        Rr = Rr * (r * C0)
        dt = dt + sd
    return Rr, Rp, dt


@njit(cache=True, nogil=True, inline="always")
def _compose(r, p, t, gr, gp, gt, nr, np_, nt):
    """``(r, p, t) o (gr, gp, gt) o (nr, np_, nt)`` (a value in, a value out: loops over it vectorize)."""
    p = p + r * gp
    r = r * gr
    return r * nr, p + r * np_, (t + gt) + nt


@njit(cache=True, nogil=True)
def compose_step(Rr, Rp, Rt, gr, gp, gt, nr, np_, nt):
    """One walk step of motion selection for every sample ``n``, in place: the walk so far
    ``(Rr, Rp, Rt)[n]`` (rotation, offset complex64, time float32), then the step's path
    ``(gr, gp, gt)``, then the node it arrives at ``(nr, np_, nt)`` -- each per sample or one
    for all (length 1).  ``R o (r, p, t) = (R.r r, R.p + R.r p, R.t + t)``; complex products as
    numba computes them (no fused multiply-adds, unlike numpy's vectorized ones, so the same on
    every CPU).  A loop for each case of per-sample and shared transforms (a loop that picks its
    index by case, or writes through a helper, does not vectorize)."""
    N = len(Rr)
    if len(gr) > 1 and len(nr) > 1:
        for n in range(N):
            Rr[n], Rp[n], Rt[n] = _compose(Rr[n], Rp[n], Rt[n], gr[n], gp[n], gt[n], nr[n], np_[n], nt[n])
    elif len(gr) > 1:
        r1, p1, t1 = nr[0], np_[0], nt[0]
        for n in range(N):
            Rr[n], Rp[n], Rt[n] = _compose(Rr[n], Rp[n], Rt[n], gr[n], gp[n], gt[n], r1, p1, t1)
    elif len(nr) > 1:
        r0, p0, t0 = gr[0], gp[0], gt[0]
        for n in range(N):
            Rr[n], Rp[n], Rt[n] = _compose(Rr[n], Rp[n], Rt[n], r0, p0, t0, nr[n], np_[n], nt[n])
    else:
        r0, p0, t0, r1, p1, t1 = gr[0], gp[0], gt[0], nr[0], np_[0], nt[0]
        for n in range(N):
            Rr[n], Rp[n], Rt[n] = _compose(Rr[n], Rp[n], Rt[n], r0, p0, t0, r1, p1, t1)


@njit(cache=True, nogil=True, inline="always")
def _xi(r, ap, t, ok, wa, wt):
    """Eq. 3 of one sample in float32, as numpy computes ``|p| + w_a |angle(r)| + w_t |dt|`` from
    float32 arrays (``atan2f``: numpy's float32 ``arctan2`` where it has no vector version of it);
    ``inf`` where not ``ok``."""
    if not ok:
        return np.float32(np.inf)
    return (ap + wa * abs(math.atan2(r.imag, r.real))) + wt * abs(t)


@njit(cache=True, nogil=True)
def best_sample(Rr, ap, Rt, valid, wa, wt):
    """``argmin`` of Eq. 3's closure error over the samples of a cycle (:func:`_xi` of ``(Rr[n],
    ap[n] = |Rp[n]|, Rt[n])``, ``inf`` where ``valid`` is false; ``valid`` per sample or one for
    all), the first of equal minima as numpy's ``argmin``.  The same index as numpy's score
    would give, with few arctangents: a lower bound of every sample's score, ``|angle r| >=
    |sin angle r| = |Im r| / |r|`` (``>= pi/2`` where ``Re r < 0``) shrunk by 1e-6 to stay under
    ``atan2f``'s rounding, put through the same float32 sum (rounding is monotone, the weights are
    >= 0), rules out every sample whose bound exceeds the best exact score found so far.  Any
    non-finite input: every sample scored exactly."""
    N = len(Rr)
    nv = len(valid)
    lb = np.empty(N, np.float32)
    lo, arg, exact = np.float32(np.inf), 0, False
    for n in range(N):
        r = Rr[n]
        c, s = np.float64(r.real), np.float64(r.imag)
        if not (math.isfinite(c) and math.isfinite(s) and math.isfinite(ap[n]) and math.isfinite(Rt[n])):
            exact = True
            break
        rho = math.sqrt(c * c + s * s)
        low = abs(s) / rho if rho > 0.0 else 0.0
        if c < 0.0:
            low = max(low, 0.5 * math.pi)
        low = max(low * (1.0 - 1e-6) - 1e-30, 0.0)  # (1e-30: where atan2f's result is subnormal)
        b = (ap[n] + wa * np.float32(low)) + wt * abs(Rt[n])
        if not valid[n if nv > 1 else 0]:
            b = np.float32(np.inf)
        lb[n] = b
        if b < lo:
            lo, arg = b, n
    if exact:  # numpy's argmin: the first NaN, else the first minimum
        best, arg = np.float32(np.inf), 0
        for n in range(N):
            x = _xi(Rr[n], ap[n], Rt[n], valid[n if nv > 1 else 0], wa, wt)
            if math.isnan(x):
                return n
            if x < best:
                best, arg = x, n
        return arg
    best = _xi(Rr[arg], ap[arg], Rt[arg], valid[arg if nv > 1 else 0], wa, wt)
    for n in range(N):
        if lb[n] <= best:
            x = _xi(Rr[n], ap[n], Rt[n], valid[n if nv > 1 else 0], wa, wt)
            if x < best or (x == best and n < arg):
                best, arg = x, n
    return arg


@njit(cache=True, nogil=True)
def _revise(mask, side_ptr, side_idx, ptr0, o_from, n_from, o_to):
    """Drop the alive candidates of one side of a constraint that no alive candidate of the other
    side supports (CSR rows from ``side_ptr[ptr0:]``, columns local to the other node).
    Returns how many were dropped."""
    dropped = 0
    for a in range(n_from):
        if mask[o_from + a]:
            supported = False
            for t in range(side_ptr[ptr0 + a], side_ptr[ptr0 + a + 1]):
                if mask[o_to + side_idx[t]]:
                    supported = True
                    break
            if not supported:
                mask[o_from + a] = False
                dropped += 1
    return dropped


@njit(cache=True, nogil=True)
def arc_consistency(mask, changed, start, key_x, key_y, node_off, fwd_start, fwd_ptr, fwd_idx, bwd_start, bwd_ptr,
                    bwd_idx, nb_ptr, nb_key):
    """AC-3 over the cascade's binary constraints, in place (:func:`choreo.synthesis._fix`).

    ``mask (T,) bool``: every node's candidates end to end (node ``n`` at ``node_off[n]:node_off[n
    + 1]``); ``changed (V,) bool`` is set for each node that loses candidates; the constraints of
    the nodes ``start`` are revised first (constraint ids index ``key_x``/``key_y``).  Constraint
    ``c`` allows candidate ``a`` of ``key_x[c]`` with the candidates ``fwd_idx[fwd_ptr[fwd_start[c]
    + a]:...]`` of ``key_y[c]``, and ``b`` of ``key_y[c]`` with ``bwd_idx[...]`` of ``key_x[c]``
    likewise; ``nb_key[nb_ptr[n]:nb_ptr[n + 1]]`` lists the constraints node ``n`` takes part in.  A revision drops ``x``'s
    unsupported candidates, then ``y``'s against what is left of ``x``, and queues the other
    constraints of a node that lost candidates.  Returns the first node left without candidates,
    or -1.  The masks it ends with are the largest arc-consistent ones (whatever the order), as
    the numpy version's (:func:`choreo.synthesis._arc_consistency`)."""
    C, V = key_x.shape[0], node_off.shape[0] - 1
    count = np.zeros(V, np.int64)
    for n in range(V):
        for i in range(node_off[n], node_off[n + 1]):
            count[n] += mask[i]
    queued = np.zeros(C, np.bool_)
    ring = np.empty(C, np.int64)  # each constraint is queued at most once at a time
    head, size = 0, 0
    for n in start:
        for t in range(nb_ptr[n], nb_ptr[n + 1]):
            c = nb_key[t]
            if not queued[c]:
                ring[size] = c
                queued[c] = True
                size += 1
    while size:
        c = ring[head]
        head = (head + 1) % C
        size -= 1
        queued[c] = False
        x, y = key_x[c], key_y[c]
        for node, other, ptr, idx, row0 in ((x, y, fwd_ptr, fwd_idx, fwd_start[c]),
                                             (y, x, bwd_ptr, bwd_idx, bwd_start[c])):
            d = _revise(mask, ptr, idx, row0, node_off[node], node_off[node + 1] - node_off[node], node_off[other])
            if d:
                changed[node] = True
                count[node] -= d
                if count[node] == 0:
                    return node
                for t in range(nb_ptr[node], nb_ptr[node + 1]):
                    k = nb_key[t]
                    if k != c and not queued[k]:
                        ring[(head + size) % C] = k
                        queued[k] = True
                        size += 1
    return -1


@njit(cache=True, nogil=True)
def path_frames(trans, trans_ptr, trans_src, trans_dst, p, first, last):
    """The frames of connecting path ``p`` of the transition table (:meth:`choreo.paths.PathTable.expand`):
    from frame ``first`` on, each of its transitions ``trans[trans_ptr[p]:trans_ptr[p + 1]]``
    (``trans_src[x] -> trans_dst[x]``) in turn, to frame ``last``; and the positions of the
    frames that follow a transition.  Returns ``(frames, jumps)`` int64."""
    lo, hi = trans_ptr[p], trans_ptr[p + 1]
    n, cur = 0, first
    for q in range(lo, hi):  # (a range that would run backwards is empty, as numpy's arange)
        n += max(trans_src[trans[q]] + 1 - cur, 0)
        cur = trans_dst[trans[q]]
    n += max(last + 1 - cur, 0)
    frames = np.empty(n, np.int64)
    jumps = np.empty(hi - lo, np.int64)
    n, cur = 0, first
    for q in range(lo, hi):
        a = trans_src[trans[q]]
        for f in range(cur, a + 1):
            frames[n] = f
            n += 1
        jumps[q - lo] = n
        cur = trans_dst[trans[q]]
    for f in range(cur, last + 1):
        frames[n] = f
        n += 1
    return frames, jumps


@njit(cache=True, nogil=True)
def unwrap_segments(a, starts, out):
    """``numpy.unwrap`` (period ``2 pi``) of each segment ``a[starts[i]:starts[i + 1]]`` into
    ``out``, the same bits: jumps ``d`` of more than ``pi`` replaced by numpy's ``mod(d + pi, 2
    pi) - pi`` (``pi`` for ``-pi`` on a rising jump), the corrections summed in order."""
    period, high = 2.0 * np.pi, np.pi
    for q in range(len(starts) - 1):
        lo, hi = starts[q], starts[q + 1]
        if hi <= lo:
            continue
        out[lo] = a[lo]
        total = 0.0
        for i in range(lo + 1, hi):
            dd = a[i] - a[i - 1]
            corr = 0.0  # (numpy's correction of a jump below pi, computed or not)
            if not abs(dd) < high:
                m = np.fmod(dd + high, period)  # numpy's float mod: fmod, moved to the divisor's sign
                if m != 0.0:
                    if m < 0.0:
                        m += period
                else:
                    m = 0.0
                ddmod = m - high
                if ddmod == -high and dd > 0:
                    ddmod = high
                corr = ddmod - dd
            total += corr
            out[i] = a[i] + total


# --------------------------------------------------------------------------- banded solves


@njit(cache=True, nogil=True)
def band_gram(cols, vals, n, u):
    """The lower band ``(u + 1, n)`` of ``R^T R`` for rows ``R`` whose entries ``vals (rows, q)``
    lie in columns ``cols (rows, q)`` (entries of a row in one column add), for
    :class:`choreo.editing._BandGram`: per row, the products of its entries ``a <= b`` in order,
    each on ``G[max, min]`` (twice on the diagonal for two entries in one column).  Returns
    ``(band, widest)``: ``widest`` is the widest span of a row's columns; the band is only
    valid when it is at most ``u``."""
    out = np.zeros((u + 1, n))
    widest = 0
    R, q = cols.shape
    for r in range(R):
        for a in range(q):
            ca, va = cols[r, a], vals[r, a]
            for b in range(a, q):
                cb = cols[r, b]
                d = abs(ca - cb)
                if d > u:
                    widest = max(widest, d)
                    continue
                f = 2.0 if (a != b and d == 0) else 1.0
                out[d, min(ca, cb)] += va * vals[r, b] * f
    return out, widest


@njit(cache=True, nogil=True)
def group_band(mb, group, k):
    """``Z^T M Z`` for a symmetric band ``mb (3, n)`` (lower storage) and frames joined into ``k``
    groups of consecutive frames (``group (n,)`` nondecreasing, at most one apart), for the time
    warp's reduced problems (:meth:`choreo.editing._Temporal._eqp`): entry ``(c + e, c)`` joins
    groups ``group[c + e]`` and ``group[c]``, at most ``e`` apart; within one group it lands on
    the diagonal twice.  Summed in the order of numpy's bincounts per diagonal (same bits)."""
    n = mb.shape[1]
    d0, d1, d2 = np.zeros(k), np.zeros(k), np.zeros(k)  # the diagonal's sums from mb[0], mb[1], mb[2]
    o11, o12, o22 = np.zeros(k), np.zeros(k), np.zeros(k)  # off-diagonal f from mb[e]
    for c in range(n):
        d0[group[c]] += mb[0, c]
    for c in range(n - 1):
        gc = group[c]
        if group[c + 1] == gc:
            d1[gc] += 2.0 * mb[1, c]
        else:
            o11[gc] += mb[1, c]
    for c in range(n - 2):
        gc = group[c]
        dg = group[c + 2] - gc
        if dg == 0:
            d2[gc] += 2.0 * mb[2, c]
        elif dg == 1:
            o12[gc] += mb[2, c]
        else:
            o22[gc] += mb[2, c]
    ab = np.empty((3, k))
    for g in range(k):
        ab[0, g] = (d0[g] + d1[g]) + d2[g]
        ab[1, g] = o11[g] + o12[g]
        ab[2, g] = o22[g]
    return ab


@njit(cache=True, nogil=True, inline="always")
def _band_at(ab, i, j):
    """``A[i, j]`` of a symmetric matrix in LAPACK lower band storage ``ab[d, c] = A[c + d, c]``
    (0 outside the band)."""
    if i < j:
        i, j = j, i
    d = i - j
    return ab[d, j] if d < ab.shape[0] else 0.0


@njit(cache=True, nogil=True)
def band_factor(ab, iface):
    """The banded Cholesky factor of ``A_RR``: the symmetric band ``ab (w, n)`` (LAPACK lower
    storage, ``ab[d, c] = A[c + d, c]``) with the rows and columns ``iface`` cleared and 1 on
    their diagonal (the interface unknowns set apart, :class:`choreo.editing._BandFactor`).

    Returns ``(l, inv, info)``: ``l (n, w)`` with ``l[c, d] = L[c + d, c]`` (a column's entries
    side by side), ``inv (n,)`` the reciprocals of the diagonal, and ``info`` 0, or ``c + 1``
    when the pivot of column ``c`` is not positive (NaN included: the matrix is not positive
    definite).  Column by column, as LAPACK's unblocked ``pbtf2``: the column scaled by the
    reciprocal of its pivot's square root, then the rank-one update of the next ``w - 1``
    columns."""
    w, n = ab.shape
    a = np.empty((n, w))
    for c in range(n):
        for d in range(w):
            a[c, d] = ab[d, c]
    for c in iface:
        for d in range(w):
            a[c, d] = 0.0  # column c below the diagonal
            if c - d >= 0:
                a[c - d, d] = 0.0  # row c left of the diagonal
        a[c, 0] = 1.0
    inv = np.empty(n)
    for c in range(n):
        pivot = a[c, 0]
        if not pivot > 0.0:
            return a, inv, c + 1
        s = math.sqrt(pivot)
        a[c, 0] = s
        r = 1.0 / s
        inv[c] = r
        kn = min(w - 1, n - 1 - c)
        for d in range(1, kn + 1):
            a[c, d] *= r
        for e in range(1, kn + 1):
            le = a[c, e]
            for d in range(e, kn + 1):
                a[c + e, d - e] -= a[c, d] * le
    return a, inv, 0


@njit(cache=True, nogil=True, inline="always")
def _band_forward1(l, inv, x):
    """``x <- L^-1 x`` for one column ``x (n,)`` (a chain of dependent steps: its own loop)."""
    n, w = l.shape
    for c in range(n):
        v = x[c] * inv[c]
        x[c] = v
        for d in range(1, min(w - 1, n - 1 - c) + 1):
            x[c + d] -= l[c, d] * v


@njit(cache=True, nogil=True, inline="always")
def _band_backward1(l, inv, x):
    """``x <- L^-T x`` for one column ``x (n,)``."""
    n, w = l.shape
    for c in range(n - 1, -1, -1):
        t = 0.0
        for d in range(min(w - 1, n - 1 - c), 0, -1):
            t += l[c, d] * x[c + d]
        x[c] = (x[c] - t) * inv[c]


@njit(cache=True, nogil=True)
def band_solve(l, inv, iface, blocks, flat, schur, x):
    """Solves ``A x = b`` in place (``x (n,)`` holds ``b``) with the block Cholesky factor of
    :class:`choreo.editing._BandFactor` and :class:`choreo.editing._Banded`: ``l``, ``inv``
    (:func:`band_factor` of ``A_RR``), the interface ``iface (k,)`` with ``W = L_R^-1 A_RI`` in
    ``blocks``/``flat`` (:func:`interface_solve`) and ``schur (k, k)`` the upper Cholesky
    factor of the Schur complement (LAPACK ``potrf``'s or :func:`_cholesky_upper`'s; only its
    upper triangle is read).
    Forward substitution with the interface rows of ``b`` set apart, the interface solved, then
    back substitution; ``W``'s products by BLAS."""
    k = len(iface)
    r = np.empty(k)
    for c in range(k):
        r[c] = x[iface[c]]
        x[iface[c]] = 0.0
    _band_forward1(l, inv, x)
    if k:
        for s in range(len(blocks)):
            st, end, c0, c1, off = blocks[s, 0], blocks[s, 1], blocks[s, 2], blocks[s, 3], blocks[s, 4]
            w = flat[off:off + (end - st) * (c1 - c0)].reshape(end - st, c1 - c0)
            wy = np.dot(w.T, x[st:end])  # r_I -= W^T y
            for c in range(c1 - c0):
                r[c0 + c] -= wy[c]
        for c in range(k):  # U^T z = r, then U x_I = z (in r)
            t = r[c]
            for e in range(c):
                t -= schur[e, c] * r[e]
            r[c] = t / schur[c, c]
        for c in range(k - 1, -1, -1):
            t = r[c]
            for e in range(c + 1, k):
                t -= schur[c, e] * r[e]
            r[c] = t / schur[c, c]
        for s in range(len(blocks)):
            st, end, c0, c1, off = blocks[s, 0], blocks[s, 1], blocks[s, 2], blocks[s, 3], blocks[s, 4]
            w = flat[off:off + (end - st) * (c1 - c0)].reshape(end - st, c1 - c0)
            wx = np.dot(w, r[c0:c1])  # y_R -= W x_I
            for i in range(end - st):
                x[st + i] -= wx[i]
    _band_backward1(l, inv, x)
    for c in range(k):
        x[iface[c]] = r[c]


@njit(cache=True, nogil=True)
def interface_solve(ab, l, inv, iface, owner, bounds):
    """``W = L_R^-1 A_RI`` and the interface's ``A_II - W^T W`` for :class:`choreo.editing._BandFactor`.

    ``ab``: ``A``'s lower band ``(bw + 1, N)``; ``l``, ``inv``: the banded Cholesky factor of
    ``A_RR`` (:func:`band_factor`); ``iface (k,)`` sorted; ``owner (k,)`` the segment of each
    interface unknown (so nondecreasing), ``bounds (S, 2)`` the segments (``A`` is
    block-diagonal over them).  ``W`` is block-diagonal by segment: a segment's interface
    columns are nonzero from the first of them (less the band) to the segment's end.  Returns
    ``(base (k, k), blocks (S', 5), flat)``: per segment with interface unknowns ``[st, end, c0,
    c1, offset]``, its block of ``W`` (rows ``st:end``, columns ``c0:c1``) stored row by row at
    ``flat[offset:]``.  The forward substitution runs on a block's columns together, each from
    its first nonzero row (``A_RI``'s column of unknown ``g`` starts at row ``g - bw``; the
    rows above stay zeros); ``W^T W`` by BLAS."""
    bw, k = ab.shape[0] - 1, len(iface)
    base = np.zeros((k, k))
    for c in range(k):
        for c2 in range(max(0, c - bw), min(k, c + bw + 1)):
            if abs(iface[c2] - iface[c]) <= bw:
                base[c2, c] = _band_at(ab, iface[c2], iface[c])
    n_seg = 0
    for c in range(k):
        if c == 0 or owner[c] != owner[c - 1]:
            n_seg += 1
    blocks = np.empty((n_seg, 5), np.int64)
    size, q = 0, -1
    for c in range(k):
        if c == 0 or owner[c] != owner[c - 1]:
            q += 1
            sg = owner[c]
            blocks[q, 0] = max(bounds[sg, 0], iface[c] - bw)
            blocks[q, 1] = bounds[sg, 1]
            blocks[q, 2] = c
            blocks[q, 4] = size
        blocks[q, 3] = c + 1
        size += blocks[q, 1] - blocks[q, 0]
    flat = np.zeros(size)
    for q in range(n_seg):
        st, end, c0, c1, off = blocks[q]
        nc, rows = c1 - c0, end - st
        y = flat[off:off + rows * nc].reshape(rows, nc)  # rows st:end, row-major
        for c in range(c0, c1):  # A_RI's columns: A[i, g] on the rows i near g that are off the interface
            g = iface[c]
            for i in range(max(st, g - bw), min(end, g + bw + 1)):
                y[i - st, c - c0] = _band_at(ab, i, g)
            for c2 in range(max(c0, c - bw), min(c1, c + bw + 1)):
                y[iface[c2] - st, c - c0] = 0.0
        on = 0  # columns 0 .. on - 1 have reached their first nonzero row
        for j in range(rows):  # forward substitution L y = A_RI
            while on < nc and iface[c0 + on] - bw - st <= j:
                on += 1
            r = inv[st + j]
            for c in range(on):
                y[j, c] *= r
            for d in range(1, min(bw, rows - 1 - j) + 1):
                ld = l[st + j, d]
                for c in range(on):
                    y[j + d, c] -= y[j, c] * ld
        wtw = np.dot(y.T, y)
        for a in range(nc):
            for b in range(nc):
                base[c0 + a, c0 + b] -= wtw[a, b]
    return base, blocks, flat


# --------------------------------------------------------------------------- the time warp


@njit(cache=True, nogil=True)
def time_m(band, crow, ccol, cval, ccount, d):
    """The time warp's normal matrix times ``d``: the symmetric band ``band (3, n)`` (lower
    storage) plus ``C^T C`` for the coupling rows ``C`` (``cval[e]`` at ``(crow[e], ccol[e])``,
    ``ccount`` rows), summed in the order of :meth:`choreo.editing._Temporal` 's numpy original
    (the same bits)."""
    n = len(d)
    cd = np.zeros(ccount)
    for e in range(len(crow)):
        cd[crow[e]] += cval[e] * d[ccol[e]]
    out = np.zeros(n)
    for e in range(len(crow)):
        out[ccol[e]] += cval[e] * cd[crow[e]]
    for i in range(n):
        out[i] = band[0, i] * d[i] + out[i]
    for e in (1, 2):  # the off-diagonals, both triangles
        for i in range(e, n):
            out[i] += band[e, i - e] * d[i - e]
        for i in range(n - e):
            out[i] += band[e, i] * d[i + e]
    return out


@njit(cache=True, nogil=True)
def _cholesky_upper(a):
    """``U`` (upper, ``U^T U = a``) of a small dense SPD matrix, and whether every pivot was
    positive (not NaN)."""
    k = a.shape[0]
    u = np.zeros((k, k))
    for j in range(k):
        s = a[j, j]
        for e in range(j):
            s -= u[e, j] * u[e, j]
        if not s > 0.0:
            return u, False
        u[j, j] = math.sqrt(s)
        for i in range(j + 1, k):
            t = a[j, i]
            for e in range(j):
                t -= u[e, j] * u[e, i]
            u[j, i] = t / u[j, j]
    return u, True


@njit(cache=True, nogil=True)
def _sorted_unique(a):
    """The distinct values of a small integer array, increasing (insertion into a sorted list;
    compiles in a fraction of numba's ``np.unique``)."""
    out = np.empty(len(a), np.int64)
    n = 0
    for v in a:
        i = n
        while i > 0 and out[i - 1] > v:
            i -= 1
        if i > 0 and out[i - 1] == v:
            continue
        for j in range(n, i, -1):
            out[j] = out[j - 1]
        out[i] = v
        n += 1
    return out[:n].copy()


@njit(cache=True, nogil=True)
def time_eqp(band, crow, ccol, cval, ccount, rhs, lo, links, starts, active):
    """The time warp's minimizer with the links ``active`` held at their bounds ``lo`` (a link
    ``a`` joins frames ``links[a]`` and ``links[a] + 1``; :meth:`choreo.editing._Temporal._eqp`).

    Held links join frames into groups of consecutive frames of one track; the reduced matrix
    ``Z^T M Z`` is still banded (:func:`group_band`), the coupling rows on the groups form the
    interface of a block Cholesky factorization (:func:`band_factor`, :func:`interface_solve`,
    the Schur complement's own Cholesky, :func:`band_solve`).  ``starts``: each track's first
    frame (never joined).  Returns ``(d (n,), ok)``; ``ok`` is False when a matrix was not
    positive definite."""
    n, L = len(rhs), len(links)
    joined = np.zeros(n, np.bool_)
    inc = np.zeros(n)
    for a in range(L):
        if active[a]:
            joined[links[a] + 1] = True
            inc[links[a] + 1] = lo[a]
    group = np.empty(n, np.int64)
    offset = np.empty(n)
    g, cum, base_cum = -1, 0.0, 0.0
    for i in range(n):
        cum += inc[i]
        if not joined[i]:
            g += 1
            base_cum = cum
        group[i] = g
        offset[i] = cum - base_cum
    k = g + 1
    ab = group_band(band, group, k)
    S = len(starts)
    bounds = np.empty((S, 2), np.int64)
    for s in range(S):
        bounds[s, 0] = group[starts[s]]
        bounds[s, 1] = group[starts[s + 1]] if s + 1 < S else k
    ucol = np.empty(len(ccol), np.int64)
    for e in range(len(ccol)):
        ucol[e] = group[ccol[e]]
    iface = _sorted_unique(ucol)
    owner = np.empty(len(iface), np.int64)  # the segment of each interface group
    for c in range(len(iface)):
        s = 0
        while bounds[s, 1] <= iface[c]:
            s += 1
        owner[c] = s
    d = np.zeros(n)
    l, inv, info = band_factor(ab, iface)
    if info != 0:
        return d, False
    schur = np.zeros((0, 0))
    blocks, flat = np.zeros((0, 5), np.int64), np.zeros(0)
    if len(iface):
        base, blocks, flat = interface_solve(ab, l, inv, iface, owner, bounds)
        uu = np.zeros((ccount, len(iface)))
        for e in range(len(ucol)):
            at = 0
            while iface[at] != ucol[e]:
                at += 1
            uu[crow[e], at] += cval[e]
        utu = np.dot(uu.T, uu)
        for a in range(len(iface)):
            for b in range(len(iface)):
                base[a, b] += utu[a, b]
        schur, ok = _cholesky_upper(base)
        if not ok:
            return d, False
    m_off = time_m(band, crow, ccol, cval, ccount, offset)
    x = np.zeros(k)
    for i in range(n):
        x[group[i]] += rhs[i] - m_off[i]
    band_solve(l, inv, iface, blocks, flat, schur, x)
    for i in range(n):
        d[i] = x[group[i]] + offset[i]
    return d, True


@njit(cache=True, nogil=True)
def time_multipliers(band, crow, ccol, cval, ccount, rhs, links, track_end, d):
    """``d f / d h`` per link at ``d`` (``h`` the increments, ``f`` the time warp's energy): the
    bounds' multipliers at a solution; ``track_end (n,)`` one past the last frame of each
    frame's track."""
    n = len(d)
    md = time_m(band, crow, ccol, cval, ccount, d)
    suffix = np.zeros(n + 1)  # suffix[m] = sum over m' >= m of the gradient 2 (M d - rhs)
    s = 0.0
    for i in range(n - 1, -1, -1):
        s += 2.0 * (md[i] - rhs[i])
        suffix[i] = s
    out = np.empty(len(links))
    for a in range(len(links)):
        f = links[a] + 1
        out[a] = suffix[f] - suffix[track_end[f]]
    return out


@njit(cache=True, nogil=True)
def time_pdas(band, crow, ccol, cval, ccount, rhs, lo, links, starts, track_end, iterations, tol):
    """The time warp by a primal-dual active-set method (:meth:`choreo.editing._Temporal.solve`):
    the unconstrained minimizer, then with the links whose steps fall below their bounds held
    there, updated from the multipliers and the steps until the set repeats.  Returns ``(d,
    status, held, iterations)``: status 0 unconstrained, 1 converged, 2 not within
    ``iterations``, -1 a matrix not positive definite."""
    L = len(links)
    active = np.zeros(L, np.bool_)
    d, ok = time_eqp(band, crow, ccol, cval, ccount, rhs, lo, links, starts, active)
    if not ok:
        return d, -1, 0, 0
    feasible = True
    for a in range(L):
        h = d[links[a] + 1] - d[links[a]]
        active[a] = h < lo[a]
        if h < lo[a] - tol:
            feasible = False
    if feasible:
        return d, 0, 0, 1
    new = np.empty(L, np.bool_)
    for it in range(iterations):
        d, ok = time_eqp(band, crow, ccol, cval, ccount, rhs, lo, links, starts, active)
        if not ok:
            return d, -1, 0, it + 1
        lam = time_multipliers(band, crow, ccol, cval, ccount, rhs, links, track_end, d)
        same = True
        held = 0
        for a in range(L):
            h = d[links[a] + 1] - d[links[a]]
            new[a] = (active[a] and lam[a] > 0) or (not active[a] and h < lo[a] - tol)
            if new[a] != active[a]:
                same = False
            held += active[a]
        if same:
            return d, 1, held, it + 1
        for a in range(L):
            active[a] = new[a]
    return d, 2, 0, iterations


@njit(cache=True, nogil=True)
def rotations(theta, theta0):
    """``exp(i (theta - theta0))`` ``(n,)``, for :func:`spatial_within`."""
    out = np.empty(len(theta), np.complex128)
    for f in range(len(theta)):
        d = theta[f] - theta0[f]
        out[f] = complex(math.cos(d), math.sin(d))
    return out


@njit(cache=True, nogil=True)
def spatial_within(theta, p, theta0, p0, L0t, L0p, interior, sv, V0p, lap, aw, anchor, jacobian, gram, gram0, rot):
    """The rows of single tracks of the editor's spatial energy (:meth:`choreo.editing._Spatial.residual`).

    Unknowns per frame: heading ``theta`` and floor position ``p = z + i x`` (``n`` frames of all
    tracks, one after the other), ``dtheta = theta - theta0``.  Rows: Laplacians at the
    ``interior`` frames ``g`` (``q``-th): ``sqrt(lap aw) (D2 theta - L0t)_q`` and
    ``sqrt(lap) ((D2 p)_q - exp(i dtheta_g) L0p_q)`` (real and imaginary); anchors
    ``sqrt(anchor aw) dtheta``, ``sqrt(anchor) (p - p0)``; with step weights ``sv (n - 1,)``
    (empty: none) step rows ``sqrt(aw) sv_k (dtheta_{k+1} - dtheta_k)`` and
    ``sv_k (p_{k+1} - p_k - exp(i dtheta_k) V0p_k)``; ``rot`` holds ``exp(i dtheta)``
    (:func:`rotations`).  Returns ``(cost, grad, band, h)``: the
    rows' sum of squares; with ``jacobian`` their ``J^T r`` ``(3 n,)`` (interleaved ``theta, z,
    x``) and the diagonal second-order term ``h (n,)`` (``sum r d^2 r / d theta^2``), else
    empty; with ``gram`` too, the lower band ``(7, 3 n)`` of ``J^T J``: ``gram0`` (its constant
    part) plus the heading-with-position products of the rotated rows, else empty."""
    n, m = len(theta), len(interior)
    sl, sa, san = math.sqrt(lap), math.sqrt(aw), math.sqrt(anchor)
    steps = len(sv) > 0
    cost = 0.0
    grad = np.zeros(3 * n if jacobian else 0)
    h = np.zeros(n if jacobian else 0)
    band = gram0.copy() if (jacobian and gram) else np.zeros((7, 0))
    for q in range(m):  # Laplacian rows
        g = interior[q]
        w = rot[g] * L0p[q]
        lp = ((p[g - 1] - 2.0 * p[g]) + p[g + 1]) - w
        ra = sl * sa * (((theta[g - 1] - 2.0 * theta[g]) + theta[g + 1]) - L0t[q])
        rr, ri = sl * lp.real, sl * lp.imag
        cost += ra * ra + rr * rr + ri * ri
        if jacobian:
            for d, c in ((-1, 1.0), (0, -2.0), (1, 1.0)):
                f = g + d
                grad[3 * f] += sl * sa * (c * ra)
                grad[3 * f + 1] += sl * (c * rr)
                grad[3 * f + 2] += sl * (c * ri)
            grad[3 * g] += sl * (w.imag * rr - w.real * ri)
            h[g] += lap * (lp.real * w.real + lp.imag * w.imag)
            if gram:
                wi, wr = lap * w.imag, lap * w.real
                # Laplacian row at g: (1, -2, 1) on z / x of g - 1, g, g + 1, +-Im / Re w_g on theta_g
                band[2, 3 * g - 2] += wi  # theta_g with z_{g-1}
                band[1, 3 * g - 1] -= wr  # ... x_{g-1}
                band[1, 3 * g] -= 2 * wi  # ... z_g
                band[2, 3 * g] += 2 * wr  # ... x_g
                band[4, 3 * g] += wi  # ... z_{g+1}
                band[5, 3 * g] -= wr  # ... x_{g+1}
    for f in range(n):  # anchors
        dth = theta[f] - theta0[f]
        dz, dx = p[f].real - p0[f].real, p[f].imag - p0[f].imag
        a0, a1, a2 = san * sa * dth, san * dz, san * dx
        cost += a0 * a0 + a1 * a1 + a2 * a2
        if jacobian:
            grad[3 * f] += anchor * aw * dth
            grad[3 * f + 1] += anchor * dz
            grad[3 * f + 2] += anchor * dx
    if steps:
        for k in range(n - 1):  # step rows
            s = sv[k]
            dk = theta[k] - theta0[k]
            wv = rot[k] * V0p[k]
            lv = (p[k + 1] - p[k]) - wv
            rvt = sa * s * ((theta[k + 1] - theta0[k + 1]) - dk)
            rvr, rvi = s * lv.real, s * lv.imag
            cost += rvt * rvt + rvr * rvr + rvi * rvi
            if jacobian:
                grad[3 * k] -= sa * (s * rvt)
                grad[3 * k + 3] += sa * (s * rvt)
                grad[3 * k] += s * (wv.imag * rvr - wv.real * rvi)
                grad[3 * k + 1] -= s * rvr
                grad[3 * k + 4] += s * rvr
                grad[3 * k + 2] -= s * rvi
                grad[3 * k + 5] += s * rvi
                h[k] += s * s * (lv.real * wv.real + lv.imag * wv.imag)
                if gram:  # step row at k: (-1, 1) on z / x of k, k + 1, +-Im / Re wv_k on theta_k
                    vi, vr = s * s * wv.imag, s * s * wv.real
                    band[1, 3 * k] -= vi
                    band[4, 3 * k] += vi
                    band[2, 3 * k] += vr
                    band[5, 3 * k] -= vr
    return cost, grad, band, h


# --------------------------------------------------------------------------- poses


@njit(cache=True, nogil=True, inline="always")
def _qprod(ax, ay, az, aw, bx, by, bz, bw):
    """The Hamilton product ``a * b`` of two quaternions ``(x, y, z, w)``: the products and sums of
    :func:`choreo.rotations.qmul`, in its order."""
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


@njit(cache=True, nogil=True)
def forward_positions(order, parents, has_child, rot, pos):
    """:func:`choreo.skeleton.forward_positions`: world positions ``(F, J, 3)`` from local rotations
    ``(F, J, 4)`` (``x, y, z, w``) and translations ``(F, J, 3)``, the joints in ``order``
    (parents first, the root left out); the same products and sums as
    :func:`choreo.rotations.qrot` and :func:`choreo.rotations.qmul`, in the same order."""
    F, J = rot.shape[0], rot.shape[1]
    out = np.empty((F, J, 3))
    g = np.empty((J, 4))
    for f in range(F):
        for d in range(4):
            g[0, d] = rot[f, 0, d]
        for d in range(3):
            out[f, 0, d] = pos[f, 0, d]
        for j in order:
            p = parents[j]
            ux, uy, uz, uw = g[p, 0], g[p, 1], g[p, 2], g[p, 3]
            vx, vy, vz = pos[f, j, 0], pos[f, j, 1], pos[f, j, 2]
            tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
            out[f, j, 0] = out[f, p, 0] + (vx + uw * tx + (uy * tz - uz * ty))
            out[f, j, 1] = out[f, p, 1] + (vy + uw * ty + (uz * tx - ux * tz))
            out[f, j, 2] = out[f, p, 2] + (vz + uw * tz + (ux * ty - uy * tx))
            if has_child[j]:
                g[j, 0], g[j, 1], g[j, 2], g[j, 3] = _qprod(ux, uy, uz, uw, rot[f, j, 0], rot[f, j, 1],
                                                            rot[f, j, 2], rot[f, j, 3])
    return out


@njit(cache=True, nogil=True)
def qmul(a, b):
    """:func:`choreo.rotations.qmul` of two quaternion arrays of one shape ``(m, S, 4)``, the same
    products and sums (so the same bits)."""
    out = np.empty_like(a)
    for i in range(a.shape[0]):
        for s in range(a.shape[1]):
            out[i, s, 0], out[i, s, 1], out[i, s, 2], out[i, s, 3] = _qprod(
                a[i, s, 0], a[i, s, 1], a[i, s, 2], a[i, s, 3], b[i, s, 0], b[i, s, 1], b[i, s, 2], b[i, s, 3])
    return out


@njit(cache=True, nogil=True)
def fade(drot, w, owner, rot, joints):
    """Offsets faded by weights, applied: ``rot[p, joints] = qslerp(IDENTITY, drot[owner[p]], w[p])
    * rot[p, joints]`` in place, for offsets ``drot (m, S, 4)`` (``S = len(joints)``), weights
    ``w (p,)`` in ``[0, 1]``, ``owner (p,)`` and rotations ``rot (p, J, 4)``.  The slerp from
    the identity to ``b`` (``drot`` on the hemisphere of the identity) is written out -- the
    angle ``acos(b_w)`` (once per offset), the weights ``sin((1 - t) theta) / sin(theta)`` and
    ``sin(t theta) / sin(theta)`` (linear within 0.0005 of the identity), a normalization -- and
    the product is :func:`choreo.rotations.qmul`'s."""
    m, S = drot.shape[0], len(joints)
    b = np.empty((m, S, 4))
    theta = np.empty((m, S))
    safe = np.empty((m, S))
    for o in range(m):
        for s in range(S):
            sign = -1.0 if drot[o, s, 3] < 0 else 1.0
            for d in range(4):
                b[o, s, d] = sign * drot[o, s, d]
            dot = b[o, s, 3]  # IDENTITY . b
            if dot > 0.9995:
                theta[o, s] = -1.0  # close to the identity: linear weights
            else:
                theta[o, s] = math.acos(min(max(dot, -1.0), 1.0))
                safe[o, s] = math.sin(theta[o, s])
    for p in range(len(w)):
        t, o = w[p], owner[p]
        for s in range(S):
            th = theta[o, s]
            if th < 0:
                wa, wb = 1.0 - t, t
            else:
                wa, wb = math.sin((1.0 - t) * th) / safe[o, s], math.sin(t * th) / safe[o, s]
            qx, qy, qz, qw = wb * b[o, s, 0], wb * b[o, s, 1], wb * b[o, s, 2], wb * b[o, s, 3] + wa
            n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
            if n > 0:
                qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
            j = joints[s]
            rot[p, j, 0], rot[p, j, 1], rot[p, j, 2], rot[p, j, 3] = _qprod(
                qx, qy, qz, qw, rot[p, j, 0], rot[p, j, 1], rot[p, j, 2], rot[p, j, 3])


@njit(cache=True, nogil=True)
def place_poses(table_xz, table_y, frames, blended, fk, r, p):
    """World joint positions ``(n, J, 3)`` of assembled frames, for :func:`choreo.graph.assemble_positions`.

    Frame ``i``'s pose in its own ground frame is the database frame ``frames[i]``'s (floor
    positions ``table_xz`` complex ``z + i x`` and heights ``table_y``, ``(N, J)``), or where
    ``blended[i] >= 0`` row ``blended[i]`` of ``fk (m, J, 3)``; it is carried to the world by
    the ground transform ``(r[i], p[i])``: ``r c + p`` on the floor."""
    n, J = len(frames), table_xz.shape[1]
    out = np.empty((n, J, 3))
    for i in range(n):
        b, f, ri, pi = blended[i], frames[i], r[i], p[i]
        for j in range(J):
            if b >= 0:
                c, h = complex(fk[b, j, 2], fk[b, j, 0]), fk[b, j, 1]
            else:
                c, h = table_xz[f, j], table_y[f, j]
            w = ri * c + pi
            out[i, j, 0] = w.imag
            out[i, j, 1] = h
            out[i, j, 2] = w.real
    return out


# --------------------------------------------------------------------------- joint positions


@njit(cache=True, nogil=True, inline="always")
def _ground_rp(g, i):
    """Ground frame ``g[i]`` ``[x, z, heading]`` as a floor transform ``(r, p)``."""
    return complex(math.cos(g[i, 2]), math.sin(g[i, 2])), complex(g[i, 1], g[i, 0])


@njit(cache=True, nogil=True)
def assembled_ground(ground, take_start, take_stop, frames, starts, lengths, placed, origins, take, jump, out):
    """The ground side of assembly (:func:`choreo.graph._assembled_ground`) for sequences laid one
    after the other in ``frames``: sequence ``s`` is ``frames[starts[s] : starts[s] + lengths[s]]``,
    placed on ``origins[s]`` where ``placed[s]``.  Writes every frame's take ``take``, whether a
    jump lands on it ``jump`` (a frame that does not follow the one before in its take; never a
    sequence's first) and its assembled ground frame ``out (n, 3)``.

    Per sequence, the alignment starts as ``origin o g(f_0)^-1`` (or the identity) and at each
    jump ``a -> b`` becomes ``A o succ(a) o g(b)^-1``, ``succ(a)`` the ground frame of the frame
    after ``a`` (past its take's end, the last step repeated: ``g(a) o g(a-1)^-1 o g(a)``); each
    frame's ground frame is ``A o g(f)``.  The rotation is a running product of the jumps', the
    offset ``p_0`` plus a running sum (as the numpy original's cumulative product and sum)."""
    nt = len(take_stop)
    for s in range(len(starts)):
        a0, n = starts[s], lengths[s]
        if placed[s]:
            o_r = complex(math.cos(origins[s, 2]), math.sin(origins[s, 2]))
            o_p = complex(origins[s, 1], origins[s, 0])
            g_r, g_p = _ground_rp(ground, frames[a0])
            rc = g_r.conjugate()
            ip = -rc * g_p
            r0, p0 = o_r * rc, o_p + o_r * ip
        else:
            r0, p0 = 1.0 + 0j, 0j
        cr, acc = r0, 0j
        for k in range(a0, a0 + n):
            f = frames[k]
            lo, hi = 0, nt  # the take: how many take stops are <= f
            while lo < hi:
                mid = (lo + hi) // 2
                if take_stop[mid] <= f:
                    lo = mid + 1
                else:
                    hi = mid
            take[k] = lo
            jump[k] = k > a0 and (f != frames[k - 1] + 1 or lo != take[k - 1])
            if jump[k]:
                a, ta = frames[k - 1], take[k - 1]
                if a + 1 < take_stop[ta]:
                    s_r, s_p = _ground_rp(ground, a + 1)
                else:  # succ(a) = here o (prev^-1 o here), as a ground frame
                    h_r, h_p = _ground_rp(ground, a)
                    q_r, q_p = _ground_rp(ground, max(a - 1, take_start[ta]))
                    qc = q_r.conjugate()
                    st_r, st_p = qc * h_r, -qc * q_p + qc * h_p
                    c_r, c_p = h_r * st_r, h_p + h_r * st_p
                    hh = math.atan2(c_r.imag, c_r.real)
                    s_r, s_p = complex(math.cos(hh), math.sin(hh)), complex(c_p.real, c_p.imag)
                g_r, g_p = _ground_rp(ground, f)
                rc = g_r.conjugate()
                ip = -rc * g_p
                j_r, j_p = s_r * rc, s_p + s_r * ip
                acc = acc + cr * j_p
                cr = cr * j_r
            g_r, g_p = _ground_rp(ground, f)
            a_p = p0 + acc
            r, q = cr * g_r, a_p + cr * g_p
            out[k, 0], out[k, 1], out[k, 2] = q.imag, q.real, math.atan2(r.imag, r.real)


@njit(cache=True, nogil=True)
def ground_transforms(g, r, p):
    """Ground frames ``g (n, 3)`` ``[x, z, heading]`` as floor transforms (:func:`choreo.ground.from_ground`):
    ``r = cos h + i sin h`` (the bits of numpy's ``exp(i h)``) and ``p = z + i x``, into ``r``, ``p`` ``(n,)``."""
    for n in range(g.shape[0]):
        h = g[n, 2]
        r[n] = complex(math.cos(h), math.sin(h))
        p[n] = complex(g[n, 1], g[n, 0])


@njit(cache=True, nogil=True)
def ground_edit(pos, mr, mp, out):
    """:func:`choreo.editing.apply_ground_edit`: every frame ``f`` of ``pos (F, J, 3)`` moved on
    the floor by the transform ``(mr[f], mp[f])`` (complex ``z + i x``; heights kept), into ``out``."""
    F, J = pos.shape[0], pos.shape[1]
    for f in range(F):
        r, p = mr[f], mp[f]
        for j in range(J):
            c = r * complex(pos[f, j, 2], pos[f, j, 0]) + p
            out[f, j, 0] = c.imag
            out[f, j, 1] = pos[f, j, 1]
            out[f, j, 2] = c.real
    return out


@njit(cache=True, nogil=True)
def part_speeds(pos, parts, hips, times):
    """Per frame step ``(F - 1,)``: the fastest of joints ``parts`` relative to joint ``hips``
    (m/s; ``pos (F, J, 3)``, ``times (F,)``), for :func:`choreo.editing._activity`."""
    F = pos.shape[0]
    out = np.zeros(max(F - 1, 0))
    for f in range(F - 1):
        best = 0.0
        for e in parts:
            dx = (pos[f + 1, e, 0] - pos[f + 1, hips, 0]) - (pos[f, e, 0] - pos[f, hips, 0])
            dy = (pos[f + 1, e, 1] - pos[f + 1, hips, 1]) - (pos[f, e, 1] - pos[f, hips, 1])
            dz = (pos[f + 1, e, 2] - pos[f + 1, hips, 2]) - (pos[f, e, 2] - pos[f, hips, 2])
            best = max(best, math.sqrt(dx * dx + dy * dy + dz * dz))
        out[f] = best / (times[f + 1] - times[f])
    return out


@njit(cache=True, nogil=True)
def planted_slides(p0, t0, p1, t1, feet, planted_speed, planted_height):
    """Floor speeds after editing of the planted feet, for :func:`choreo.editing.foot_slide`.

    Joint ``feet[q]`` is planted over step ``f`` when, in ``p0 (F, J, 3)`` at times ``t0``, it
    moves slower than ``planted_speed`` on the floor and is within ``planted_height`` of its
    lowest; its speed over the step in ``p1`` at times ``t1`` is listed (by step, then foot)."""
    F, nf = p0.shape[0], len(feet)
    low = np.full(nf, np.inf)
    for f in range(F):
        for q in range(nf):
            low[q] = min(low[q], p0[f, feet[q], 1])
    out = np.empty(max(F - 1, 0) * nf)
    n = 0
    for f in range(F - 1):
        dt0, dt1 = t0[f + 1] - t0[f], t1[f + 1] - t1[f]
        for q in range(nf):
            j = feet[q]
            dx, dz = p0[f + 1, j, 0] - p0[f, j, 0], p0[f + 1, j, 2] - p0[f, j, 2]
            if math.sqrt(dx * dx + dz * dz) / dt0 < planted_speed and p0[f, j, 1] <= low[q] + planted_height:
                ex, ez = p1[f + 1, j, 0] - p1[f, j, 0], p1[f + 1, j, 2] - p1[f, j, 2]
                out[n] = math.sqrt(ex * ex + ez * ez) / dt1  # (hypot's care with overflow is three times slower)
                n += 1
    return out[:n]


# --------------------------------------------------------------------------- interpenetration


@njit(cache=True, nogil=True, inline="always")
def _segment_distance(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    """The distance between segments ``p1 q1`` and ``p2 q2``: the closest points ``p1 + s (q1 -
    p1)`` and ``p2 + t (q2 - p2)`` with ``s, t`` in ``[0, 1]`` (the clamped solution of the 2 x 2
    normal equations; a degenerate segment is a point)."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    a_s, e_s = max(a, 1e-12), max(e, 1e-12)
    den = a * e - b * b
    s = 0.0
    if den > 1e-12 * a_s * e_s:
        s = min(max((b * f - c * e) / max(den, 1e-300), 0.0), 1.0)
    t = (b * s + f) / e_s
    if t < 0:
        s = min(max(-c / a_s, 0.0), 1.0)
    elif t > 1:
        s = min(max((b - c) / a_s, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    ex = (p1x + d1x * s) - (p2x + d2x * t)
    ey = (p1y + d1y * s) - (p2y + d2y * t)
    ez = (p1z + d1z * s) - (p2z + d2z * t)
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True, nogil=True, inline="always")
def _frame_capsules(P, row0, nf, k0, wm, a_idx, b_idx, grow, A, B, body, t):
    """Body ``t``'s capsules on one clock frame into ``A[t]``, ``B[t]`` ``(C, 3)`` (their ends)
    and its box ``body[t] (6,)``.

    The track's frames are rows ``row0 .. row0 + nf - 1`` of ``P (rows, J, 3)``; the clock frame
    is ``frame k0 (1 - wm) + frame min(k0 + 1, nf - 1) wm`` (:func:`choreo.editing._clock_plan`,
    as :func:`choreo.editing.resample_warped` interpolates); capsule ``c`` runs from joint
    ``a_idx[c]`` to ``b_idx[c]`` and its box reaches ``grow[c]`` beyond the segment
    (:func:`choreo.editing._capsule_growth`).  The body box is the union of the capsules' boxes,
    ``[lo x, lo y, lo z, hi x, hi y, hi z]``."""
    r0 = row0 + k0
    r1 = row0 + min(k0 + 1, nf - 1)
    vm = 1.0 - wm
    for d in range(3):
        lo, hi = np.inf, -np.inf
        for c in range(len(a_idx)):
            ja, jb = a_idx[c], b_idx[c]
            a = P[r0, ja, d] * vm + P[r1, ja, d] * wm
            b = P[r0, jb, d] * vm + P[r1, jb, d] * wm
            A[t, c, d] = a
            B[t, c, d] = b
            lo = min(lo, min(a, b) - grow[c])
            hi = max(hi, max(a, b) + grow[c])
        body[t, d] = lo
        body[t, 3 + d] = hi


@njit(cache=True, nogil=True, inline="always")
def _capsule_meets(A, B, t, c, grow, body, u):
    """Whether capsule ``c`` of body ``t`` (its segment ``A[t, c]``-``B[t, c]`` grown by
    ``grow``) meets the box ``body[u]`` ``[lo x, lo y, lo z, hi x, hi y, hi z]`` (touching counts)."""
    for d in range(3):
        a, b = A[t, c, d], B[t, c, d]
        if min(a, b) - grow > body[u, 3 + d] or body[u, d] > max(a, b) + grow:
            return False
    return True


@njit(cache=True, nogil=True, inline="always")
def _capsules_meet(A, B, x, c1, y, c2, g1, g2):
    """Whether the boxes of capsule ``c1`` of body ``x`` and ``c2`` of body ``y`` meet."""
    for d in range(3):
        a1, b1, a2, b2 = A[x, c1, d], B[x, c1, d], A[y, c2, d], B[y, c2, d]
        if min(a1, b1) - g1 > max(a2, b2) + g2 or min(a2, b2) - g2 > max(a1, b1) + g1:
            return False
    return True


@njit(cache=True, nogil=True, inline="always")
def _pair_depth(A, B, body, x, y, rad, grow, near1, near2):
    """The deepest overlap ``max(r_a + r_b - distance)`` of bodies ``x`` and ``y`` on one frame
    (capsule ends ``A``, ``B`` ``(T, C, 3)``, boxes ``body (T, 6)``: :func:`_frame_capsules`;
    ``near1``, ``near2`` ``(C,)`` scratch).  Only capsule pairs whose boxes meet, each box meeting
    the other body's, are measured; ``-inf`` when the body boxes do not meet or no such pair is
    left.  Pruning loses nothing above the tolerance: two capsules that overlap by more than
    ``tol`` (``distance < r_a + r_b - tol``) have meeting boxes -- on every axis their segments'
    extents are closer than the distance, which is less than the sum of the two growths (``rad -
    tol / 2`` each) -- and so do either capsule's box and the other body's box."""
    if (body[x, 0] > body[y, 3] or body[y, 0] > body[x, 3] or body[x, 1] > body[y, 4] or body[y, 1] > body[x, 4]
            or body[x, 2] > body[y, 5] or body[y, 2] > body[x, 5]):
        return -np.inf
    n1 = n2 = 0
    for c in range(len(rad)):  # capsules whose box meets the other body's
        if _capsule_meets(A, B, x, c, grow[c], body, y):
            near1[n1] = c
            n1 += 1
        if _capsule_meets(A, B, y, c, grow[c], body, x):
            near2[n2] = c
            n2 += 1
    best = -np.inf
    for p in range(n1):
        c1 = near1[p]
        for q in range(n2):
            c2 = near2[q]
            if not _capsules_meet(A, B, x, c1, y, c2, grow[c1], grow[c2]):
                continue
            dist = _segment_distance(A[x, c1, 0], A[x, c1, 1], A[x, c1, 2], B[x, c1, 0], B[x, c1, 1], B[x, c1, 2],
                                     A[y, c2, 0], A[y, c2, 1], A[y, c2, 2], B[y, c2, 0], B[y, c2, 1], B[y, c2, 2])
            best = max(best, (rad[c1] + rad[c2]) - dist)
    return best


@njit(cache=True, nogil=True)
def penetrations(P, row0, nf, idx, w, span, run, a_idx, b_idx, rad, grow, tol):
    """Every (clock frame, pair of bodies) whose deepest capsule overlap exceeds ``tol``.

    ``P (rows, J, 3)``: the joint positions of all bodies, body ``t`` in rows ``row0[t] ..
    row0[t] + nf[t] - 1``.  On a common clock of ``M`` frames, body ``t`` is there on clock
    frames ``span[t, 0] .. span[t, 1]`` (``idx (T, M)``, ``w (T, M)``: the frame before and the
    weight of the frame after, :func:`choreo.editing._clock_plan`) and runs on ``run[t, 0] ..
    run[t, 1]``; outside its run it holds its first or last pose (the same ``idx``, ``w``).
    Frame by frame, each body's capsules are resampled once (not again while it holds a pose)
    and every pair present is measured (:func:`_pair_depth`) -- except where both hold their
    poses as on the frame before: the same depth.  Returns ``(clock frame, i, j, depth)``
    arrays in clock-frame order, then pair order ``i < j``."""
    T, C, M = len(row0), len(a_idx), idx.shape[1]
    A = np.empty((T, C, 3))
    B = np.empty((T, C, 3))
    body = np.empty((T, 6))
    near1 = np.empty(C, np.int64)
    near2 = np.empty(C, np.int64)
    state = np.full(T, -1, np.int64)  # -1 absent, 0 running, 1 before its run, 2 after it
    held = np.zeros(T, np.bool_)  # holds the pose it had on the frame before
    last = np.full((T, T), -np.inf)
    cap = 256
    o_f, o_i, o_j, o_d = (np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap, np.int64),
                          np.empty(cap))
    n = 0
    for m in range(M):
        for t in range(T):
            s = -1
            if span[t, 0] <= m <= span[t, 1]:
                s = 1 if m < run[t, 0] else (2 if m > run[t, 1] else 0)
            held[t] = s > 0 and s == state[t]
            state[t] = s
            if s >= 0 and not held[t]:
                _frame_capsules(P, row0[t], nf[t], idx[t, m], w[t, m], a_idx, b_idx, grow, A, B, body, t)
        for x in range(T):
            if state[x] < 0:
                continue
            for y in range(x + 1, T):
                if state[y] < 0:
                    continue
                if held[x] and held[y]:
                    d = last[x, y]
                else:
                    d = _pair_depth(A, B, body, x, y, rad, grow, near1, near2)
                    last[x, y] = d
                if d > tol:
                    if n == cap:
                        cap *= 2
                        o_f, o_i, o_j, o_d = (_grown(o_f, cap), _grown(o_i, cap), _grown(o_j, cap),
                                              _grown(o_d, cap))
                    o_f[n], o_i[n], o_j[n], o_d[n] = m, x, y, d
                    n += 1
    return o_f[:n].copy(), o_i[:n].copy(), o_j[:n].copy(), o_d[:n].copy()


@njit(cache=True, nogil=True)
def _grown(a, size):
    out = np.empty(size, a.dtype)
    for i in range(len(a)):
        out[i] = a[i]
    return out


_WARM = False


def warm_up() -> None:
    """Compile (or load from the cache) every kernel, on tiny inputs of the types the callers pass;
    once per process."""
    global _WARM
    if _WARM:
        return
    _WARM = True
    i64 = np.int64
    ab, iface, one = np.ones((2, 3)), np.array([1], i64), np.zeros(1, i64)
    l, inv, _ = band_factor(ab, iface)
    base, blocks, flat = interface_solve(ab, l, inv, iface, one, np.array([[0, 3]], i64))
    band_solve(l, inv, iface, blocks, flat, np.ones((1, 1)), np.ones(3))
    N = 2
    idx, c, f = np.empty(N, i64), np.empty(N, np.complex64), np.empty(N, np.float32)
    compose_step(c.copy(), c.copy(), f.copy(), c, c, f, c[:1], c[:1], f[:1])
    compose_step(c.copy(), c.copy(), f.copy(), c[:1], c[:1], f[:1], c, c, f)
    for edge in (np.zeros(1, XFORM), np.zeros(0, XFORM)):
        draw_entries(np.zeros(N, i64), np.zeros(1, ROW), np.zeros(1, ENTRY), np.zeros(1, XFORM), np.zeros(N),
                     np.zeros(N), edge, idx.copy(), c, c.copy(), f, c.copy(), c.copy(), f.copy(), idx, idx.copy())
    draw_paths(np.zeros(N, PAIR), np.zeros(N), np.zeros(1, XFORM), c, c.copy(), f, idx)
    best_sample(c, f, f, np.ones(1, np.bool_), np.float32(1), np.float32(1))
    uniform(np.random.default_rng(0), 5)
    i32 = np.zeros(1, np.int32)
    path_frames(i32, np.array([0, 1], i64), one, one, 0, 0, 0)
    unwrap_segments(np.zeros(2), np.array([0, 2], i64), np.empty(2))
    tf, st = np.zeros((1, 3), np.float32), np.zeros(1, np.int16)  # the transition table's arrays
    for forward in (True, False):
        path_rows(tf, st, one, 30.0, forward, np.zeros((1, 8), np.float32))
    cx, fl = np.ones(1, np.complex128), np.zeros(1)
    walk_transform(one, np.ones(1, np.bool_), one, one, one, one, one, one, cx, cx, cx, cx, cx, cx, cx, cx, fl, fl,
                   tf, st, 30.0)
    band_gram(np.zeros((1, 3), i64), np.ones((1, 3)), 3, 2)
    group_band(np.ones((3, 3)), np.zeros(3, i64), 1)
    band3, crow, cval = np.ones((3, 4)), np.array([0, 0], i64), np.array([1.0, -1.0])
    links, lo4 = np.array([0, 2], i64), np.array([-1.0, -1.0])
    time_pdas(band3, crow, np.array([1, 2], i64), cval, 1, np.ones(4), lo4, links, np.array([0, 2], i64),
              np.array([2, 2, 4, 4], i64), 2, 1e-12)
    th, c = np.zeros(3), np.zeros(3, np.complex128)
    for jac, gram in ((False, False), (True, False), (True, True)):
        spatial_within(th, c, th, c, th[:1], c[:1], np.ones(1, i64), np.ones(2), c[:2], 1.0, 1.0, 1.0, jac, gram,
                       np.zeros((7, 9)), rotations(th, th))
    pos, t, rot = np.zeros((2, 2, 3)), np.arange(2.0), np.zeros((2, 2, 4))
    forward_positions(np.ones(1, i64), np.zeros(2, i64), np.zeros(2, np.bool_), rot, pos)
    fade(rot, t, np.zeros(2, i64), rot.copy(), np.arange(2))
    qmul(rot, rot)
    table_xz, table_y = np.zeros((2, 2), np.complex128), np.zeros((2, 2))
    table_xz.setflags(write=False)  # as choreo.graph's per-database tables are
    table_y.setflags(write=False)
    place_poses(table_xz, table_y, np.zeros(2, i64), np.zeros(2, i64), pos, np.ones(2, np.complex128),
                np.zeros(2, np.complex128))
    ground_edit(pos, np.ones(2, np.complex128), np.zeros(2, np.complex128), pos.copy())
    ground_transforms(np.zeros((2, 3)), np.empty(2, np.complex128), np.empty(2, np.complex128))
    assembled_ground(np.zeros((2, 3)), one, np.array([2], i64), np.zeros(2, i64), one, np.array([2], i64),
                     np.ones(1, np.bool_), np.zeros((1, 3)), np.empty(2, i64), np.empty(2, np.bool_), np.empty((2, 3)))
    part_speeds(pos, np.zeros(1, i64), 0, t)
    planted_slides(pos, t, pos, t, np.zeros(1, i64), 0.2, 0.05)
    one = np.ones(1, i64)
    penetrations(np.zeros((1, 1, 3)), np.zeros(2, i64), np.ones(2, i64), np.zeros((2, 1), i64), np.zeros((2, 1)),
                 np.zeros((2, 2), i64), np.zeros((2, 2), i64), one - 1, one - 1, np.ones(1), np.ones(1), 0.0)
    z, r2, r3 = np.zeros(1, i64), np.arange(2, dtype=i64), np.arange(3, dtype=i64)
    arc_consistency(np.ones(2, np.bool_), np.zeros(2, np.bool_), z, z, one, r3, z, r2, z, z, r2, z, r3, np.zeros(2, i64))
