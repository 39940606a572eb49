"""The motion graph over the database frames (paper §3, after Lee, Chai et al. 2002).

Nodes are frames of the database's one frame axis; edges are integer pairs ``a -> b`` meaning
"after frame ``a`` play frame ``b``".  Two kinds:

- *natural* edges ``i -> i + 1`` inside a take (:attr:`MotionGraph.natural` says where one
  exists in the pruned graph);
- *transitions* ``src[e] -> dst[e]`` with a cost, found where frame ``b`` is a good stand-in
  for the frame that naturally follows ``a``.

Which frames may branch.  Event clips are played whole: a transition leaves from an idle frame
or from a clip's last frame, and lands on an idle frame or a clip's first frame; a clip is
entered only at its first frame and left only at its last (naturally or by a transition).
Synthetic takes hold just their clip, so they are reached and left through transitions only.

Distance (:func:`frame_features`).  Every frame is described in its *own* ground frame
(``db.ground``: origin on the floor under the hips, heading about +Y, see :mod:`choreo.ground`), so the
distance ignores where a character stands and which way it faces:

- ``P[i, j]``: joint ``j``'s position in frame ``i``'s ground frame (m), all 26 canonical
  joints including the ``_End`` leaves (so hand and foot twists count too);
- ``V[i, j]``: the joint's world velocity (central difference inside the take, m/s) turned into
  frame ``i``'s ground frame, scaled by :attr:`GraphConfig.velocity_time` (s) so it is a length;
  the Hips term is the root velocity in the ground frame, and a turning body shows up as
  tangential joint velocities.

With joint weights ``w_j`` (summing to 1) the per-frame squared distance is
``d(i, k) = sum_j w_j (|P[i,j] - P[k,j]|^2 + |V[i,j] - V[k,j]|^2)`` (m^2).  As Lee et al. do,
frames are compared over a window: the transition ``a -> b`` costs

    D(a -> b) = mean over o in offsets of d(a + 1 + o, b + o),   offsets = -(W//2) .. W-1-W//2

(``W`` = :attr:`GraphConfig.window`): the frames around the frame ``b`` replaces are compared
with the frames around ``b``.  Frames a window reaches beyond its take are extrapolated
linearly from the take's first or last two frames (a synthetic clip's last frame has no
successor on record; we continue its motion by one step).  ``cost = sqrt(D)`` is an RMS
distance in metres and a transition needs ``cost <= threshold``.

Transitions are the 2-D local minima of ``D`` over (source, destination) below the threshold,
each the smallest value in a ``(2 g + 1) x (2 g + 1)`` neighbourhood (``g`` =
:attr:`GraphConfig.min_gap`) of cells whose frames both belong to the same run of eligible
frames as the centre's (a clip boundary frame is its own run), so transitions are at least ``g``
frames apart in source or destination.  Near-diagonal cells inside one take
(``|b - (a + 1)| < min_jump``) are not transitions at all.

Speed.  The ``N x N`` matrix is never stored.  ``D(a -> b) = M(a + 1, b)`` where
``M(u, v) = |w(u) - w(v)|^2`` for windowed feature vectors ``w`` (``W x 156`` numbers), and ``M`` is
symmetric, so one pass over the upper triangle of ``M`` serves both ``u - 1 -> v`` and
``v - 1 -> u``.  The vectors are projected on their principal components; square blocks of ``M``
are one matrix product each on the first :attr:`GraphConfig.scan_rank` components (a lower bound
of the distance: no cell below the threshold is missed), cells below the threshold are
re-measured on up to :attr:`GraphConfig.max_rank` components (keeping
:attr:`GraphConfig.pca_energy` of the variance), local minima are found among those sparse cells
by sorted-key lookups, and the survivors are measured exactly on the full features: only the exact
value decides.

Pruning.  The largest strongly connected component of the idle frames (natural idle -> idle
edges and idle -> idle transitions, ``scipy.sparse.csgraph.connected_components``) is the core;
event clips (chains first -> ... -> last) that are entered from it and lead back into it, maybe
through other clips, join it (the strongly connected component of core + clip frames that
contains the core).  What remains (:attr:`MotionGraph.alive`) has no dead ends: every frame
has a successor inside it.

Blending (:func:`assemble`).  On a transition ``a -> b`` the played pose jumps from the pose
of ``a + 1`` to the pose of ``b``; the jump is carried as an offset (per-joint rotation, Hips
position relative to the ground frame) that starts at full size on ``b`` -- so the first frame
after ``a`` shows exactly the pose that would have followed ``a`` -- and fades out with a cosine
over :attr:`GraphConfig.blend_frames` frames.  The ground-frame trajectory is not blended: on
``a -> b`` frame ``b``'s ground frame is aligned onto frame ``a + 1``'s (see
:func:`successor_ground`), and the character continues from there.

Joint positions of assembled motion (:func:`assemble_positions`, what synthesis needs for every
candidate).  The assembled pose relative to the ground frame is the database frame's own except
on the blended frames, so each database frame's joint positions in its own ground frame are
computed once per database; a candidate then needs forward kinematics only on its blended
frames, and one 2-D rigid transform per frame (the assembled ground frame) for all joints.

2-D ground transforms are :class:`choreo.ground.Transform2D` (complex ``(r, p)``; a ground frame
``(x, z, heading)`` is ``(exp(i heading), z + i x)``) and compose with :func:`choreo.ground.compose`.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from . import cache, kernels
from .ground import compose, from_ground, inverse, to_ground
from .rotations import qconj, qmul
from .skeleton import Motion, forward_kinematics, forward_positions

FORMAT_VERSION = 5

#: Default joint weights: every canonical joint 1, the five ``_End`` leaves 0.5 (their motion is
#: mostly their parent's).  Normalized to sum to 1 when used.
DEFAULT_JOINT_WEIGHTS: tuple[tuple[str, float], ...] = (
    ("Hips", 1.0), ("Spine", 1.0), ("Chest", 1.0), ("Neck", 1.0), ("Head", 1.0), ("Head_End", 0.5),
    ("LeftShoulder", 1.0), ("LeftArm", 1.0), ("LeftForeArm", 1.0), ("LeftHand", 1.0), ("LeftHand_End", 0.5),
    ("RightShoulder", 1.0), ("RightArm", 1.0), ("RightForeArm", 1.0), ("RightHand", 1.0), ("RightHand_End", 0.5),
    ("LeftUpLeg", 1.0), ("LeftLeg", 1.0), ("LeftFoot", 1.0), ("LeftToe", 1.0), ("LeftToe_End", 0.5),
    ("RightUpLeg", 1.0), ("RightLeg", 1.0), ("RightFoot", 1.0), ("RightToe", 1.0), ("RightToe_End", 0.5),
)


@dataclass(frozen=True)
class GraphConfig:
    """Parameters of :func:`build_graph` (distances in metres, times in seconds or frames)."""

    #: Largest transition cost, RMS metres of the windowed distance ``sqrt(D)``.  Lee et al. 2002
    #: and Kovar et al. 2002 pick it by eye.  Measured on the default database (43.5k frames, 243
    #: clips) while tuning: 0.05 m leaves ~2.5k idle frames in the core and no clip; 0.08 m 15.6k
    #: idle frames, 74 clips; 0.09 m 17.9k, 108 clips; 0.10 m 19.9k, 127 clips (with 1.5x the
    #: transitions and of the build time of 0.09).  Clips whose first or last pose is far from any
    #: idle motion (mid-gesture take boundaries, falls ending on the floor) stay out at any of these.
    threshold: float = 0.09
    #: Largest cost of an *endpoint* transition: one landing on an event clip's first frame or
    #: leaving its last frame.  Most attacks and gestures here were captured in short takes of
    #: their own (Bandai: one action per file, the action starting within a few frames), so
    #: their first and last poses rarely lie within ``threshold`` of any idle pose and, with
    #: only 2-D local minima, most event clips could never be entered or left.  For each clip
    #: endpoint the best few matches (:attr:`endpoint_matches`, at most one per take, 1-D minima)
    #: under this larger bound are added; their pose jump is blended out like any other.
    endpoint_threshold: float = 0.2
    #: Endpoint transitions kept per clip start and per clip end.
    endpoint_matches: int = 6
    #: Largest cost of a *rescue* transition (:func:`_rescue`): after pruning, the first frame
    #: of a clip still outside the graph is matched against the frames left alive (and its last
    #: frame likewise, unless it ends lying on the floor), the best match per take under this
    #: bound.  The endpoint matches above are chosen before pruning, and the best ones are
    #: often other unconnected clips (synthetic reactions share their standing poses), so a
    #: clip could stay out although a good alive match exists; a few attacks captured in a
    #: stance of their own (Bandai's upward slashes, the boxer's combinations) start or end
    #: 0.21-0.26 m from any alive pose.  0 switches rescue off.
    rescue_threshold: float = 0.26
    #: Rounds of rescue (each can connect clips through clips the previous round connected).
    rescue_rounds: int = 2
    #: A clip whose last frame has the hips lower than this (m) ends on the floor: never left.
    lying_hips_height: float = 0.5
    #: Frames compared around a transition (Lee et al. 2002 use a small window).
    window: int = 5
    #: Seconds that turn a joint velocity into a length: ``|dv| * velocity_time`` metres
    #: (0.05 s: a 1 m/s velocity difference weighs like a 5 cm position difference).
    velocity_time: float = 0.05
    #: ``(joint name, weight)`` for every skeleton joint; normalized to sum 1.
    joint_weights: tuple[tuple[str, float], ...] = DEFAULT_JOINT_WEIGHTS
    #: Local-minimum radius in frames: transitions are the smallest cost in their
    #: ``(2 min_gap + 1)^2`` neighbourhood, so at least this far apart in source or destination.
    min_gap: int = 3
    #: Inside one take, no transition ``a -> b`` with ``|b - (a + 1)| < min_jump`` frames
    #: (those merely skip or repeat a few frames of the same recording).
    min_jump: int = 15
    #: Frames over which a transition's pose jump fades out (Kovar et al. 2002 blend ~1/3 s).
    blend_frames: int = 8
    #: Share of the windowed features' variance kept by the projection used to scan the matrix.
    pca_energy: float = 0.9995
    #: Upper bound on the projection's dimension (candidates are re-measured on this many).
    max_rank: int = 96
    #: Principal components used by the dense pass over the matrix (a cheap lower bound).
    scan_rank: int = 16
    #: Side of the square blocks of the distance matrix (memory ``block^2`` float32).
    block: int = 2048

    def __post_init__(self) -> None:
        problems = []
        if not self.threshold > 0:
            problems.append(f"threshold must be > 0 m, got {self.threshold}")
        if self.window < 1:
            problems.append(f"window must be >= 1 frame, got {self.window}")
        if self.velocity_time < 0:
            problems.append(f"velocity_time must be >= 0 s, got {self.velocity_time}")
        if self.min_gap < 1 or self.min_jump < 2 or self.blend_frames < 0:
            problems.append("min_gap must be >= 1, min_jump >= 2 and blend_frames >= 0 frames")
        if not 0 < self.pca_energy <= 1 or min(self.max_rank, self.scan_rank, self.block) < 1:
            problems.append("pca_energy must be in (0, 1], max_rank, scan_rank and block >= 1")
        if problems:
            raise ValueError("GraphConfig: " + "; ".join(problems))

    @property
    def offsets(self) -> np.ndarray:
        """Window offsets ``(W,)``: pair ``(a + 1 + o, b + o)`` is compared for each ``o``."""
        return np.arange(self.window) - self.window // 2

    @property
    def max_pose_jump(self) -> float:
        """Largest :func:`pose_jump` a transition can have, metres.

        ``D`` is the mean of ``window`` per-frame terms, one of which is ``pose_jump**2`` plus a
        non-negative velocity part, so ``pose_jump <= threshold * sqrt(window)`` -- with the
        larger :attr:`endpoint_threshold` for transitions into or out of an event clip.
        """
        return float(max(self.threshold, self.endpoint_threshold, self.rescue_threshold) * np.sqrt(self.window))

    def weights(self, names: tuple[str, ...]) -> np.ndarray:
        """Normalized joint weights ``(J,)`` in the order of ``names``."""
        table = dict(self.joint_weights)
        missing = [n for n in names if n not in table]
        if missing:
            raise ValueError(f"GraphConfig.joint_weights has no weight for joints {missing}; give every joint one")
        w = np.array([float(table[n]) for n in names])
        if np.any(w < 0) or w.sum() <= 0:
            raise ValueError("GraphConfig.joint_weights must be >= 0 and not all zero")
        return w / w.sum()


# ---------------------------------------------------------------------------- frame bookkeeping
def take_index(db) -> np.ndarray:
    """Take of every frame ``(N,)``."""
    return np.repeat(np.arange(len(db.take_start)), db.take_stop - db.take_start)


@dataclass(frozen=True)
class _Roles:
    first: np.ndarray  # (N,) bool, some clip starts here
    last: np.ndarray  # (N,) bool, some clip ends here (its last frame)
    clip_of: np.ndarray  # (N,) int, a clip containing the frame, -1 none
    node: np.ndarray  # (N,) bool, idle or inside a clip
    src_ok: np.ndarray  # (N,) bool, a transition may leave here
    dst_ok: np.ndarray  # (N,) bool, a transition may land here
    natural: np.ndarray  # (N,) bool, i -> i + 1 is an edge (before pruning)


def _roles(db) -> _Roles:
    N = db.n_frames
    first = np.zeros(N, bool)
    last = np.zeros(N, bool)
    clip_of = np.full(N, -1, np.int64)
    ok = db.clip_stop > db.clip_start
    first[db.clip_start[ok]] = True
    last[db.clip_stop[ok] - 1] = True
    lengths = np.where(ok, db.clip_stop - db.clip_start, 0)
    frames = np.repeat(db.clip_start, lengths) + (np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths))
    clip_of[frames] = np.repeat(np.arange(len(lengths)), lengths)
    idle = np.asarray(db.idle, bool)
    node = idle | (clip_of >= 0)
    src_ok = (idle | last) & node
    dst_ok = (idle | first) & node
    take = take_index(db)
    nat = np.zeros(N, bool)
    if N > 1:
        same = take[1:] == take[:-1]
        enter = src_ok[:-1] & dst_ok[1:]
        inside = (clip_of[:-1] >= 0) & (clip_of[:-1] == clip_of[1:]) & ~last[:-1] & ~first[1:]
        nat[:-1] = same & (enter | inside)
    return _Roles(first, last, clip_of, node, src_ok, dst_ok, nat)


# ---------------------------------------------------------------------------- features
def positions_of(db, frames: np.ndarray) -> np.ndarray:
    """World joint positions ``(n, J, 3)`` (m, the take's world frame) of arbitrary frames ``(n,)``."""
    frames = np.asarray(frames, dtype=np.int64)
    rot = np.asarray(db.rotations[frames], dtype=float)
    pos = np.broadcast_to(db.skeleton.offsets, rot.shape[:2] + (3,)).copy()
    pos[:, 0] = db.root_positions[frames]
    return forward_kinematics(db.skeleton.parents, rot, pos)[1]


def local_positions(db, frames: np.ndarray) -> np.ndarray:
    """Joint positions ``(n, J, 3)`` of frames ``(n,)`` in each frame's own ground frame, metres
    (x to the character's left, y up, z forward)."""
    frames = np.asarray(frames, dtype=np.int64)
    return _to_local(positions_of(db, frames), db.ground[frames])


def _to_local(vec: np.ndarray, g: np.ndarray, translate: bool = True) -> np.ndarray:
    """World vectors ``(n, J, 3)`` expressed in ground frames ``g (n, 3)``."""
    out = np.array(vec, dtype=float)
    if translate:
        out[..., 0] -= g[:, None, 0]
        out[..., 2] -= g[:, None, 1]
    c, s = np.cos(g[:, 2])[:, None], np.sin(g[:, 2])[:, None]
    x, z = out[..., 0].copy(), out[..., 2].copy()
    out[..., 0] = c * x - s * z
    out[..., 2] = s * x + c * z
    return out


def frame_features(db, config: GraphConfig = GraphConfig()) -> np.ndarray:
    """Weighted per-frame features ``(N, 2 J 3)`` (m): ``sqrt(w_j) P`` then ``sqrt(w_j) tau V``.

    ``|f_i - f_k|^2`` is the per-frame squared distance ``d(i, k)`` of the module docstring.
    """
    N, J = db.n_frames, len(db.skeleton)
    w = np.sqrt(config.weights(db.skeleton.names))[None, :, None]
    pos = db.positions()
    P = _to_local(pos, db.ground)
    vel = np.zeros_like(pos)
    if N > 1:
        take = take_index(db)
        nxt = np.minimum(np.arange(N) + 1, N - 1)
        prv = np.maximum(np.arange(N) - 1, 0)
        nxt = np.where(take[nxt] == take, nxt, np.arange(N))
        prv = np.where(take[prv] == take, prv, np.arange(N))
        span = (nxt - prv).astype(float)
        vel = (pos[nxt] - pos[prv]) / np.where(span > 0, span, 1.0)[:, None, None] * db.fps
    V = _to_local(vel, db.ground, translate=False)
    return np.concatenate([(w * P).reshape(N, J * 3), (w * config.velocity_time * V).reshape(N, J * 3)], axis=1)


class _Extrapolator:
    """Features of frames ``i`` relative to an anchor's take, extrapolated past the take's ends."""

    def __init__(self, F: np.ndarray, take_lo: np.ndarray, take_hi: np.ndarray):
        self.F = F
        N = len(F)
        idx = np.arange(N)
        slope = np.zeros_like(F)
        is_last = idx == take_hi - 1
        is_first = idx == take_lo
        long_take = (take_hi - take_lo) > 1
        sel = is_last & long_take
        slope[sel] = F[sel] - F[idx[sel] - 1]
        sel = is_first & long_take & ~is_last
        slope[sel] = F[idx[sel] + 1] - F[sel]
        self.slope = slope
        self.lo, self.hi = take_lo, take_hi

    def __call__(self, i: np.ndarray, anchor: np.ndarray) -> np.ndarray:
        c = np.clip(i, self.lo[anchor], self.hi[anchor] - 1)
        out = self.F[c]
        off = i - c
        if np.any(off):
            out = out + off[:, None].astype(out.dtype) * self.slope[c]
        return out


def _windowed(ext: _Extrapolator, frames: np.ndarray, anchor: np.ndarray, offsets: np.ndarray,
              dtype=np.float32) -> np.ndarray:
    """``(n, W d)``: features of ``frames + o`` for each window offset, scaled by ``1/sqrt(W)``."""
    scale = 1.0 / np.sqrt(len(offsets))
    return np.concatenate([ext(frames + o, anchor).astype(dtype) * dtype(scale) for o in offsets], axis=1)


def _exact_distance(ext: _Extrapolator, a: np.ndarray, b: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Windowed squared distance ``D(a -> b)`` (m^2) for pairs of frames ``(n,)``, float64."""
    out = np.zeros(len(a))
    for start in range(0, len(a), 65536):
        sa, sb = a[start:start + 65536], b[start:start + 65536]
        acc = np.zeros(len(sa))
        for o in offsets:
            d = ext(sa + 1 + o, sa) - ext(sb + o, sb)
            acc += np.einsum("ij,ij->i", d, d)
        out[start:start + 65536] = acc / len(offsets)
    return out


def pose_jump(db, a, b, config: GraphConfig = GraphConfig()) -> np.ndarray:
    """How far frame ``b``'s pose is from the pose that naturally follows frame ``a``, metres.

    RMS over joints (weights of ``config``) of the ground-frame joint positions of ``b`` and of
    ``a + 1`` -- or, past the end of ``a``'s take, ``2 P(a) - P(a - 1)``.  Zero for ``b = a + 1``.
    Computed by forward kinematics from ``db.rotations``/``db.root_positions`` and ``db.ground``
    directly (not from the graph's features).
    ``a``, ``b``: frame indices, scalars or ``(n,)``; returns ``(n,)`` (or a scalar).
    """
    a_arr, b_arr = np.atleast_1d(np.asarray(a, dtype=np.int64)), np.atleast_1d(np.asarray(b, dtype=np.int64))
    take = take_index(db)
    hi = db.take_stop[take[a_arr]]
    lo = db.take_start[take[a_arr]]
    w = config.weights(db.skeleton.names)

    def P(frames):
        return local_positions(db, frames)

    has_next = a_arr + 1 < hi
    succ = P(np.where(has_next, a_arr + 1, a_arr))
    back = P(np.maximum(a_arr - 1, lo))
    here = P(a_arr)
    succ = np.where(has_next[:, None, None], succ, 2 * here - back)
    d2 = np.sum((succ - P(b_arr)) ** 2, axis=-1) @ w
    out = np.sqrt(d2)
    return out if np.ndim(a) or np.ndim(b) else float(out[0])


def successor_ground(ground: np.ndarray, take_start: np.ndarray, take_stop: np.ndarray) -> np.ndarray:
    """Ground frame ``(N, 3)`` of the frame that naturally follows each frame.

    ``ground[i + 1]`` inside a take; after a take's last frame, the last step repeated
    (``g(i) o g(i - 1)^-1 o g(i)``; a one-frame take repeats ``g(i)``).  A transition ``a -> b``
    aligns ``ground[b]`` onto ``successor_ground[a]``.  ``ground (N, 3)``: ``[x, z, heading]``.
    """
    return successor_ground_of(ground, take_start, take_stop, np.arange(len(ground)))


def successor_ground_of(ground: np.ndarray, take_start: np.ndarray, take_stop: np.ndarray,
                        frames: np.ndarray) -> np.ndarray:
    """:func:`successor_ground` of the frames ``frames (m,)`` only, ``(m, 3)``."""
    ground = np.asarray(ground, dtype=float)
    frames = np.asarray(frames, dtype=np.int64)
    N = len(ground)
    take = np.searchsorted(take_stop, frames, side="right")  # takes are contiguous and in order
    out = ground[np.minimum(frames + 1, max(N - 1, 0))].copy()
    end = np.flatnonzero(frames + 1 >= take_stop[take])
    if len(end):
        f = frames[end]
        here = from_ground(ground[f])
        prev = from_ground(ground[np.maximum(f - 1, take_start[take[end]])])
        step = compose(inverse(prev), here)
        out[end] = to_ground(compose(here, step))
    return out


# ---------------------------------------------------------------------------- the graph
@dataclass(frozen=True, eq=False)
class MotionGraph:
    """The pruned motion graph: arrays on the database's frame axis (N frames, E transitions).

    ===================  =========  =========================================================
    ``take_start/stop``  ``(T,)``   take ranges ``[start, stop)`` (copied from the database)
    ``clip_start/stop``  ``(C,)``   event clip ranges
    ``idle``             ``(N,)``   idle filler frames (copied)
    ``alive``            ``(N,)``   frames in the pruned strongly connected graph
    ``natural``          ``(N,)``   ``i -> i + 1`` is an edge of the pruned graph
    ``clip_alive``       ``(C,)``   the clip is part of the pruned graph
    ``clip_terminal``    ``(C,)``   the clip can be entered from the pruned graph but never
                                    left (a fall that ends lying down): a scene may end a
                                    character with it; its frames are ``alive`` but a random
                                    walk never enters it
    ``src``, ``dst``     ``(E,)``   transitions ``src -> dst`` (both alive), sorted by ``src``
    ``cost``             ``(E,)``   ``sqrt(D)``, RMS metres (module docstring)
    ===================  =========  =========================================================

    ``fps``, ``threshold`` (m), ``max_pose_jump`` (m), ``blend_frames`` and the build counts
    ``n_candidates`` (transitions before pruning), ``n_nodes`` (frames that are idle or in a
    clip), ``n_idle_core`` (idle frames in the strongly connected core) are scalars.
    """

    fps: float
    threshold: float
    max_pose_jump: float
    blend_frames: int
    take_start: np.ndarray
    take_stop: np.ndarray
    clip_start: np.ndarray
    clip_stop: np.ndarray
    idle: np.ndarray
    alive: np.ndarray
    natural: np.ndarray
    clip_alive: np.ndarray
    clip_terminal: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    cost: np.ndarray
    n_candidates: int = 0
    n_nodes: int = 0
    n_idle_core: int = 0
    build_seconds: float = field(default=0.0, compare=False)

    _ARRAYS = ("take_start", "take_stop", "clip_start", "clip_stop", "idle", "alive", "natural",
               "clip_alive", "clip_terminal", "src", "dst", "cost")
    _SCALARS = ("fps", "threshold", "max_pose_jump", "blend_frames", "n_candidates", "n_nodes", "n_idle_core",
                "build_seconds")

    @property
    def n_frames(self) -> int:
        return int(len(self.alive))

    @property
    def n_transitions(self) -> int:
        return int(len(self.src))

    @cached_property
    def out_ptr(self) -> np.ndarray:
        """CSR offsets ``(N + 1,)``: transitions leaving frame ``i`` are ``out_ptr[i]:out_ptr[i+1]``."""
        return np.searchsorted(self.src, np.arange(self.n_frames + 1)).astype(np.int64)

    def transitions_from(self, frame: int) -> slice:
        """Indices (a slice into ``src/dst/cost``) of the transitions leaving ``frame``."""
        return slice(int(self.out_ptr[frame]), int(self.out_ptr[frame + 1]))

    def successors(self, frame: int) -> np.ndarray:
        """Frames that may follow ``frame`` (natural successor first, then transition targets)."""
        dst = self.dst[self.transitions_from(frame)]
        if self.natural[frame]:
            return np.concatenate([[frame + 1], dst])
        return dst.copy()

    @cached_property
    def next_branch(self) -> np.ndarray:
        """``(N,)``: the first frame ``>= i`` on ``i``'s natural chain that has a transition out or
        no natural successor (where a walk must choose).  Meaningful for alive frames."""
        N = self.n_frames
        choose = (np.diff(self.out_ptr) > 0) | ~self.natural
        idx = np.where(choose, np.arange(N), N)
        return np.minimum.accumulate(idx[::-1])[::-1]

    @cached_property
    def terminal_frames(self) -> np.ndarray:
        """``(N,)`` bool: frames of terminal clips (``clip_terminal``)."""
        out = np.zeros(self.n_frames, bool)
        for c in np.flatnonzero(self.clip_terminal):
            out[self.clip_start[c]:self.clip_stop[c]] = True
        return out

    def random_walk(self, rng: np.random.Generator, n_frames: int, start: int | None = None) -> np.ndarray:
        """Frames ``(n_frames,)`` of a random walk; at every branch point each way out (the natural
        successor counts as one) is equally likely.  ``start``: an alive frame (random if None)."""
        alive = np.flatnonzero(self.alive & ~self.terminal_frames)
        if len(alive) == 0:
            raise ValueError("the motion graph has no alive frames; nothing to walk on")
        f = int(rng.choice(alive)) if start is None else int(start)
        if not self.alive[f]:
            raise ValueError(f"start frame {f} is not in the pruned motion graph")
        pieces, total = [], 0
        while total < n_frames:  # one iteration per branch point, not per frame
            k = int(self.next_branch[f])
            pieces.append(np.arange(f, k + 1))
            total += k + 1 - f
            options = self.successors(k)
            options = options[~self.terminal_frames[options]]  # a terminal clip is a dead end
            f = int(options[rng.integers(len(options))])
        return np.concatenate(pieces)[:n_frames]

    def summary(self) -> dict[str, Any]:
        """Figures for ``choreo db info``.

        ``nodes``: frames that can be graph nodes (idle or in an event clip) before pruning;
        ``transitions``: transitions in the pruned graph (``transitions_found`` before pruning);
        ``scc_frames``: frames in the pruned, dead-end-free strongly connected part (the idle
        core plus the event clips it reaches and that lead back to it); ``idle_core_frames``;
        ``clips_alive`` / ``clips``; ``threshold_m``; ``mean_cost_m``; ``build_seconds``.
        """
        return {
            "nodes": int(self.n_nodes),
            "transitions": self.n_transitions,
            "transitions_found": int(self.n_candidates),
            "scc_frames": int(self.alive.sum()),
            "scc_seconds": round(float(self.alive.sum()) / self.fps, 1),
            "idle_core_frames": int(self.n_idle_core),
            "clips_alive": int(self.clip_alive.sum()),
            "clips_terminal": int(self.clip_terminal.sum()),
            "clips": int(len(self.clip_alive)),
            "threshold_m": self.threshold,
            "mean_cost_m": round(float(self.cost.mean()), 4) if len(self.cost) else None,
            "build_seconds": round(float(self.build_seconds), 2),
        }

    # -------------------------------------------------------------- storage (choreo.cache)
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays (scalars as 0-d arrays) for :func:`choreo.cache.save`."""
        out = {k: np.asarray(getattr(self, k)) for k in self._ARRAYS}
        out.update({k: np.asarray(getattr(self, k)) for k in self._SCALARS})
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "MotionGraph":
        """Inverse of :meth:`to_arrays`; checks shapes and ranges (``ValueError`` naming the array)."""
        missing = [k for k in cls._ARRAYS + cls._SCALARS if k not in arrays]
        if missing:
            raise ValueError(f"motion graph arrays missing: {missing}")
        kw: dict[str, Any] = {k: np.asarray(arrays[k]) for k in cls._ARRAYS}
        for k in ("idle", "alive", "natural", "clip_alive", "clip_terminal"):
            kw[k] = kw[k].astype(bool)
        for k in cls._SCALARS:
            v = np.asarray(arrays[k])
            if v.shape != ():
                raise ValueError(f"motion graph scalar {k!r} has shape {v.shape}")
            kw[k] = v.item()
        g = cls(**kw)
        N, E, C = g.n_frames, len(g.src), len(g.clip_start)
        bad = []
        if any(len(getattr(g, k)) != N for k in ("idle", "natural")):
            bad.append("per-frame arrays disagree in length")
        if len(g.dst) != E or len(g.cost) != E:
            bad.append("transition arrays disagree in length")
        if E and (g.src.min() < 0 or g.dst.min() < 0 or g.src.max() >= N or g.dst.max() >= N):
            bad.append("transition frames outside the frame axis")
        if E and np.any(np.diff(g.src) < 0):
            bad.append("transitions not sorted by source")
        if len(g.clip_stop) != C or len(g.clip_alive) != C or len(g.clip_terminal) != C:
            bad.append("clip arrays disagree in length")
        if len(g.take_stop) and g.take_stop[-1] != N:
            bad.append("takes do not cover the frame axis")
        if bad:
            raise ValueError("motion graph arrays are inconsistent: " + "; ".join(bad))
        return g


def build_graph(db, config: GraphConfig = GraphConfig()) -> MotionGraph:
    """Find transitions, prune, and return the :class:`MotionGraph` of database ``db``.

    Built with one BLAS thread: the distances come from matrix products whose rounding
    depends on how BLAS splits them across threads, and a distance on a threshold then
    flips a transition (seen: two builds of the same database, one transition apart).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        return _build_graph(db, config)


def _build_graph(db, config: GraphConfig) -> MotionGraph:
    import time

    t0 = time.perf_counter()
    N = db.n_frames
    roles = _roles(db)
    take = take_index(db)
    lo, hi = db.take_start[take], db.take_stop[take]
    offsets = config.offsets
    F = frame_features(db, config)
    ext = _Extrapolator(F, lo, hi)
    cand_a, cand_b = _scan(ext, roles, take, lo, hi, config)
    if len(cand_a):
        d2 = _exact_distance(ext, cand_a, cand_b, offsets)
        keep = d2 <= config.threshold ** 2
        cand_a, cand_b, d2 = cand_a[keep], cand_b[keep], d2[keep]
    else:
        d2 = np.zeros(0)
    ea, eb = _endpoint_candidates(ext, roles, take, db, config)
    if len(ea):
        e2 = _exact_distance(ext, ea, eb, offsets)
        keep = e2 <= config.endpoint_threshold ** 2
        pairs = set(zip(cand_a.tolist(), cand_b.tolist()))
        new = np.array([(a, b) not in pairs for a, b in zip(ea.tolist(), eb.tolist())], bool) & keep
        cand_a = np.concatenate([cand_a, ea[new]])
        cand_b = np.concatenate([cand_b, eb[new]])
        d2 = np.concatenate([d2, e2[new]])
    order = np.lexsort((cand_b, cand_a))
    src, dst, cost = cand_a[order], cand_b[order], np.sqrt(d2[order])
    alive, core = _prune(N, roles, np.asarray(db.idle, bool), src, dst)
    for _ in range(config.rescue_rounds if config.rescue_threshold > 0 else 0):
        ra, rb, rt = _rescue(ext, roles, take, db, alive, config)
        if not len(ra):
            break
        r2 = _exact_distance(ext, ra, rb, offsets)
        keep = r2 <= rt ** 2
        known = set(zip(src.tolist(), dst.tolist()))
        keep &= np.array([(a, b) not in known for a, b in zip(ra.tolist(), rb.tolist())], bool)
        if not keep.any():
            break
        src, dst = np.concatenate([src, ra[keep]]), np.concatenate([dst, rb[keep]])
        cost = np.concatenate([cost, np.sqrt(r2[keep])])
        order = np.lexsort((dst, src))
        src, dst, cost = src[order], dst[order], cost[order]
        alive, core = _prune(N, roles, np.asarray(db.idle, bool), src, dst)
    ok = db.clip_stop > db.clip_start
    clip_alive = ok & alive[np.minimum(db.clip_start, max(N - 1, 0))] if N else ok
    clip_terminal = _terminal_clips(db, roles, alive, clip_alive, src, dst)
    for c in np.flatnonzero(clip_terminal):
        alive[db.clip_start[c]:db.clip_stop[c]] = True
    live = alive[src] & alive[dst]
    natural = roles.natural & alive & np.concatenate([alive[1:], [False]])
    return MotionGraph(
        fps=float(db.fps), threshold=float(config.threshold), max_pose_jump=config.max_pose_jump,
        blend_frames=int(config.blend_frames),
        take_start=np.asarray(db.take_start, np.int64), take_stop=np.asarray(db.take_stop, np.int64),
        clip_start=np.asarray(db.clip_start, np.int64), clip_stop=np.asarray(db.clip_stop, np.int64),
        idle=np.asarray(db.idle, bool), alive=alive, natural=natural, clip_alive=clip_alive,
        clip_terminal=clip_terminal, src=src[live].astype(np.int64), dst=dst[live].astype(np.int64), cost=cost[live],
        n_candidates=int(len(src)), n_nodes=int(roles.node.sum()), n_idle_core=int(core.sum()),
        build_seconds=time.perf_counter() - t0,
    )


def _terminal_clips(db, roles: _Roles, alive: np.ndarray, clip_alive: np.ndarray, src: np.ndarray,
                    dst: np.ndarray) -> np.ndarray:
    """``(C,)``: clips outside the pruned graph that it can enter -- by a transition from an alive
    frame onto the clip's first frame, or by the natural step from an alive frame just before
    it -- and play through (a natural chain to its last frame), but not leave."""
    N = len(alive)
    entered = np.zeros(N, bool)
    entered[dst[alive[src]]] = True
    out = np.zeros(len(db.clip_start), bool)
    for c in np.flatnonzero(~clip_alive & (db.clip_stop > db.clip_start)):
        s, e = int(db.clip_start[c]), int(db.clip_stop[c])
        by_step = s > 0 and alive[s - 1] and roles.natural[s - 1]
        if (entered[s] or by_step) and roles.natural[s:e - 1].all():
            out[c] = True
    return out


def _best_matches(ext: "_Extrapolator", take: np.ndarray, fixed: np.ndarray, other: np.ndarray,
                  bound2: np.ndarray, as_dst: bool, offsets: np.ndarray, matches: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Transitions between each frame of ``fixed`` and frames of ``other`` of *other* takes:
    ``other -> fixed`` when ``as_dst`` (frames ``other + 1 + o`` compared with ``fixed + o``), else
    ``fixed -> other``.  Per fixed frame ``k``: the best one per take with squared windowed distance
    ``<= bound2[k]`` (m^2, on float32 features: the caller re-measures exactly), then the
    ``matches`` best overall.  One matrix product (in row blocks of ``other``) over all of them.
    Returns ``(a, b, k)``: sources, destinations, and the index into ``fixed`` of each.
    """
    empty = np.zeros(0, np.int64)
    if not len(fixed) or not len(other):
        return empty, empty, empty
    if as_dst:
        A, B = _windowed(ext, other + 1, other, offsets), _windowed(ext, fixed, fixed, offsets)
    else:
        A, B = _windowed(ext, other, other, offsets), _windowed(ext, fixed + 1, fixed, offsets)
    nb = np.sum(B * B, 1)[None, :]
    D = np.concatenate([np.maximum(np.sum(a * a, 1)[:, None] + nb - 2.0 * (a @ B.T), 0.0)
                        for a in (A[i:i + 8192] for i in range(0, len(A), 8192))])
    t_other = take[other]
    D = np.where(t_other[:, None] == take[fixed][None, :], np.inf, D)
    out_o, out_k = [], []
    for k in range(len(fixed)):
        col = D[:, k]
        ok = np.flatnonzero(col <= bound2[k])
        if not len(ok):
            continue
        order = ok[np.argsort(col[ok], kind="stable")]
        _, first = np.unique(t_other[order], return_index=True)  # best per take
        pick = order[np.sort(first)][:matches]  # still in increasing distance
        out_o.append(other[pick])
        out_k.append(np.full(len(pick), k))
    if not out_o:
        return empty, empty, empty
    o, k = np.concatenate(out_o).astype(np.int64), np.concatenate(out_k).astype(np.int64)
    return (o, fixed[k].astype(np.int64), k) if as_dst else (fixed[k].astype(np.int64), o, k)


def _endpoint_candidates(ext: "_Extrapolator", roles: _Roles, take: np.ndarray, db,
                         config: GraphConfig) -> tuple[np.ndarray, np.ndarray]:
    """Endpoint transitions ``(a, b)`` (see :attr:`GraphConfig.endpoint_threshold`).

    For every event clip's first frame ``b``: sources ``a`` among the frames a transition may
    leave (idle frames and clips' last frames) of *other* takes, the best one per take, then the
    :attr:`GraphConfig.endpoint_matches` best overall under the bound; likewise for every clip's
    last frame as a source (:func:`_best_matches`).
    """
    ok = db.clip_stop > db.clip_start
    pieces = [
        _best_matches(ext, take, fixed, np.flatnonzero(may), np.full(len(fixed), config.endpoint_threshold ** 2),
                      as_dst, config.offsets, config.endpoint_matches)
        for fixed, may, as_dst in ((np.unique(db.clip_start[ok]), roles.src_ok, True),
                                   (np.unique(db.clip_stop[ok] - 1), roles.dst_ok, False))
    ]
    return np.concatenate([p[0] for p in pieces]), np.concatenate([p[1] for p in pieces])


def _rescue(ext: "_Extrapolator", roles: _Roles, take: np.ndarray, db, alive: np.ndarray,
            config: GraphConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rescue transitions ``(a, b, bound)`` between clip endpoints and the frames pruning left
    alive (:attr:`GraphConfig.rescue_threshold`).

    Entries onto every clip's first frame and exits from its last frame (unless the hips end
    below :attr:`GraphConfig.lying_hips_height`), the best per take and the
    :attr:`GraphConfig.endpoint_matches` best overall (:func:`_best_matches`):

    - from / to alive *idle* frames, under :attr:`GraphConfig.rescue_threshold` for a clip
      outside the graph and :attr:`GraphConfig.endpoint_threshold` for one inside it.  The
      endpoint matches, chosen before pruning, mostly join clips to other clips' endpoints
      (the Bandai takes start and end near a neutral stance) or to frames pruning removed, and
      a connecting path runs through idle frames only: an attack whose end reaches no idle
      frame leads nowhere within a path's time limit;
    - for a clip outside the graph, also from / to alive clip endpoints (rescue bound).

    ``bound`` is the threshold of each; the caller re-measures exactly and applies it.
    """
    ok = np.flatnonzero(db.clip_stop > db.clip_start)
    dead = ~alive[db.clip_start[ok]]
    lying = np.asarray(db.root_positions)[db.clip_stop[ok] - 1, 1] < config.lying_hips_height
    idle = np.asarray(db.idle, bool)
    out_a, out_b, out_t = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], [np.zeros(0)]
    for frames, is_dead, as_dst in ((db.clip_start[ok], dead, True),
                                    (db.clip_stop[ok][~lying] - 1, dead[~lying], False)):
        frames, first = np.unique(frames, return_index=True)
        is_dead = is_dead[first]
        may = alive & (roles.src_ok if as_dst else roles.dst_ok)
        bound = np.where(is_dead, config.rescue_threshold, config.endpoint_threshold)
        for fixed, other, bnd in ((frames, may & idle, bound), (frames[is_dead], may & ~idle, bound[is_dead])):
            slack2 = (bnd * 1.05) ** 2  # float32 features; the exact distance decides
            a, b, k = _best_matches(ext, take, fixed, np.flatnonzero(other), slack2, as_dst, config.offsets,
                                    config.endpoint_matches)
            out_a.append(a)
            out_b.append(b)
            out_t.append(bnd[k])
    return np.concatenate(out_a), np.concatenate(out_b), np.concatenate(out_t)


def _run_ids(ok: np.ndarray, boundary: np.ndarray, take: np.ndarray) -> np.ndarray:
    """Run id per frame ``(N,)`` (-1 where not ``ok``): consecutive ``ok`` frames of one take share a
    run unless either is a clip ``boundary`` frame (a clip's first or last frame is a run alone)."""
    N = len(ok)
    new = ok.copy()
    if N > 1:
        cont = ok[1:] & ok[:-1] & (take[1:] == take[:-1]) & ~boundary[1:] & ~boundary[:-1]
        new[1:] &= ~cont
    ids = np.cumsum(new) - 1
    return np.where(ok, ids, -1)


def _pca_basis(X: np.ndarray, energy: float, max_rank: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean ``(D,)`` and orthonormal basis ``(D, r)`` (by decreasing variance) keeping ``energy`` of
    the variance of the rows of ``X``."""
    mean = X.mean(axis=0, dtype=np.float64)
    xc = X - mean.astype(X.dtype)
    cov = (xc.T @ xc).astype(np.float64)
    vals, vecs = np.linalg.eigh(cov)
    vals, vecs = vals[::-1].clip(min=0), vecs[:, ::-1]
    total = vals.sum()
    if total <= 0:
        return mean, vecs[:, :1]
    r = int(np.searchsorted(np.cumsum(vals) / total, energy) + 1)
    r = max(1, min(r, max_rank, X.shape[1]))
    return mean, vecs[:, :r]


def _below_zero(G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.nonzero(G <= 0)`` for a 2-D block where such cells are rare: the boolean mask is read
    eight bytes at a time to skip empty stretches."""
    m = G <= 0
    flat = m.reshape(-1)
    if flat.size % 8:
        k = np.flatnonzero(flat)
    else:
        w = np.flatnonzero(flat.view(np.uint64))
        k = (w[:, None] * 8 + np.arange(8)).reshape(-1)
        k = k[flat[k]]
    return np.divmod(k, G.shape[1])


def _pair_sqdist(X: np.ndarray, Y: np.ndarray, i: np.ndarray, j: np.ndarray, chunk: int = 16384) -> np.ndarray:
    """``|X[i] - Y[j]|^2`` for index pairs ``(n,)``, in cache-sized chunks."""
    out = np.empty(len(i), np.float32)
    for s in range(0, len(i), chunk):
        d = X[i[s:s + chunk]] - Y[j[s:s + chunk]]
        out[s:s + chunk] = np.einsum("ij,ij->i", d, d)
    return out


def _scan(ext: _Extrapolator, roles: _Roles, take: np.ndarray, lo: np.ndarray, hi: np.ndarray,
          config: GraphConfig) -> tuple[np.ndarray, np.ndarray]:
    """Transition candidates ``(a, b)``: 2-D local minima of the projected ``D`` below the threshold.

    ``D(a -> b) = M(a + 1, b)`` with ``M(u, v) = |w(u) - w(v)|^2`` over windowed features ``w``
    (when ``a + 1`` is in ``a``'s take), and ``M`` is symmetric: one pass over the upper triangle
    of the frames involved gives both ``u - 1 -> v`` and ``v - 1 -> u``.  Sources at a take's end
    (``a + 1`` extrapolated) are a few extra rows.  The dense pass uses the first ``scan_rank``
    principal components (a lower bound of the distance: nothing below the threshold is missed);
    candidates are re-measured on ``max_rank`` components before the local-minimum test.
    """
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64))
    N = len(take)
    offsets = config.offsets
    src = np.flatnonzero(roles.src_ok)
    has_next = src + 1 < hi[src]
    tail = src[~has_next]  # sources whose successor is extrapolated
    is_u = np.zeros(N, bool)
    is_u[src[has_next] + 1] = True  # u = a + 1
    is_v = roles.dst_ok
    W = np.flatnonzero(is_u | is_v)
    if len(W) == 0 or not is_v.any():
        return empty
    Xw = _windowed(ext, W, W, offsets)
    mean, B = _pca_basis(Xw, config.pca_energy, config.max_rank)
    B32, m32 = B.astype(np.float32), mean.astype(np.float32)
    P = (Xw - m32) @ B32  # (|W|, r2)
    del Xw
    T = (_windowed(ext, tail + 1, tail, offsets) - m32) @ B32 if len(tail) else np.zeros((0, B.shape[1]), np.float32)
    r1 = min(config.scan_rank, P.shape[1])
    thr2 = config.threshold ** 2
    # order W by the first component: |q_i - q_j| >= |q_i1 - q_j1|, so in that order the cells a
    # row block can have below the threshold lie in one band of columns
    order = np.argsort(P[:, 0], kind="stable")
    W, P = W[order], P[order]
    Q = np.ascontiguousarray(P[:, :r1])
    n1 = np.einsum("ij,ij->i", Q, Q)
    s1 = Q[:, 0]
    # augmented rows/cols: U_i . V_j = |q_i - q_j|^2 - thr^2
    U = np.concatenate([-2.0 * Q, np.ones((len(Q), 1), np.float32), (n1 - thr2)[:, None]], axis=1).astype(np.float32)
    V = np.concatenate([Q, n1[:, None], np.ones((len(Q), 1), np.float32)], axis=1).astype(np.float32)
    isu_w, isv_w = is_u[W], is_v[W]
    bs = config.block
    thr = config.threshold
    ca, cb, cv = [], [], []
    for i0 in range(0, len(W), bs):
        i1 = min(len(W), i0 + bs)
        j_end = int(np.searchsorted(s1, s1[i1 - 1] + thr, "right"))
        for j0 in range(i0, j_end, bs):
            j1 = min(j_end, j0 + bs)
            ii, jj = _below_zero(U[i0:i1] @ V[j0:j1].T)
            up = ii + i0 < jj + j0
            ii, jj = ii[up], jj[up]
            val = _pair_sqdist(P[i0:i1], P[j0:j1], ii, jj)  # re-measured on all components
            ok = val <= thr2
            ii, jj, val = ii[ok] + i0, jj[ok] + j0, val[ok]
            f = isu_w[ii] & isv_w[jj]  # (W[i] - 1) -> W[j]
            ca.append(W[ii[f]] - 1)
            cb.append(W[jj[f]])
            cv.append(val[f])
            f = isu_w[jj] & isv_w[ii]  # (W[j] - 1) -> W[i]
            ca.append(W[jj[f]] - 1)
            cb.append(W[ii[f]])
            cv.append(val[f])
    Vf = np.flatnonzero(isv_w)
    for t0 in range(0, len(tail), bs):  # take-end sources: extrapolated rows against every target
        Tb = T[t0:t0 + bs]
        d = np.einsum("ij,ij->i", Tb, Tb)[:, None] + np.einsum("ij,ij->i", P[Vf], P[Vf])[None, :] - 2.0 * Tb @ P[Vf].T
        ti, vj = np.nonzero(d <= thr2)
        ca.append(tail[t0 + ti])
        cb.append(W[Vf[vj]])
        cv.append(d[ti, vj])
    a = np.concatenate(ca).astype(np.int64)
    b = np.concatenate(cb).astype(np.int64)
    val = np.concatenate(cv).astype(np.float32)
    # no near-diagonal transitions inside a take
    ok = ~((take[a] == take[b]) & (np.abs(b - (a + 1)) < config.min_jump))
    a, b, val = a[ok], b[ok], val[ok]
    if len(a) == 0:
        return empty
    boundary = roles.first | roles.last
    run_a = _run_ids(roles.src_ok, boundary, take)
    run_b = _run_ids(roles.dst_ok, boundary, take)
    g = config.min_gap
    nb3 = [(da, db) for da in (-1, 0, 1) for db in (-1, 0, 1) if (da, db) != (0, 0)]
    nbg = [(da, db) for da in range(-g, g + 1) for db in range(-g, g + 1) if max(abs(da), abs(db)) > 1]
    key = a * N + b
    order = np.argsort(key)
    key, a, b, val = key[order], a[order], b[order], val[order]
    alive = np.ones(len(a), bool)
    for nbs in (nb3, nbg):  # 3x3 first (removes most), then the whole neighbourhood
        idx = np.flatnonzero(alive)
        for da, db in nbs:
            aa, bb = a[idx] + da, b[idx] + db
            inside = (aa >= 0) & (aa < N) & (bb >= 0) & (bb < N)
            aa_c, bb_c = np.clip(aa, 0, N - 1), np.clip(bb, 0, N - 1)
            inside &= (run_a[aa_c] == run_a[a[idx]]) & (run_b[bb_c] == run_b[b[idx]])
            pos = np.minimum(np.searchsorted(key, aa_c * N + bb_c), len(key) - 1)
            found = inside & (key[pos] == aa_c * N + bb_c)
            nv = val[pos]
            beaten = found & ((nv < val[idx]) | ((nv == val[idx]) & ((da, db) < (0, 0))))
            alive[idx[beaten]] = False
            idx = idx[~beaten]
    return a[alive], b[alive]


def _prune(N: int, roles: _Roles, idle: np.ndarray, src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Alive frames ``(N,)`` and the idle core ``(N,)`` (module docstring, Pruning)."""
    alive = np.zeros(N, bool)
    if N == 0:
        return alive, alive
    nat_src = np.flatnonzero(roles.natural)
    a = np.concatenate([nat_src, src])
    b = np.concatenate([nat_src + 1, dst])
    # 1. the idle core
    ii = idle[a] & idle[b]
    n_comp, lab = connected_components(coo_matrix((np.ones(ii.sum()), (a[ii], b[ii])), shape=(N, N)).tocsr(),
                                       directed=True, connection="strong")
    counts = np.bincount(lab[idle], minlength=n_comp) if idle.any() else np.zeros(n_comp, int)
    if counts.max(initial=0) < 2:  # a single frame without a self-loop is not a cycle
        return alive, alive
    core = idle & (lab == int(np.argmax(counts)))
    # 2. the core plus event clips that enter and leave it
    member = core | (roles.clip_of >= 0)
    mm = member[a] & member[b]
    n_comp, lab = connected_components(coo_matrix((np.ones(mm.sum()), (a[mm], b[mm])), shape=(N, N)).tocsr(),
                                       directed=True, connection="strong")
    core_label = lab[np.flatnonzero(core)[0]]
    alive = member & (lab == core_label)
    # a clip is alive only as a whole chain (it is, by strong connectivity of its chain)
    return alive, core


# ---------------------------------------------------------------------------- assembling motion
def assemble(db, frames: np.ndarray, blend_frames: int = 0,
             origin: np.ndarray | None = None, keep: np.ndarray | None = None) -> tuple[Motion, np.ndarray]:
    """One continuous motion from a sequence of database frames (a walk or an expanded path).

    ``frames (n,)``: frame indices; wherever ``frames[k] != frames[k-1] + 1`` there is a jump
    (a transition ``frames[k-1] -> frames[k]``).  Every stretch between jumps is re-rooted on the
    ground: at a jump ``a -> b`` frame ``b``'s ground frame is placed on ``successor_ground[a]``
    carried along, so the ground trajectory continues exactly (module docstring).  The first frame
    keeps its own ground frame, or is placed on ``origin (3,)`` (x, z, heading) when given.

    ``blend_frames > 0`` fades each jump's pose offset out over that many frames (cosine); the
    pose relative to the ground frame is blended, the ground trajectory is not.  ``keep``
    (positions in ``frames``, any order): frames whose pose no blend may touch (a contact frame
    shortly after a jump stays as captured: the fade ends before it).

    Returns the motion (root positions in metres, world frame) and its ground frames ``(n, 3)``.
    :func:`assemble_positions` gives the world joint positions of such motions faster, and
    :func:`assemble_ground` the ground frames alone.
    """
    frames = np.asarray(frames, dtype=np.int64)
    jpos, _, take, ground_out = _assembled_ground(db, frames, np.zeros(1, np.int64), [origin])
    # pose relative to each frame's own ground frame: hips position and rotations (joint 0 turned)
    hips_local, rot = _local_poses(db, frames)
    if blend_frames > 0 and len(jpos):
        kept = None if keep is None else np.unique(np.asarray(keep, np.int64))
        f, hips_f, rot_f = _blend(db, frames, jpos, take, blend_frames, keep=kept)
        hips_local[f], rot[f] = hips_f, rot_f
    root, rot = _world_pose(hips_local, rot, ground_out)
    return Motion.from_root(db.skeleton, rot, root, db.fps), ground_out


def assemble_ground(db, frames: np.ndarray, origin: np.ndarray | None = None) -> np.ndarray:
    """The ground frames ``(n, 3)`` of :func:`assemble` (not blended, so ``blend_frames`` plays no part)."""
    return _assembled_ground(db, np.asarray(frames, dtype=np.int64), np.zeros(1, np.int64), [origin])[3]


def assemble_positions(db, sequences: Sequence[np.ndarray], blend_frames: int = 0,
                       origins: Sequence[np.ndarray | None] | None = None,
                       exact: Sequence[np.ndarray] | None = None,
                       keep: Sequence[np.ndarray] | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """World joint positions ``(n, J, 3)`` (m) and ground frames ``(n, 3)`` of the motion that
    :func:`assemble` builds from each frame sequence, without building it.

    ``sequences``: frame sequences ``(n_s,)`` (one per character of a candidate, say), each
    assembled on its own with ``origins[s]`` (``None``: its own ground frame) and the same
    ``blend_frames`` (and ``keep[s]``, frames no blend touches, as :func:`assemble` takes them).
    Per sequence, the positions equal
    ``assemble(db, frames, blend_frames, origin, keep)[0].global_positions()`` to rounding (1e-14 m),
    and bit for bit at the frame indices ``exact[s]`` (any number, repeats allowed), which
    are computed that way; the ground frames are the same bit for bit.

    How.  The assembled motion is each frame's pose relative to its own ground frame, carried
    to the world by the assembled ground frame -- a turn about +Y and a floor translation -- and
    that pose is the database frame's own except where a blend touches it (the first
    ``blend_frames`` frames after each jump).  So the joint positions of every frame in its own
    ground frame come from a table made once per database (:func:`prepare_assembly`), and only
    the blended frames go through forward kinematics here
    (:func:`choreo.skeleton.forward_positions`).  Floor positions are complex numbers ``z + i x``
    (:mod:`choreo.ground`), so moving them to the world is ``r c + p`` with the ground frame's
    transform ``(r, p)``.  This order of operations rounds differently from forward kinematics
    in the world, hence ``exact``.  All sequences are blended and moved together, on one
    concatenated frame axis: at these sizes numpy's cost per call matters as much as the
    arithmetic.
    """
    seqs = [np.asarray(f, dtype=np.int64) for f in sequences]
    origins = [None] * len(seqs) if origins is None else list(origins)
    exact = [()] * len(seqs) if exact is None else list(exact)
    keep = [()] * len(seqs) if keep is None else list(keep)
    if not len(origins) == len(exact) == len(keep) == len(seqs):
        raise ValueError(f"assemble_positions: {len(seqs)} sequences but {len(origins)} origins, "
                         f"{len(exact)} exact and {len(keep)} kept frame lists")
    if not seqs:
        return []
    lengths = np.array([len(f) for f in seqs])
    starts = np.cumsum(lengths) - lengths
    frames = np.concatenate(seqs)
    jpos, end, take, ground = _assembled_ground(db, frames, starts, origins)
    ex = np.concatenate([np.zeros(0, np.int64)] + [np.arange(n)[np.asarray(e, np.int64)] + s
                                                   for e, s, n in zip(exact, starts, lengths)])
    J = len(db.skeleton)
    hips_ex, rot_ex = _local_poses(db, frames[ex])
    f, hips, rot = np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, J, 4))
    if blend_frames > 0 and len(jpos):
        kept = np.unique(np.concatenate([np.zeros(0, np.int64)] + [np.arange(n)[np.asarray(k, np.int64)] + s
                                                                   for k, s, n in zip(keep, starts, lengths)]))
        f, hips, rot = _blend(db, frames, jpos, take, blend_frames, end, _inner_joints(db.skeleton.parents), kept)
        k = np.minimum(np.searchsorted(f, ex), len(f) - 1)
        blended = f[k] == ex
        hips_ex[blended], rot_ex[blended] = hips[k[blended]], rot[k[blended]]
    root_ex, rot_ex = _world_pose(hips_ex, rot_ex, ground[ex])  # as assemble does
    # one forward kinematics: the blended frames in their ground frames, the exact ones in the world
    pos = np.broadcast_to(db.skeleton.offsets, (len(f) + len(ex), J, 3)).copy()
    pos[:, 0] = np.concatenate([hips, root_ex])
    fk = forward_positions(db.skeleton.parents, np.concatenate([rot, rot_ex]), pos)
    table_xz, table_y = _position_table(db)
    blended = np.full(len(frames), -1, np.int64)
    blended[f] = np.arange(len(f))
    t = from_ground(ground)
    out = kernels.place_poses(table_xz, table_y, frames, blended, fk, np.ascontiguousarray(t.r, dtype=complex),
                              np.ascontiguousarray(t.p, dtype=complex))
    out[ex] = fk[len(f):]
    return [(out[s:s + n], ground[s:s + n]) for s, n in zip(starts, lengths)]


def prepare_assembly(db) -> None:
    """Make the per-database tables that :func:`assemble` and :func:`assemble_positions` read.

    They are made on first use anyway and kept while the database object lives (see
    :func:`_db_table`); :func:`choreo.synthesis.generate` calls this before it forks workers so
    that they share the tables.  For the default 43.5k frames: about 0.15 s and 30 MB.
    """
    _root_table(db)
    _position_table(db)


#: Per database object (weakly: gone with the database), tables by name (:func:`_db_table`).
_DB_TABLES: "weakref.WeakKeyDictionary[Any, dict[str, Any]]" = weakref.WeakKeyDictionary()


def _db_table(db, name: str, build):
    """``build(db)``, made once per database object and kept while it lives (the database's
    arrays must not be changed in place afterwards)."""
    try:
        tables = _DB_TABLES.setdefault(db, {})
    except TypeError:  # not weak-referenceable: no caching
        return build(db)
    if name not in tables:
        tables[name] = build(db)
    return tables[name]


def _root_table(db) -> tuple[np.ndarray, np.ndarray]:
    """Every frame's hips position in its own ground frame ``(N, 3)`` and hips rotation relative
    to the ground heading ``(N, 4)`` (read-only; see :func:`_local_poses`)."""
    def build(db):
        hips = _to_local(db.root_positions[:, None, :], db.ground)[:, 0]
        root = qmul(_yaw(-db.ground[:, 2]), np.asarray(db.rotations[:, 0], dtype=float))
        hips.setflags(write=False)
        root.setflags(write=False)
        return hips, root
    return _db_table(db, "root", build)


def _position_table(db) -> tuple[np.ndarray, np.ndarray]:
    """Every frame's joint positions in its own ground frame (:func:`local_positions`, to rounding:
    forward kinematics of the pose :func:`_local_poses` gives): floor positions ``z + i x``
    ``(N, J)`` complex and heights ``(N, J)``, read-only."""
    def build(db):
        N, J = db.n_frames, len(db.skeleton)
        xz, y = np.empty((N, J), complex), np.empty((N, J))
        for s in range(0, N, 8192):  # chunks bound the forward kinematics' temporary arrays
            hips, rot = _local_poses(db, np.arange(s, min(N, s + 8192)))
            pos = np.broadcast_to(db.skeleton.offsets, rot.shape[:2] + (3,)).copy()
            pos[:, 0] = hips
            p = forward_positions(db.skeleton.parents, rot, pos)
            xz[s:s + 8192] = p[..., 2] + 1j * p[..., 0]
            y[s:s + 8192] = p[..., 1]
        xz.setflags(write=False)
        y.setflags(write=False)
        return xz, y
    return _db_table(db, "positions", build)


def _assembled_ground(db, frames: np.ndarray, starts: np.ndarray, origins: Sequence[np.ndarray | None]
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ground side of :func:`assemble` for sequences laid one after the other in ``frames (n,)``,
    sequence ``s`` starting at ``starts[s]`` and placed on ``origins[s]``.

    Returns where the frames jump, ``jpos (m,)`` (``frames[k-1] -> frames[k]`` inside a
    sequence, within a take or across takes), where each jump's sequence ends ``(m,)``
    (exclusive), the take of every frame ``(n,)`` and the assembled ground frames ``(n, 3)``.
    Each sequence is assembled on its own, with the operations of one sequence alone
    (:func:`choreo.kernels.assembled_ground`: at a jump ``a -> b`` the stretch from ``b`` on is
    aligned onto :func:`successor_ground` of ``a``).
    """
    frames = np.ascontiguousarray(frames, dtype=np.int64)
    starts = np.ascontiguousarray(starts, dtype=np.int64)
    n, S = len(frames), len(starts)
    lengths = np.diff(np.append(starts, n))
    if S == 0 or lengths.min() <= 0:
        raise ValueError("assemble: no frames")
    placed = np.array([o is not None for o in origins], bool)
    at = np.zeros((S, 3))
    for s, o in enumerate(origins):
        if o is not None:
            at[s] = np.asarray(o, dtype=float).reshape(3)
    take, jump, ground = np.empty(n, np.int64), np.empty(n, bool), np.empty((n, 3))
    kernels.assembled_ground(np.ascontiguousarray(db.ground, dtype=float),
                             np.ascontiguousarray(db.take_start, np.int64), np.ascontiguousarray(db.take_stop, np.int64),
                             frames, starts, lengths, placed, at, take, jump, ground)
    jpos = np.flatnonzero(jump)
    return jpos, (starts + lengths)[np.searchsorted(starts, jpos, side="right") - 1], take, ground


def _inner_joints(parents: np.ndarray) -> np.ndarray:
    """Joints with children ``(k,)``: the only ones whose rotations move other joints."""
    has_child = np.zeros(len(parents), bool)
    has_child[np.asarray(parents)[1:]] = True
    return np.flatnonzero(has_child)


def _world_pose(hips: np.ndarray, rot: np.ndarray, ground: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Root world positions ``(n, 3)`` and rotations ``(n, J, 4)`` (joint 0 turned to the world) of
    ground-relative poses (:func:`_local_poses`) placed on ground frames ``(n, 3)``; ``rot`` is
    changed in place."""
    root = np.empty((len(hips), 3))
    c, s = np.cos(ground[:, 2]), np.sin(ground[:, 2])
    root[:, 0] = ground[:, 0] + c * hips[:, 0] + s * hips[:, 2]
    root[:, 2] = ground[:, 1] - s * hips[:, 0] + c * hips[:, 2]
    root[:, 1] = hips[:, 1]
    rot[:, 0] = qmul(_yaw(ground[:, 2]), rot[:, 0])
    return root, rot


def _yaw(h: np.ndarray) -> np.ndarray:
    """Quaternions ``(n, 4)`` of rotations by ``h`` rad about +Y."""
    h = np.asarray(h, float)
    return np.stack([np.zeros_like(h), np.sin(h / 2), np.zeros_like(h), np.cos(h / 2)], axis=-1)


def blend_weights(k: np.ndarray, blend_frames) -> np.ndarray:
    """Offset weight ``k`` frames after a jump: 1 at ``k = 0``, cosine down to 0 at ``blend_frames``
    (one length, or one per entry of ``k``; a length of 0 or less: no offset at all)."""
    k = np.asarray(k, float)
    K = np.broadcast_to(np.asarray(blend_frames, float), k.shape)
    Ks = np.where(K > 0, K, 1.0)
    return np.where((k < K) & (K > 0), 0.5 * (1.0 + np.cos(np.pi * np.clip(k, 0, Ks) / Ks)), 0.0)


def _local_poses(db, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hips position in the ground frame ``(m, 3)`` and rotations ``(m, J, 4)`` (joint 0 relative
    to the ground heading) of frames ``f (m,)``."""
    hips, root = _root_table(db)
    rot = np.array(db.rotations[f], dtype=float)
    rot[:, 0] = root[f]
    return hips[f], rot


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`~choreo.rotations.qmul` of two arrays of one shape ``(m, S, 4)``, compiled (the same bits)."""
    return kernels.qmul(np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float))


def _blend(db, frames: np.ndarray, jpos: np.ndarray, take: np.ndarray, K: int,
           end: np.ndarray | None = None, joints: np.ndarray | None = None, keep: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Offset blending in ground-relative pose space (see :func:`assemble`), on the frames it touches.

    At jump ``k`` (``frames[k-1] -> frames[k]``) the offset takes the pose that would have
    followed ``a = frames[k-1]`` -- frame ``a + 1``, or past the take's end a step extrapolated
    from ``a - 1`` and ``a`` -- *as it was played*, i.e. with what is left of the previous
    jump's offset when that jump is less than ``K`` frames back, onto frame ``frames[k]``; it
    fades out over ``K`` frames or until the next jump.  Successor poses and the fading are
    computed for all jumps at once; the offsets of jumps that follow one another within ``K``
    frames are chained one link at a time (all second jumps of such runs at once, then all
    third ones, ...).

    ``jpos (m,)``: the jumps' positions in ``frames``, increasing; ``take (n,)``: the take of
    each frame.  ``frames`` may be several sequences one after the other (see
    :func:`assemble_positions`): ``end (m,)`` is then where each jump's sequence ends
    (exclusive), and neither an offset nor a chain runs past it.  ``joints``: blend only these
    joints' rotations (default all); the others keep their frame's own -- enough for joint
    positions, which never depend on the rotation of a joint without children.  ``keep``
    (increasing positions in ``frames``): frames no blend may touch (contact frames, whose poses
    the interactions are measured on): a jump fewer than ``K`` frames before one fades out over
    that many frames instead (none when the jump lands on it).  Returns
    ``f (p,)``, the positions in ``frames`` that a blend touches (increasing), and the blended
    pose there as :func:`_local_poses` gives poses: hips ``(p, 3)``, rotations ``(p, J, 4)``.
    """
    n = len(frames)
    end = np.full(len(jpos), n) if end is None else np.asarray(end)
    sub = slice(None) if joints is None else np.asarray(joints)
    Kj = np.full(len(jpos), int(K))  # each jump's fade length
    if keep is not None and len(keep):
        keep = np.asarray(keep, np.int64)
        nxt = np.minimum(np.searchsorted(keep, jpos), len(keep) - 1)
        Kj = np.where(keep[nxt] >= jpos, np.minimum(Kj, keep[nxt] - jpos), Kj)
    reach = np.minimum(np.minimum(np.append(jpos[1:], n), end) - jpos, Kj)  # frames each offset covers
    owner = np.repeat(np.arange(len(jpos)), reach)
    first = np.cumsum(reach) - reach  # where each jump's own frame is in f
    age = np.arange(len(owner)) - first[owner]
    f = jpos[owner] + age
    hips, rot = _local_poses(db, frames[f])
    a = frames[jpos - 1]
    ta = take[jpos - 1]
    inside = a + 1 < db.take_stop[ta]
    s_hips, s_rot = _local_poses(db, np.where(inside, a + 1, a))
    s_rot = s_rot[:, sub]
    if not inside.all():
        o = np.flatnonzero(~inside)
        h1, r1 = _local_poses(db, np.maximum(a[o] - 1, db.take_start[ta[o]]))
        s_hips[o] = 2 * s_hips[o] - h1
        s_rot[o] = _qmul(s_rot[o], _qmul(qconj(r1[:, sub]), s_rot[o]))
    hips_b, rot_b = _local_poses(db, frames[jpos])  # the pose each jump lands on
    inv_b = qconj(rot_b[:, sub])
    dpos = s_hips - hips_b
    drot = _qmul(s_rot, inv_b)
    gap = np.diff(jpos, prepend=-K)
    K_prev = np.append(K, Kj[:-1])
    chained = (gap < K_prev) & (np.append(-1, end[:-1]) == end)  # the previous jump's offset is still fading
    ids = np.arange(len(jpos))
    link = ids - np.maximum.accumulate(np.where(chained, 0, ids))  # 0 unchained, 1 chained to an unchained jump, ...
    every = np.arange(drot.shape[1])
    if link.max(initial=0) > 0:
        w_gap = blend_weights(gap, K_prev)  # what is left of the previous offset at each jump
        by_link = np.argsort(link, kind="stable")
        bounds = np.searchsorted(link[by_link], np.arange(1, link.max() + 2))
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            x = by_link[lo:hi]
            w = w_gap[x]
            dpos[x] = (s_hips[x] + w[:, None] * dpos[x - 1]) - hips_b[x]
            carried = s_rot[x]  # a copy (x is an index array): fade applies the carried offset in place
            kernels.fade(drot[x - 1], w, np.arange(len(x)), carried, every)
            drot[x] = _qmul(carried, inv_b[x])
    w = blend_weights(age, Kj[owner])
    hips = hips + w[:, None] * dpos[owner]
    kernels.fade(drot, w, owner, rot, every if joints is None else np.asarray(joints, np.int64))
    return f, hips, rot


# ---------------------------------------------------------------------------- caching
def graph_key(db, config: GraphConfig = GraphConfig()) -> str:
    """Cache key: the database's key, the configuration and the format version."""
    return cache.digest("graph", FORMAT_VERSION, db.key, asdict(config))


def load_or_build_graph(db, cache_dir: Path, config: GraphConfig = GraphConfig(),
                        rebuild: bool = False) -> tuple[MotionGraph, dict[str, Any]]:
    """The cached graph of ``db`` if it is valid, else a fresh build (then cached).

    Returns ``(graph, report)``; ``report["status"]`` is ``"loaded"`` or ``"built"`` and
    ``report["cache_problem"]`` says why an entry found on disk was not trusted.
    """
    key = graph_key(db, config)
    report: dict[str, Any] = {"key": key}
    if not rebuild:
        try:
            arrays, _ = cache.load(cache_dir, "graph", key, FORMAT_VERSION, MotionGraph._ARRAYS)
            g = MotionGraph.from_arrays(arrays)
            if g.n_frames != db.n_frames:
                raise cache.CacheError(f"graph cache has {g.n_frames} frames, database {db.n_frames}")
            report["status"] = "loaded"
            return g, report
        except FileNotFoundError:
            pass
        except (cache.CacheError, ValueError) as e:
            report["cache_problem"] = str(e)
    g = build_graph(db, config)
    cache.save(cache_dir, "graph", key, FORMAT_VERSION, g.to_arrays(), {"config": asdict(config), "summary": g.summary()})
    cache.prune(cache_dir, "graph", key)
    report["status"] = "built"
    return g, report
