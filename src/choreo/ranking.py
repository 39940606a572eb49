"""Scene ranking (paper §5): plausibility prior, scene distance (Eq. 9-10), PageRank and DivRank.

A :class:`CandidateSet` holds ``n`` candidate scenes of one event graph as plain arrays (see
:class:`CandidateSet`): the database clip chosen at every event node and
participant slot, the connecting path chosen on every event edge, and per-candidate metrics of
motion editing.  :class:`Ranker` turns it, once, into an ``(n, n)`` scene distance matrix, the
sparse similarity graph and the normalized metric columns; ranking again with new weights then
costs a few hundred sparse matrix-vector products.

Plausibility P (a *cost*: lower is better)
-----------------------------------------
The paper's weighted sum of five metrics, each a penalty (it "penalizes" collisions and
repetitions), so P is read as a cost and the best scene has the smallest P::

    P = w_se * m_se + w_te * m_te      (P_deform: spatial / temporal Laplacian energy)
      + w_rs * m_rs + w_rt * m_rt      (P_residual: Eq. 6 + 8 spatial / Eq. 7 temporal residuals)
      + w_col * m_col                  (P_col: interpenetration between characters)
      + w_div * m_div                  (P_div: repeated use of one database clip in the scene)
      - w_pref * pref                  (P_pref: mean user preference of the scene's clips)
      + w_slide * m_slide              (ours, off by default: planted feet sliding after editing)

Raw metrics have units (m^2, s^2, m, s, frames, counts) and the paper's weights (2.0, 0.5, 2.0,
0.5, 3.0, 1.0, 0.0) only mean something once the metrics are on one scale.  Each metric ``m_k``
is therefore the raw value divided by the *median of its positive values over the candidate
set* (robust to outliers; "positive" because collision and repetition are zero for most good
candidates, and the median of a mostly-zero column is 0), but by no less than a floor in the
metric's unit (:data:`METRIC_FLOORS`: 1 mm, 1 ms, one frame, one repeat), so that numerical noise
-- motion editing leaves Eq. 6-8 residuals of ~1e-8 -- is not blown up into a full penalty.  A
candidate with a typical amount of a penalty thus pays about that penalty's weight; a column
that is zero (or negligible) everywhere pays (almost) nothing.
Preferences are user scores per clip or verb (any real number, higher = preferred), taken
as given (not normalized): the term is minus the mean score over the scene's used slots.

Prior for the random walks
--------------------------
PageRank and DivRank need a positive distribution ``p*`` that sums to 1.  We use a softmax of
the standardized cost::

    p*(s) ∝ exp( -(P(s) - min P) / (T * spread(P)) ),
    spread(P) = 1.4826 * median |P - median P|   (the normal-consistent MAD; std, then 1 if 0)

so ``p*`` does not change when every weight is multiplied by one constant.  ``T`` is not a fixed
number: it is solved (bisection) so that the prior's perplexity ``exp(entropy)`` is
``prior_candidates`` (default 50) but at most ``prior_share_max * n`` (a quarter; :class:`RankConfig`),
i.e. the prior mass lies on about the best 50 candidates whatever the spread of their costs (on a
set of 40, on the best 10: a uniform prior would let DivRank ignore quality).  A fixed ``T`` (0.2 robust
standard deviations) passed the issue's criteria on one real set of 1000 and failed on another
of 200 (DivRank's top-10 collapsed onto quality-only's): the spread of P differs from set to set.
``RankConfig.temperature`` still fixes ``T`` when given.

Scene distance (Eq. 9) and similarity (Eq. 10)
----------------------------------------------
::

    dist(S, S') = mean_nodes  mean_slots A[e_i, e'_i]                     (node term)
                + w_p  mean_edges  xi(p_j, p'_j)                           (path term)
                + w_s  (1 - |E(S) ∩ E(S')| / |E(S) ∪ E(S')|)               (set term)
    xi = |v - v'| + w_a |wrap(theta - theta')| + w_t |t - t'|               (Eq. 3, w_a 1.12, w_t 0.38)
    similarity = 1 / (dist + epsilon)                                       (Eq. 10)

``A`` is the affinity (dissimilarity) matrix over database clips (:mod:`choreo.affinity`, in
[0, 1]).  A two-character node compares active with active and responsive with responsive and
averages the slots.  A path is compared by its ground transform (``dx, dz`` metres and ``dtheta``
radians, in the path's start frame) and duration (s); the angle difference is wrapped to
``[-pi, pi]`` since it is the rotation part of a transform.  ``E(S)`` is the *set* of event
clips of the scene, clips of :data:`IGNORED_VERBS` (``idle`` fillers of pseudo nodes) left out.

The paper gives no ``w_p``, ``w_s`` or ``epsilon``.  By default (:class:`DistanceConfig` with
``None``) ``w_p`` and ``w_s`` are chosen on the candidate set so that the three terms have the
same mean over all pairs (the reading "make the three terms comparable": each then carries a
third of the mean distance), and ``epsilon`` is 5 % of the median off-diagonal distance (so a
duplicate scene is about 20 times as similar as a typical pair, not infinitely).  The resolved
numbers are kept in :class:`SceneDistances`.

The ranking graph
-----------------
Each candidate is linked to its ``neighbours`` (default 20) most similar candidates with its Eq. 10
weight, links kept in both directions (union of the k-nearest-neighbour lists: symmetric, sparse);
``neighbours=None`` keeps every pair.  Not in the paper, which leaves the graph implicit; we do it
because 1 / (dist + epsilon) over *all* pairs has a narrow range (measured on four real sets of
200-1000 candidates: the 95th percentile of the similarities is 4.5 times the 5th), so every step
of a walk is nearly a jump anywhere and DivRank's "a rich node absorbs its neighbours' score" has
no neighbourhood to act on: on the full graph its top-10 touched 2-5 of 10 clusters, no more than
quality-only's, and its coverage was no better; on the 20-neighbour graph 4-6 clusters and
coverage 0.55-0.85 of quality-only's (same defaults otherwise).
A sparse graph is also what makes re-ranking cheap: O(n k) per iteration instead of O(n^2).

Rankers
-------
* ``quality``: candidates sorted by P.
* ``pagerank`` (VisualRank, Jing and Baluja 2008): personalized PageRank on the ranking graph
  (zero diagonal, rows normalized into transition probabilities ``W``), prior as the
  personalization vector: ``pi <- (1 - d) p* + d W^T pi``, ``d = 0.85``.
* ``divrank`` (Mei, Guo, Radev 2010, pointwise variant): the organic walk
  ``p0 = alpha W + (1 - alpha) I`` reinforced by the current scores::

      D(u)      = sum_v p0(u, v) pi(v)
      pi'(v)    = (1 - lambda) p*(v) + lambda * pi(v) * sum_u p0(u, v) pi(u) / D(u)

  started from ``p*`` and iterated until the L1 change of one step is below ``tol`` (checked
  every 4 steps).  ``tol = 1e-6``: on three sets of 400-1000 candidates and five weightings each
  the top-10 equalled the top-10 at 1e-13 every time, at a third to a tenth of the iterations
  (DivRank's last digits settle slowly, as mass moves between near-equal neighbours).

Both walks keep ``sum pi = 1`` (renormalized once at the end against rounding).  PageRank's
``d W^T`` is built once per damping and kept by the :class:`Ranker`; DivRank needs only the
symmetric weights ``S`` and ``alpha / rowsum(S)`` (``alpha W pi = (alpha / deg) * S pi`` and
``alpha W^T x = S ((alpha / deg) * x)``).

Defaults ``alpha = 0.9``, ``lambda = 0.9``, ``prior_candidates = 50``, ``neighbours = 50`` are
ours, chosen by sweeps on 1000 generated candidates of each shipped example (three_people,
payback, tournament, movie; ``benchmarks/bench_ranking.py``) over neighbours 10-100, a prior on
20-250 candidates, ``lambda`` 0.9-0.99 and ``alpha`` 0.6-0.9: a handful of combinations met the
issue's criteria on all four (DivRank's top-10 more diverse and covering better than
quality-only's and PageRank's, mean P within 25 % of quality-only's), this one with mean P
2-11 % above quality-only's and the fewest iterations (re-ranking 1000 candidates in 12-31 ms).
The criterion is fragile: quality-only's top-10 is already nearly as diverse as a random sample
of the candidates (P varies from scene to scene with little relation to where a scene lies in
the Eq. 9 space), so DivRank's margins over it are a few per cent (diversity +2 % on
three_people, coverage -1 %), and whether a combination passes changed when the candidates
changed (the pseudo-node planning of :mod:`choreo.synthesis` changed them; ``lambda = 0.97``
passed before and failed after).  On another scene, a punch duel, DivRank trails quality-only
in diversity by 3 % on 200 candidates and 7 % on 300 (coverage equal, and 14 % better on 300).  The previous defaults (0.6, 0.9, 25 %
of n, 20 neighbours), chosen on a two-person scene before the motion graph's rescue pass, met
the criteria on one of the four examples.

Top-k: the ``k`` highest scores of the converged walk (the paper: "the top of the ranking"), ties
broken by candidate index.  No greedy pick-and-update variant: DivRank's reinforcement is what
spreads its top-k (Mei et al. present it as the alternative to such greedy heuristics).

Measures of a top-k (:class:`Measures`)
---------------------------------------
``quality`` mean P of the top-k (lower is better); ``diversity`` mean pairwise Eq. 9 distance
within the top-k (higher is better); ``coverage`` mean over all candidates of the distance to the
nearest top-k member (lower is better); ``clusters_touched`` how many of the candidate set's
clusters contain a top-k member, the clusters being an average-linkage hierarchical clustering
of the Eq. 9 distance matrix (scipy) cut into ``n_clusters`` (default ``k``) flat clusters.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import cdist, squareform

__all__ = [
    "CandidateSet", "PlausibilityWeights", "DistanceConfig", "RankConfig", "SceneDistances",
    "Measures", "RankResult", "Ranker", "METHODS", "METRICS", "METRIC_FLOORS", "IGNORED_VERBS",
    "rank", "scene_distances", "node_distance", "path_distance", "set_distance", "similarity",
    "ranking_graph", "clip_repeats", "normalize_metric", "prior_from_cost", "pagerank", "divrank",
    "measures", "cluster_labels", "candidates_from_generate",
]

#: Per-candidate metrics every :class:`CandidateSet` carries (raw, non-negative, ``(n,)`` each).
METRICS = ("spatial_energy", "temporal_energy", "residual_spatial", "residual_temporal", "collision")
#: Ranking methods of :func:`rank`.
METHODS = ("divrank", "pagerank", "quality")
#: Verbs whose clips are fillers, not "event clips": left out of the Jaccard set E(S) and of P_div.
IGNORED_VERBS = ("idle",)


# --------------------------------------------------------------------------- input


@dataclass(frozen=True, eq=False)
class CandidateSet:
    """``n`` candidate scenes of one event graph (``V`` event nodes, ``E`` event edges).

    ``node_clips``  ``(n, V, P)`` int: database clip index per event node and participant slot,
                    ``-1`` for a slot the node does not use (a one-character node in a graph
                    whose largest node has ``P`` participants).  Every candidate uses the same
                    slots (they instantiate one graph).
    ``edge_paths``  ``(n, E, 4)`` float: per event edge the chosen connecting path's ground
                    transform and duration ``(dx, dz, dtheta, t)`` (m, m, rad, s) in the path's
                    start frame.
    ``metrics``     name -> ``(n,)`` float, at least :data:`METRICS`: ``spatial_energy`` and
                    ``temporal_energy`` (Laplacian editing energies per frame), ``residual_spatial``
                    (Eq. 6 and 8 residuals after editing), ``residual_temporal`` (Eq. 7),
                    ``collision`` (interpenetration, e.g. frames); all finite and >= 0.
    ``clip_verbs``  verb per database clip index, or None (then P_pref by verb is unavailable
                    and no clip is treated as an idle filler).
    ``ids``         ``(n,)`` candidate ids (any int or str), shown in results.
    ``clip_names``  database clip id per clip index, or None (then preferences name clips by index).
    """

    node_clips: np.ndarray
    edge_paths: np.ndarray
    metrics: Mapping[str, np.ndarray]
    clip_verbs: Sequence[str] | None = None
    ids: np.ndarray | None = None
    clip_names: Sequence[str] | None = None

    def __post_init__(self) -> None:
        nc = np.asarray(self.node_clips)
        if nc.ndim != 3 or nc.shape[0] < 1 or nc.shape[1] < 1 or nc.shape[2] < 1:
            raise ValueError(f"CandidateSet.node_clips must be (n, V, P) with n, V, P >= 1, got shape {nc.shape}")
        if not np.issubdtype(nc.dtype, np.integer):
            if not np.all(np.isfinite(nc)) or not np.all(nc == np.round(nc)):
                raise ValueError("CandidateSet.node_clips must hold integer clip indices (-1 = unused slot)")
        nc = nc.astype(np.int64)
        if np.any(nc < -1):
            raise ValueError("CandidateSet.node_clips: clip indices are >= 0, and -1 marks an unused slot; "
                             f"found {int(nc.min())}")
        n, V, _ = nc.shape
        used = nc >= 0
        differs = np.any(used != used[:1], axis=(1, 2))
        if differs.any():
            bad = int(np.flatnonzero(differs)[0])
            raise ValueError(f"CandidateSet.node_clips: candidate {bad} uses other participant slots than "
                             "candidate 0; candidates of one event graph fill the same slots")
        empty = ~used[0].any(axis=1)
        if empty.any():
            raise ValueError(f"CandidateSet.node_clips: event node {int(np.flatnonzero(empty)[0])} has no clip "
                             "in any slot; every event node needs one")
        ep = np.asarray(self.edge_paths, dtype=float)
        if ep.ndim == 2 and ep.shape[0] == n and ep.shape[1] == 0:
            ep = ep.reshape(n, 0, 4)
        if ep.ndim != 3 or ep.shape[0] != n or ep.shape[2] != 4:
            raise ValueError(f"CandidateSet.edge_paths must be (n={n}, E, 4) [dx, dz, dtheta, t], got shape {ep.shape}")
        if not np.all(np.isfinite(ep)):
            raise ValueError("CandidateSet.edge_paths has NaN or inf entries")
        metrics = {}
        for name in METRICS:
            if name not in self.metrics:
                raise ValueError(f"CandidateSet.metrics lacks {name!r}; required: {', '.join(METRICS)}")
        for name, v in self.metrics.items():
            a = np.asarray(v, dtype=float)
            if a.shape != (n,):
                raise ValueError(f"CandidateSet.metrics[{name!r}] must be ({n},), got shape {a.shape}")
            if name in METRICS:
                bad = np.flatnonzero(~np.isfinite(a) | (a < 0))
                if bad.size:
                    raise ValueError(f"CandidateSet.metrics[{name!r}] must be finite and >= 0; candidate "
                                     f"{int(bad[0])} has {a[bad[0]]}")
            a.setflags(write=False)
            metrics[name] = a
        ids = np.arange(n) if self.ids is None else np.asarray(self.ids)
        if ids.shape != (n,):
            raise ValueError(f"CandidateSet.ids must be ({n},), got shape {ids.shape}")
        top = int(nc.max())
        for label, seq in (("clip_verbs", self.clip_verbs), ("clip_names", self.clip_names)):
            if seq is not None and len(seq) <= top:
                raise ValueError(f"CandidateSet.{label} has {len(seq)} entries but node_clips uses clip {top}")
        for a in (nc, ep, ids):
            a.setflags(write=False)
        object.__setattr__(self, "node_clips", nc)
        object.__setattr__(self, "edge_paths", ep)
        object.__setattr__(self, "metrics", metrics)
        object.__setattr__(self, "ids", ids)
        if self.clip_verbs is not None:
            object.__setattr__(self, "clip_verbs", tuple(str(v) for v in self.clip_verbs))
        if self.clip_names is not None:
            object.__setattr__(self, "clip_names", tuple(str(v) for v in self.clip_names))

    @property
    def n(self) -> int:
        return int(self.node_clips.shape[0])

    @property
    def slot_mask(self) -> np.ndarray:
        """``(V, P)`` bool: the participant slots every candidate fills."""
        return self.node_clips[0] >= 0

    def event_clip_mask(self, n_clips: int, ignore_verbs: Sequence[str] = IGNORED_VERBS) -> np.ndarray:
        """``(n_clips,)`` bool: clips that count as event clips (verb not in ``ignore_verbs``)."""
        keep = np.ones(n_clips, dtype=bool)
        if self.clip_verbs is not None and ignore_verbs:
            verbs = np.asarray(self.clip_verbs[:n_clips] + ("",) * max(0, n_clips - len(self.clip_verbs)))
            keep &= ~np.isin(verbs, list(ignore_verbs))
        return keep


def candidates_from_generate(out_dir: str | os.PathLike, paths, db=None, w_angle: float = 1.12) -> CandidateSet:
    """The :class:`CandidateSet` of a ``choreo generate`` output folder (:func:`choreo.synthesis.write`).

    ``paths``: the transition table (:class:`choreo.paths.PathTable`) the candidates were made
    with -- the output stores global path indices, whose ``(dx, dz, dtheta)`` and duration
    (``steps / fps``) become ``edge_paths``.  ``db``: the database (for clip verbs and ids;
    optional).  Metrics, from each candidate's ``summary.json`` record:

    * ``spatial_energy``, ``temporal_energy``: the editing energies per frame;
    * ``residual_spatial``: mean Eq. 6 position (m) + ``w_angle`` x mean Eq. 6 angle (rad, the
      Eq. 3 weight that puts radians on the metre scale) + mean Eq. 8 distance (m), after editing;
    * ``residual_temporal``: mean Eq. 7 time residual (s) after editing;
    * ``collision``: interpenetrating (frame, character pair) count after editing;
    * ``closure`` (extra): the largest Eq. 3 cycle closure error after selection;
    * ``foot_slide_share`` (extra, when every candidate has it): planted feet sliding after editing.
    """
    from . import synthesis

    d = Path(out_dir)
    result = synthesis.load(d)
    n = result.n
    V = len(result.node_clips)
    Pmax = max(a.shape[1] for a in result.node_clips)
    node_clips = np.full((n, V, Pmax), -1, dtype=np.int64)
    for v, a in enumerate(result.node_clips):
        node_clips[:, v, : a.shape[1]] = a
    path = np.asarray(result.path, dtype=np.int64)
    if path.size and (path.min() < 0 or path.max() >= paths.n_paths):
        raise ValueError(f"{d}: path indices outside the transition table's 0..{paths.n_paths - 1}; "
                         "rank with the transition table the candidates were generated with")
    edge_paths = np.concatenate([np.asarray(paths.transform, dtype=float)[path],
                                 (np.asarray(paths.steps, dtype=float)[path] / paths.fps)[..., None]], axis=-1)
    names = ("spatial_energy", "temporal_energy", "residual_spatial", "residual_temporal", "collision", "closure")
    cols = {k: np.zeros(n) for k in names}
    for i, m in enumerate(result.metrics):
        if "spatial_energy" not in m or "residuals_after" not in m:
            raise ValueError(f"{d}/summary.json: candidate {i} has no editing metrics (spatial_energy, "
                             "residuals_after); generate with motion editing switched on")
        res = m["residuals_after"]
        cols["spatial_energy"][i] = m["spatial_energy"]
        cols["temporal_energy"][i] = m["temporal_energy"]
        cols["residual_spatial"][i] = (res["eq6_position"]["mean"] + w_angle * res["eq6_angle"]["mean"]
                                       + res["eq8_distance"]["mean"])
        cols["residual_temporal"][i] = res["eq7_time"]["mean"]
        cols["collision"][i] = m.get("interpenetration_frames", 0)
        cols["closure"][i] = max(m.get("closure") or [0.0])
    if result.metrics and all("foot_slide_share" in m for m in result.metrics):
        cols["foot_slide_share"] = np.array([m["foot_slide_share"] for m in result.metrics], dtype=float)
    verbs = names_ = None
    if db is not None:
        if getattr(db, "key", result.database_key) != result.database_key:
            raise ValueError(f"{d}: made with database {result.database_key!r}, this one is {db.key!r}")
        verbs = [c["verb"] for c in db.clips]
        names_ = [c["id"] for c in db.clips]
    try:
        return CandidateSet(node_clips, edge_paths, cols, clip_verbs=verbs, ids=np.arange(n), clip_names=names_)
    except ValueError as e:  # a metric NaN, negative ... in the file
        raise ValueError(f"{d}/summary.json: its metrics cannot be ranked ({e}); generate the candidates again") from e


# --------------------------------------------------------------------------- configuration


#: Largest plausibility weight: P stays a finite, drawable number (1e300 overflowed the figure).
MAX_WEIGHT = 1e6


@dataclass(frozen=True)
class PlausibilityWeights:
    """Weights of the plausibility cost P (module docstring); all defaults are the paper's §5."""

    spatial_energy: float = 2.0  # P_deform, spatial Laplacian energy (§5)
    temporal_energy: float = 0.5  # P_deform, temporal (time warp) Laplacian energy (§5)
    residual_spatial: float = 2.0  # P_residual, Eq. 6 and 8 residuals (§5)
    residual_temporal: float = 0.5  # P_residual, Eq. 7 residual (§5)
    collision: float = 3.0  # P_col (§5)
    diversity: float = 1.0  # P_div, repeated clips in one scene (§5)
    preference: float = 0.0  # P_pref, user preference (§5)
    #: Not the paper's, 0 by default: planted feet's sliding share after editing (the metric
    #: ``foot_slide_share``, :func:`choreo.editing.foot_slide`), for re-ranking away from scenes
    #: whose characters glide (``choreo rank DIR --weights sliding=2``).
    sliding: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 <= v <= MAX_WEIGHT:
                raise ValueError(f"PlausibilityWeights.{f.name} must be a number from 0 to {MAX_WEIGHT:g}, got {v!r}")

    def vector(self) -> np.ndarray:
        """``(8,)`` the weights in :meth:`names` order."""
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=float)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def parse(cls, text: str, base: "PlausibilityWeights | None" = None) -> "PlausibilityWeights":
        """Weights from ``"collision=1.5,diversity=0"`` (unnamed weights keep ``base``'s / the defaults)."""
        base = base or cls()
        values = asdict(base)
        for item in filter(None, (s.strip() for s in text.split(","))):
            name, sep, num = item.partition("=")
            name = name.strip()
            if not sep or name not in values:
                raise ValueError(f"weights: {item!r} is not NAME=NUMBER with NAME one of {', '.join(values)}")
            try:
                values[name] = float(num)
            except ValueError:
                raise ValueError(f"weights: {item!r}: {num.strip()!r} is not a number") from None
        return cls(**values)


@dataclass(frozen=True)
class DistanceConfig:
    """Eq. 9 / Eq. 10 parameters; ``None`` = chosen on the candidate set (module docstring)."""

    w_path: float | None = None  # w_p of Eq. 9 (not in the paper); None: path term mean = node term mean
    w_set: float | None = None  # w_s of Eq. 9 (not in the paper); None: set term mean = node term mean
    w_angle: float = 1.12  # w_a of Eq. 3 (§4)
    w_time: float = 0.38  # w_t of Eq. 3 (§4)
    epsilon: float | None = None  # Eq. 10; None: epsilon_fraction * median off-diagonal distance
    epsilon_fraction: float = 0.05
    neighbours: int | None = 50  # ranking graph: Eq. 10 links to each scene's k nearest; None = all pairs

    def __post_init__(self) -> None:
        for name in ("w_path", "w_set", "epsilon"):
            v = getattr(self, name)
            if v is not None and (not math.isfinite(v) or v < 0):
                raise ValueError(f"DistanceConfig.{name} must be None or a finite number >= 0, got {v!r}")
        for name in ("w_angle", "w_time"):
            if not math.isfinite(getattr(self, name)) or getattr(self, name) < 0:
                raise ValueError(f"DistanceConfig.{name} must be finite and >= 0")
        if not 0 < self.epsilon_fraction < math.inf:
            raise ValueError(f"DistanceConfig.epsilon_fraction must be > 0, got {self.epsilon_fraction}")
        if self.epsilon is not None and self.epsilon == 0:
            raise ValueError("DistanceConfig.epsilon must be > 0 (Eq. 10 divides by dist + epsilon)")
        if self.neighbours is not None and (not isinstance(self.neighbours, int) or self.neighbours < 1):
            raise ValueError(f"DistanceConfig.neighbours must be None or an int >= 1, got {self.neighbours!r}")


@dataclass(frozen=True)
class RankConfig:
    """Random-walk parameters (module docstring)."""

    damping: float = 0.85  # PageRank: probability of following a link (Brin and Page 1998)
    alpha: float = 0.9  # DivRank organic walk: probability of moving (1 - alpha: stay); ours
    lam: float = 0.9  # DivRank: probability of the reinforced walk vs a jump to the prior; ours
    prior_candidates: float = 50.0  # prior softmax sharpened until its perplexity is this many candidates; ours
    prior_share_max: float = 0.25  # ... but at most this share of n (a small set keeps a prior that prefers quality)
    temperature: float | None = None  # or a fixed softmax temperature, in robust standard deviations of P
    tol: float = 1e-6  # L1 change of the scores in one step that ends the iteration
    max_iter: int = 2000

    def __post_init__(self) -> None:
        for name in ("damping", "alpha", "lam"):
            v = getattr(self, name)
            if not 0.0 < v < 1.0:
                raise ValueError(f"RankConfig.{name} must be in (0, 1), got {v}")
        if self.temperature is not None and not 0.0 < self.temperature < math.inf:
            raise ValueError(f"RankConfig.temperature must be None or > 0, got {self.temperature}")
        if not 1.0 <= self.prior_candidates < math.inf:
            raise ValueError(f"RankConfig.prior_candidates must be a finite number >= 1, got {self.prior_candidates}")
        if not 0.0 < self.prior_share_max <= 1.0:
            raise ValueError(f"RankConfig.prior_share_max must be in (0, 1], got {self.prior_share_max}")
        if not self.tol > 0 or self.max_iter < 1:
            raise ValueError("RankConfig.tol must be > 0 and max_iter >= 1")


# --------------------------------------------------------------------------- Eq. 9 terms


def _check_affinity(affinity: np.ndarray, node_clips: np.ndarray) -> np.ndarray:
    A = np.asarray(affinity, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"the affinity matrix must be square (C, C), got shape {A.shape}")
    top = int(node_clips.max())
    if top >= A.shape[0]:
        raise ValueError(f"node_clips uses clip {top} but the affinity matrix covers {A.shape[0]} clips; "
                         "rebuild the affinity matrix for this database")
    if not np.all(np.isfinite(A)):
        raise ValueError("the affinity matrix has NaN or inf entries")
    if not np.allclose(A, A.T, atol=1e-9):
        raise ValueError("the affinity matrix is not symmetric; Eq. 9 needs a symmetric clip dissimilarity")
    return A


def node_distance(node_clips: np.ndarray, affinity: np.ndarray) -> np.ndarray:
    """Node term of Eq. 9, ``(n, n)``: mean over event nodes of the clip dissimilarity.

    ``node_clips (n, V, P)`` (slots with ``-1`` unused, the same for every row); ``affinity
    (C, C)``.  At a node with several used slots the dissimilarities of corresponding slots are
    averaged, then nodes are averaged with equal weight.  One ``(n, n)`` gather per used slot.
    """
    node_clips = np.asarray(node_clips)
    A = _check_affinity(affinity, node_clips)
    mask = node_clips[0] >= 0
    per_node = mask.sum(axis=1)
    nodes = np.flatnonzero(per_node > 0)
    n = node_clips.shape[0]
    out = np.zeros((n, n))
    for v in nodes:
        w = 1.0 / (per_node[v] * len(nodes))
        for p in np.flatnonzero(mask[v]):
            x = node_clips[:, v, p]
            out += w * A[np.ix_(x, x)]
    return out


def path_distance(edge_paths: np.ndarray, w_angle: float = 1.12, w_time: float = 0.38) -> np.ndarray:
    """Path term of Eq. 9 (without ``w_p``), ``(n, n)``: mean over event edges of Eq. 3.

    ``edge_paths (n, E, 4)`` = ``(dx, dz, dtheta, t)`` (m, m, rad, s) per edge;
    ``xi = |(dx, dz) - (dx', dz')| + w_angle |wrap(dtheta - dtheta')| + w_time |t - t'|``.
    All zeros when ``E = 0``.
    """
    ep = np.asarray(edge_paths, dtype=float)
    n, E = ep.shape[0], ep.shape[1]
    out = np.zeros((n, n))
    theta = np.angle(np.exp(1j * ep[:, :, 2]))  # (n, E) in (-pi, pi], so |theta - theta'| < 2 pi
    for j in range(E):
        out += cdist(ep[:, j, :2], ep[:, j, :2])  # |v - v'| (m)
        da = np.abs(theta[:, None, j] - theta[None, :, j])
        np.minimum(da, 2.0 * np.pi - da, out=da)  # |wrap(theta - theta')| in [0, pi]
        da *= w_angle
        out += da
        dt = np.abs(ep[:, None, j, 3] - ep[None, :, j, 3])
        dt *= w_time
        out += dt
    if E:
        out /= E
    return out


def _incidence(node_clips: np.ndarray, keep: np.ndarray) -> sp.csr_matrix:
    """``(n, C)`` 0/1 sparse: which (kept) clips each candidate uses, each at most once."""
    n = node_clips.shape[0]
    flat = node_clips.reshape(n, -1)
    rows = np.repeat(np.arange(n), flat.shape[1])
    cols = flat.ravel()
    ok = cols >= 0
    ok[ok] = keep[cols[ok]]
    m = sp.csr_matrix((np.ones(int(ok.sum())), (rows[ok], cols[ok])), shape=(n, len(keep)))
    m.sum_duplicates()
    m.data[:] = 1.0
    return m


def set_distance(node_clips: np.ndarray, n_clips: int, keep: np.ndarray | None = None) -> np.ndarray:
    """Set term of Eq. 9 (without ``w_s``), ``(n, n)``: ``1 - Jaccard`` of the scenes' clip sets.

    ``keep (n_clips,)`` bool selects the clips that count (default all); two scenes with no
    kept clip at all are at distance 0.  One sparse incidence product.
    """
    node_clips = np.asarray(node_clips)
    keep = np.ones(n_clips, dtype=bool) if keep is None else np.asarray(keep, dtype=bool)
    B = _incidence(node_clips, keep)
    inter = (B @ B.T).toarray()
    size = np.asarray(B.sum(axis=1)).ravel()
    union = size[:, None] + size[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        jac = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 1.0)
    out = 1.0 - jac
    np.fill_diagonal(out, 0.0)
    return out


@dataclass(frozen=True, eq=False)
class SceneDistances:
    """Eq. 9 with its parts, all ``(n, n)`` symmetric with zero diagonal (read-only).

    ``total = node + w_path * path + w_set * set``; ``w_path``, ``w_set``, ``epsilon`` are the
    resolved numbers (chosen on the data when :class:`DistanceConfig` left them ``None``).
    """

    node: np.ndarray
    path: np.ndarray
    set: np.ndarray
    total: np.ndarray
    w_path: float
    w_set: float
    epsilon: float

    def summary(self) -> dict[str, float]:
        """Means over distinct pairs of each term (with its weight) and the resolved parameters."""
        n = self.total.shape[0]
        iu = np.triu_indices(n, 1)

        def mean(a: np.ndarray) -> float:
            return float(a[iu].mean()) if n > 1 else 0.0

        return {"node_mean": mean(self.node), "path_mean": self.w_path * mean(self.path),
                "set_mean": self.w_set * mean(self.set), "total_mean": mean(self.total),
                "w_path": self.w_path, "w_set": self.w_set, "epsilon": self.epsilon}


def _balance(reference: float, term: float) -> float:
    return reference / term if term > 0 and reference > 0 else 1.0


def scene_distances(cands: CandidateSet, affinity: np.ndarray, config: DistanceConfig = DistanceConfig(),
                    ignore_verbs: Sequence[str] = IGNORED_VERBS) -> SceneDistances:
    """Eq. 9 between every pair of candidates, with the weights resolved (module docstring)."""
    A = _check_affinity(affinity, cands.node_clips)
    node = node_distance(cands.node_clips, A)
    path = path_distance(cands.edge_paths, config.w_angle, config.w_time)
    sets = set_distance(cands.node_clips, A.shape[0], cands.event_clip_mask(A.shape[0], ignore_verbs))
    n = cands.n
    iu = np.triu_indices(n, 1)
    means = [float(t[iu].mean()) if n > 1 else 0.0 for t in (node, path, sets)]
    w_path = _balance(means[0], means[1]) if config.w_path is None else float(config.w_path)
    w_set = _balance(means[0], means[2]) if config.w_set is None else float(config.w_set)
    total = node + w_path * path + w_set * sets
    total = 0.5 * (total + total.T)
    np.fill_diagonal(total, 0.0)
    if config.epsilon is not None:
        eps = float(config.epsilon)
    else:
        med = float(np.median(total[iu])) if n > 1 else 0.0
        eps = config.epsilon_fraction * med if med > 0 else config.epsilon_fraction
    for a in (node, path, sets, total):
        a.setflags(write=False)
    return SceneDistances(node, path, sets, total, w_path, w_set, eps)


def similarity(distance: np.ndarray, epsilon: float) -> np.ndarray:
    """Eq. 10, ``(n, n)``: ``1 / (dist + epsilon)`` off the diagonal, 0 on it (no self-links)."""
    s = 1.0 / (np.asarray(distance, dtype=float) + epsilon)
    np.fill_diagonal(s, 0.0)
    return s


def ranking_graph(sim: np.ndarray, neighbours: int | None) -> np.ndarray | sp.csr_matrix:
    """The ranking graph's symmetric weights: ``sim (n, n)`` itself (``neighbours=None``) or, as
    sparse CSR, only the links from each scene to its ``neighbours`` most similar scenes, kept in
    both directions (the union of the k-nearest-neighbour lists, so the matrix stays symmetric)."""
    S = np.asarray(sim, dtype=float)
    n = S.shape[0]
    if neighbours is None or neighbours >= n - 1:
        return S
    k = int(neighbours)
    off = S.copy()
    np.fill_diagonal(off, -np.inf)  # never one's own neighbour
    idx = np.argpartition(-off, k - 1, axis=1)[:, :k]
    rows = np.repeat(np.arange(n), k)
    cols = idx.ravel()
    m = sp.csr_matrix((S[rows, cols], (rows, cols)), shape=(n, n))
    return m.maximum(m.T).tocsr()


# --------------------------------------------------------------------------- plausibility


def clip_repeats(node_clips: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
    """``(n,)`` P_div raw: used (kept) slots minus distinct (kept) clips in each scene."""
    node_clips = np.asarray(node_clips)
    n = node_clips.shape[0]
    flat = np.sort(node_clips.reshape(n, -1), axis=1)
    valid = flat >= 0
    if keep is not None:
        valid[valid] = np.asarray(keep, dtype=bool)[flat[valid]]
    dup = np.zeros_like(valid)
    dup[:, 1:] = (flat[:, 1:] == flat[:, :-1]) & valid[:, 1:] & valid[:, :-1]
    return dup.sum(axis=1).astype(float)


#: Smallest scale per metric, in the metric's unit: values far below it are numerical noise or
#: invisible, and dividing them by their own (tiny) median would turn noise into a full penalty.
#: Motion editing leaves Eq. 6-8 residuals of ~1e-8 (m, s): with these floors they cost ~1e-5.
METRIC_FLOORS = {
    "spatial_energy": 0.0,  # m^2 + rad^2 per frame: every value is a real (relative) deformation
    "temporal_energy": 0.0,  # s^2 per frame
    "residual_spatial": 1e-3,  # m (1 mm; radians enter as 1.12 rad = 1 m, Eq. 3)
    "residual_temporal": 1e-3,  # s (1 ms, 1/33 of a frame)
    "collision": 1.0,  # interpenetrating (frame, pair) counts
    "foot_slide_share": 0.01,  # share of planted foot-steps sliding (1 %)
    "diversity": 1.0,  # repeated clips
}


def normalize_metric(values: np.ndarray, floor: float = 0.0) -> tuple[np.ndarray, float]:
    """``(values / scale, scale)``: ``scale`` = the median of the positive values, at least
    ``floor`` (1 if there is no positive value and no floor)."""
    v = np.asarray(values, dtype=float)
    pos = v[v > 0]
    scale = max(float(np.median(pos)) if pos.size else 0.0, float(floor))
    return v / (scale if scale > 0 else 1.0), (scale if scale > 0 else 1.0)


def _spread(x: np.ndarray) -> float:
    mad = 1.4826 * float(np.median(np.abs(x - np.median(x))))
    if mad > 0:
        return mad
    sd = float(np.std(x))
    return sd if sd > 0 else 1.0


def _softmax(z: np.ndarray) -> np.ndarray:
    p = np.exp(z - z.max())
    return p / p.sum()


def prior_from_cost(cost: np.ndarray, temperature: float | None = None, support: float = 0.25
                    ) -> tuple[np.ndarray, float]:
    """``(prior (n,), temperature)``: positive, sums to 1, softmax of ``-cost / (T * spread(cost))``.

    With ``temperature`` given, ``T`` is that; otherwise ``T`` is found (bisection on ``log T``;
    the entropy of a softmax grows with its temperature) so that the prior's perplexity
    ``exp(entropy)`` is ``support * n`` (at least 1): the prior mass then lies on about the best
    ``support`` fraction of the candidates whatever the spread of their costs.  The returned
    ``temperature`` is the ``T`` used (robust standard deviations of the cost).
    """
    c = np.asarray(cost, dtype=float)
    n = c.size
    c = c - c.min()
    spread = _spread(c)
    if temperature is not None:
        return _softmax(-c / (temperature * spread)), float(temperature)
    if not np.any(c > 0) or support >= 1.0:
        return np.full(n, 1.0 / n), math.inf
    target = math.log(min(max(support * n, 1.0), float(n)))
    lo, hi = -20.0, 10.0  # log T
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        p = _softmax(-c / (math.exp(mid) * spread))
        nz = p[p > 0]
        if -float(np.sum(nz * np.log(nz))) < target:
            lo = mid
        else:
            hi = mid
    T = math.exp(0.5 * (lo + hi))
    p = _softmax(-c / (T * spread))
    return np.maximum(p, np.finfo(float).tiny) / np.maximum(p, np.finfo(float).tiny).sum(), T


# --------------------------------------------------------------------------- random walks


def _check_walk_inputs(sim, prior: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
    S = sim.tocsr().astype(float) if sp.issparse(sim) else np.asarray(sim, dtype=float)
    p = np.asarray(prior, dtype=float)
    if S.ndim != 2 or S.shape[0] != S.shape[1] or p.shape != (S.shape[0],):
        raise ValueError(f"similarity must be (n, n) and prior (n,), got {S.shape} and {p.shape}")
    values = S.data if sp.issparse(S) else S
    if values.size and (np.any(values < 0) or not np.all(np.isfinite(values))):
        raise ValueError("similarity weights must be finite and >= 0")
    if np.any(S.diagonal() != 0):
        raise ValueError("similarity must have a zero diagonal (no self-links)")
    asym = abs(S - S.T).max() if sp.issparse(S) else np.abs(S - S.T).max()
    if asym > 1e-9 * max(float(values.max()) if values.size else 0.0, 1.0):
        raise ValueError("similarity must be symmetric")
    if np.any(p <= 0) or not math.isclose(float(p.sum()), 1.0, rel_tol=1e-9):
        raise ValueError("the prior must be positive and sum to 1")
    deg = np.asarray(S.sum(axis=1)).ravel()
    if np.any(deg <= 0):
        raise ValueError(f"candidate {int(np.flatnonzero(deg <= 0)[0])} has no similarity to any other")
    return S, p, deg


def _transition_t(S, deg: np.ndarray, scale: float):
    """``scale W^T`` with ``W = S / deg`` row-stochastic, CSR (or dense) for ``@``."""
    if sp.issparse(S):
        return sp.csr_matrix(S.multiply((scale / deg)[:, None]).T)
    return np.ascontiguousarray((S * (scale / deg)[:, None]).T)


_CHECK_EVERY = 4  # iterations between convergence checks (each check is an extra O(n) pass)


def _iterate(step, p: np.ndarray, tol: float, max_iter: int):
    """``pi <- step(pi)`` from ``p`` until the L1 change of one step is below ``tol`` (checked every
    :data:`_CHECK_EVERY` steps): ``(pi / sum, iterations, converged)``."""
    pi = p.copy()
    for it in range(1, max_iter + 1):
        new = step(pi)
        if it % _CHECK_EVERY == 0 or it == max_iter:
            delta = float(np.abs(new - pi).sum())
            pi = new
            if delta < tol:
                return pi / pi.sum(), it, True
        else:
            pi = new
    return pi / pi.sum(), max_iter, False


def _pagerank(WdT, p: np.ndarray, damping: float, tol: float, max_iter: int):
    """``pi <- (1 - d) p + (d W^T) pi`` with ``WdT = d W^T`` precomputed."""
    jump = (1.0 - damping) * p

    def step(pi: np.ndarray) -> np.ndarray:
        new = WdT @ pi
        new += jump
        return new

    return _iterate(step, p, tol, max_iter)


def _divrank(S, a_deg: np.ndarray, p: np.ndarray, alpha: float, lam: float, tol: float, max_iter: int):
    """Pointwise DivRank on the symmetric weights ``S`` with ``a_deg = alpha / rowsum(S)``.

    ``alpha W pi = a_deg * (S pi)`` and, ``S`` being symmetric, ``alpha W^T x = S (a_deg * x)``:
    one matrix serves both products (it stays in cache; two stored transposes did not).
    """
    stay = 1.0 - alpha
    jump = (1.0 - lam) * p

    def step(pi: np.ndarray) -> np.ndarray:
        D = S @ pi
        D *= a_deg  # D(u) = sum_v p0(u, v) pi(v), p0 = alpha W + (1 - alpha) I
        D += stay * pi
        x = pi / D
        new = S @ (a_deg * x)  # (p0^T x)(v)
        new += stay * x
        new *= pi
        new *= lam
        new += jump
        return new

    return _iterate(step, p, tol, max_iter)


def pagerank(sim, prior: np.ndarray, damping: float = 0.85, tol: float = 1e-6,
             max_iter: int = 2000) -> tuple[np.ndarray, int, bool]:
    """Personalized PageRank on a symmetric similarity graph: ``(scores (n,), iterations, converged)``.

    ``sim (n, n)`` dense or sparse, symmetric, >= 0, zero diagonal (:func:`ranking_graph`);
    ``prior (n,)`` positive, sums to 1.  Transition ``W = sim / rowsum``; iterate
    ``pi <- (1 - d) p + d W^T pi`` from ``p`` until the L1 change is below ``tol``.
    """
    S, p, deg = _check_walk_inputs(sim, prior)
    return _pagerank(_transition_t(S, deg, damping), p, damping, tol, max_iter)


def divrank(sim, prior: np.ndarray, alpha: float = 0.6, lam: float = 0.9, tol: float = 1e-6,
            max_iter: int = 2000) -> tuple[np.ndarray, int, bool]:
    """Pointwise DivRank (Mei, Guo, Radev 2010): ``(scores (n,), iterations, converged)``.

    Organic walk ``p0 = alpha W + (1 - alpha) I`` with ``W = sim / rowsum``; from ``pi = prior``::

        D  = p0 pi                       (D(u) = sum_v p0(u, v) pi(v))
        pi <- (1 - lam) prior + lam * pi * (p0^T (pi / D))

    until the L1 change is below ``tol``.  ``sim`` as in :func:`pagerank`.
    """
    S, p, deg = _check_walk_inputs(sim, prior)
    return _divrank(S, alpha / deg, p, alpha, lam, tol, max_iter)


# --------------------------------------------------------------------------- measures


def cluster_labels(distance: np.ndarray, n_clusters: int) -> np.ndarray:
    """``(n,)`` flat cluster labels 1..k: average linkage on ``distance (n, n)`` cut to at most k clusters."""
    D = np.asarray(distance, dtype=float)
    n = D.shape[0]
    if n < 2:
        return np.ones(n, dtype=int)
    Z = linkage(squareform(D, checks=False), method="average")
    return fcluster(Z, t=max(1, min(n_clusters, n)), criterion="maxclust").astype(int)


@dataclass(frozen=True)
class Measures:
    """The four measures of a top-k (module docstring); distances are Eq. 9 units."""

    quality: float  # mean P of the top-k (cost: lower is better)
    diversity: float  # mean pairwise distance within the top-k (higher is better)
    coverage: float  # mean distance from every candidate to its nearest top-k member (lower is better)
    clusters_touched: int  # clusters with a top-k member
    n_clusters: int  # clusters the candidate set was cut into

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def measures(distance: np.ndarray, cost: np.ndarray, top: np.ndarray, labels: np.ndarray) -> Measures:
    """Measures of the top-k ``top (k,)`` (candidate indices), given the Eq. 9 ``distance (n, n)``,
    the cost ``P (n,)`` and cluster ``labels (n,)``."""
    D = np.asarray(distance, dtype=float)
    top = np.asarray(top, dtype=int)
    if top.size == 0:
        raise ValueError("a top-k needs at least one candidate")
    k = top.size
    sub = D[np.ix_(top, top)]
    diversity = float(sub[np.triu_indices(k, 1)].mean()) if k > 1 else 0.0
    coverage = float(D[:, top].min(axis=1).mean())
    return Measures(quality=float(np.asarray(cost)[top].mean()), diversity=diversity, coverage=coverage,
                    clusters_touched=int(np.unique(np.asarray(labels)[top]).size),
                    n_clusters=int(np.unique(labels).size))


# --------------------------------------------------------------------------- ranker


@dataclass(frozen=True, eq=False)
class RankResult:
    """One ranking of a candidate set.

    ``order (n,)`` candidate indices best first; ``scores (n,)`` the walk's stationary scores (for
    ``quality``: the prior, decreasing in P); ``top (k,)`` = ``order[:k]``, ``top_ids (k,)`` their
    candidate ids; ``plausibility (n,)`` P (cost); ``prior (n,)``; ``iterations`` and ``converged``
    of the walk (0 and True for ``quality``).
    """

    method: str
    order: np.ndarray
    scores: np.ndarray
    top: np.ndarray
    top_ids: np.ndarray
    plausibility: np.ndarray
    prior: np.ndarray
    measures: Measures
    weights: PlausibilityWeights
    config: RankConfig
    iterations: int
    converged: bool
    temperature: float = math.nan  # the prior's softmax temperature (robust standard deviations of P)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready summary: the top-k with ids, P and scores, the measures and the parameters."""
        def plain(x: Any) -> Any:
            return x.item() if isinstance(x, np.generic) else x

        return {
            "method": self.method,
            "top": [{"rank": r + 1, "index": int(i), "id": plain(self.top_ids[r]),
                     "P": float(self.plausibility[i]), "score": float(self.scores[i])}
                    for r, i in enumerate(self.top)],
            "measures": self.measures.to_json(),
            "weights": asdict(self.weights),
            "config": asdict(self.config),
            "iterations": self.iterations,
            "converged": self.converged,
            "prior_temperature": self.temperature if math.isfinite(self.temperature) else None,
        }


@contextlib.contextmanager
def _one_blas_thread(active: bool):
    """Dense walks run on one BLAS thread: an (n, n) matrix-vector product is memory-bound, and on a
    busy 2-core machine OpenBLAS's thread barriers made each product ~10 times slower (measured,
    n = 1000: 0.3 ms on one thread, 3-8 ms on two)."""
    if not active:
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        yield


class Ranker:
    """Rank one candidate set again and again; the expensive parts are computed once.

    On construction: the Eq. 9 distances (:attr:`distances`, :attr:`distance` ``(n, n)``), the
    Eq. 10 similarity (:attr:`similarity` ``(n, n)``), the ranking graph (:attr:`graph`, sparse
    ``(n, n)``) and the normalized metric columns (:attr:`metric_columns` ``(n, 6)``, scales in
    :attr:`metric_scales`).  Cluster labels and the walks' transition matrices are built on first
    use per parameter value and kept.  :meth:`rank` then forms P and the prior (O(n)) and runs
    the walk (two sparse matrix-vector products per DivRank step).  ``floors``: per-metric
    minimum scales (default :data:`METRIC_FLOORS`); ``ignore_verbs``: filler verbs left out of
    the Jaccard set and of P_div.
    """

    def __init__(self, cands: CandidateSet, affinity: np.ndarray, distance: DistanceConfig = DistanceConfig(),
                 ignore_verbs: Sequence[str] = IGNORED_VERBS, floors: Mapping[str, float] | None = None):
        self.cands = cands
        self.distance_config = distance
        self.ignore_verbs = tuple(ignore_verbs)
        self.distances = scene_distances(cands, affinity, distance, self.ignore_verbs)
        self.distance = self.distances.total
        sim = similarity(self.distance, self.distances.epsilon)
        sim.setflags(write=False)
        self.similarity = sim
        self.graph = ranking_graph(sim, distance.neighbours)
        self._deg = np.asarray(self.graph.sum(axis=1)).ravel()
        if cands.n > 1 and np.any(self._deg <= 0):  # (one candidate: ranked by its P alone)
            raise ValueError("a candidate has no similarity to any other; check the distance matrix")
        n_clips = int(np.asarray(affinity).shape[0])
        self.n_clips = n_clips
        keep = cands.event_clip_mask(n_clips, self.ignore_verbs)
        floors = dict(METRIC_FLOORS if floors is None else floors)
        cols, scales = [], {}
        for name in METRICS:
            col, scales[name] = normalize_metric(cands.metrics[name], floors.get(name, 0.0))
            cols.append(col)
        repeats = clip_repeats(cands.node_clips, keep)
        col, scales["diversity"] = normalize_metric(repeats, floors.get("diversity", 0.0))
        cols.append(col)
        self.metric_columns = np.stack(cols, axis=1)  # (n, 6), METRICS + diversity, normalized
        self.metric_columns.setflags(write=False)
        #: ``(n,)`` normalized ``foot_slide_share`` for the sliding weight, None when the set lacks it
        self.slide_column = None
        if "foot_slide_share" in cands.metrics:
            self.slide_column, scales["foot_slide_share"] = normalize_metric(
                cands.metrics["foot_slide_share"], floors.get("foot_slide_share", 0.0))
        self.metric_scales = scales
        self._labels: dict[int, np.ndarray] = {}
        self._walk_cache: dict[float, Any] = {}

    # ---- P and prior

    def preference_scores(self, preferences: Mapping[int | str, float] | None) -> np.ndarray:
        """``(n_clips,)`` score per clip from a mapping clip index / clip id / verb -> score.

        Verb entries apply to every clip of that verb; clip entries (index or id) override them.
        """
        score = np.zeros(self.n_clips)
        if not preferences:
            return score
        names = {c: i for i, c in enumerate(self.cands.clip_names or ())}
        verbs = np.asarray(self.cands.clip_verbs) if self.cands.clip_verbs is not None else None
        clip_entries = []
        for key, value in preferences.items():
            v = float(value)
            if not math.isfinite(v):
                raise ValueError(f"preference for {key!r} must be a finite number, got {value!r}")
            if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
                if not 0 <= int(key) < self.n_clips:
                    raise ValueError(f"preference: clip index {key} is outside 0..{self.n_clips - 1}")
                clip_entries.append((int(key), v))
            elif isinstance(key, str) and key in names:
                clip_entries.append((names[key], v))
            elif isinstance(key, str) and verbs is not None and np.any(verbs == key):
                score[: len(verbs)][verbs == key] = v
            else:
                raise ValueError(f"preference key {key!r} is neither a clip index, a clip id nor a verb of "
                                 "this candidate set's database")
        for i, v in clip_entries:
            score[i] = v
        return score

    def plausibility(self, weights: PlausibilityWeights = PlausibilityWeights(),
                     preferences: Mapping[int | str, float] | None = None) -> np.ndarray:
        """``(n,)`` P, the plausibility cost (lower is better; module docstring)."""
        w = weights.vector()
        P = self.metric_columns @ w[:6]
        if weights.sliding:
            if self.slide_column is None:
                raise ValueError("weights: sliding needs the candidates' foot_slide_share metric, which this "
                                 "set lacks (generated before it was measured?); regenerate, or leave sliding at 0")
            P = P + weights.sliding * self.slide_column
        if w[6] != 0 and preferences:
            score = self.preference_scores(preferences)
            nc = self.cands.node_clips.reshape(self.cands.n, -1)
            used = nc[0] >= 0
            P = P - w[6] * score[nc[:, used]].mean(axis=1)
        return P

    def _transitions(self, scale: float):
        """``scale W^T`` of the ranking graph (PageRank), kept per damping ``scale``."""
        if scale not in self._walk_cache:
            self._walk_cache[scale] = _transition_t(self.graph, self._deg, scale)
        return self._walk_cache[scale]

    # ---- clusters

    def cluster_labels(self, n_clusters: int) -> np.ndarray:
        """``(n,)`` average-linkage cluster labels (cached per ``n_clusters``)."""
        if n_clusters not in self._labels:
            self._labels[n_clusters] = cluster_labels(self.distance, n_clusters)
        return self._labels[n_clusters]

    # ---- ranking

    def rank(self, method: str = "divrank", top: int = 10, weights: PlausibilityWeights = PlausibilityWeights(),
             config: RankConfig = RankConfig(), preferences: Mapping[int | str, float] | None = None,
             n_clusters: int | None = None) -> RankResult:
        """Rank by ``method`` (one of :data:`METHODS`) and measure the top ``top``."""
        if method not in METHODS:
            raise ValueError(f"unknown ranking method {method!r}; use one of {', '.join(METHODS)}")
        n = self.cands.n
        if not 1 <= top:
            raise ValueError(f"top must be >= 1, got {top}")
        k = min(top, n)
        P = self.plausibility(weights, preferences)
        support = min(config.prior_candidates / n, config.prior_share_max)
        prior, temperature = prior_from_cost(P, config.temperature, support)
        if method == "quality" or n == 1:
            scores, iterations, converged = prior, 0, True
        else:
            with _one_blas_thread(not sp.issparse(self.graph)):
                if method == "pagerank":
                    scores, iterations, converged = _pagerank(self._transitions(config.damping), prior,
                                                              config.damping, config.tol, config.max_iter)
                else:
                    scores, iterations, converged = _divrank(self.graph, config.alpha / self._deg, prior,
                                                             config.alpha, config.lam, config.tol, config.max_iter)
        order = np.lexsort((np.arange(n), -scores)) if method != "quality" else np.lexsort((np.arange(n), P))
        top_idx = order[:k].copy()
        labels = self.cluster_labels(n_clusters or k)
        m = measures(self.distance, P, top_idx, labels)
        for a in (order, scores, top_idx, P, prior):
            a.setflags(write=False)
        return RankResult(method=method, order=order, scores=scores, top=top_idx,
                          top_ids=self.cands.ids[top_idx], plausibility=P, prior=prior, measures=m,
                          weights=weights, config=config, iterations=iterations, converged=converged,
                          temperature=temperature)


def rank(cands: CandidateSet, affinity: np.ndarray, method: str = "divrank", top: int = 10,
         weights: PlausibilityWeights = PlausibilityWeights(), distance: DistanceConfig = DistanceConfig(),
         config: RankConfig = RankConfig(), preferences: Mapping[int | str, float] | None = None,
         n_clusters: int | None = None) -> RankResult:
    """One-shot ranking: ``Ranker(cands, affinity, distance).rank(method, top, weights, ...)``.

    Keep a :class:`Ranker` instead to re-rank with new weights without rebuilding the distances.
    """
    return Ranker(cands, affinity, distance).rank(method, top, weights, config, preferences, n_clusters)
