"""Scene synthesis: motion cascade, pruning, motion selection per cycle, candidate scenes (paper §4).

From a :class:`~choreo.spec.Scene` to many candidate scenes (Algorithm 1): every event node gets
its candidate clips (the *motion cascade*), dead ends are pruned (Figure 3), each cycle of the
event graph is closed by sampling (Eq. 1-5), and each candidate is assembled and edited
(Eq. 6-8, :mod:`choreo.editing`).

Notation
--------
Nodes ``n`` (events, :class:`~choreo.eventgraph.EventGraph` order), characters ``c``, edges
``(c, a -> b)``; node ``n`` has ``m_n`` participants (``event.participants``: subjects, then
objects) and ``K_n`` candidates ``k``.  2-D transforms are :class:`choreo.ground.Transform2D`
(complex ``r`` unit rotation, ``p = z + i x`` offset, metres); ``g(f)`` is the database ground
frame of frame ``f`` (its take's world).  Times in seconds, frames at ``db.fps``.

The node frame (design contract, generalizes Eq. 1-5)
-----------------------------------------------------
A candidate of node ``n`` fixes, for every participant ``q``, its clip and where that clip
lies in the *node frame* -- the ground frame of the first participant at its clip's first
frame, time 0 at that clip's first frame:

- ``A[k, q]``  clip world -> node frame: participant ``q`` is at ``A o g(f)`` at database frame ``f``;
- ``S[k, q] = A o g(first)``, ``E[k, q] = A o g(last)`` (``last = stop - 1``, the frame a
  connecting path leaves from, :mod:`choreo.paths`);
- ``s[k, q]`` start time, ``e[k, q] = s + (last - first) / fps`` (time of the last frame).

Single-verb clips (and ``idle`` clips of idle events and pseudo nodes) are chosen per
participant.  With ``m >= 2`` participants (a group bow) they stand in a *formation*: on a
circle, ``spacing`` metres apart (:attr:`SynthesisConfig.formation_spacing`) from their
neighbours, facing its centre, starting together: participant ``q`` at angle
``phi_q = 2 pi q / m`` has ``S = (exp(i phi_q), R (1 - exp(i phi_q)))`` with
``R = spacing / (2 sin(pi / m))`` (participant 0 at the origin facing +Z, the centre ``R``
ahead of it).  Two-person verbs use the database's pairs (``db.pairs``): the active clip in
its own world, the responsive clip moved by the pair's ``transform`` and started
``time_offset`` frames later; symmetric verbs (shake_hands ...) take captured pairs either way
round.

A path ``P`` (``(dx, dz, dtheta)`` of the transition table, duration ``d``) on edge
``(c, a -> b)`` places node ``b``: ``W_b = W_a o E[a, c] o P o S[b, c]^-1`` and
``tau_b = tau_a + e[a, c] + d - s[b, c]``.  Around a cycle of the undirected graph, a forward
step composes that transform, a backward step its inverse, a relay (the walk switching
character at a node) is implicit in the node frame; the product must be the identity and the
signed time sum zero.  The residual ``(v, theta, delta)`` is scored by Eq. 3,
``xi = |v| + w_a |theta| + w_t |delta|``.

Pruning (Figure 3)
------------------
Edges between the same two nodes are one constraint (``M[k_a, k_b]``: every such edge has a
connecting path between the two candidates' clips).  Pruning is arc consistency over these
constraints (a candidate with no partner in a neighbour is a dead end, Figure 3c) plus
*cycle feasibility* on every cycle of the ordering (a candidate through which no closed
combination of candidates exists around the cycle, Figure 3d: the product of the constraint
matrices along the walk has a zero diagonal entry), repeated until nothing changes.  During
selection, nodes already decided become single candidates and arc consistency runs again from
them (Algorithm 1, line 5), so that each free path is sampled among candidates that can still
be completed: along a path between decided nodes arc consistency is enough (a path is a tree).

Motion selection per cycle (Eq. 1-5)
------------------------------------
Cycles are visited in :func:`choreo.eventgraph.order_cycles` order.  A cycle's free nodes are
sampled ``samples_per_cycle`` times along its walk, each conditioned on the previous node (a
uniform entry of the constraint's CSR row, which arc consistency keeps non-empty), its free
edges get a uniformly chosen path of their clip pair; only a step onto an already decided node
can find no path (that sample scores ``inf``).  Per cycle the walk is precomputed as
``leave_0 o P_1 o node_1 o ... o P_L o node_L`` (``node_i = arrive o leave`` at the i-th node,
per candidate), so a step costs two gathers of 32-byte records -- a CSR entry of the step that
carries the drawn node's row, and a path row from the edge's own copy of the paths its alive
clip pairs can use -- composed over all samples at once as complex64 arrays; the best ``xi``
wins (first index on ties) and its closure is recomputed in double precision.  (The path
gathers are random reads from tables of 1-6 MB an edge: with the random numbers themselves,
what a cycle of 10,000 samples mostly waits for.)  A cycle with no valid sample restarts the
candidate (:attr:`SynthesisConfig.max_attempts`).  Edges on no cycle (trees) and nodes on no
cycle are then chosen freely (conditioned on a decided neighbour), and nodes are placed along
:meth:`~choreo.eventgraph.CycleOrder.placement` from a root at the world origin, time 0.  More
samples than :attr:`SynthesisConfig.pass_samples` are spread over several such passes over the
cycles and the pass whose Eq. 3 errors sum least is kept (:func:`select_motions`).

Pseudo and bridge nodes (paper §4)
----------------------------------
:func:`prepare_scene` inserts idle pseudo nodes where one side of a cycle is much longer in time
(:func:`choreo.eventgraph.insert_pseudo_nodes`) and idle *bridges* where a character's
consecutive events have no direct connecting path; :func:`pruned_cascade` adds more bridges when
pruning empties an event because of its edges to a neighbour.

Assembly and editing
--------------------
Each character plays its clips and the expanded paths between them (:func:`choreo.graph.assemble`
with the graph's blending; a candidate's world joint positions come from
:func:`choreo.graph.assemble_positions`, all characters at once), starting at ``W o S`` of its
first node, at time ``tau + s`` of its first node, 1 / fps a frame.  Interactions (Eq. 6-8) are
placed at each pair's contact frames (reference: the pair's interpersonal transform, parts and contact
distance) and, for group single-verb events, between participant 0 and each other participant
at their clips' first frames (reference: the formation).  :func:`choreo.editing.edit` removes
the residuals.  :func:`track_closure` measures each cycle's closure on the trajectories
themselves (at the interaction frames): on the assembled ones it equals the sampled closure, on
the edited ones it is what editing left.

Output (:func:`write`)
----------------------
``candidates.npz`` (node choices, clips, paths, placements, start times, closures, per-frame
edit offsets and time warps: enough for :func:`rebuild_candidate` to rebuild every frame),
``summary.json`` (scene with its pseudo nodes, seed, database key, configuration, per-candidate
metrics) and ``timing.json`` (Table 3's rows; the one file that differs between runs).

Determinism
-----------
One seed: ``SeedSequence(seed).spawn(2)`` gives the cascade's stream and the candidates' parent,
whose ``spawn(n)`` children drive one candidate each, so a candidate does not depend on how many
are generated or in which batch.
"""

from __future__ import annotations

import dataclasses
import gc
import json
import math
import time
from collections import defaultdict, deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from . import ground as gr
from . import kernels
from .annotations import BODY_PARTS, VERBS
from .editing import EditConfig, EditResult, Interaction, Track, edit
from .eventgraph import CycleOrder, EventGraph, PseudoNodeConfig, insert_pseudo_nodes, order_cycles
from .graph import assemble, assemble_ground, assemble_positions, prepare_assembly
from .ground import Transform2D
from .rotations import qmul, qslerp
from .skeleton import Motion
from .spec import IDLE, Event, Scene, clip_matches, phrase_filters

__all__ = [
    "FORMAT_VERSION", "SynthesisConfig", "SynthesisError", "NodeCandidates", "Cascade", "Selection",
    "CandidateScene", "GenerateResult", "RebuiltCharacter", "build_cascade", "prune", "select_motions",
    "place_nodes", "closure_errors", "track_closure", "assemble_candidate", "generate", "write", "load",
    "rebuild_candidate",
    "prepare_scene", "pruned_cascade", "Progress",
]

FORMAT_VERSION = 1
_EDGE_TABLE_MAX = 4_000_000  # candidate pairs of one edge up to which its path ranges are tabulated
_PAIR_TABLE_MAX = 1 << 18  # candidate pairs of one edge up to which the sampler tabulates their clip pairs (8 MB)

#: ``progress(done, total, label)``, called as generation advances; the CLI draws a bar.
Progress = Callable[[int, int, str], None]


@dataclass(frozen=True)
class SynthesisConfig:
    """Parameters of :func:`generate` (distances in metres, times in seconds)."""

    samples_per_cycle: int = 10_000  # paper §4: "we picked 10,000 random samples for each cycle"
    #: Most samples per cycle one pass of selection draws (a pass visits every cycle in order,
    #: Algorithm 1 lines 4-7).  A larger ``samples_per_cycle`` is spread over
    #: ``ceil(samples_per_cycle / pass_samples)`` independent passes and the pass whose cycles'
    #: Eq. 3 errors sum least is kept (:func:`select_motions`): one pass plateaus near 10,000
    #: samples, because a cycle visited late whose free path has few choices cannot undo what
    #: earlier cycles decided, however many samples it draws (paper §6: "the improvement plateaus
    #: at about 10,000 to 20,000 samples per cycle").  Measured on three_people, 1000
    #: candidates (Table 4 in ``benchmarks/README.md``): 100,000 samples in one pass, mean
    #: energies 1.84e-8 m^2 and 1.95e-7 s^2 per frame (10,000: 2.09e-8 and 1.79e-7); in 10 passes
    #: of 10,000, 8.89e-9 and 5.21e-8 (seeds 1 and 2: 8.7e-9 and 5.7e-8, 8.2e-9 and 5.4e-8).
    pass_samples: int = 10_000
    w_angle: float = 1.12  # Eq. 3, m per rad
    w_time: float = 0.38  # Eq. 3, m per s
    formation_spacing: float = 1.2  # m between neighbours of a group single-verb event
    group_spacing: float = 2.0  # m between the footprints of groups of characters that never interact
    #: Most candidates a group single-verb event keeps (tuples of per-participant clips); beyond
    #: it a seeded random subset is taken.
    max_node_candidates: int = 4096
    #: Idle pseudo nodes (paper §4); None: use the scene as given.
    pseudo: PseudoNodeConfig | None = PseudoNodeConfig()
    #: Longest connecting path (s) the pseudo-node plan counts on to fill time (at most the
    #: table's time limit; None: the limit).  The table holds 4 s paths for most clip pairs, but
    #: a long path walks the character metres away, so the sampler (Eq. 3 prices 1 s like 0.38 m)
    #: keeps the short ones and leaves the time to the warp.  Measured, 40 candidates each
    #: (planning with 4 s -> 1.5 s): three_people 2 -> 7 pseudo nodes, median Eq. 7 mismatch before
    #: editing 3.7 -> 1.3 s, temporal energy 7.5e-7 -> 4.2e-8; payback 6 -> 17 nodes, 4.3 -> 1.5 s,
    #: 7.4e-8 -> 1.4e-8 (spatial energy +15 % and +75 %); movie 1 -> 3, 4.5 -> 4.3 s (one cycle of
    #: it stays 4 s off).  With 4 s the warp ran ~12 % of three_people's frames at double speed.
    pseudo_path_seconds: float | None = 1.5
    #: No idle pad after a character's last event when it ends knocked down (a 'high' hit
    #: reaction ends lying on the floor; no motion gets up from there).
    no_pad_after_knockdown: bool = True
    #: Most idle bridge nodes put between two events whose clips never connect directly
    #: (:func:`prepare_scene`); 0 switches bridging off.
    max_bridge_nodes: int = 2
    #: Rounds of :func:`pruned_cascade` that each bridge the edges of an event pruning emptied.
    max_bridge_rounds: int = 8
    max_attempts: int = 20  # restarts of one candidate when a cycle has no valid sample
    edit: EditConfig = EditConfig()
    #: Joint positions in the editing tracks (Eq. 8 and interpenetration need them).
    positions: bool = True
    #: Run motion editing; False stops after assembly (metrics before editing only).
    run_editing: bool = True

    def __post_init__(self) -> None:
        if min(self.samples_per_cycle, self.pass_samples, self.max_node_candidates, self.max_attempts) < 1:
            raise ValueError("SynthesisConfig: samples_per_cycle, pass_samples, max_node_candidates and max_attempts "
                             f"must be >= 1 (got {self.samples_per_cycle}, {self.pass_samples}, "
                             f"{self.max_node_candidates}, {self.max_attempts})")
        if self.pseudo_path_seconds is not None and not self.pseudo_path_seconds > 0:
            raise ValueError(f"SynthesisConfig.pseudo_path_seconds must be None or > 0 s, got {self.pseudo_path_seconds}")
        if not (self.w_angle >= 0 and self.w_time >= 0 and self.formation_spacing > 0 and self.group_spacing >= 0):
            raise ValueError("SynthesisConfig: w_angle, w_time and group_spacing must be >= 0 and formation_spacing > 0")


class SynthesisError(ValueError):
    """A scene that cannot be synthesized with this database (the message says what is missing).

    ``events``: when pruning emptied an event, ``(its id, the neighbouring event id or None)``."""

    events: tuple[str, str | None] | None = None


# =========================================================================== the cascade


@dataclass(frozen=True, eq=False)
class NodeCandidates:
    """Candidates of one event node (``K`` candidates, ``m`` participants).

    ``clips (K, m) int``: database clip index per participant (``event.participants`` order);
    ``pair (K,) int``: index into ``db.pairs`` (two-person verbs) or -1; ``active (K,) int``: the
    participant holding the pair's active clip (0 for single verbs); ``A``, ``S``, ``E``
    ``Transform2D (K, m)`` and ``s``, ``e`` ``(K, m)`` s: see the module docstring (node frame);
    ``ref (K, m) int``: the frame of each clip (from its first) where the participants'
    interaction is constrained -- the contact frames of a pair, the first frames otherwise --
    and ``R (K, m)`` the participants' ground frames there, in the node frame.
    ``kind``: ``'pair'``, ``'single'`` or ``'idle'``.
    """

    event: Event
    characters: tuple[int, ...]
    kind: str
    clips: np.ndarray
    pair: np.ndarray
    active: np.ndarray
    A: Transform2D
    S: Transform2D
    E: Transform2D
    s: np.ndarray
    e: np.ndarray
    ref: np.ndarray
    R: Transform2D

    @property
    def K(self) -> int:
        return int(self.clips.shape[0])

    @property
    def m(self) -> int:
        return int(self.clips.shape[1])

    def position(self, character: int) -> int:
        return self.characters.index(character)


@dataclass(frozen=True, eq=False)
class Cascade:
    """The motion cascade of a scene: its event graph, cycle order and node candidates, with the
    flat arrays the batched sampler gathers from.

    Flat candidate slots: participant ``q`` of candidate ``k`` of node ``n`` is slot
    ``base[n] + q * K_n + k``; ``f_clip``, ``f_S``/``f_Sinv``/``f_E``/``f_Einv`` (complex),
    ``f_s``/``f_e`` are indexed by slot.  Per edge: ``edge_from_base``/``edge_to_base`` (the slot
    of candidate 0 of the edge's character in its earlier/later node).  Path arrays: ``path_transform``
    (``(P, 3)`` dx, dz, dtheta), ``path_steps`` (frames at ``fps``) and ``pair_ptr`` (``(C*C+1,)``) of the
    transition table.  ``masks``: candidates alive after :func:`prune` (all True before).
    """

    scene: Scene
    graph: EventGraph
    order: CycleOrder
    nodes: tuple[NodeCandidates, ...]
    fps: float
    n_clips: int
    base: np.ndarray
    f_clip: np.ndarray
    f_S: Transform2D
    f_Sinv: Transform2D
    f_E: Transform2D
    f_Einv: Transform2D
    f_s: np.ndarray
    f_e: np.ndarray
    edge_qa: np.ndarray
    edge_qb: np.ndarray
    edge_from_base: np.ndarray
    edge_to_base: np.ndarray
    pair_ptr: np.ndarray
    path_transform: np.ndarray
    path_steps: np.ndarray
    time_limit: float
    masks: tuple[np.ndarray, ...]
    #: ``(x, y) -> M (K_x, K_y) bool`` for node pairs joined by edges, ``x < y``.
    constraints: Mapping[tuple[int, int], np.ndarray]

    def constraint(self, x: int, y: int) -> np.ndarray:
        """``M[k_x, k_y]``: every edge between nodes ``x`` and ``y`` has a path for these candidates."""
        return self.constraints[(x, y)] if x < y else self.constraints[(y, x)].T

    @cached_property
    def pack_leave(self) -> np.ndarray:
        """``(slots, 3)`` complex ``[E.r, E.p, e]``: leaving a node forwards."""
        return _pack(self.f_E, self.f_e)

    @cached_property
    def pack_arrive(self) -> np.ndarray:
        """``(slots, 3)`` complex ``[S^-1.r, S^-1.p, -s]``: arriving at a node forwards."""
        return _pack(self.f_Sinv, -self.f_s)

    @cached_property
    def pack_back_leave(self) -> np.ndarray:
        """``(slots, 3)`` complex ``[S.r, S.p, s]``: leaving a node backwards (against time)."""
        return _pack(self.f_S, self.f_s)

    @cached_property
    def pack_back_arrive(self) -> np.ndarray:
        """``(slots, 3)`` complex ``[E^-1.r, E^-1.p, -e]``: arriving at a node backwards."""
        return _pack(self.f_Einv, -self.f_e)

    def path_rows(self, idx: np.ndarray, forward: bool, out: np.ndarray | None = None) -> np.ndarray:
        """``(len(idx), 3)`` complex64 ``[T.r, T.p, d]`` of connecting paths ``idx`` (global
        indices), or ``[T^-1.r, T^-1.p, -d]`` when walked backwards (not ``forward``)
        (:func:`choreo.kernels.path_rows`).  Packed when needed: a scene uses a small part of the
        table (three_people 1.2 M of 11 M paths).  With ``out``, :data:`_XFORM` records
        ``(len(idx),)``, the rows are written there instead (and ``out`` returned)."""
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        if out is None:
            rows = np.zeros((len(idx), 3), np.complex64)
            kernels.path_rows(self.path_transform, self.path_steps, idx, float(self.fps), bool(forward),
                              rows.view(np.float32))
            return rows
        if out.dtype != _XFORM or out.shape != idx.shape:
            raise ValueError(f"path_rows: out must be {len(idx)} transform records, got {out.dtype} {out.shape}")
        kernels.path_rows(self.path_transform, self.path_steps, idx, float(self.fps), bool(forward),
                          out.view(np.float32).reshape(len(idx), -1))
        return out

    @cached_property
    def _edge_tables(self) -> dict[int, tuple[np.ndarray, np.ndarray, int] | None]:
        out: dict[int, tuple[np.ndarray, np.ndarray, int] | None] = {}
        g = self.graph
        for e in range(g.n_edges):
            a, b = int(g.edge_from[e]), int(g.edge_to[e])
            Ka, Kb = self.nodes[a].K, self.nodes[b].K
            if Ka * Kb > _EDGE_TABLE_MAX:
                out[e] = None
                continue
            ci = self.nodes[a].clips[:, self.edge_qa[e]]
            cj = self.nodes[b].clips[:, self.edge_qb[e]]
            pidx = (ci[:, None] * self.n_clips + cj[None, :]).reshape(-1)
            lo = self.pair_ptr[pidx]
            out[e] = (lo, self.pair_ptr[pidx + 1] - lo, Kb)
        return out

    @cached_property
    def _csr_cache(self) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
        return {}

    @cached_property
    def _sampler_cache(self) -> dict[tuple, Any]:
        """The sampler's tables per edge, cycle and walk step (:func:`_edge_rows`, :func:`_node_rows`,
        :func:`_step_table`), each node's constraints (:func:`_neighbours`), the constraints' CSR
        rows for re-pruning (:func:`_arc_tables`) and the (character, node) pairs the walks visit
        (:func:`track_closure`), built on first use."""
        return {}

    @cached_property
    def _cycle_cache(self) -> dict[int, tuple]:
        return {}

    def csr(self, x: int, y: int, masks: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Rows of ``constraint(x, y)`` restricted to ``masks[y]`` as CSR ``(indptr (K_x+1,), indices)``;
        cached while ``masks[y]`` is this cascade's own mask."""
        static = masks[y] is self.masks[y]
        if static and (x, y) in self._csr_cache:
            return self._csr_cache[(x, y)]
        out = _csr(self.constraint(x, y) & masks[y][None, :])
        if static:
            self._csr_cache[(x, y)] = out
        return out

    def edge_paths(self, e: int) -> tuple[np.ndarray, np.ndarray, int] | None:
        """``(lo, count, K_b)`` of edge ``e``: the first path and the number of paths of the clip
        pair of candidates ``(k_a, k_b)`` at flat index ``k_a * K_b + k_b``; None for huge nodes."""
        return self._edge_tables[e]

    @cached_property
    def placement(self) -> tuple[tuple[int, ...], tuple]:
        """:meth:`choreo.eventgraph.CycleOrder.placement`, computed once."""
        return self.order.placement()

    def with_masks(self, masks: Sequence[np.ndarray]) -> Cascade:
        return dataclasses.replace(self, masks=tuple(np.asarray(m, bool) for m in masks))


def _pack(t: Transform2D, seconds: np.ndarray) -> np.ndarray:
    """``(slots, 3)`` complex64 ``[t.r, t.p, seconds]``: a transform and a time, one row per slot."""
    return np.stack([t.r, t.p, seconds + 0j], axis=1).astype(np.complex64)


def _role_clips(db, verb: str, role: str, event: Event, filter_role: str | None = None) -> np.ndarray:
    """Database clip indices of ``verb``/``role`` whose phrases satisfy the event's filters."""
    fr = role if filter_role is None else filter_role
    return np.array([i for i, c in enumerate(db.clips)
                     if c["verb"] == verb and c["role"] == role and clip_matches(event, fr, c.get("phrases") or {})],
                    dtype=np.int64)


def _clip_frames(db, clips: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    first = db.clip_start[clips].astype(np.int64)
    last = db.clip_stop[clips].astype(np.int64) - 1
    return first, last


def _tr(t: Transform2D, idx) -> Transform2D:
    return Transform2D(t.r[idx], t.p[idx])


def _single_node(db, event: Event, chars: tuple[int, ...], config: SynthesisConfig, rng: np.random.Generator,
                 path_out: np.ndarray, path_in: np.ndarray, nexts: Sequence[str | None], prevs: Sequence[str | None],
                 names: Sequence[str]) -> NodeCandidates:
    verb = event.verb
    kind = "idle" if verb == IDLE else "single"
    role = "single" if verb == IDLE or not VERBS[verb].pair else "active"  # a punch in the air: the active half
    opts = _role_clips(db, verb, role, event, filter_role=None if verb == IDLE else role)
    m = len(chars)
    per = []
    for q in range(m):
        # In a group, a clip this character could never leave or enter is dropped before the
        # product of the participants' choices is formed (pruning would drop it anyway).
        ok = np.ones(len(opts), bool)
        if m > 1 and len(opts):
            if nexts[q] is not None:
                ok &= path_out[opts]
            if prevs[q] is not None:
                ok &= path_in[opts]
            if not ok.any():
                side = [f"left towards event {nexts[q]!r}" if nexts[q] is not None else "",
                        f"entered from event {prevs[q]!r}" if prevs[q] is not None else ""]
                raise SynthesisError(
                    f"event {event.id!r} ({verb}; {', '.join(names[c] for c in chars)}): none of the {len(opts)} "
                    f"{verb!r} clips {names[chars[q]]} could play can be {' and '.join(x for x in side if x)} "
                    "through a connecting path (the transition table has none); the spec is impossible with this "
                    "database: add clips that the motion graph connects, or change the event")
        per.append(opts[ok])
    sizes = [len(p) for p in per]
    total = int(np.prod(sizes, dtype=np.float64)) if m else 0
    if total == 0:
        tuples = np.zeros((0, m), np.int64)
    elif total <= config.max_node_candidates:
        grids = np.meshgrid(*[np.arange(s) for s in sizes], indexing="ij")
        tuples = np.stack([g.reshape(-1) for g in grids], axis=1)
    else:
        raw = np.stack([rng.integers(0, s, size=4 * config.max_node_candidates) for s in sizes], axis=1)
        tuples = np.unique(raw, axis=0)
        tuples = tuples[np.sort(rng.permutation(len(tuples))[:config.max_node_candidates])]
    clips = np.stack([per[q][tuples[:, q]] for q in range(m)], axis=1) if len(tuples) else np.zeros((0, m), np.int64)
    K = len(clips)
    # formation: participants on a circle facing its centre (module docstring)
    phi = 2.0 * np.pi * np.arange(m) / m
    R = config.formation_spacing / (2.0 * np.sin(np.pi / m)) if m > 1 else 0.0
    F = Transform2D(np.exp(1j * phi), R * (1.0 - np.exp(1j * phi)))
    first, last = _clip_frames(db, clips.reshape(-1))
    g_first = gr.from_ground(db.ground[first]).r.reshape(K, m), gr.from_ground(db.ground[first]).p.reshape(K, m)
    G0 = Transform2D(*g_first)
    Fb = Transform2D(np.broadcast_to(F.r, (K, m)), np.broadcast_to(F.p, (K, m)))
    A = gr.compose(Fb, gr.inverse(G0))
    GL = gr.from_ground(db.ground[last])
    E = gr.compose(A, Transform2D(GL.r.reshape(K, m), GL.p.reshape(K, m)))
    s = np.zeros((K, m))
    e = ((last - first) / db.fps).reshape(K, m)
    return NodeCandidates(event, chars, kind, clips, np.full(K, -1, np.int64), np.zeros(K, np.int64),
                          A, Fb, E, s, e, np.zeros((K, m), np.int64), Fb)


def _pair_node(db, event: Event, chars: tuple[int, ...]) -> NodeCandidates:
    info = VERBS[event.verb]
    if len(chars) != 2:
        raise SynthesisError(
            f"event {event.id!r}: verb {event.verb!r} is a two-person verb and takes one subject and one object "
            f"({'two subjects for the symmetric verb' if info.symmetric else 'e.g. subjects: [A], objects: [B]'}), "
            f"but it has {len(chars)} participants; split it into one event per pair")
    index = {c["id"]: i for i, c in enumerate(db.clips)}
    roles = event.roles
    rows = []  # (pair index, clip of participant 0, clip of participant 1, participant holding the active clip)
    for pi, p in enumerate(db.pairs):
        if p.get("verb") != event.verb or p["active"] not in index or p["responsive"] not in index:
            continue
        a, r = index[p["active"]], index[p["responsive"]]
        ca, cr = db.clips[a], db.clips[r]
        if info.symmetric:
            if roles != ("active", "active"):
                continue
            for first, second, act in ((a, r, 0), (r, a, 1)):
                if (clip_matches(event, "active", db.clips[first].get("phrases") or {})
                        and clip_matches(event, "active", db.clips[second].get("phrases") or {})):
                    rows.append((pi, first, second, act))
        else:
            if roles != ("active", "responsive") or ca["role"] != "active" or cr["role"] != "responsive":
                continue
            if clip_matches(event, "active", ca.get("phrases") or {}) and clip_matches(
                    event, "responsive", cr.get("phrases") or {}):
                rows.append((pi, a, r, 0))
    K = len(rows)
    arr = np.array(rows, dtype=np.int64).reshape(K, 4)
    pair, clips, active = arr[:, 0], arr[:, 1:3], arr[:, 3]
    # each participant's placement in the active clip's world, and its start time there (s)
    Tx = np.array([db.pairs[i]["transform"] for i in pair], dtype=float).reshape(K, 3)
    off = np.array([db.pairs[i]["time_offset"] for i in pair], dtype=float) / db.fps
    is_resp = np.stack([active != 0, active != 1], axis=1)  # (K, 2): participant holds the responsive clip
    Txc = gr.from_ground(Tx)
    W = Transform2D(np.where(is_resp, Txc.r[:, None], 1.0 + 0j), np.where(is_resp, Txc.p[:, None], 0j))
    t_start = np.where(is_resp, off[:, None], 0.0)
    first, last = _clip_frames(db, clips.reshape(-1))
    G0 = gr.from_ground(db.ground[first])
    GL = gr.from_ground(db.ground[last])
    G0 = Transform2D(G0.r.reshape(K, 2), G0.p.reshape(K, 2))
    GL = Transform2D(GL.r.reshape(K, 2), GL.p.reshape(K, 2))
    world0 = gr.compose(W, G0)  # participants' first frames in the active clip's world
    N0inv = gr.inverse(_tr(world0, (slice(None), slice(0, 1))))  # node frame: participant 0's first frame
    A = gr.compose(Transform2D(np.broadcast_to(N0inv.r, (K, 2)), np.broadcast_to(N0inv.p, (K, 2))), W)
    S = gr.compose(A, G0)
    E = gr.compose(A, GL)
    s = t_start - t_start[:, :1]
    e = s + ((last - first) / db.fps).reshape(K, 2)
    fa = np.array([db.pairs[i]["active_contact"] for i in pair], dtype=np.int64).reshape(K)
    fr = np.array([db.pairs[i]["responsive_contact"] for i in pair], dtype=np.int64).reshape(K)
    ref = np.where(is_resp, fr[:, None], fa[:, None])
    GR = gr.from_ground(db.ground[first + ref.reshape(-1)])
    R = gr.compose(A, Transform2D(GR.r.reshape(K, 2), GR.p.reshape(K, 2)))
    return NodeCandidates(event, chars, "pair", clips, pair, active, A, S, E, s, e, ref, R)


def build_cascade(scene: Scene, db, paths, config: SynthesisConfig = SynthesisConfig(),
                  rng: np.random.Generator | None = None, order: CycleOrder | None = None) -> Cascade:
    """The motion cascade of ``scene`` (pseudo nodes already inserted, see :func:`prepare_scene`).

    ``paths`` is the :class:`choreo.paths.PathTable` of ``db``'s motion graph; ``rng`` draws
    subsets of group candidates (only when a group has more than ``max_node_candidates``).
    Raises :class:`SynthesisError` for an event with no matching clips.
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    graph = EventGraph.from_scene(scene)
    order = order if order is not None else order_cycles(graph)
    if paths.n_clips != len(db.clips):
        raise SynthesisError(f"the transition table has {paths.n_clips} clips, the database {len(db.clips)}: "
                             "it was built for another database; rebuild it (choreo.paths.load_or_build_paths)")
    counts = paths.counts
    path_out = counts.sum(axis=1) > 0
    path_in = counts.sum(axis=0) > 0
    nodes = []
    for n, ev in enumerate(scene.events):
        chars = graph.participants[n]
        cname = graph.characters
        info = VERBS.get(ev.verb)
        if info is not None and info.pair and (ev.objects or info.symmetric):  # a captured pair's two clips
            node = _pair_node(db, ev, chars)
        else:
            pos = [graph.chains[c].index(n) for c in chars]
            nexts = [scene.events[graph.chains[c][i + 1]].id if i + 1 < len(graph.chains[c]) else None
                     for c, i in zip(chars, pos)]
            prevs = [scene.events[graph.chains[c][i - 1]].id if i > 0 else None for c, i in zip(chars, pos)]
            node = _single_node(db, ev, chars, config, rng, path_out, path_in, nexts, prevs, cname)
        if node.K == 0:
            filt = phrase_filters(ev)
            what = ("idle clips (verb 'idle'; build the database with BuildOptions.idle_clips)" if ev.verb == IDLE
                    else f"clips of verb {ev.verb!r} in roles {sorted(set(ev.roles))}"
                         + (f" matching phrases {filt}" if filt else ""))
            raise SynthesisError(
                f"event {ev.id!r} ({ev.verb}, {', '.join(cname[c] for c in chars)}): the database has no {what}"
                + "; loosen its phrases or add such clips")
        nodes.append(node)
    return _finish_cascade(scene, graph, order, tuple(nodes), db.fps, paths)


def _finish_cascade(scene, graph, order, nodes, fps, paths) -> Cascade:
    sizes = np.array([nd.K * nd.m for nd in nodes], np.int64)
    base = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)

    def flat(get):
        return np.concatenate([np.asarray(get(nd)).T.reshape(-1) for nd in nodes]) if nodes else np.zeros(0)

    f_clip = flat(lambda nd: nd.clips).astype(np.int64)
    f_S = Transform2D(flat(lambda nd: nd.S.r), flat(lambda nd: nd.S.p))
    f_E = Transform2D(flat(lambda nd: nd.E.r), flat(lambda nd: nd.E.p))
    f_s = flat(lambda nd: nd.s).astype(float)
    f_e = flat(lambda nd: nd.e).astype(float)
    E_ = graph.n_edges
    qa = np.zeros(E_, np.int64)
    qb = np.zeros(E_, np.int64)
    fb = np.zeros(E_, np.int64)
    tb = np.zeros(E_, np.int64)
    for e in range(E_):
        c, a, b = int(graph.edge_character[e]), int(graph.edge_from[e]), int(graph.edge_to[e])
        qa[e], qb[e] = nodes[a].position(c), nodes[b].position(c)
        fb[e] = base[a] + qa[e] * nodes[a].K
        tb[e] = base[b] + qb[e] * nodes[b].K
    counts = paths.counts
    cons: dict[tuple[int, int], np.ndarray] = {}
    for e in range(E_):
        a, b = int(graph.edge_from[e]), int(graph.edge_to[e])
        ca = nodes[a].clips[:, qa[e]]
        cb = nodes[b].clips[:, qb[e]]
        M = counts[ca[:, None], cb[None, :]] > 0
        key, Mk = ((a, b), M) if a < b else ((b, a), M.T)
        cons[key] = cons[key] & Mk if key in cons else Mk
    masks = tuple(np.ones(nd.K, bool) for nd in nodes)
    return Cascade(scene, graph, order, nodes, float(fps), int(paths.n_clips), base, f_clip, f_S, gr.inverse(f_S),
                   f_E, gr.inverse(f_E), f_s, f_e, qa, qb, fb, tb, np.asarray(paths.pair_ptr, np.int64),
                   paths.transform, paths.steps, float(paths.time_limit), masks, cons)


# =========================================================================== pruning


class _Killer(NamedTuple):
    node: int
    other: int  # the neighbour (arc consistency) or -1 (cycle feasibility, dead clips)
    cycle: int  # index into order.cycles for cycle feasibility, else -1
    edge: int = -1  # an edge whose clips have no paths at all (leaving or entering)


def _neighbours(cascade: Cascade) -> dict[int, list[tuple[int, int]]]:
    """The constraints (node pairs) each node takes part in (cached on the cascade)."""
    key = ("neighbours",)
    if key not in cascade._sampler_cache:
        nb: dict[int, list[tuple[int, int]]] = defaultdict(list)
        for (x, y) in cascade.constraints:
            nb[x].append((x, y))
            nb[y].append((x, y))
        cascade._sampler_cache[key] = nb
    return cascade._sampler_cache[key]


def _arc_consistency(cascade: Cascade, masks: list[np.ndarray], start: Sequence[int] | None = None,
                     fm: Mapping[tuple[int, int], np.ndarray] | None = None) -> _Killer | None:
    """AC-3 on ``masks`` in place; returns what emptied a node, or None.  ``start``: nodes whose
    masks changed (default: every constraint is revised)."""
    nb = _neighbours(cascade)
    fm = fm if fm is not None else {k: v.astype(np.float32) for k, v in cascade.constraints.items()}
    if start is None:
        queue = deque(sorted(cascade.constraints))
    else:
        queue = deque(sorted({k for n in start for k in nb[n]}))
    queued = set(queue)
    while queue:
        key = queue.popleft()
        queued.discard(key)
        x, y = key
        M = fm[key]
        mx, my = masks[x], masks[y]
        nx_ = mx & ((M @ my.astype(np.float32)) > 0)
        ny_ = my & ((nx_.astype(np.float32) @ M) > 0)
        for node, new, old, other in ((x, nx_, mx, y), (y, ny_, my, x)):
            kept = np.count_nonzero(new)  # new lies within old: fewer means changed
            if not kept:
                masks[node] = new
                return _Killer(node, other, -1)
            if kept != np.count_nonzero(old):
                masks[node] = new
                for k2 in nb[node]:
                    if k2 != key and k2 not in queued:
                        queue.append(k2)
                        queued.add(k2)
    return None


class _ArcTables(NamedTuple):
    """The constraints of a cascade as CSR rows for :func:`choreo.kernels.arc_consistency`
    (see there); constraint ids number the node pairs in sorted order."""

    key_x: np.ndarray
    key_y: np.ndarray
    node_off: np.ndarray
    fwd_start: np.ndarray
    fwd_ptr: np.ndarray
    fwd_idx: np.ndarray
    bwd_start: np.ndarray
    bwd_ptr: np.ndarray
    bwd_idx: np.ndarray
    nb_ptr: np.ndarray
    nb_key: np.ndarray


def _arc_tables(cascade: Cascade) -> _ArcTables:
    """:class:`_ArcTables` of ``cascade`` (cached on it)."""
    key = ("arc",)
    if key not in cascade._sampler_cache:
        keys = tuple(sorted(cascade.constraints))
        node_off = np.concatenate([[0], np.cumsum([len(m) for m in cascade.masks])]).astype(np.int64)
        sides = []
        for transpose in (False, True):  # x's rows over y's candidates, then y's over x's
            start, ptrs, idxs, n_ptr, n_idx = [], [], [], 0, 0
            for xy in keys:
                M = np.asarray(cascade.constraints[xy], bool)
                ptr, idx = _csr(M.T if transpose else M)
                start.append(n_ptr)
                ptrs.append(ptr + n_idx)
                idxs.append(idx)
                n_ptr, n_idx = n_ptr + len(ptr), n_idx + len(idx)
            sides.append((np.array(start, np.int64), _cat64(ptrs), _cat64(idxs)))
        nb, ids = _neighbours(cascade), {xy: c for c, xy in enumerate(keys)}
        of_node = [[ids[xy] for xy in nb.get(n, ())] for n in range(len(cascade.masks))]
        nb_ptr = np.concatenate([[0], np.cumsum([len(c) for c in of_node])]).astype(np.int64)
        cascade._sampler_cache[key] = _ArcTables(
            np.array([x for x, _ in keys], np.int64), np.array([y for _, y in keys], np.int64), node_off,
            *sides[0], *sides[1], nb_ptr, np.array([c for cs in of_node for c in cs], np.int64))
    return cascade._sampler_cache[key]


def _cat64(arrays: Sequence[np.ndarray]) -> np.ndarray:
    return np.concatenate(arrays).astype(np.int64) if len(arrays) else np.zeros(0, np.int64)


def _dead_clips(cascade: Cascade, masks: list[np.ndarray]) -> _Killer | None:
    """Drop candidates whose clip has no path at all out along an edge leaving the node, or in
    along an edge entering it (the commonest dead end: a clip the motion graph cannot leave)."""
    counts = np.diff(cascade.pair_ptr).reshape(cascade.n_clips, cascade.n_clips)
    out_ok, in_ok = counts.sum(axis=1) > 0, counts.sum(axis=0) > 0
    g = cascade.graph
    for e in range(g.n_edges):
        ends = ((int(g.edge_from[e]), cascade.edge_qa[e], out_ok), (int(g.edge_to[e]), cascade.edge_qb[e], in_ok))
        for node, q, ok in ends:
            masks[node] = masks[node] & ok[cascade.nodes[node].clips[:, q]]
            if not masks[node].any():
                return _Killer(node, -1, -1, e)
    return None


def _cycle_feasible(cascade: Cascade, masks: list[np.ndarray]) -> tuple[bool, _Killer | None]:
    """Cycle feasibility on every cycle of the order: drop candidates through which no closed
    combination exists.  Returns (anything changed, killer or None)."""
    changed = False
    for ci, cyc in enumerate(cascade.order.cycles):
        nodes = list(cyc.walk.nodes)  # start ... start
        L = len(nodes) - 1
        mats = []
        for i in range(L):
            x, y = nodes[i], nodes[i + 1]
            M = cascade.constraint(x, y)[masks[x]][:, masks[y]].astype(np.float32)
            mats.append(M)
        for r in range(L):
            x = nodes[r]
            P = mats[r]
            for i in range(1, L - 1):
                P = np.minimum(P @ mats[(r + i) % L], 1.0)
            last = mats[(r + L - 1) % L]
            diag = (P * last.T).sum(axis=1) > 0 if L > 1 else np.diag(P) > 0
            if not diag.all():
                idx = np.flatnonzero(masks[x])
                masks[x] = masks[x].copy()
                masks[x][idx[~diag]] = False
                changed = True
                if not masks[x].any():
                    return True, _Killer(x, -1, ci)
                # the matrices touching x shrink
                return True, None
    return changed, None


def _describe_kill(cascade: Cascade, killer: _Killer, original: Sequence[int]) -> str:
    g, sc = cascade.graph, cascade.scene
    n = killer.node
    ev = sc.events[n]
    nd = cascade.nodes[n]
    who = ", ".join(g.characters[c] for c in nd.characters)
    what = {"pair": "clip pairs", "single": "clips" if nd.m == 1 else "clip combinations",
            "idle": "idle clips"}[nd.kind]
    head = (f"event {ev.id!r} ({ev.verb}{', pseudo idle node' if ev.pseudo else ''}; {who}): none of its "
            f"{original[n]} candidate {what} is left after pruning (paper Figure 3): ")
    if killer.edge >= 0:
        e = killer.edge
        c = g.characters[int(g.edge_character[e])]
        a, b = g.events[int(g.edge_from[e])], g.events[int(g.edge_to[e])]
        leaving = int(g.edge_from[e]) == n
        verb = ev.verb
        body = (f"{c}'s {verb!r} clips here have no connecting path at all "
                f"{'out of them (towards' if leaving else 'into them (from'} event {b if leaving else a!r}, "
                f"{c}'s edge {a} -> {b}): the motion graph does not "
                f"{'leave' if leaving else 'reach'} them (choreo.graph MotionGraph.clip_alive)")
    elif killer.other >= 0:
        o = killer.other
        edges = [e for e in range(g.n_edges) if {int(g.edge_from[e]), int(g.edge_to[e])} == {n, o}]
        desc = "; ".join(f"{g.characters[int(g.edge_character[e])]}'s edge {g.events[int(g.edge_from[e])]} -> "
                         f"{g.events[int(g.edge_to[e])]}" for e in edges)
        body = (f"no candidate has a connecting path (within {cascade.time_limit:g} s, the transition table) to or "
                f"from any remaining candidate of event {g.events[o]!r} along {desc}")
    else:
        cyc = cascade.order.cycles[killer.cycle]
        names = " - ".join(g.events[x] for x in cyc.walk.nodes)
        body = (f"no combination of candidates closes the cycle {names} (every character needs a connecting path "
                f"along its edge of the cycle)")
    return (head + body + ". The spec is impossible with this database: loosen the events' phrases, "
            f"{_IDLE_ADVICE}or add clips that connect (a clip the motion graph cannot reach or leave has no "
            "paths at all).")


#: Part of :func:`_describe_kill`'s advice, left out once idle bridge nodes were tried (:func:`pruned_cascade`).
_IDLE_ADVICE = "put an idle event between them, "


def prune(cascade: Cascade) -> Cascade:
    """Prune the cascade (module docstring, Figure 3) until stable; the returned cascade's
    ``masks`` mark the surviving candidates.  Raises :class:`SynthesisError` naming the event
    and the edge or cycle that emptied it."""
    masks = [m.copy() for m in cascade.masks]
    original = [int(m.sum()) for m in masks]
    fm = {k: v.astype(np.float32) for k, v in cascade.constraints.items()}
    killer = _dead_clips(cascade, masks)
    if killer is None:
        killer = _arc_consistency(cascade, masks, fm=fm)
    while killer is None:
        changed, killer = _cycle_feasible(cascade, masks)
        if killer is not None or not changed:
            break
        killer = _arc_consistency(cascade, masks, fm=fm)
    if killer is not None:
        err = SynthesisError(_describe_kill(cascade, killer, original))
        err.events = (cascade.graph.events[killer.node],
                      cascade.graph.events[killer.other] if killer.other >= 0 else None)
        raise err
    return cascade.with_masks(masks)


# =========================================================================== selection


@dataclass(frozen=True)
class Selection:
    """One candidate scene's choices: ``node_choice (V,) int`` candidate per node, ``path (E,) int``
    global path index per edge (into the transition table), ``closure (n_cycles, 4)`` the best
    sample's ``(xi, |v| m, |theta| rad, |delta| s)`` per cycle, ``attempts`` restarts used + 1,
    ``valid (n_cycles,)`` number of valid samples of each cycle in the final attempt."""

    node_choice: np.ndarray
    path: np.ndarray
    closure: np.ndarray
    attempts: int
    valid: np.ndarray


class _Failed(Exception):
    pass


def _csr(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of a boolean matrix as CSR (indptr, indices)."""
    rows, cols = np.nonzero(M)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=M.shape[0]))]).astype(np.int64)
    return indptr, cols.astype(np.int64)


def _path_of(cascade: Cascade, e: int, ka, kb, u):
    """Global path index for edge ``e`` with candidates ``ka`` (earlier node) and ``kb``, chosen by
    ``u`` in [0, 1); and whether the pair has any path."""
    tab = cascade.edge_paths(e)
    if tab is not None:
        lo_t, cnt_t, Kb = tab
        flat = ka * Kb + kb
        lo, cnt = np.take(lo_t, flat), np.take(cnt_t, flat)
    else:
        ci = cascade.f_clip[cascade.edge_from_base[e] + ka]
        cj = cascade.f_clip[cascade.edge_to_base[e] + kb]
        pidx = ci * cascade.n_clips + cj
        lo = cascade.pair_ptr[pidx]
        cnt = cascade.pair_ptr[pidx + 1] - lo
    p = lo + np.minimum((u * cnt).astype(np.int64), np.maximum(cnt - 1, 0))
    return p, cnt > 0


def _step_transform(cascade: Cascade, e: int, forward: bool, kx, ky, p):
    """Transform ``(r, p)`` and signed time (s) of walking edge ``e`` from node x (choice ``kx``)
    to node y (``ky``) with path ``p`` (float64; scalars or arrays): forwards ``E o P o S^-1``
    and ``e + d - s``, backwards the inverse ``S o P^-1 o E^-1`` and ``-(e + d - s)``."""
    fb, tb = cascade.edge_from_base[e], cascade.edge_to_base[e]
    T = gr.from_ground(np.asarray(cascade.path_transform[p], np.float64))
    d = np.asarray(cascade.path_steps[p], np.float64) / cascade.fps
    if forward:
        a, b = fb + kx, tb + ky
        A, B, C = (cascade.f_E.r[a], cascade.f_E.p[a]), T, (cascade.f_Sinv.r[b], cascade.f_Sinv.p[b])
        dt = cascade.f_e[a] + d - cascade.f_s[b]
    else:  # x is the later node (edge_to), y the earlier
        a, b = tb + kx, fb + ky
        A, B, C = (cascade.f_S.r[a], cascade.f_S.p[a]), gr.inverse(T), (cascade.f_Einv.r[b], cascade.f_Einv.p[b])
        dt = -(cascade.f_e[b] + d - cascade.f_s[a])
    r = A[0] * B[0]
    pp = A[1] + A[0] * (B[1] + B[0] * C[1])
    return r * C[0], pp, dt


def _score(config: SynthesisConfig, r, p, dt):
    return np.abs(p) + config.w_angle * np.abs(np.angle(r)) + config.w_time * np.abs(dt)


def _pack_rows(cascade: Cascade, table: np.ndarray, base: int, K: int) -> np.ndarray:
    return table[base:base + K]


def _compose_packed(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A o B`` of packed ``[rotation, offset, time]`` rows (broadcast)."""
    out = np.empty(np.broadcast_shapes(A.shape, B.shape), np.complex64)
    out[..., 0] = A[..., 0] * B[..., 0]
    out[..., 1] = A[..., 1] + A[..., 0] * B[..., 1]
    out[..., 2] = A[..., 2] + B[..., 2]
    return out


def _cycle_tables(cascade: Cascade, ci: int) -> tuple[tuple, list[tuple]]:
    """For cycle ``ci``'s walk ``n_0 -> n_1 -> ... -> n_L = n_0``: per candidate, the transform
    of leaving ``n_0`` on step 1, and for ``i = 1 .. L`` that of ``arrive at n_i o leave n_i``
    between steps i and i + 1 (for ``i = L`` only arriving back at ``n_0``); so that the walk is
    ``leave_0 o P_1 o node_1 o P_2 o ... o P_L o node_L``.  Each as ``(rotation complex64 (K,),
    offset complex64 (K,), time float32 (K,))``."""
    cache = cascade._cycle_cache
    if ci in cache:
        return cache[ci]
    steps = cascade.order.cycles[ci].walk.steps

    def leave(st) -> np.ndarray:
        nd = cascade.nodes[st.node_from]
        if st.forward:
            return _pack_rows(cascade, cascade.pack_leave, int(cascade.edge_from_base[st.edge]), nd.K)
        return _pack_rows(cascade, cascade.pack_back_leave, int(cascade.edge_to_base[st.edge]), nd.K)

    def arrive(st) -> np.ndarray:
        nd = cascade.nodes[st.node_to]
        if st.forward:
            return _pack_rows(cascade, cascade.pack_arrive, int(cascade.edge_to_base[st.edge]), nd.K)
        return _pack_rows(cascade, cascade.pack_back_arrive, int(cascade.edge_from_base[st.edge]), nd.K)

    def soa(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.ascontiguousarray(rows[:, 0]), np.ascontiguousarray(rows[:, 1]),
                np.ascontiguousarray(rows[:, 2].real.astype(np.float32)))

    first = soa(leave(steps[0]))
    nodes = [soa(_compose_packed(arrive(steps[i]), leave(steps[i + 1]))) for i in range(len(steps) - 1)]
    out = (first, nodes + [soa(arrive(steps[-1]))])
    cache[ci] = out
    return out


#: The sampler's record layouts (:mod:`choreo.kernels`, whose loops read them).
_XFORM, _ROW, _ENTRY, _PAIR = kernels.XFORM, kernels.ROW, kernels.ENTRY, kernels.PAIR
_NO_ROWS = np.zeros(0, _XFORM)  # the edge rows of a step whose edge is decided
_NO_U = np.zeros(0)
_ALL_VALID = np.ones(1, bool)


def _transforms(N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Empty per-sample transforms ``(rotation complex64, offset complex64, time float32)``, as
    the draw kernels fill them."""
    return np.empty(N, np.complex64), np.empty(N, np.complex64), np.empty(N, np.float32)


class _EdgeRows(NamedTuple):
    """The connecting paths one walk direction of edge ``e`` can use, gathered once.

    Between the distinct clips ``ua`` of the alive candidates (the cascade's own masks) of the
    edge's earlier node and those ``ub`` of its later node; ``pairs`` ``(len(ua) * len(ub),)``
    :data:`_PAIR`, clip pair ``ia * len(ub) + ib``; ``rows`` :data:`_XFORM` holds the pairs' paths
    (:meth:`Cascade.path_rows`, inverted when walked backwards), pair after pair, plus a zero
    row at the end.  ``ia``/``ib`` ``(K,)``: each
    candidate's clip as an index into ``ua``/``ub`` (-1 for candidates pruned away)."""

    rows: np.ndarray
    pairs: np.ndarray
    ia: np.ndarray
    ib: np.ndarray
    nb: int


def _edge_rows(cascade: Cascade, e: int, forward: bool) -> _EdgeRows:
    """:class:`_EdgeRows` of edge ``e`` (cached on the cascade)."""
    key = ("edge", e, forward)
    cache = cascade._sampler_cache
    if key in cache:
        return cache[key]
    g = cascade.graph
    ends = []
    for n, q in ((int(g.edge_from[e]), cascade.edge_qa[e]), (int(g.edge_to[e]), cascade.edge_qb[e])):
        clips, alive = cascade.nodes[n].clips[:, q], cascade.masks[n]
        u = np.unique(clips[alive])
        i = np.full(len(clips), -1, np.int64)
        i[alive] = np.searchsorted(u, clips[alive])
        ends.append((u, i))
    (ua, ia), (ub, ib) = ends
    pidx = (ua[:, None] * cascade.n_clips + ub[None, :]).reshape(-1)
    pairs = np.zeros(len(pidx), _PAIR)
    lo = cascade.pair_ptr[pidx]
    cnt = cascade.pair_ptr[pidx + 1] - lo
    pairs["lo"], pairs["cnt"] = lo, cnt
    pairs["clo"] = np.cumsum(cnt) - cnt
    total = int(cnt.sum())
    rows = np.zeros(total + 1, _XFORM)
    idx = np.repeat(lo - pairs["clo"], cnt) + np.arange(total)  # the pairs' paths, pair after pair
    cascade.path_rows(idx, forward, out=rows[:total])
    out = _EdgeRows(rows, pairs, ia, ib, len(ub))
    cache[key] = out
    return out


def _pairs_of(cascade: Cascade, e: int, forward: bool, ka, kb) -> np.ndarray:
    """The :data:`_PAIR` records of edge ``e`` (:func:`_edge_rows`) for alive candidates ``ka`` of
    its earlier node and ``kb`` of its later node (ints or arrays).  Where the two nodes have at
    most :data:`_PAIR_TABLE_MAX` candidate pairs, through one table of them all (cached)."""
    er = _edge_rows(cascade, e, forward)
    flat = _pair_table(cascade, e, forward)
    if flat is None:
        return np.take(er.pairs, np.take(er.ia, ka) * er.nb + np.take(er.ib, kb), mode="clip")
    return np.take(flat, ka * len(er.ib) + kb)


def _pair_table(cascade: Cascade, e: int, forward: bool) -> np.ndarray | None:
    """:func:`_pairs_of`'s table of the :data:`_PAIR` of every two alive candidates of edge ``e``'s
    nodes, ``(K_a * K_b,)`` (``None`` above :data:`_PAIR_TABLE_MAX` pairs); cached."""
    key = ("pairs", e, forward)
    cache = cascade._sampler_cache
    if key not in cache:
        er = _edge_rows(cascade, e, forward)
        Ka, Kb = len(er.ia), len(er.ib)
        cache[key] = (None if Ka * Kb > _PAIR_TABLE_MAX else
                      np.take(er.pairs, (er.ia[:, None] * er.nb + er.ib[None, :]).reshape(-1), mode="clip"))
    return cache[key]


def prepare_selection(cascade: Cascade) -> None:
    """Build every table motion selection will read from the pruned ``cascade`` (they depend on
    nothing else): each cycle's node rows, the CSR of each walk step onto a node still to choose,
    the paths of each edge so walked and the pair tables of free edges between chosen nodes, and
    the tree edges' path tables.  Selection builds them on first use anyway;
    :func:`generate` builds them before it forks workers, so that the workers share one copy
    instead of each building its own (three_people: 1.2 M path rows, 40 MB, ~0.1 s and 10,000
    page faults a worker).  Follows :func:`_sample_cycle`: a step's node is still to choose
    unless an earlier cycle, or this cycle's start or an earlier step, has chosen it."""
    chosen = np.zeros(cascade.graph.n_nodes, bool)
    for ci, cyc in enumerate(cascade.order.cycles):
        _node_rows(cascade, ci)
        free = set(cyc.free_edges)
        known = chosen.copy()
        known[cyc.walk.start] = True
        for i, st in enumerate(cyc.walk.steps):
            if not known[st.node_to]:
                _step_table(cascade, ci, i)
                known[st.node_to] = True
            elif st.edge in free:
                _pair_table(cascade, st.edge, st.forward)
        chosen[list(cyc.walk.nodes)] = True
    cascade._edge_tables  # the trees' (_path_of)
    _arc_tables(cascade)  # re-pruning's (_fix)


def _node_rows(cascade: Cascade, ci: int) -> list[np.ndarray]:
    """The per-node tables of :func:`_cycle_tables` (``node_i``, ``i = 1 .. L``) of cycle ``ci``
    as :data:`_XFORM` records (cached)."""
    key = ("nodes", ci)
    cache = cascade._sampler_cache
    if key not in cache:
        out = []
        for t in _cycle_tables(cascade, ci)[1]:
            rec = np.zeros(len(t[0]), _XFORM)
            rec["r"], rec["p"], rec["t"] = t
            out.append(rec)
        cache[key] = out
    return cache[key]


def _step_table(cascade: Cascade, ci: int, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step ``i`` (``x -> y`` on edge ``e``) of cycle ``ci``'s walk: the CSR of
    ``constraint(x, y)`` between the alive candidates (the cascade's own masks) of ``x`` and
    ``y`` as ``rows`` ``(K_x,)`` :data:`_ROW` and ``entries`` :data:`_ENTRY`, with ``lo``, each
    entry's first path in the transition table.  Within a row the entries are in increasing
    ``k_y``, as :func:`_csr` lists them.  Cached."""
    key = ("step", ci, i)
    cache = cascade._sampler_cache
    if key in cache:
        return cache[key]
    st = cascade.order.cycles[ci].walk.steps[i]
    x, y = st.node_from, st.node_to
    M = cascade.constraint(x, y) & cascade.masks[x][:, None] & cascade.masks[y][None, :]
    indptr, indices = _csr(M)
    rows = np.zeros(len(indptr) - 1, _ROW)
    rows["lo"], rows["cnt"] = indptr[:-1], np.diff(indptr)
    kx = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    ka, kb = (kx, indices) if st.forward else (indices, kx)
    er = _edge_rows(cascade, st.edge, st.forward)
    pair = np.take(er.pairs, er.ia[ka] * er.nb + er.ib[kb])
    entries = np.zeros(len(indices), _ENTRY)
    entries["k"], entries["cnt"], entries["clo"] = indices, pair["cnt"], pair["clo"]
    out = (rows, entries, pair["lo"].copy())
    cache[key] = out
    return out


def _step_within(cascade: Cascade, ci: int, i: int, masks: Sequence[np.ndarray], kx
                 ) -> tuple[np.ndarray | None, np.ndarray, np.ndarray]:
    """The entries of :func:`_step_table` whose ``k_y`` is alive in ``masks[y]``: for a decided
    ``x`` (``kx`` an int) only its row, ``(None, entries, lo)``; else ``(rows, entries, lo)``.
    The same lists, in the same order, as the CSR of ``constraint(x, y) & masks[y]``, for every
    ``x`` alive in ``masks[x]``; ``masks`` must lie within the cascade's own masks (selection
    only ever narrows them)."""
    rows, entries, lo = _step_table(cascade, ci, i)
    y = cascade.order.cycles[ci].walk.steps[i].node_to
    my = masks[y]
    static = my is cascade.masks[y]
    if not static and (my & ~cascade.masks[y]).any():
        raise ValueError(f"selection masks of node {y} are not within the cascade's masks")
    if np.ndim(kx) == 0:
        a = int(rows["lo"][kx])
        b = a + int(rows["cnt"][kx])
        if static:
            return None, entries[a:b], lo[a:b]
        keep = my[entries["k"][a:b]]
        return None, entries[a:b][keep], lo[a:b][keep]
    if static:
        return rows, entries, lo
    keep = my[entries["k"]]
    c = np.concatenate([[0], np.cumsum(keep)])
    first = rows["lo"].astype(np.int64)
    out = np.zeros(len(rows), _ROW)
    out["lo"] = c[first]
    out["cnt"] = c[first + rows["cnt"].astype(np.int64)] - out["lo"]
    return out, entries[keep], lo[keep]


def _sample_cycle(cascade: Cascade, ci: int, choice: np.ndarray, path: np.ndarray, masks: list[np.ndarray],
                  rng: np.random.Generator, N: int, config: SynthesisConfig,
                  timing: dict[str, float]) -> tuple[np.ndarray, int]:
    """Sample cycle ``ci``'s free nodes and edges ``N`` times, keep the best (in ``choice``/``path``
    in place).  Returns ``(closure (4,), valid samples)``; raises _Failed when none is valid.

    A free node is drawn among the candidates the constraint with the previous node allows (a
    CSR entry, :func:`_step_within`), and its edge's path among that entry's paths, so only a
    step onto an already decided node can be invalid.  Random numbers: one ``rng.random((R, N))``
    (a row per drawn node and per free edge, used in walk order), then, for a free start node,
    ``rng.integers``.  The walk ``leave_0 o P_1 o node_1 o ... o P_L o node_L``
    (:func:`_cycle_tables`) is composed in single precision; a step gathers its path row from the
    edge's :class:`_EdgeRows` and its node row with the drawn entry (or from :func:`_node_rows`).
    Only the winner's global path indices are formed; its closure is recomputed in double
    precision (:func:`_walk_closure`)."""
    cyc = cascade.order.cycles[ci]
    steps = cyc.walk.steps
    free_edges = set(cyc.free_edges)
    first, node_soa = _cycle_tables(cascade, ci)
    node_rows = _node_rows(cascade, ci)
    k: dict[int, Any] = {}
    valid: np.ndarray | None = None
    start = cyc.walk.start
    drawn = [y for y in (st.node_to for st in steps) if choice[y] < 0 and y != start]
    u = iter(kernels.uniform(rng, (len(drawn) + len(free_edges), N)))  # = rng.random(...)
    if choice[start] >= 0:
        k[start] = int(choice[start])
    else:
        alive = np.flatnonzero(masks[start])
        k[start] = alive[rng.integers(0, len(alive), size=N)]
    # free edge -> (first global path: per sample, one, or per entry with the entry per sample;
    # the entry per sample or None; path offset per sample)
    chosen_p: dict[int, tuple[Any, np.ndarray | None, np.ndarray]] = {}
    take = np.take
    ks = k[start]
    if np.ndim(ks):
        Rr, Rp, Rt = take(first[0], ks), take(first[1], ks), take(first[2], ks)  # new arrays
    else:
        Rr, Rp, Rt = (np.full(N, f[ks], f.dtype) for f in first)
    for i, st in enumerate(steps):
        x, y, e = st.node_from, st.node_to, st.edge
        free_e = e in free_edges
        G = None
        if y not in k and choice[y] < 0:
            rows, entries, lo = _step_within(cascade, ci, i, masks, k[x])
            if len(entries) == 0:
                raise _Failed(ci)
            # rows of alive candidates are never empty (arc consistency), so every draw is valid
            kx = k[x]
            if rows is None:  # x decided: its one row
                rows, kx = np.zeros(1, _ROW), np.zeros(N, np.int64)
                rows["cnt"] = len(entries)
            u_node = next(u)
            ky, idx, nd = np.empty(N, np.int64), np.empty(N, np.int64), _transforms(N)
            if free_e:
                G, j = _transforms(N), np.empty(N, np.int64)
                kernels.draw_entries(kx, rows, entries, node_rows[i], u_node, next(u),
                                     _edge_rows(cascade, e, st.forward).rows, ky, *nd, *G, idx, j)
                chosen_p[e] = (lo, idx, j)
            else:  # no edge rows: the path outputs are not written
                kernels.draw_entries(kx, rows, entries, node_rows[i], u_node, _NO_U, _NO_ROWS, ky, *nd, *nd, idx, idx)
            k[y] = ky
        else:
            if y not in k:
                k[y] = int(choice[y])
            ky = k[y]
            nd = tuple(take(a, ky) if np.ndim(ky) else a[ky:ky + 1] for a in node_soa[i])
            if free_e:
                ka, kb = (k[x], k[y]) if st.forward else (k[y], k[x])
                pr = _pairs_of(cascade, e, st.forward, ka, kb)
                ok = pr["cnt"] > 0
                valid = ok if valid is None else valid & ok
                # u * cnt < cnt, so the offset stays within the pair's paths (0 when it has none)
                G, j = _transforms(N), np.empty(N, np.int64)
                kernels.draw_paths(pr.reshape(-1), next(u),
                                   _edge_rows(cascade, e, st.forward).rows, *G, j)
                chosen_p[e] = (pr["lo"], None, j)
        if G is None:  # a decided edge: its one path (one transform for all samples: length 1)
            P = cascade.path_rows(np.array([int(path[e])]), st.forward, out=np.zeros(1, _XFORM))
            G = P["r"].copy(), P["p"].copy(), P["t"].copy()
        kernels.compose_step(Rr, Rp, Rt, *G, *nd)
    if valid is not None:
        # (a decided pair's one check holds for all N)
        n_valid = int(np.count_nonzero(valid)) if np.ndim(valid) else (N if valid else 0)
    else:
        n_valid, valid = N, _ALL_VALID
    if n_valid == 0:
        raise _Failed(ci)
    # argmin of _score(config, Rr, Rp, Rt), invalid samples inf (the same index, few arctangents)
    best = int(kernels.best_sample(Rr, np.abs(Rp), Rt, np.reshape(valid, -1),
                                   np.float32(config.w_angle), np.float32(config.w_time)))
    for n, v in k.items():
        choice[n] = int(v if np.ndim(v) == 0 else v[best])
    for e in cyc.free_edges:
        lo, idx, j = chosen_p[e]
        lo = lo if idx is None else lo[idx[best]]
        path[e] = int(lo if np.ndim(lo) == 0 else lo[best]) + int(j[best])
    return _walk_closure(cascade, cyc.walk, choice, path, config), n_valid


def _walk_closure(cascade: Cascade, walk, choice: np.ndarray, path: np.ndarray,
                  config: SynthesisConfig) -> np.ndarray:
    """``(xi, |v|, |theta|, |delta|)`` of one closed walk for these choices (double precision).

    The walk composes :func:`_step_transform` step by step, compiled
    (:func:`choreo.kernels.walk_transform`: the same IEEE operations in the same order, the
    paths' rotations ``exp(i dtheta)`` as ``cos + i sin``); the score with numpy as before."""
    steps = walk.steps
    edge = np.array([st.edge for st in steps], np.int64)
    forward = np.array([st.forward for st in steps], np.bool_)
    node_from = np.array([st.node_from for st in steps], np.int64)
    node_to = np.array([st.node_to for st in steps], np.int64)
    c = cascade
    Rr, Rp, dt = kernels.walk_transform(
        edge, forward, node_from, node_to, np.ascontiguousarray(choice, np.int64),
        np.ascontiguousarray(path, np.int64), c.edge_from_base, c.edge_to_base, c.f_E.r, c.f_E.p, c.f_Sinv.r,
        c.f_Sinv.p, c.f_S.r, c.f_S.p, c.f_Einv.r, c.f_Einv.p, c.f_e, c.f_s, c.path_transform, c.path_steps,
        float(c.fps))
    Rr, Rp, dt = np.complex128(Rr), np.complex128(Rp), np.float64(dt)
    return np.array([float(_score(config, Rr, Rp, dt)), abs(Rp), abs(np.angle(Rr)), abs(dt)])


def _fix(cascade: Cascade, masks: list[np.ndarray], choice: np.ndarray, nodes: Sequence[int]) -> None:
    """Decide ``nodes`` (their ``choice``) and re-prune from them: arc consistency, compiled
    (:func:`choreo.kernels.arc_consistency`; the same masks as :func:`_arc_consistency`).  Only
    masks that lose candidates are replaced (the sampler caches by a mask's identity)."""
    for n in nodes:
        m = np.zeros_like(masks[n])
        m[choice[n]] = True
        masks[n] = m
    if not nodes:
        return
    t = _arc_tables(cascade)
    flat = np.concatenate(masks)
    changed = np.zeros(len(masks), np.bool_)
    if kernels.arc_consistency(flat, changed, np.asarray(nodes, np.int64), t.key_x, t.key_y, t.node_off,
                               t.fwd_start, t.fwd_ptr, t.fwd_idx, t.bwd_start, t.bwd_ptr, t.bwd_idx, t.nb_ptr,
                               t.nb_key) >= 0:
        raise _Failed(-1)
    for n in np.flatnonzero(changed).tolist():
        masks[n] = flat[t.node_off[n]:t.node_off[n + 1]]


def select_motions(cascade: Cascade, rng: np.random.Generator, config: SynthesisConfig = SynthesisConfig(),
                   samples: int | None = None, timing: dict[str, float] | None = None) -> Selection:
    """Choose every node's candidate and every edge's path for one candidate scene
    (Algorithm 1, lines 4-7, then trees): see the module docstring.  ``cascade`` should be
    pruned.  ``timing`` accumulates ``pruning`` and ``motion_selection`` seconds.

    ``samples`` (default ``config.samples_per_cycle``) per cycle are drawn in
    ``ceil(samples / config.pass_samples)`` passes over the cycles (one when the scene has no
    cycle), one after the other from ``rng``, as evenly as they divide (the first passes take the
    remainder); the pass with the smallest sum of its cycles' Eq. 3 errors is returned (the
    first on ties).  A pass that finds no valid combination in ``config.max_attempts`` is
    skipped; :class:`SynthesisError` only when every pass fails."""
    N = int(samples if samples is not None else config.samples_per_cycle)
    timing = timing if timing is not None else defaultdict(float)
    passes = -(-N // config.pass_samples) if cascade.order.cycles else 1
    if passes == 1:
        return _select_pass(cascade, rng, config, N, timing)
    best, error = None, None
    for j in range(passes):
        try:
            sel = _select_pass(cascade, rng, config, N // passes + (j < N % passes), timing)
        except SynthesisError as exc:
            error = exc
            continue
        if best is None or sel.closure[:, 0].sum() < best.closure[:, 0].sum():
            best = sel
    if best is None:
        raise error
    return best


def _select_pass(cascade: Cascade, rng: np.random.Generator, config: SynthesisConfig, N: int,
                 timing: dict[str, float]) -> Selection:
    """One pass of :func:`select_motions`: ``N`` samples for each cycle in order, then trees."""
    g = cascade.graph
    V, E_ = g.n_nodes, g.n_edges
    last_fail = None
    for attempt in range(1, config.max_attempts + 1):
        choice = np.full(V, -1, np.int64)
        path = np.full(E_, -1, np.int64)
        masks = list(cascade.masks)  # entries are replaced, never written into
        closure = np.zeros((len(cascade.order.cycles), 4))
        valid = np.zeros(len(cascade.order.cycles), np.int64)
        try:
            for ci, cyc in enumerate(cascade.order.cycles):
                t0 = time.perf_counter()
                closure[ci], valid[ci] = _sample_cycle(cascade, ci, choice, path, masks, rng, N, config, timing)
                t1 = time.perf_counter()
                _fix(cascade, masks, choice, [n for n in cyc.walk.nodes[:-1] if np.count_nonzero(masks[n]) > 1])
                t2 = time.perf_counter()
                timing["motion_selection"] += t1 - t0
                timing["pruning"] += t2 - t1
            t0 = time.perf_counter()
            _choose_trees(cascade, choice, path, masks, rng)
            timing["motion_selection"] += time.perf_counter() - t0
        except _Failed as f:
            last_fail = f.args[0] if f.args else -1
            continue
        return Selection(choice, path, closure, attempt, valid)
    where = (f"cycle {' - '.join(g.events[x] for x in cascade.order.cycles[last_fail].walk.nodes)}"
             if last_fail is not None and last_fail >= 0 else "the pruned cascade")
    raise SynthesisError(f"no valid combination of clips and paths found for {where} in {config.max_attempts} "
                         f"attempts of {N} samples: the connections are too sparse; raise samples_per_cycle or "
                         "max_attempts, loosen phrases, or add idle events")


def _choose_trees(cascade: Cascade, choice: np.ndarray, path: np.ndarray, masks: list[np.ndarray],
                  rng: np.random.Generator) -> None:
    """Nodes and edges no cycle decided: in placement order, each node conditioned on the node it
    is reached from (within the pruned masks), each edge a uniform path of its clip pair."""
    roots, steps = cascade.placement
    for r in roots:
        if choice[r] < 0:
            alive = np.flatnonzero(masks[r])
            choice[r] = int(alive[rng.integers(0, len(alive))])
    for st in steps:
        x, y = st.node_from, st.node_to
        if choice[y] < 0:
            row = np.flatnonzero(cascade.constraint(x, y)[choice[x]] & masks[y])
            if len(row) == 0:
                raise _Failed(-1)
            choice[y] = int(row[rng.integers(0, len(row))])
    g = cascade.graph
    for e in range(g.n_edges):
        if path[e] < 0:
            a, b = int(g.edge_from[e]), int(g.edge_to[e])
            p, ok = _path_of(cascade, e, choice[a], choice[b], rng.random())
            if not ok:
                raise _Failed(-1)
            path[e] = int(p)


# =========================================================================== placement


def place_nodes(cascade: Cascade, node_choice: np.ndarray, path: np.ndarray,
                group_spacing: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """World placement ``W (V, 3)`` (x, z, heading) and start time ``tau (V,)`` (s) of every node,
    propagated from each component's root (world origin, time 0) along the placement forest;
    components that never interact are then set ``group_spacing`` metres apart side by side
    (:func:`_apart`), and times shifted so that the earliest character starts at 0."""
    g = cascade.graph
    V = g.n_nodes
    Wr = np.ones(V, complex)
    Wp = np.zeros(V, complex)
    tau = np.zeros(V)
    roots, steps = cascade.placement
    for st in steps:
        x, y, e = st.node_from, st.node_to, st.edge
        r, p, d = _step_transform(cascade, e, st.forward, int(node_choice[x]), int(node_choice[y]), int(path[e]))
        Wp[y] = Wp[x] + Wr[x] * p
        Wr[y] = Wr[x] * r
        tau[y] = tau[x] + d
    if len(roots) > 1:
        Wp = _apart(cascade, node_choice, roots, steps, Wr, Wp, group_spacing)
    starts = []
    for c, chain in enumerate(g.chains):
        if chain:
            n0 = chain[0]
            nd = cascade.nodes[n0]
            starts.append(tau[n0] + nd.s[node_choice[n0], nd.position(c)])
    if starts:
        tau = tau - min(starts)
    return gr.to_ground(Transform2D(Wr, Wp)), tau


def _apart(cascade: Cascade, node_choice: np.ndarray, roots: Sequence[int], steps, Wr: np.ndarray,
           Wp: np.ndarray, gap: float) -> np.ndarray:
    """Node positions ``Wp`` with the groups that never interact (the placement forest's trees,
    each rooted at the world origin) side by side along +X instead of on top of each other: each
    group's footprint -- where its participants start and end their events -- begins ``gap``
    metres (:attr:`SynthesisConfig.group_spacing`) beyond the previous one's, centred on the
    first's Z."""
    comp = np.full(len(Wp), -1)
    for k, r in enumerate(roots):
        comp[r] = k
    for st in steps:
        comp[st.node_to] = comp[st.node_from]
    pts = [Wp[n] + Wr[n] * np.concatenate([nd.S.p[k], nd.E.p[k]])  # floor points z + i x
           for n, (nd, k) in enumerate(zip(cascade.nodes, np.asarray(node_choice, int)))]
    owner = np.concatenate([np.full(len(q), comp[n]) for n, q in enumerate(pts)])
    pts = np.concatenate(pts)
    z_lo, x_lo = np.full(len(roots), np.inf), np.full(len(roots), np.inf)
    z_hi, x_hi = np.full(len(roots), -np.inf), np.full(len(roots), -np.inf)
    for lo, hi, v in ((z_lo, z_hi, pts.real), (x_lo, x_hi, pts.imag)):
        np.minimum.at(lo, owner, v)
        np.maximum.at(hi, owner, v)
    out = Wp.copy()
    z0, edge = 0.5 * (z_lo[0] + z_hi[0]), x_hi[0]
    for c in range(1, len(roots)):
        shift = (z0 - 0.5 * (z_lo[c] + z_hi[c])) + 1j * (edge + gap - x_lo[c])
        out[comp == c] += shift
        edge = x_hi[c] + shift.imag
    return out


def closure_errors(cascade: Cascade, node_choice: np.ndarray, path: np.ndarray,
                   config: SynthesisConfig = SynthesisConfig()) -> np.ndarray:
    """``(n_cycles, 4)``: ``(xi, |v| m, |theta| rad, |delta| s)`` of every cycle's walk for these choices."""
    return np.array([_walk_closure(cascade, cyc.walk, node_choice, path, config)
                     for cyc in cascade.order.cycles]).reshape(-1, 4)


# =========================================================================== assembly


class _CharPlan(NamedTuple):
    frames: np.ndarray  # (F,) database frames
    spans: tuple[tuple[int, int, int], ...]  # (node, offset of the clip's first frame, clip index)
    origin: np.ndarray  # (3,) ground frame of the first frame in the scene world
    t0: float  # s, scene time of the first frame


def _plan_character(cascade: Cascade, c: int, node_choice, path, W, tau, paths) -> _CharPlan:
    g = cascade.graph
    chain = g.chains[c]
    pieces, spans = [], []
    n_frames = 0
    edges = {(int(g.edge_from[e]), int(g.edge_to[e])): e for e in np.flatnonzero(g.edge_character == c)}
    for i, n in enumerate(chain):
        nd = cascade.nodes[n]
        k, q = int(node_choice[n]), nd.position(c)
        clip = int(nd.clips[k, q])
        if i > 0:
            prev = chain[i - 1]
            e = edges[(prev, n)]
            pn = cascade.nodes[prev]
            ci = int(pn.clips[node_choice[prev], pn.position(c)])
            rank = int(path[e]) - int(cascade.pair_ptr[ci * cascade.n_clips + clip])
            fr = paths.expand(ci, clip, rank).frames[1:-1]
            pieces.append(fr)
            n_frames += len(fr)
        a, b = int(paths.clip_first[clip]), int(paths.clip_last[clip]) + 1
        spans.append((n, n_frames, clip))
        pieces.append(np.arange(a, b))
        n_frames += b - a
    n0 = chain[0]
    nd0 = cascade.nodes[n0]
    k0, q0 = int(node_choice[n0]), nd0.position(c)
    S0 = Transform2D(nd0.S.r[k0, q0], nd0.S.p[k0, q0])
    origin = gr.to_ground(gr.compose(gr.from_ground(W[n0]), S0))
    t0 = float(tau[n0] + nd0.s[k0, q0])
    return _CharPlan(np.concatenate(pieces).astype(np.int64), tuple(spans), origin, t0)


def _node_interactions(db, cascade: Cascade, n: int, k: int, offsets: Mapping[tuple[int, int], int]
                       ) -> list[Interaction]:
    """Interactions of node ``n``'s candidate ``k``; ``offsets[(c, n)]`` is the track frame where
    character ``c``'s clip of ``n`` starts."""
    nd = cascade.nodes[n]
    out = []
    if nd.m < 2:
        return out
    if nd.kind == "pair":
        rec = db.pairs[int(nd.pair[k])]
        qa = int(nd.active[k])
        qr = 1 - qa
        fa, fr = int(rec["active_contact"]), int(rec["responsive_contact"])
        ca, cr = int(nd.clips[k, qa]), int(nd.clips[k, qr])
        ga = gr.compose(Transform2D(nd.A.r[k, qa], nd.A.p[k, qa]), gr.from_ground(db.ground[db.clip_start[ca] + fa]))
        gj = gr.compose(Transform2D(nd.A.r[k, qr], nd.A.p[k, qr]), gr.from_ground(db.ground[db.clip_start[cr] + fr]))
        rel = tuple(float(v) for v in gr.to_ground(gr.relative(ga, gj)))
        parts = (rec.get("active_part"), rec.get("responsive_part"))
        has_contact = any(x.get("partner_part") for x in db.clips[ca].get("contacts", ())) or not rec.get("captured")
        use_parts = has_contact and parts[0] in BODY_PARTS and parts[1] in BODY_PARTS
        ci_, cj_ = nd.characters[qa], nd.characters[qr]
        out.append(Interaction(ci_, offsets[(ci_, n)] + fa, cj_, offsets[(cj_, n)] + fr, rel,
                               parts if use_parts else None,
                               float(rec["contact_distance"]) if use_parts else None))
        return out
    c0 = nd.characters[0]
    S0 = Transform2D(nd.S.r[k, 0], nd.S.p[k, 0])
    for q in range(1, nd.m):
        rel = tuple(float(v) for v in gr.to_ground(gr.relative(S0, Transform2D(nd.S.r[k, q], nd.S.p[k, q]))))
        cq = nd.characters[q]
        out.append(Interaction(c0, offsets[(c0, n)], cq, offsets[(cq, n)], rel))
    return out


@dataclass(frozen=True, eq=False)
class CandidateScene:
    """One assembled candidate: the selection, node placements, the editing tracks and
    interactions (with ``interaction_nodes (I,)`` the node of each), per-character plans, and
    the editing result (None when editing is off)."""

    selection: Selection
    placement: np.ndarray  # (V, 3) x, z, heading
    start_time: np.ndarray  # (V,) s
    tracks: tuple[Track, ...]
    interactions: tuple[Interaction, ...]
    interaction_nodes: np.ndarray
    plans: tuple[_CharPlan, ...]
    edited: EditResult | None


def _contact_offsets(db) -> list[np.ndarray]:
    """Per database clip, the frames (from the clip's first) at which a captured or composed pair
    it belongs to makes contact: the poses the interactions are measured on (Eq. 6 and 8), which
    assembly keeps unblended (:func:`choreo.graph.assemble`'s ``keep``).  Made once per database."""
    from .graph import _db_table

    def build(db):
        index = {c["id"]: i for i, c in enumerate(db.clips)}
        per: list[set[int]] = [set() for _ in db.clips]
        for p in db.pairs:
            for role in ("active", "responsive"):
                clip = index.get(p.get(role))
                if clip is not None and p.get(f"{role}_contact") is not None:
                    per[clip].add(int(p[f"{role}_contact"]))
        return [np.array(sorted(x), np.int64) for x in per]
    return _db_table(db, "contact_offsets", build)


def _kept_frames(db, spans) -> np.ndarray:
    """Track frames that blending leaves as captured: the contact frames of the clips placed at
    ``spans`` ``(node or event, first frame in the track, clip)``."""
    offsets = _contact_offsets(db)
    return np.concatenate([np.zeros(0, np.int64)] + [int(first) + offsets[int(clip)] for _, first, clip in spans])


def assemble_candidate(db, graph, paths, cascade: Cascade, selection: Selection,
                       config: SynthesisConfig = SynthesisConfig(), timing: dict[str, float] | None = None
                       ) -> CandidateScene:
    """Place the nodes, assemble every character's motion and edit (module docstring)."""
    timing = timing if timing is not None else defaultdict(float)
    t0 = time.perf_counter()
    W, tau = place_nodes(cascade, selection.node_choice, selection.path, config.group_spacing)
    g = cascade.graph
    plans, offsets = [], {}
    for c, name in enumerate(g.characters):
        if not g.chains[c]:
            raise SynthesisError(f"character {name!r} takes part in no event; remove it or give it an event")
        plan = _plan_character(cascade, c, selection.node_choice, selection.path, W, tau, paths)
        plans.append(plan)
        for n, off, _ in plan.spans:
            offsets[(c, n)] = off
    inters, inodes = [], []
    for n in range(g.n_nodes):
        new = _node_interactions(db, cascade, n, int(selection.node_choice[n]), offsets)
        inters.extend(new)
        inodes.extend([n] * len(new))
    if config.positions:
        # all characters at once; the interaction frames bit for bit as forward kinematics of the
        # assembled motion gives them: editing's Eq. 8 reads them there, and its solve turns even
        # 1e-15 m differences into visible ones (choreo.graph.assemble_positions)
        exact = [[it.k for it in inters if it.i == c] + [it.l for it in inters if it.j == c]
                 for c in range(len(plans))]
        assembled = assemble_positions(db, [p.frames for p in plans], blend_frames=int(graph.blend_frames),
                                       origins=[p.origin for p in plans], exact=exact,
                                       keep=[_kept_frames(db, p.spans) for p in plans])
    else:
        assembled = [(None, assemble_ground(db, p.frames, p.origin)) for p in plans]
    tracks = [Track(name, ground, plan.t0 + np.arange(len(plan.frames)) / db.fps, pos)
              for name, plan, (pos, ground) in zip(g.characters, plans, assembled)]
    t1 = time.perf_counter()
    timing["assembly"] += t1 - t0
    result = edit(tracks, inters, config.edit) if config.run_editing else None
    timing["motion_editing"] += time.perf_counter() - t1
    return CandidateScene(selection, W, tau, tuple(tracks), tuple(inters), np.array(inodes, np.int64),
                          tuple(plans), result)


# =========================================================================== generate


@dataclass(frozen=True, eq=False)
class GenerateResult:
    """Candidates of :func:`generate` (n candidates, V nodes, E edges, C characters, Y cycles).

    ``scene``: the scene with pseudo nodes; ``node_choice (n, V)``; ``node_clips``: per node a
    ``(n, m_n)`` array of database clip indices (participants order); ``path (n, E)`` global path
    index, ``path_rank (n, E)`` its index in its clip pair's row of the transition table;
    ``placement (n, V, 3)`` node frames in the scene world (x, z m, heading rad); ``start_time
    (n, V)`` s; ``closure (n, Y, 4)`` per cycle ``(xi, |v|, |theta|, |delta|)`` after selection;
    ``edit_ptr (n*C+1,)`` with ``edit_offsets (F_total, 3)`` ``(dx, dz, dheading)`` and
    ``edit_dt (F_total,)`` warped minus nominal time (s) for every frame of every track
    (candidate-major, then character); ``track_t0 (n, C)`` nominal time of each track's first
    frame and ``track_origin (n, C, 3)`` its ground frame in the scene world; ``metrics``:
    JSON-ready per-candidate dicts; ``timing``: seconds per Table 3 row.
    """

    scene: Scene
    seed: int
    database_key: str
    config: SynthesisConfig
    fps: float
    blend_frames: int
    cycles: tuple[tuple[int, ...], ...]  # node sequence of each cycle's walk
    node_choice: np.ndarray
    node_clips: tuple[np.ndarray, ...]
    path: np.ndarray
    path_rank: np.ndarray
    placement: np.ndarray
    start_time: np.ndarray
    closure: np.ndarray
    edit_ptr: np.ndarray
    edit_offsets: np.ndarray
    edit_dt: np.ndarray
    track_t0: np.ndarray
    track_origin: np.ndarray
    metrics: tuple[dict, ...]
    timing: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.node_choice.shape[0])


def _knocked_down(ev: Event, character: str) -> bool:
    if ev.verb == IDLE or not VERBS[ev.verb].attack or character not in ev.objects:
        return False
    return ev.phrases.get("strength") == "high"


def prepare_scene(scene: Scene, db, paths, config: SynthesisConfig = SynthesisConfig(),
                  rng: np.random.Generator | None = None) -> Scene:
    """``scene`` with idle pseudo nodes (paper §4), in two steps.

    1. Timing (:func:`choreo.eventgraph.insert_pseudo_nodes`, duration mode): event durations
       are the median span of their candidates, connecting paths last ``1 / fps`` to
       ``pseudo_path_seconds`` (at most the table's time limit), an idle node lasts as long as
       the median idle clip.  No idle pad
       follows a character that ends knocked down (``no_pad_after_knockdown``).
    2. Bridges: where a character's consecutive events have no connecting path between any of
       its candidate clips, up to ``max_bridge_nodes`` idle pseudo nodes (``<name>.bridge<k>``)
       are put between them when a chain of that many idle clips connects them (the paper's
       "arbitrarily long connections").

    Without ``config.pseudo`` the scene is returned as is.
    """
    if config.pseudo is None:
        return scene
    probe = build_cascade(scene, db, paths, config, rng)
    durations = {}
    for nd in probe.nodes:
        span = nd.e.max(axis=1) - nd.s.min(axis=1)
        durations[nd.event.id] = float(np.median(span))
    idle = np.array([i for i, c in enumerate(db.clips) if c["verb"] == IDLE], dtype=np.int64)
    if not len(idle):
        return scene
    idle_s = float(np.median((db.clip_stop[idle] - db.clip_start[idle] - 1) / db.fps))
    longest = float(paths.time_limit) if config.pseudo_path_seconds is None else min(
        float(config.pseudo_path_seconds), float(paths.time_limit))
    pc = dataclasses.replace(config.pseudo, max_path_duration=longest,
                             min_path_duration=min(1.0 / db.fps, longest), idle_duration=idle_s)
    out = insert_pseudo_nodes(scene, pc, durations)
    if config.no_pad_after_knockdown:
        drop = set()
        originals = {e.id for e in scene.events}
        for c in scene.characters:
            chain = scene.chains.get(c, ())
            if chain and _knocked_down(scene.event(chain[-1]), c):
                new = out.chains[c]
                last = new.index(chain[-1])
                drop.update(x for x in new[last + 1:] if x not in originals)
        if drop:
            out = dataclasses.replace(
                out, events=tuple(e for e in out.events if e.id not in drop),
                chains={c: tuple(x for x in ch if x not in drop) for c, ch in out.chains.items()})
    plays = {}  # (event id, character) -> clips it may play there
    for nd in probe.nodes:
        for q, c in enumerate(nd.event.participants):
            plays[(nd.event.id, c)] = np.unique(nd.clips[:, q])
    if config.max_bridge_nodes <= 0:
        return out
    return _bridge(out, plays, idle, paths.counts > 0, config.max_bridge_nodes)


def _bridge(scene: Scene, plays: Mapping[tuple[str, str], np.ndarray], idle: np.ndarray, link: np.ndarray,
            most: int) -> Scene:
    """Idle bridge nodes on edges whose clips never connect directly (see :func:`prepare_scene`)."""
    def clips(eid: str, c: str) -> np.ndarray:
        return plays.get((eid, c), idle)

    used = {e.id for e in scene.events}
    before: dict[str, list[Event]] = defaultdict(list)
    chains = {}
    for c in scene.characters:
        chain = list(scene.chains.get(c, ()))
        new = chain[:1]
        for a, b in zip(chain, chain[1:]):
            ca, cb = clips(a, c), clips(b, c)
            k = 0
            if not link[np.ix_(ca, cb)].any():
                reach = link[np.ix_(ca, idle)].any(axis=0)  # idle clips one path away
                for hops in range(1, most + 1):
                    if link[np.ix_(idle[reach], cb)].any():
                        k = hops
                        break
                    reach = link[np.ix_(idle[reach], idle)].any(axis=0) if reach.any() else reach
            for _ in range(k):
                j = 1
                while f"{c}.bridge{j}" in used:
                    j += 1
                eid = f"{c}.bridge{j}"
                used.add(eid)
                before[b].append(Event(eid, IDLE, (c,), (), {}, True))
                new.append(eid)
            new.append(b)
        chains[c] = tuple(new)
    if not before:
        return scene
    events = []
    for e in scene.events:
        events.extend(before.get(e.id, ()))
        events.append(e)
    return dataclasses.replace(scene, events=tuple(events), chains=chains)


def track_closure(cascade: Cascade, node_choice: np.ndarray, plans: Sequence[_CharPlan],
                  grounds: Sequence[np.ndarray], times: Sequence[np.ndarray],
                  config: SynthesisConfig = SynthesisConfig()) -> np.ndarray:
    """Cycle closure measured on the characters' trajectories: ``(n_cycles, 4)`` as
    :func:`closure_errors`.

    Each character ``c`` at node ``n`` implies a node frame ``N = G o (A o g(f))^-1`` and node
    time ``t - s - f / fps`` from its ground frame ``G`` and time ``t`` (``grounds[c] (F, 3)``,
    ``times[c] (F,)``) at the frame ``f`` of its clip where the node's interaction is constrained
    (:attr:`NodeCandidates.ref`); a step of a walk along ``c`` from ``x`` to ``y``
    is ``N[x, c]^-1 o N[y, c]``.  On the assembled tracks this equals the sampled closure (the
    trajectory continues exactly through clips and paths); on the edited tracks it is what is
    left after editing.
    """
    frames: dict[tuple[int, int], int] = {}
    for c, plan in enumerate(plans):
        for n, off, _ in plan.spans:
            frames[(c, n)] = off
    out = np.zeros((len(cascade.order.cycles), 4))
    # every (character, node) a walk visits, implied all at once (the list depends on the cascade only)
    if ("closure_keys",) not in cascade._sampler_cache:
        keys = sorted({(st.character, n) for cyc in cascade.order.cycles for st in cyc.walk.steps
                       for n in (st.node_from, st.node_to)})
        cascade._sampler_cache[("closure_keys",)] = (keys, {key: i for i, key in enumerate(keys)})
    keys, at = cascade._sampler_cache[("closure_keys",)]
    m = len(keys)
    g, rr, rp, t = np.zeros((m, 3)), np.ones(m, complex), np.zeros(m, complex), np.zeros(m)
    for i, (c, n) in enumerate(keys):
        nd = cascade.nodes[n]
        k, q = int(node_choice[n]), nd.position(c)
        f = int(nd.ref[k, q])
        g[i] = grounds[c][frames[(c, n)] + f]
        rr[i], rp[i] = nd.R.r[k, q], nd.R.p[k, q]
        t[i] = float(times[c][frames[(c, n)] + f] - nd.s[k, q] - f / cascade.fps)
    N = gr.compose(gr.from_ground(g), gr.inverse(Transform2D(rr, rp)))
    Nr, Np, t = N.r.tolist(), N.p.tolist(), t.tolist()
    for ci, cyc in enumerate(cascade.order.cycles):
        r, p, dt = 1.0 + 0j, 0j, 0.0
        for st in cyc.walk.steps:
            x, y = at[(st.character, st.node_from)], at[(st.character, st.node_to)]
            xc = Nr[x].conjugate()  # N_x^-1 o N_y, composed onto the walk so far
            sr, sp = xc * Nr[y], xc * (Np[y] - Np[x])
            p, r = p + r * sp, r * sr
            dt += t[y] - t[x]
        out[ci] = [float(_score(config, r, p, dt)), abs(p), abs(np.angle(r)), abs(dt)]
    return out


def _metrics(cand: CandidateScene, cascade: Cascade, config: SynthesisConfig) -> dict[str, Any]:
    """Per-candidate metrics (lists are per cycle, :func:`~choreo.eventgraph.order_cycles` order):
    ``closure`` Eq. 3 ``xi`` of the selected sample and ``closure_parts`` its ``(|v| m, |theta|
    rad, |delta| s)``; ``closure_edited`` the same measured on the edited trajectories
    (:func:`track_closure`); editing energies per frame, residuals before/after (Eq. 6-8),
    interpenetrating frames, planted feet's slide (:func:`choreo.editing.foot_slide`: mean m/s
    and share of planted foot-steps sliding); ``frames`` per character."""
    sel = cand.selection
    out: dict[str, Any] = {
        "closure": [_r(x) for x in sel.closure[:, 0]],
        "closure_parts": [[_r(v) for v in row[1:]] for row in sel.closure],
        "attempts": int(sel.attempts),
        "valid_samples": [int(v) for v in sel.valid],
    }
    res = cand.edited
    if res is None:
        from .editing import residuals
        out["residuals_before"] = _round_tree(residuals(cand.tracks, cand.interactions).summary())
    else:
        edited = track_closure(cascade, sel.node_choice, cand.plans, res.ground, res.times, config)
        out["closure_edited"] = [_r(x) for x in edited[:, 0]]
        out["closure_edited_parts"] = [[_r(v) for v in row[1:]] for row in edited]
        m = res.metrics()
        out.update({
            "spatial_energy": _r(m["spatial_energy"]), "temporal_energy": _r(m["temporal_energy"]),
            "residuals_before": _round_tree(m["residuals_before"]),
            "residuals_after": _round_tree(m["residuals_after"]),
            "interpenetration_frames": int(m["interpenetration_frames"]),
            "interpenetration_max_depth": _r(m["interpenetration_max_depth"]),
            "foot_slide": _r(m["foot_slide"]), "foot_slide_share": _r(m["foot_slide_share"]),
        })
    out["frames"] = [int(t.n_frames) for t in cand.tracks]
    return out


def _r(x: float) -> float:
    x = float(x)
    return float(f"{x:.6g}") if math.isfinite(x) else x


def _round_tree(d):
    if isinstance(d, dict):
        return {k: _round_tree(v) for k, v in d.items()}
    if isinstance(d, float):
        return _r(d)
    return d


def pruned_cascade(scene: Scene, db, paths, config: SynthesisConfig = SynthesisConfig(),
                   seed_seq: np.random.SeedSequence | None = None,
                   timing: dict[str, float] | None = None) -> tuple[Scene, Cascade]:
    """Pseudo nodes (:func:`prepare_scene`), cycle order, cascade and pruning of ``scene``.

    When pruning empties an event because of its edges to a neighbouring event, one idle bridge
    node is put on each of those edges and everything is redone, up to
    ``config.max_bridge_rounds`` times and ``max_bridge_nodes`` in a row (then, or for any other
    cause, the first :class:`SynthesisError` stands).  With ``config.pseudo = None`` the scene is
    used exactly as given.  ``timing`` accumulates ``pseudo_nodes``,
    ``cycle_ordering``, ``cascade`` and ``pruning`` seconds.
    """
    timing = timing if timing is not None else defaultdict(float)
    seed_seq = seed_seq if seed_seq is not None else np.random.SeedSequence(0)
    t0 = time.perf_counter()
    full = prepare_scene(scene, db, paths, config, np.random.default_rng(seed_seq.spawn(1)[0]))
    timing["pseudo_nodes"] += time.perf_counter() - t0
    first: SynthesisError | None = None
    rounds = config.max_bridge_rounds if config.pseudo is not None and config.max_bridge_nodes > 0 else 0
    for round_ in range(rounds + 1):
        t0 = time.perf_counter()
        order = order_cycles(EventGraph.from_scene(full))
        t1 = time.perf_counter()
        timing["cycle_ordering"] += t1 - t0
        cascade = build_cascade(full, db, paths, config, np.random.default_rng(seed_seq), order)
        t2 = time.perf_counter()
        timing["cascade"] += t2 - t1
        try:
            cascade = prune(cascade)
            timing["pruning"] += time.perf_counter() - t2
            return full, cascade
        except SynthesisError as err:
            timing["pruning"] += time.perf_counter() - t2
            first = first or err
            bridged = _bridge_run(full, *err.events) if err.events is not None and err.events[1] else None
            if round_ == rounds or bridged is None or bridged >= config.max_bridge_nodes:
                if err is first:
                    raise
                tried = str(first).replace(_IDLE_ADVICE, "")  # bridging is what that advice does: it was tried
                raise SynthesisError(f"{tried} Idle motion between the two events was tried as well and does not "
                                     "connect them either.") from err
            t3 = time.perf_counter()
            full = _bridge_events(full, *err.events)
            timing["pseudo_nodes"] += time.perf_counter() - t3
    raise AssertionError("unreachable")


def _bridge_run(scene: Scene, x: str, y: str) -> int:
    """Most idle pseudo nodes in a row on a chain through the edge ``x - y`` (0: none)."""
    pseudo = {e.id for e in scene.events if e.pseudo}
    most = 0
    for c in scene.characters:
        chain = list(scene.chains.get(c, ()))
        for i, (a, b) in enumerate(zip(chain, chain[1:])):
            if {a, b} == {x, y}:
                lo, hi = i, i + 1  # widen to the nearest events that are not pseudo nodes
                while lo >= 0 and chain[lo] in pseudo:
                    lo -= 1
                while hi < len(chain) and chain[hi] in pseudo:
                    hi += 1
                most = max(most, hi - lo - 1)
    return most


def _bridge_events(scene: Scene, x: str, y: str) -> Scene:
    """One idle bridge node on every character's edge between events ``x`` and ``y``."""
    used = {e.id for e in scene.events}
    before: dict[str, list[Event]] = defaultdict(list)
    chains = {}
    for c in scene.characters:
        chain = list(scene.chains.get(c, ()))
        new = chain[:1]
        for a, b in zip(chain, chain[1:]):
            if {a, b} == {x, y}:
                j = 1
                while f"{c}.bridge{j}" in used:
                    j += 1
                used.add(f"{c}.bridge{j}")
                before[b].append(Event(f"{c}.bridge{j}", IDLE, (c,), (), {}, True))
                new.append(f"{c}.bridge{j}")
            new.append(b)
        chains[c] = tuple(new)
    events = []
    for e in scene.events:
        events.extend(before.get(e.id, ()))
        events.append(e)
    return dataclasses.replace(scene, events=tuple(events), chains=chains)


def generate(scene: Scene, db, graph, paths, n: int = 1000, seed: int = 0,
             config: SynthesisConfig = SynthesisConfig(), progress: Progress | None = None,
             workers: int = 1) -> GenerateResult:
    """Algorithm 1: ``n`` candidate scenes of ``scene`` (validated, :func:`choreo.spec.load_scene`)
    from database ``db``, its motion graph ``graph`` and transition table ``paths``.

    Deterministic for ``seed`` (module docstring).  ``timing`` holds Table 3's rows in seconds:
    ``cycle_ordering`` (:func:`~choreo.eventgraph.order_cycles`), ``pruning``
    (static pruning + the per-cycle re-pruning), ``motion_selection`` (sampling, trees),
    ``motion_editing`` (:func:`choreo.editing.edit`), plus ``pseudo_nodes`` (planning them, with a
    first cascade for the event durations), ``cascade``, ``assembly`` (with, once per database
    object, the tables of :func:`choreo.graph.prepare_assembly`) and ``total`` (wall clock).
    ``workers > 1`` shares the candidates among that many forked processes (POSIX; elsewhere
    one); every candidate draws from its own child of the seed, so the result is the same for
    any number of workers, and the per-candidate rows of ``timing`` (selection, assembly,
    editing) are then summed over the workers (CPU seconds, more than the wall clock).
    Raises :class:`SynthesisError` when the scene is impossible with this database.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1 candidate, got {n}")
    workers = _usable_workers(workers, n)
    if graph.n_frames != db.n_frames:
        raise SynthesisError(f"the motion graph has {graph.n_frames} frames, the database {db.n_frames}: rebuild it")
    t_all = time.perf_counter()
    timing: dict[str, float] = defaultdict(float)
    root = np.random.SeedSequence(int(seed))
    static_seq, cand_seq = root.spawn(2)
    full, cascade = pruned_cascade(scene, db, paths, config, static_seq, timing)
    eg, order = cascade.graph, cascade.order
    V, E_, C = eg.n_nodes, eg.n_edges, len(eg.characters)
    node_choice = np.zeros((n, V), np.int64)
    path = np.zeros((n, E_), np.int64)
    placement = np.zeros((n, V, 3))
    start_time = np.zeros((n, V))
    closure = np.zeros((n, len(order.cycles), 4))
    track_t0 = np.zeros((n, C))
    track_origin = np.zeros((n, C, 3))
    offs, dts, lens, metrics = [], [], [], []
    ctx = _CandidateContext(db, graph, paths, cascade, config, cand_seq)
    t0 = time.perf_counter()
    prepare_selection(cascade)  # here, so that forked workers share the tables
    timing["motion_selection"] += time.perf_counter() - t0
    if config.positions:  # per-database tables, made once (here, so that forked workers share them)
        t0 = time.perf_counter()
        prepare_assembly(db)
        _contact_offsets(db)
        timing["assembly"] += time.perf_counter() - t0
    if workers > 1:  # compiled loops loaded (compiled the first time) once, not per worker
        t0 = time.perf_counter()
        kernels.warm_up()
        timing["kernels"] += time.perf_counter() - t0
    for i, rec in enumerate(_candidate_records(ctx, n, workers, progress)):
        node_choice[i], path[i], closure[i] = rec.node_choice, rec.path, rec.closure
        placement[i], start_time[i] = rec.placement, rec.start_time
        track_t0[i], track_origin[i] = rec.track_t0, rec.track_origin
        offs.extend(rec.offsets)
        dts.extend(rec.dt)
        lens.extend(len(d) for d in rec.dt)
        metrics.append(rec.metrics)
        for k, v in rec.timing.items():
            timing[k] += v
    timing["total"] = time.perf_counter() - t_all
    node_clips = tuple(cascade.nodes[v].clips[node_choice[:, v]] for v in range(V))
    rank = path - _pair_lo(cascade, node_choice, node_clips)
    info = {
        "nodes": V, "edges": E_, "cycles": len(order.cycles), "cycle_rank": eg.cycle_rank,
        "pseudo_nodes": int(eg.pseudo.sum()), "characters": C,
        "candidates_per_node": [int(nd.K) for nd in cascade.nodes],
        "candidates_after_pruning": [int(m.sum()) for m in cascade.masks],
        "workers": workers,
    }
    return GenerateResult(
        scene=full, seed=int(seed), database_key=str(db.key), config=config, fps=float(db.fps),
        blend_frames=int(graph.blend_frames), cycles=tuple(tuple(c.walk.nodes) for c in order.cycles),
        node_choice=node_choice, node_clips=node_clips, path=path, path_rank=rank, placement=placement,
        start_time=start_time, closure=closure,
        edit_ptr=np.concatenate([[0], np.cumsum(lens)]).astype(np.int64),
        edit_offsets=np.concatenate(offs) if offs else np.zeros((0, 3), np.float32),
        edit_dt=np.concatenate(dts) if dts else np.zeros(0, np.float32),
        track_t0=track_t0, track_origin=track_origin, metrics=tuple(metrics), timing=dict(timing), info=info,
    )


class _CandidateContext(NamedTuple):
    """What every candidate of one :func:`generate` call needs (shared with forked workers)."""

    db: Any
    graph: Any
    paths: Any
    cascade: Cascade
    config: SynthesisConfig
    seeds: np.random.SeedSequence  # candidate i draws from its child i (see _candidate)


class _Record(NamedTuple):
    """One candidate's share of a :class:`GenerateResult` (C characters)."""

    node_choice: np.ndarray
    path: np.ndarray
    closure: np.ndarray
    placement: np.ndarray
    start_time: np.ndarray
    track_t0: np.ndarray  # (C,)
    track_origin: np.ndarray  # (C, 3)
    offsets: tuple[np.ndarray, ...]  # per character (F_c, 3) float32
    dt: tuple[np.ndarray, ...]  # per character (F_c,) float32
    metrics: dict
    timing: dict


def _candidate(ctx: _CandidateContext, i: int) -> _Record:
    timing: dict[str, float] = defaultdict(float)
    # the i-th child of ctx.seeds, as ctx.seeds.spawn(n)[i] is, made where it is used (spawning
    # a thousand children up front took 60 ms before any worker started)
    parent = ctx.seeds
    rng = np.random.default_rng(np.random.SeedSequence(parent.entropy, spawn_key=parent.spawn_key + (i,),
                                                       pool_size=parent.pool_size))
    sel = select_motions(ctx.cascade, rng, ctx.config, timing=timing)
    cand = assemble_candidate(ctx.db, ctx.graph, ctx.paths, ctx.cascade, sel, ctx.config, timing)
    offs, dts = [], []
    for c, tr in enumerate(cand.tracks):
        if cand.edited is not None:
            offs.append(cand.edited.root_offsets[c].astype(np.float32))
            dts.append((cand.edited.times[c] - tr.times).astype(np.float32))
        else:
            offs.append(np.zeros((tr.n_frames, 3), np.float32))
            dts.append(np.zeros(tr.n_frames, np.float32))
    return _Record(
        sel.node_choice, sel.path, sel.closure, cand.placement, cand.start_time,
        np.array([tr.times[0] for tr in cand.tracks]), np.array([p.origin for p in cand.plans], float),
        tuple(offs), tuple(dts), _metrics(cand, ctx.cascade, ctx.config), dict(timing),
    )


def _worker(ctx: _CandidateContext, blocks: Sequence[tuple[int, int]], next_block, results) -> None:
    """A forked worker of :func:`_candidate_records`: takes the next block nobody has taken (a
    counter shared by the workers, so that handing out work never waits for the parent) and
    puts its records on ``results`` as ``(block, records, True)`` -- or ``(block, error, False)``
    and stops.  ``results`` is a queue whose feeder thread sends while the worker goes on."""
    from threadpoolctl import threadpool_limits

    try:
        with threadpool_limits(1):  # one BLAS thread per worker: the arrays are small, the cores are the workers'
            while True:
                with next_block.get_lock():
                    b = next_block.value
                    next_block.value = b + 1
                if b >= len(blocks):
                    break
                try:
                    records = [_candidate(ctx, i) for i in range(*blocks[b])]
                except Exception as exc:  # the parent raises it
                    results.put((b, _sendable(exc), False))
                    break
                results.put((b, records, True))
    except KeyboardInterrupt:  # the parent, interrupted too, stops the workers
        pass
    results.close()
    results.join_thread()


def _sendable(exc: Exception) -> Exception:
    """``exc`` if it survives pickling, else a RuntimeError with its text and traceback."""
    import pickle
    import traceback

    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:
        return RuntimeError("".join(traceback.format_exception(exc)))


def _usable_workers(workers: int, n: int) -> int:
    import multiprocessing

    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if "fork" not in multiprocessing.get_all_start_methods():
        return 1
    return max(1, min(int(workers), n))


def _candidate_records(ctx: _CandidateContext, n: int, workers: int, progress: Progress | None):
    """Yield the :class:`_Record` of candidates ``0 .. n-1`` in order, computed by ``workers`` processes."""
    w = _usable_workers(workers, n)
    if w == 1:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(1):  # BLAS threads cost more than they give on these small arrays
            for i in range(n):
                yield _candidate(ctx, i)
                if progress:
                    progress(i + 1, n, "candidates")
        return
    import multiprocessing
    import queue

    # blocks of a few candidates (each a few tens of ms), a block's records reaching the parent
    # (and the progress bar) together; smaller towards the end, so that no worker idles long
    # while another finishes its last block
    blocks, a = [], 0
    while a < n:
        size = max(1, min(8, -(-(n - a) // (4 * w))))
        blocks.append((a, a + size))
        a += size
    # Not multiprocessing.Pool: its worker-handler thread wakes on every result in the pipe and
    # polls the workers until the result thread has read it all (0.3 CPU s of the parent's in a
    # thousand three-person candidates, taken from the two workers on two cores), and workers
    # wait for the parent to hand out blocks and read results.  Here workers take blocks from a
    # shared counter and send from their queue's feeder thread.
    mp = multiprocessing.get_context("fork")
    results = mp.Queue()
    next_block = mp.Value("q", 0)
    procs = [mp.Process(target=_worker, args=(ctx, blocks, next_block, results), daemon=True) for _ in range(w)]
    # the parent's objects out of the collector's reach while the workers run: a worker's full
    # collection would otherwise walk (and, writing their headers, copy) all 150,000 of them
    gc.freeze()
    started = []
    try:
        for p in procs:
            p.start()
            started.append(p)
        done: dict[int, list[_Record]] = {}
        want = 0
        while want < len(blocks):
            try:
                b, payload, ok = results.get(timeout=0.5)
            except queue.Empty:
                lost = [p.exitcode for p in procs if p.exitcode not in (None, 0)]
                if lost or all(p.exitcode is not None for p in procs):
                    raise RuntimeError(
                        f"a generation worker stopped (exit code {lost[0] if lost else 0}) before its candidates "
                        "were done: out of memory? Run with fewer workers (--workers 1 shows any error directly)"
                    ) from None
                continue
            if not ok:
                raise payload
            done[b] = payload
            while want in done:
                yield from done.pop(want)
                if progress:
                    progress(blocks[want][1], n, "candidates")
                want += 1
    finally:
        for p in started:
            if p.is_alive():
                p.terminate()
        for p in started:
            p.join()
        results.close()
        gc.unfreeze()


def _pair_lo(cascade: Cascade, node_choice: np.ndarray, node_clips) -> np.ndarray:
    g = cascade.graph
    out = np.zeros((len(node_choice), g.n_edges), np.int64)
    for e in range(g.n_edges):
        a, b = int(g.edge_from[e]), int(g.edge_to[e])
        ci = node_clips[a][:, cascade.edge_qa[e]]
        cj = node_clips[b][:, cascade.edge_qb[e]]
        out[:, e] = cascade.pair_ptr[ci * cascade.n_clips + cj]
    return out


# =========================================================================== storage


def _scene_record(scene: Scene) -> dict[str, Any]:
    return {
        "name": scene.name, "characters": list(scene.characters),
        "events": [{"id": e.id, "verb": e.verb, "subjects": list(e.subjects), "objects": list(e.objects),
                    "phrases": dict(sorted(e.phrases.items())), "pseudo": bool(e.pseudo)} for e in scene.events],
        "chains": {c: list(scene.chains[c]) for c in scene.characters},
    }


def _scene_from_record(rec: Mapping[str, Any]) -> Scene:
    events = tuple(Event(e["id"], e["verb"], tuple(e["subjects"]), tuple(e["objects"]), dict(e["phrases"]),
                         bool(e["pseudo"])) for e in rec["events"])
    return Scene(rec["name"], tuple(rec["characters"]), events, {c: tuple(v) for c, v in rec["chains"].items()})


def _jsonable(x):
    if dataclasses.is_dataclass(x):
        return _jsonable(asdict(x))
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def write(result: GenerateResult, out_dir: str | Path) -> Path:
    """Write ``candidates.npz`` (arrays, enough to rebuild every frame), ``summary.json`` (scene,
    seed, database key, configuration, per-candidate metrics) and ``timing.json`` (Table 3 rows;
    the only file that changes between identical runs).  Returns ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    arrays = {
        "node_choice": result.node_choice.astype(np.int32), "path": result.path.astype(np.int64),
        "path_rank": result.path_rank.astype(np.int32), "placement": result.placement,
        "start_time": result.start_time, "closure": result.closure, "edit_ptr": result.edit_ptr,
        "edit_offsets": result.edit_offsets.astype(np.float32), "edit_dt": result.edit_dt.astype(np.float32),
        "track_t0": result.track_t0, "track_origin": result.track_origin,
    }
    for v, a in enumerate(result.node_clips):
        arrays[f"node_clips_{v}"] = a.astype(np.int32)
    tmp = out / "candidates.npz.tmp"
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    tmp.replace(out / "candidates.npz")
    summary = {
        "format_version": FORMAT_VERSION, "scene": _scene_record(result.scene), "seed": result.seed,
        "database_key": result.database_key, "fps": result.fps, "blend_frames": result.blend_frames,
        "candidates": result.n, "cycles": [list(c) for c in result.cycles], "info": result.info,
        "config": _jsonable(result.config), "metrics": list(result.metrics),
    }
    _write_json(out / "summary.json", summary)
    _write_json(out / "timing.json", {k: round(v, 6) for k, v in sorted(result.timing.items())})
    return out


def _write_json(path: Path, obj) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=False, allow_nan=True) + "\n")
    tmp.replace(path)


def load(out_dir: str | Path) -> GenerateResult:
    """Read what :func:`write` wrote (``config`` is the default one; the written one is in
    ``info['config']``).  A folder that is not one, or whose files are damaged, raises
    ``FileNotFoundError`` or ``ValueError`` naming the file and what is wrong with it; an
    unreadable ``timing.json`` (Table 3 seconds only) is ignored."""
    import zipfile

    d = Path(out_dir)
    for name in ("summary.json", "candidates.npz"):
        if not (d / name).is_file():
            raise FileNotFoundError(f"{d}: not a choreo generate output (missing {name})")
    where = d / "summary.json"
    try:
        summary = json.loads(where.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ValueError(f"{where}: not readable as JSON ({e}); generate the candidates again") from e
    if not isinstance(summary, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(summary).__name__}; generate again")
    if summary.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{where}: format version {summary.get('format_version')!r}, "
                         f"this choreo reads {FORMAT_VERSION}; generate again")
    npz = d / "candidates.npz"
    try:
        with np.load(npz, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, EOFError, ValueError, zipfile.BadZipFile) as e:
        raise ValueError(f"{npz}: not a readable candidates file ({type(e).__name__}); generate again") from e
    timing = {}
    try:
        if (d / "timing.json").exists():
            timing = dict(json.loads((d / "timing.json").read_text(encoding="utf-8")))
    except (OSError, UnicodeDecodeError, ValueError, TypeError):
        timing = {}  # Table 3 seconds only: nothing else depends on them
    missing = [k for k in ("scene", "seed", "database_key", "fps", "blend_frames", "cycles", "info", "config",
                           "metrics") if k not in summary]
    if missing:
        raise ValueError(f"{where}: missing {', '.join(missing)}; generate the candidates again")
    try:
        scene = _scene_from_record(summary["scene"])
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{where}: its 'scene' is damaged ({e}); generate the candidates again") from e
    V = len(scene.events)
    per_candidate = ["node_choice", "path", "path_rank", "placement", "start_time", "closure", "track_t0",
                     "track_origin"] + [f"node_clips_{v}" for v in range(V)]
    lacking = [k for k in per_candidate + ["edit_ptr", "edit_offsets", "edit_dt"] if k not in arrays]
    if lacking:
        raise ValueError(f"{npz}: missing the arrays {', '.join(lacking)}; generate the candidates again")
    n, C = len(arrays["node_choice"]), len(scene.characters)
    bad = [f"{k} has {len(arrays[k])} rows" for k in per_candidate if arrays[k].ndim == 0 or len(arrays[k]) != n]
    if not isinstance(summary["metrics"], list) or len(summary["metrics"]) != n:
        bad.append(f"summary.json has {len(summary['metrics']) if isinstance(summary['metrics'], list) else 'no'} "
                   "metric records")
    ptr = arrays["edit_ptr"]
    if len(ptr) != n * C + 1 or (len(ptr) and not (len(arrays["edit_offsets"]) == len(arrays["edit_dt"]) == ptr[-1])):
        bad.append("the edits do not match the candidates (edit_ptr, edit_offsets, edit_dt)")
    if bad:
        raise ValueError(f"{d}: the files disagree: {n} candidates in node_choice, but {'; '.join(bad)}; "
                         "generate the candidates again")
    info = dict(summary["info"], config=summary["config"])
    return GenerateResult(
        scene=scene, seed=int(summary["seed"]), database_key=summary["database_key"], config=SynthesisConfig(),
        fps=float(summary["fps"]), blend_frames=int(summary["blend_frames"]),
        cycles=tuple(tuple(c) for c in summary["cycles"]), node_choice=arrays["node_choice"].astype(np.int64),
        node_clips=tuple(arrays[f"node_clips_{v}"].astype(np.int64) for v in range(V)),
        path=arrays["path"], path_rank=arrays["path_rank"].astype(np.int64), placement=arrays["placement"],
        start_time=arrays["start_time"], closure=arrays["closure"], edit_ptr=arrays["edit_ptr"],
        edit_offsets=arrays["edit_offsets"], edit_dt=arrays["edit_dt"], track_t0=arrays["track_t0"],
        track_origin=arrays["track_origin"],
        metrics=tuple(summary["metrics"]), timing=timing, info=info,
    )


# =========================================================================== rebuilding


class RebuiltCharacter(NamedTuple):
    """One character of a rebuilt candidate.

    ``motion``: canonical :class:`~choreo.skeleton.Motion` in the scene world (metres, Y up), on a
    regular clock of ``fps`` frames per second starting at ``start_time`` (s, scene clock);
    ``frames (F,)``: the database frames assembled (before the time warp); ``ground (F, 3)``
    and ``times (F,)``: each assembled frame's ground frame and scene time (edited and warped
    when ``edited``); ``clips``: ``(event id, database clip, first assembled frame)`` in the
    character's order.
    """

    motion: Motion
    start_time: float
    frames: np.ndarray
    ground: np.ndarray
    times: np.ndarray
    clips: tuple[tuple[str, int, int], ...]


def rebuild_candidate(result: GenerateResult, index: int, db, paths, edited: bool = True
                      ) -> dict[str, RebuiltCharacter]:
    """Every character's motion of candidate ``index`` (name -> :class:`RebuiltCharacter`),
    from the stored choices, placements and edits; ``edited=False`` gives the assembled motion
    before editing (nominal times)."""
    if not 0 <= index < result.n:
        raise IndexError(f"candidate {index} outside 0..{result.n - 1}")
    if db.key != result.database_key:
        raise ValueError(f"the candidates were made with database {result.database_key!r}, this one is {db.key!r}; "
                         "rebuild with the same database or generate again")
    scene = result.scene
    ids = [e.id for e in scene.events]
    node = {eid: v for v, eid in enumerate(ids)}
    C = len(scene.characters)
    out = {}
    for c, name in enumerate(scene.characters):
        chain = scene.chains[name]
        pieces, clips, nf = [], [], 0
        prev_clip = None
        for i, eid in enumerate(chain):
            v = node[eid]
            q = scene.events[v].participants.index(name)
            clip = int(result.node_clips[v][index, q])
            if i > 0:
                e_idx = _edge_index(scene, name, chain[i - 1], eid)
                fr = paths.expand(prev_clip, clip, int(result.path_rank[index, e_idx])).frames[1:-1]
                pieces.append(fr)
                nf += len(fr)
            a, b = int(paths.clip_first[clip]), int(paths.clip_last[clip]) + 1
            clips.append((eid, clip, nf))
            pieces.append(np.arange(a, b))
            nf += b - a
            prev_clip = clip
        frames = np.concatenate(pieces).astype(np.int64)
        motion, ground = assemble(db, frames, blend_frames=result.blend_frames, origin=result.track_origin[index, c],
                                  keep=_kept_frames(db, [(eid, first, clip) for eid, clip, first in clips]))
        times = result.track_t0[index, c] + np.arange(len(frames)) / result.fps
        k = index * C + c
        lo, hi = int(result.edit_ptr[k]), int(result.edit_ptr[k + 1])
        if hi - lo != len(frames):
            raise ValueError(f"candidate {index}, {name}: stored edits have {hi - lo} frames, the rebuilt motion "
                             f"{len(frames)}; the transition table or graph changed since generation")
        if edited:
            off = result.edit_offsets[lo:hi].astype(np.float64)
            new_ground = np.stack([ground[:, 0] + off[:, 0], ground[:, 1] + off[:, 1],
                                   gr.wrap_angle(ground[:, 2] + off[:, 2])], -1)
            motion = _reroot(motion, ground, new_ground)
            times = times + result.edit_dt[lo:hi].astype(np.float64)
            ground = new_ground
        motion, t_start = _resample(motion, times, result.fps)
        out[name] = RebuiltCharacter(motion, t_start, frames, ground, times, tuple(clips))
    return out


def _edge_index(scene: Scene, name: str, a: str, b: str) -> int:
    e = 0
    for c in scene.characters:
        ch = scene.chains[c]
        for x, y in zip(ch, ch[1:]):
            if c == name and x == a and y == b:
                return e
            e += 1
    raise KeyError(f"no edge {name}: {a} -> {b}")


def _yaw(h: np.ndarray) -> np.ndarray:
    h = np.asarray(h, float)
    return np.stack([np.zeros_like(h), np.sin(h / 2), np.zeros_like(h), np.cos(h / 2)], axis=-1)


def _reroot(motion: Motion, old: np.ndarray, new: np.ndarray) -> Motion:
    """Each frame's pose moved rigidly on the floor from its old ground frame to its new one."""
    M = gr.compose(gr.from_ground(new), gr.inverse(gr.from_ground(old)))
    root = motion.root_positions.copy()
    c = M.r * (root[:, 2] + 1j * root[:, 0]) + M.p
    root[:, 0], root[:, 2] = c.imag, c.real
    rot = motion.rotations.copy()
    rot[:, 0] = qmul(_yaw(np.angle(M.r)), rot[:, 0])
    return Motion.from_root(motion.skeleton, rot, root, motion.fps)


def _resample(motion: Motion, times: np.ndarray, fps: float) -> tuple[Motion, float]:
    """``motion`` whose frame ``k`` plays at ``times[k]`` (s) on a regular ``fps`` clock: root
    positions linearly, rotations by slerp between the neighbouring frames."""
    t = np.asarray(times, float)
    first = int(np.ceil(t[0] * fps - 1e-9))
    last = int(np.floor(t[-1] * fps + 1e-9))
    clock = np.arange(first, last + 1) / fps
    if len(t) == 1:
        return motion, float(t[0])
    idx = np.clip(np.searchsorted(t, clock, side="right") - 1, 0, len(t) - 2)
    w = np.clip((clock - t[idx]) / (t[idx + 1] - t[idx]), 0.0, 1.0)
    root = motion.root_positions[idx] * (1 - w[:, None]) + motion.root_positions[idx + 1] * w[:, None]
    J = motion.rotations.shape[1]
    rot = qslerp(motion.rotations[idx], motion.rotations[idx + 1], np.broadcast_to(w[:, None], (len(w), J)))
    return Motion.from_root(motion.skeleton, rot, root, fps), float(clock[0])
