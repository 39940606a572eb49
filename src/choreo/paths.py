"""The transition table: connecting paths between event clips (paper §4, Figure 2b(ii)).

For every ordered pair of event clips ``(e_i, e_j)`` -- ``i == j`` included -- the table holds
up to :attr:`PathConfig.max_paths` paths through the idle part of the motion graph
(:mod:`choreo.graph`) that leave ``e_i`` at its last frame ``L_i`` and arrive at ``e_j``'s first
frame ``S_j`` within :attr:`PathConfig.time_limit`.  Paths with fewer *branches* (transitions
taken) come first: all paths with ``m`` branches are collected before any with ``m + 1``; when a
branch count offers more paths than there is room for, a seeded random subset is taken (the
paper's "collection of random connecting paths"); within a pair, paths are ordered by branches,
then duration.  A pair whose shortest path takes too long is empty.

A path is the sequence of transitions it takes: starting at ``L_i`` the character plays frames
naturally (``f -> f + 1``) up to a transition's source, jumps to its destination, and so on; it
ends on ``S_j`` reached by a transition or naturally.  Every frame strictly between ``L_i`` and
``S_j`` is an alive idle frame; a direct transition (or natural step) ``L_i -> S_j`` is a path
with no idle frame.

What each path carries (``T_{i,j}`` and ``t_{i,j}`` of the paper's Table 1):

- ``t`` -- the number of frame steps from ``L_i`` to ``S_j`` divided by the frame rate (s); the
  expanded path has ``t * fps + 1`` frames, ``L_i`` first and ``S_j`` last.
- ``(dx, dz, dtheta)`` -- the ground frame at ``S_j`` expressed in the ground frame at ``L_i``
  (:func:`choreo.ground.relative`): ``dz`` metres forward, ``dx`` metres to the character's left,
  ``dtheta`` radians of heading change (positive from forward towards left, i.e. about +Y).  The
  ground trajectory follows each stretch of natural frames and, across a transition ``a -> b``,
  continues from frame ``a``'s successor: frame ``b``'s ground frame is aligned onto
  ``successor_ground[a]`` (frame ``a + 1``'s, extrapolated past a take end; see
  :func:`choreo.graph.successor_ground`).  With ``T_i = relative(g(S_i), g(L_i))`` for a clip,
  a chain ``e_i``, path, ``e_j`` places ``e_j``'s start at ``g(S_i) o T_i o T_{i,j}``.

Search.  One bounded multi-target search per source clip, layer by layer in the number of
branches; partial paths live in flat arrays (frame, elapsed frames, accumulated 2-D transform,
back-pointer).  A partial path at frame ``f`` can take any transition whose source lies on the
natural run ahead of it within the remaining time -- a contiguous range of the source-sorted
transitions, found by ``searchsorted``.  Partial paths that cannot reach any target still
short of paths in time with the branches left are dropped.  The bound is a table, computed once
by dynamic programming over the compressed graph whose nodes are *segments* (maximal runs of idle
frames entered only at their first frame and branching only at their last): the fewest frames from
each segment to each target using at most ``b`` more transitions, for every ``b`` up to
:attr:`PathConfig.max_branches`.

Storage: flat arrays, CSR-style (:class:`PathTable`), cached with :mod:`choreo.cache`.
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from . import cache
from .graph import MotionGraph, successor_ground_of
from .ground import Transform2D, compose, from_ground, inverse, to_ground

FORMAT_VERSION = 5


@dataclass(frozen=True)
class PathConfig:
    """Parameters of :func:`build_paths`."""

    time_limit: float = 4.0  # s; paper §4: "the time limit is set to four seconds"
    max_paths: int = 300  # per ordered pair; paper §4: "we picked up to 300 paths"
    #: Most transitions on one path.  Paths with few branches come first anyway; on the default
    #: database (measured) ~96 % of the table has at most 5.
    max_branches: int = 8
    #: Partial paths kept per branch count for one source clip.  Beyond it those needing the fewest
    #: further branches to reach a clip still short of paths are kept (ties: seeded random), and
    #: the source's :attr:`PathTable.complete_below` says from which branch count on the listed
    #: paths are a sample of what the kept partial paths reach rather than all there are.
    #: Measured on the default database: 10k -> ~0.5 s per source, every path with <= 2 branches
    #: found; 100k -> ~2 s per source for little gain.
    max_states: int = 10_000
    #: Seed of the random choices (among equally branched paths when there are more than room,
    #: among equally promising partial paths when capped); each source clip draws from
    #: ``default_rng([seed, L_i])``, so the table does not depend on ``workers``.
    seed: int = 0
    #: Processes searching source clips in parallel (forked, Linux only; 1 = this process).
    workers: int = 2

    def __post_init__(self) -> None:
        if (not self.time_limit > 0 or self.max_paths < 1 or self.max_branches < 0 or self.max_states < 1
                or self.workers < 1):
            raise ValueError(
                f"PathConfig: time_limit must be > 0 s, max_paths >= 1, max_branches >= 0, max_states >= 1 and "
                f"workers >= 1 (got {self.time_limit}, {self.max_paths}, {self.max_branches}, {self.max_states}, "
                f"{self.workers})")


class Expanded(NamedTuple):
    """One path as frames: ``frames (n,)`` from ``L_i`` to ``S_j``; ``jumps (m,)`` positions ``k``
    where ``frames[k]`` follows a transition (``frames[k - 1] -> frames[k]``), for blending."""

    frames: np.ndarray
    jumps: np.ndarray


@dataclass(frozen=True, eq=False)
class PathTable:
    """All connecting paths (C clips, P paths, E graph transitions).

    ==================  ===========  ==========================================================
    ``clip_first``      ``(C,)``     ``S_j``, first frame of each clip
    ``clip_last``       ``(C,)``     ``L_i``, last frame of each clip
    ``pair_ptr``        ``(C*C+1,)`` paths of pair ``(i, j)`` are ``pair_ptr[i*C+j]:pair_ptr[i*C+j+1]``
    ``branches``        ``(P,)``     transitions taken by each path
    ``steps``           ``(P,)``     frame steps from ``L_i`` to ``S_j`` (duration ``steps / fps``)
    ``transform``       ``(P, 3)``   ``(dx, dz, dtheta)``: ``S_j``'s ground frame in ``L_i``'s (m, m, rad)
    ``trans_ptr``       ``(P+1,)``   path ``p``'s transitions are ``trans[trans_ptr[p]:trans_ptr[p+1]]``
    ``trans``           ``(sum,)``   indices into ``trans_src/trans_dst``, in the order taken
    ``trans_src/dst``   ``(E,)``     the graph's transitions (frames), copied so a table stands alone
    ``complete_below``  ``(C,)``     from clip ``i``, every path with fewer branches than this was found
                                     (up to ``max_paths``); ``max_branches + 1`` when nothing was capped
    ==================  ===========  ==========================================================
    """

    fps: float
    time_limit: float
    max_paths: int
    max_branches: int
    clip_first: np.ndarray
    clip_last: np.ndarray
    pair_ptr: np.ndarray
    branches: np.ndarray
    steps: np.ndarray
    transform: np.ndarray
    trans_ptr: np.ndarray
    trans: np.ndarray
    trans_src: np.ndarray
    trans_dst: np.ndarray
    complete_below: np.ndarray
    build_seconds: float = field(default=0.0, compare=False)

    _ARRAYS = ("clip_first", "clip_last", "pair_ptr", "branches", "steps", "transform", "trans",
               "trans_src", "trans_dst", "complete_below")  # trans_ptr is the running sum of branches
    _SCALARS = ("fps", "time_limit", "max_paths", "max_branches", "build_seconds")

    @property
    def n_clips(self) -> int:
        return int(len(self.clip_first))

    @property
    def n_paths(self) -> int:
        return int(len(self.branches))

    def paths(self, i: int, j: int) -> slice:
        """Path indices (a slice) of pair ``(i, j)``: end of clip ``i`` to start of clip ``j``."""
        C = self.n_clips
        if not (0 <= i < C and 0 <= j < C):
            raise IndexError(f"clip pair ({i}, {j}) outside 0..{C - 1}")
        k = i * C + j
        return slice(int(self.pair_ptr[k]), int(self.pair_ptr[k + 1]))

    def count(self, i: int, j: int) -> int:
        s = self.paths(i, j)
        return s.stop - s.start

    @property
    def counts(self) -> np.ndarray:
        """Paths per pair ``(C, C)``."""
        return np.diff(self.pair_ptr).reshape(self.n_clips, self.n_clips)

    def durations(self, i: int, j: int) -> np.ndarray:
        """``t_{i,j}`` of every path of the pair, seconds ``(n,)``."""
        return self.steps[self.paths(i, j)] / self.fps

    def transforms(self, i: int, j: int) -> np.ndarray:
        """``T_{i,j}`` of every path of the pair as ``(n, 3)`` ``(dx, dz, dtheta)`` (m, m, rad)."""
        return self.transform[self.paths(i, j)].astype(np.float64)

    def transforms2d(self, i: int, j: int) -> Transform2D:
        """``T_{i,j}`` as :class:`choreo.ground.Transform2D` ``(n,)`` for composition."""
        return from_ground(self.transforms(i, j))

    def expand(self, i: int, j: int, k: int) -> Expanded:
        """Frames of the ``k``-th path of pair ``(i, j)`` (``L_i`` ... ``S_j``) and its jump positions."""
        s = self.paths(i, j)
        if not 0 <= k < s.stop - s.start:
            raise IndexError(f"pair ({i}, {j}) has {s.stop - s.start} paths, no path {k}")
        from . import kernels  # (numba: not imported with this module)

        frames, jumps = kernels.path_frames(self.trans, self.trans_ptr, self.trans_src, self.trans_dst,
                                            s.start + k, int(self.clip_last[i]), int(self.clip_first[j]))
        return Expanded(frames, jumps)

    def summary(self) -> dict[str, Any]:
        """Figures for ``choreo db info``: pairs with at least one path, paths per pair (mean over
        those pairs, max), shortest and longest duration (s), mean branches, total paths, sources
        whose search was capped, share of paths with at least ``complete_below`` branches (listed
        from a capped search), build time."""
        counts = np.diff(self.pair_ptr)
        nz = counts[counts > 0]
        dur = self.steps / self.fps if self.n_paths else np.zeros(0)
        return {
            "clips": self.n_clips,
            "pairs": int(len(counts)),
            "pairs_with_paths": int(len(nz)),
            "paths": self.n_paths,
            "mean_paths_per_pair": round(float(nz.mean()), 2) if len(nz) else 0.0,
            "max_paths_per_pair": int(nz.max()) if len(nz) else 0,
            "shortest_s": round(float(dur.min()), 3) if len(dur) else None,
            "longest_s": round(float(dur.max()), 3) if len(dur) else None,
            "mean_branches": round(float(self.branches.mean()), 2) if self.n_paths else None,
            "time_limit_s": self.time_limit,
            "max_paths": self.max_paths,
            "sources_truncated": int((self.complete_below < self.max_branches + 1).sum()),
            "paths_beyond_complete": round(float(self._beyond_complete().mean()), 4) if self.n_paths else 0.0,
            "build_seconds": round(float(self.build_seconds), 2),
        }

    def _beyond_complete(self) -> np.ndarray:
        """``(P,)`` bool: the path has at least ``complete_below`` of its source branches."""
        source = np.repeat(np.arange(self.n_clips), np.diff(self.pair_ptr[::self.n_clips]) if self.n_clips else 0)
        return self.branches >= self.complete_below[source]

    def to_arrays(self) -> dict[str, np.ndarray]:
        out = {k: np.asarray(getattr(self, k)) for k in self._ARRAYS}
        out.update({k: np.asarray(getattr(self, k)) for k in self._SCALARS})
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "PathTable":
        """Inverse of :meth:`to_arrays`; checks shapes and offsets (``ValueError`` naming the problem)."""
        missing = [k for k in cls._ARRAYS + cls._SCALARS if k not in arrays]
        if missing:
            raise ValueError(f"path table arrays missing: {missing}")
        kw: dict[str, Any] = {k: np.asarray(arrays[k]) for k in cls._ARRAYS}
        kw["trans_ptr"] = np.concatenate([[0], np.cumsum(kw["branches"], dtype=np.int64)])
        for k in cls._SCALARS:
            v = np.asarray(arrays[k])
            if v.shape != ():
                raise ValueError(f"path table scalar {k!r} has shape {v.shape}")
            kw[k] = v.item()
        t = cls(**kw)
        C, P = t.n_clips, t.n_paths
        bad = []
        if len(t.clip_last) != C or len(t.complete_below) != C or len(t.pair_ptr) != C * C + 1:
            bad.append("clip arrays disagree in length")
        if len(t.steps) != P or t.transform.shape != (P, 3) or len(t.trans_ptr) != P + 1:
            bad.append("per-path arrays disagree in length")
        if len(t.pair_ptr) and (t.pair_ptr[0] != 0 or t.pair_ptr[-1] != P or np.any(np.diff(t.pair_ptr) < 0)):
            bad.append("pair offsets are not a partition of the paths")
        if np.any(t.branches < 0) or t.trans_ptr[-1] != len(t.trans):
            bad.append("branch counts do not add up to the transition lists")
        if len(t.trans) and (t.trans.min() < 0 or t.trans.max() >= len(t.trans_src)):
            bad.append("transition indices out of range")
        if bad:
            raise ValueError("path table arrays are inconsistent: " + "; ".join(bad))
        return t


# ---------------------------------------------------------------------------- preparation
@dataclass(frozen=True)
class _Prepared:
    """Everything the per-source searches share (frames N, transitions E, segments S, targets K)."""

    limit: int  # frames
    run_end: np.ndarray  # (N,) last frame of the idle run through f (idle alive frames)
    after_slot: np.ndarray  # (N,) target slot reached naturally after f's run, -1 none
    seg_of: np.ndarray  # (N,) segment of an idle alive frame, -1 otherwise
    tsrc: np.ndarray  # (E,) sorted
    tdst: np.ndarray  # (E,)
    tdst_idle: np.ndarray  # (E,) bool
    tdst_slot: np.ndarray  # (E,) slot, -1 when dst is idle
    tseg: np.ndarray  # (E,) segment of an idle dst, -1 otherwise
    jump: Transform2D  # (E,) succ(src) o g(dst)^-1
    succ_src: Transform2D  # (E,) succ(src)
    slot_frame: np.ndarray  # (K,) S frames
    slot_ground: Transform2D  # (K,)
    tau: np.ndarray  # (B+1, K, S) fewest frames from a segment's start to a slot with <= b branches
    natural: np.ndarray  # (N,) graph.natural
    idle_alive: np.ndarray  # (N,)
    ground: Transform2D  # (N,)


def _prepare(graph: MotionGraph, ground: np.ndarray, config: PathConfig) -> _Prepared:
    N = graph.n_frames
    limit = int(np.floor(config.time_limit * graph.fps + 1e-9))
    ai = graph.alive & graph.idle
    nat = graph.natural
    cont = np.zeros(N, bool)  # f -> f + 1 stays on an idle run
    cont[:-1] = ai[:-1] & nat[:-1] & ai[1:]
    brk = ai & ~cont
    idx = np.where(brk, np.arange(N), N)
    run_end = np.minimum.accumulate(idx[::-1])[::-1]
    run_end = np.where(ai, run_end, -1)
    # target slots: unique first frames of alive clips
    # targets: clips in the graph, and terminal clips (entered, never left: a scene's last event)
    alive_clips = np.flatnonzero(graph.clip_alive | graph.clip_terminal)
    slot_frame = np.unique(graph.clip_start[alive_clips])
    slot_of_frame = np.full(N, -1, np.int64)
    slot_of_frame[slot_frame] = np.arange(len(slot_frame))
    after_slot = np.full(N, -1, np.int64)
    af = np.flatnonzero(ai)
    ends = run_end[af]
    nxt_ok = nat[ends] & (ends + 1 < N)
    after_slot[af[nxt_ok]] = slot_of_frame[ends[nxt_ok] + 1]
    tsrc, tdst = graph.src, graph.dst
    tdst_idle = ai[tdst]
    tdst_slot = np.where(tdst_idle, -1, slot_of_frame[tdst])
    g_all = from_ground(ground)
    succ = from_ground(successor_ground_of(ground, graph.take_start, graph.take_stop, tsrc))
    jump = compose(succ, inverse(Transform2D(g_all.r[tdst], g_all.p[tdst])))
    # segments: cut before run starts and transition targets, after transition sources
    start = np.zeros(N, bool)
    start[af] = True
    start[1:] &= ~cont[:-1]
    start[tdst[tdst_idle]] = True
    src_idle = tsrc[ai[tsrc]]
    after_src = src_idle + 1
    after_src = after_src[(after_src < N)]
    after_src = after_src[cont[after_src - 1]]
    start[after_src] = True
    start &= ai
    seg_start = np.flatnonzero(start)
    seg_of = np.full(N, -1, np.int64)
    seg_of[ai] = np.cumsum(start)[ai] - 1
    tau = _branch_budget_times(seg_start, run_end, after_slot, seg_of, tsrc, tdst, ai, tdst_slot, len(slot_frame),
                               limit, config.max_branches)
    tseg = np.where(tdst_idle, seg_of[tdst], -1)
    return _Prepared(limit, run_end, after_slot, seg_of, tsrc, tdst, tdst_idle, tdst_slot, tseg, jump, succ,
                     slot_frame, Transform2D(g_all.r[slot_frame], g_all.p[slot_frame]), tau, nat, ai, g_all)


_INF = np.iinfo(np.uint16).max


def _branch_budget_times(seg_start, run_end, after_slot, seg_of, tsrc, tdst, idle_alive, tdst_slot, K, limit,
                         max_branches) -> np.ndarray:
    """``tau[b, k, s]``: fewest frames from entering segment ``s`` (at its first frame) to arriving at
    target slot ``k`` using at most ``b`` transitions; ``_INF`` when over the time limit.

    ``tau[0]``: the natural run ahead ends on the slot's frame.  ``tau[b] = min(tau[b-1], min over
    transitions x leaving the run at or after the segment of (src_x + 1 - start) + tau[b-1][dst_x])``,
    where the inner minimum is a suffix minimum over the run's transitions sorted by source.
    """
    S = len(seg_start)
    tau = np.full((max_branches + 1, K, S), _INF, np.uint16)
    if S == 0 or K == 0:
        return tau
    nat_slot = after_slot[seg_start]
    has = nat_slot >= 0
    t0 = run_end[seg_start] + 1 - seg_start
    ok = has & (t0 <= limit)
    tau[0, nat_slot[ok], np.flatnonzero(ok)] = t0[ok]
    xi = np.flatnonzero(idle_alive[tsrc])  # transitions leaving idle frames, sorted by source
    if len(xi) == 0:
        tau[1:] = tau[0]
        return tau
    src = tsrc[xi]
    group = np.cumsum(np.concatenate([[True], run_end[src[1:]] != run_end[src[:-1]]])) - 1
    to_idle = idle_alive[tdst[xi]]
    dseg = np.where(to_idle, seg_of[tdst[xi]], 0)
    dslot = np.where(to_idle, -1, tdst_slot[xi])
    first = np.searchsorted(src, seg_start)  # first transition at or after each segment's start
    in_run = (first < len(src))
    in_run[in_run] = src[first[in_run]] <= run_end[seg_start[in_run]]
    # offsets per run make a reversed running minimum stop at run boundaries: a later run's values
    # (absolute frames up to N + limit) sit higher than anything in an earlier run
    spacing = float(len(idle_alive) + 2 * limit + 10)
    offset = group.astype(np.float64) * spacing
    base = (src + 1).astype(np.float64) + offset  # (E,)
    idle_cols = np.flatnonzero(to_idle)
    slot_cols = np.flatnonzero(~to_idle & (dslot >= 0))
    other_cols = np.flatnonzero(~to_idle & (dslot < 0))
    segs = np.flatnonzero(in_run)
    gather_at = first[segs]
    shift = offset[gather_at] + seg_start[segs]
    chunk = 16  # slots per pass, so the (chunk, E) work arrays stay in cache
    for b in range(1, max_branches + 1):
        for k0 in range(0, K, chunk):
            k1 = min(K, k0 + chunk)
            prev = tau[b - 1, k0:k1].astype(np.float64)
            prev[prev >= _INF] = np.inf
            v = np.empty((k1 - k0, len(src)))
            v[:, idle_cols] = prev[:, dseg[idle_cols]] + base[idle_cols]
            v[:, slot_cols] = np.inf
            v[:, other_cols] = np.inf
            mine = (dslot[slot_cols] >= k0) & (dslot[slot_cols] < k1)
            v[dslot[slot_cols[mine]] - k0, slot_cols[mine]] = base[slot_cols[mine]]
            suffix = np.minimum.accumulate(v[:, ::-1], axis=1)[:, ::-1]
            cand = suffix[:, gather_at] - shift
            cur = tau[b - 1, k0:k1].astype(np.float64)
            cur[:, segs] = np.minimum(cur[:, segs], np.where(cand <= limit, cand, _INF))
            tau[b, k0:k1] = cur.astype(np.uint16)
        if np.array_equal(tau[b], tau[b - 1]):  # nothing new with one more branch: nor with more
            tau[b + 1:] = tau[b]
            break
    return tau


# ---------------------------------------------------------------------------- per-source search
class _Found(NamedTuple):
    slot: np.ndarray  # (n,)
    branches: np.ndarray  # (n,)
    steps: np.ndarray  # (n,)
    transform: np.ndarray  # (n, 3)
    trans_ptr: np.ndarray  # (n + 1,)
    trans: np.ndarray  # (sum,)
    complete_below: int  # every path with fewer branches was found


_SHARED: tuple[_Prepared, PathConfig] | None = None  # what forked workers search with


def _search_chunk(Ls: list[int]) -> list[tuple[int, _Found]]:
    prep, config = _SHARED
    return [(L, _search(prep, L, config, np.random.default_rng([config.seed, L]))) for L in Ls]


def _search_all(prep: _Prepared, Ls: list[int], config: PathConfig) -> dict[int, _Found]:
    """:func:`_search` from every source frame, in ``config.workers`` forked processes if allowed."""
    global _SHARED
    workers = min(config.workers, len(Ls))
    if workers <= 1 or sys.platform != "linux":
        return {L: _search(prep, L, config, np.random.default_rng([config.seed, L])) for L in Ls}
    chunks = [Ls[k::4 * workers] for k in range(4 * workers)]
    _SHARED = (prep, config)
    try:
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
            return dict(pair for part in pool.map(_search_chunk, [c for c in chunks if c]) for pair in part)
    finally:
        _SHARED = None


def _search(prep: _Prepared, L: int, config: PathConfig, rng: np.random.Generator) -> _Found:
    """All connecting paths from frame ``L`` (a clip's last frame) to every target slot."""
    K = len(prep.slot_frame)
    limit = prep.limit
    filled = np.zeros(K, np.int64)  # paths chosen per slot
    full = np.zeros(K, bool)
    complete_below = config.max_branches + 1
    # layer arrays: frame, last frame transitions may leave from, elapsed, transform, parent, transition
    gL = Transform2D(prep.ground.r[L:L + 1], prep.ground.p[L:L + 1])
    A0 = inverse(gL)
    f = [L]; end = [L]; t = [0]
    if prep.natural[L] and L + 1 < len(prep.idle_alive) and prep.idle_alive[L + 1]:
        f.append(L + 1); end.append(int(prep.run_end[L + 1])); t.append(1)
    f, end, t = (np.array(v, dtype=np.int64) for v in (f, end, t))
    layer = {"f": f, "end": end, "t": t, "Ar": np.repeat(A0.r, len(f)), "Ap": np.repeat(A0.p, len(f)),
             "parent": np.full(len(f), -1, np.int64), "trans": np.full(len(f), -1, np.int64)}
    layers = [layer]
    # arrivals with the branch count about to be decided: (slot, steps, parent, trans)
    pending = _empty_arrivals()
    if prep.natural[L] and L + 1 < len(prep.idle_alive) and not prep.idle_alive[L + 1]:
        k = np.flatnonzero(prep.slot_frame == L + 1)
        if len(k):  # L + 1 is the first frame of a clip: a 0-branch, 1-step path from the L state
            pending = {"slot": k, "steps": np.ones(1, np.int64), "parent": np.zeros(1, np.int64),
                       "trans": np.full(1, -1, np.int64)}
    chosen: list[dict] = []
    B = config.max_branches

    bounds: dict[int, np.ndarray] = {}

    def bound(budget: int) -> np.ndarray:
        """Fewest frames from each segment to any slot still short of paths, ``budget`` branches."""
        if budget not in bounds:
            if (~full).any():
                bounds[budget] = prep.tau[budget][~full].min(axis=0).astype(np.int64)
            else:
                bounds[budget] = np.full(prep.tau.shape[2], _INF, np.int64)
        return bounds[budget]

    for m in range(config.max_branches + 1):
        L_ = layers[m]
        # natural arrivals of the current layer (m branches)
        slot = np.where(L_["f"] == L, -1, prep.after_slot[L_["f"]]) if len(L_["f"]) else np.zeros(0, np.int64)
        ok = slot >= 0
        st = L_["t"] + prep.run_end[np.maximum(L_["f"], 0)] + 1 - L_["f"]
        ok &= st <= limit
        ok[ok] &= ~full[slot[ok]]
        ii = np.flatnonzero(ok)
        arr = _cat_arrivals(pending, {"slot": slot[ii], "steps": st[ii], "parent": ii,
                                      "trans": np.full(len(ii), -1, np.int64)})
        if len(arr["slot"]):
            pick = _choose(arr, filled, config.max_paths, rng)
            sel = {k: v[pick] for k, v in arr.items()}
            # transforms of the chosen only: by a transition, A(parent in layer m-1) o succ(src);
            # naturally, A(parent in layer m) o g(S)
            by_x = sel["trans"] >= 0
            Tr = np.empty(len(pick), complex)
            Tp = np.empty(len(pick), complex)
            if by_x.any():
                P_ = layers[m - 1]
                q, xq = sel["parent"][by_x], sel["trans"][by_x]
                T = compose(Transform2D(P_["Ar"][q], P_["Ap"][q]), Transform2D(prep.succ_src.r[xq], prep.succ_src.p[xq]))
                Tr[by_x], Tp[by_x] = T.r, T.p
            if (~by_x).any():
                q, sq = sel["parent"][~by_x], sel["slot"][~by_x]
                T = compose(Transform2D(L_["Ar"][q], L_["Ap"][q]), Transform2D(prep.slot_ground.r[sq], prep.slot_ground.p[sq]))
                Tr[~by_x], Tp[~by_x] = T.r, T.p
            sel["Tr"], sel["Tp"] = Tr, Tp
            sel["branches"] = np.full(len(pick), m, np.int64)
            sel["layer"] = m
            chosen.append(sel)
            np.add.at(filled, sel["slot"], 1)
            newly = filled >= config.max_paths
            if np.any(newly != full):
                bounds.clear()
            full = newly
        if full.all() or m == config.max_branches or len(L_["f"]) == 0:
            break
        # expand: every useful transition on the run ahead within the remaining time.  Useful: into
        # a clip start still short of paths, or onto idle frames from which such a clip can still
        # be reached in time with the branches left after it.
        budget = B - m - 1
        useful = np.flatnonzero(((prep.tdst_slot >= 0) & ~full[np.maximum(prep.tdst_slot, 0)])
                                | (prep.tdst_idle & (bound(budget)[np.maximum(prep.tseg, 0)] < limit)))
        usrc = prep.tsrc[useful]
        f, t = L_["f"], L_["t"]
        last_ok = np.minimum(L_["end"], f + (limit - t) - 1)
        lo = np.searchsorted(usrc, f, "left")
        hi = np.searchsorted(usrc, last_ok, "right")
        cnt = np.maximum(hi - lo, 0)
        total = int(cnt.sum())
        parent = np.repeat(np.arange(len(f)), cnt)
        x = useful[np.repeat(lo - (np.cumsum(cnt) - cnt), cnt) + np.arange(total)]
        nt = (t - f + 1)[parent] + prep.tsrc[x]  # elapsed frames on arriving at the destination
        # arrivals by a transition into a clip start: m + 1 branches
        to_slot = prep.tdst_slot[x]
        ai_ = np.flatnonzero(to_slot >= 0)
        pending = {"slot": to_slot[ai_], "steps": nt[ai_], "parent": parent[ai_], "trans": x[ai_]}
        # new partial paths on idle frames that can still reach a slot short of paths in time with
        # the branches left; the fewest further branches needed ranks them when there are too many
        si = np.flatnonzero(to_slot < 0)
        seg = prep.tseg[x[si]]
        keep = nt[si] + bound(budget)[seg] <= limit
        si, seg = si[keep], seg[keep]
        if len(si) > config.max_states:
            # keep those that can make it with the fewest further branches r: all with a smaller r,
            # a seeded random share of the r at which the count passes max_states
            taken = np.zeros(len(si), bool)
            for r in range(budget + 1):
                ok_r = (nt[si] + bound(r)[seg] <= limit) & ~taken
                room = config.max_states - int(taken.sum())
                n_r = int(ok_r.sum())
                if n_r >= room:
                    taken[rng.choice(np.flatnonzero(ok_r), room, replace=False)] = True
                    # states needing fewer than r more branches are all kept: every path with
                    # fewer than m + 1 + r branches still gets found
                    complete_below = min(complete_below, m + 1 + r)
                    break
                taken |= ok_r
            si = si[taken]
        d = prep.tdst[x[si]]
        ps = parent[si]
        An = compose(Transform2D(L_["Ar"][ps], L_["Ap"][ps]), Transform2D(prep.jump.r[x[si]], prep.jump.p[x[si]]))
        layers.append({"f": d, "end": prep.run_end[d], "t": nt[si], "Ar": An.r, "Ap": An.p,
                       "parent": ps, "trans": x[si]})
        if len(si) == 0 and len(ai_) == 0:
            break
    return _collect(chosen, layers, complete_below)


def _empty_arrivals() -> dict:
    z = np.zeros(0, np.int64)
    return {"slot": z, "steps": z, "parent": z, "trans": z}


def _cat_arrivals(a: dict, b: dict) -> dict:
    """Arrivals ``a`` (from transitions of the previous layer) then ``b``; parents are tagged so
    that :func:`_collect` knows which layer they point into: ``a``'s into layer m-1 (trans >= 0),
    ``b``'s into layer m (trans == -1)."""
    return {k: np.concatenate([a[k], b[k]]) for k in a}


def _choose(arr: dict, filled: np.ndarray, max_paths: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of arrivals to keep: all of a slot's when they fit, else a seeded random subset."""
    slot = arr["slot"]
    shuffled = rng.permutation(len(slot))
    key = slot[shuffled].astype(np.int16 if len(filled) < 2**15 else np.int64)
    order = shuffled[np.argsort(key, kind="stable")]  # by slot, random within a slot
    s_sorted = slot[order]
    starts = np.searchsorted(s_sorted, s_sorted, "left")
    rank = np.arange(len(order)) - starts
    room = max_paths - filled[s_sorted]
    return np.sort(order[rank < room])


def _collect(chosen: list[dict], layers: list[dict], complete_below: int) -> _Found:
    """Transition sequences of the chosen arrivals, by walking back-pointers through the layers."""
    if not chosen:
        z = np.zeros(0, np.int64)
        return _Found(z, z, z, np.zeros((0, 3)), np.zeros(1, np.int64), z, complete_below)
    slots, branches, steps, Ts, seqs_ptr, seqs = [], [], [], [], [], []
    for sel in chosen:
        m = sel["layer"]
        n = len(sel["slot"])
        by_trans = sel["trans"] >= 0  # arrived by a transition from layer m-1, else naturally from layer m
        # columns: transitions taken, m per path, filled from the last backwards
        seq = np.full((n, m), -1, np.int64)
        cur = sel["parent"].copy()
        lay = np.where(by_trans, m - 1, m)
        col = np.full(n, m - 1)
        if m:
            seq[by_trans, m - 1] = sel["trans"][by_trans]
            col[by_trans] = m - 2
        for level in range(m, 0, -1):
            here = lay == level
            if here.any():
                seq[here, col[here]] = layers[level]["trans"][cur[here]]
                cur[here] = layers[level]["parent"][cur[here]]
                col[here] -= 1
                lay[here] -= 1
        slots.append(sel["slot"])
        branches.append(sel["branches"])
        steps.append(sel["steps"])
        Ts.append(to_ground(Transform2D(sel["Tr"], sel["Tp"])))
        seqs.append(seq.reshape(-1))
        seqs_ptr.append(np.full(n, m))
    slot = np.concatenate(slots)
    br = np.concatenate(branches)
    stp = np.concatenate(steps)
    T = np.concatenate(Ts)
    lens = np.concatenate(seqs_ptr)
    flat = np.concatenate(seqs)
    ptr = np.concatenate([[0], np.cumsum(lens)])
    order = np.lexsort((stp, br, slot))
    new_lens = lens[order]
    new_ptr = np.concatenate([[0], np.cumsum(new_lens)])
    gather = np.repeat(ptr[:-1][order], new_lens) + (np.arange(new_ptr[-1]) - np.repeat(new_ptr[:-1], new_lens))
    return _Found(slot[order], br[order], stp[order], T[order], new_ptr, flat[gather], complete_below)


# ---------------------------------------------------------------------------- the table
def build_paths(graph: MotionGraph, ground: np.ndarray, config: PathConfig = PathConfig()) -> PathTable:
    """The transition table of ``graph``; ``ground (N, 3)`` is the database's ground frames."""
    t0 = time.perf_counter()
    ground = np.asarray(ground, dtype=float)
    if ground.shape != (graph.n_frames, 3):
        raise ValueError(f"ground frames have shape {ground.shape}, the graph has {graph.n_frames} frames")
    prep = _prepare(graph, ground, config)
    C = len(graph.clip_start)
    clip_first = np.asarray(graph.clip_start, np.int64)
    clip_last = np.asarray(graph.clip_stop, np.int64) - 1
    slot_of_clip = np.searchsorted(prep.slot_frame, clip_first)
    targets = graph.clip_alive | graph.clip_terminal
    slot_of_clip = np.where(targets & (slot_of_clip < len(prep.slot_frame)), slot_of_clip, -1)
    results = _search_all(prep, [int(L) for L in np.unique(clip_last[graph.clip_alive])], config)
    counts = np.zeros((C, C), np.int64)
    parts = []  # (i, j, indices into that source's result)
    complete_below = np.full(C, config.max_branches + 1, np.int64)
    for i in range(C):
        if not graph.clip_alive[i]:
            continue
        res = results[int(clip_last[i])]
        complete_below[i] = res.complete_below
        lo = np.searchsorted(res.slot, np.arange(len(prep.slot_frame)), "left")
        hi = np.searchsorted(res.slot, np.arange(len(prep.slot_frame)), "right")
        for j in np.flatnonzero(slot_of_clip >= 0):
            s = slot_of_clip[j]
            counts[i, j] = hi[s] - lo[s]
            if hi[s] > lo[s]:
                parts.append((i, int(j), res, int(lo[s]), int(hi[s])))
    pair_ptr = np.concatenate([[0], np.cumsum(counts.reshape(-1))]).astype(np.int64)
    if parts:
        branches = np.concatenate([r.branches[a:b] for _, _, r, a, b in parts])
        steps = np.concatenate([r.steps[a:b] for _, _, r, a, b in parts])
        transform = np.concatenate([r.transform[a:b] for _, _, r, a, b in parts])
        trans = np.concatenate([r.trans[r.trans_ptr[a]:r.trans_ptr[b]] for _, _, r, a, b in parts])
    else:
        branches = steps = trans = np.zeros(0, np.int64)
        transform = np.zeros((0, 3))
    trans_ptr = np.concatenate([[0], np.cumsum(branches)]).astype(np.int64)
    return PathTable(
        fps=float(graph.fps), time_limit=float(config.time_limit), max_paths=int(config.max_paths),
        clip_first=clip_first, clip_last=clip_last, pair_ptr=pair_ptr,
        branches=branches.astype(np.int8 if config.max_branches < 128 else np.int32),
        steps=steps.astype(np.int16 if prep.limit < 2**15 else np.int32), transform=transform.astype(np.float32),
        trans_ptr=trans_ptr,
        trans=trans.astype(np.int32), trans_src=np.asarray(graph.src, np.int64),
        trans_dst=np.asarray(graph.dst, np.int64), complete_below=complete_below, max_branches=int(config.max_branches),
        build_seconds=time.perf_counter() - t0,
    )


def paths_key(graph_key: str, config: PathConfig = PathConfig()) -> str:
    """Cache key: the graph's key, the configuration (not ``workers``: the table does not depend on
    it) and the format version."""
    params = {k: v for k, v in asdict(config).items() if k != "workers"}
    return cache.digest("paths", FORMAT_VERSION, graph_key, params)


def load_or_build_paths(db, graph: MotionGraph, graph_key: str, cache_dir: Path,
                        config: PathConfig = PathConfig(), rebuild: bool = False) -> tuple[PathTable, dict[str, Any]]:
    """The cached table for ``graph`` (identified by ``graph_key``, see
    :func:`choreo.graph.graph_key`) if valid, else a fresh build (then cached).  ``report`` as in
    :func:`choreo.graph.load_or_build_graph`."""
    key = paths_key(graph_key, config)
    report: dict[str, Any] = {"key": key}
    if not rebuild:
        try:
            arrays, _ = cache.load(cache_dir, "paths", key, FORMAT_VERSION, PathTable._ARRAYS)
            table = PathTable.from_arrays(arrays)
            if table.n_clips != len(graph.clip_start) or len(table.trans_src) != graph.n_transitions:
                raise cache.CacheError("path table cache does not match the motion graph")
            report["status"] = "loaded"
            return table, report
        except FileNotFoundError:
            pass
        except (cache.CacheError, ValueError) as e:
            report["cache_problem"] = str(e)
    table = build_paths(graph, db.ground, config)
    cache.save(cache_dir, "paths", key, FORMAT_VERSION, table.to_arrays(),
               {"config": asdict(config), "summary": table.summary()})
    cache.prune(cache_dir, "paths", key)
    report["status"] = "built"
    return table, report
