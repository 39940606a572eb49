"""Pictures of a ranking: an MDS map of the candidate scenes and the three-panel Figure 6.

:func:`mds_embedding` places the ``n`` candidates in the plane so that plane distances follow
the Eq. 9 scene distances (metric MDS by SMACOF, scikit-learn, started from classical MDS and
seeded).  :func:`ranking_figure` draws the paper's Figure 6 layout: one panel per ranking
(quality only, PageRank, DivRank), every candidate a small dot coloured by its plausibility cost
P, the top-k ringed and numbered by rank, the panel title giving the four measures of the top-k
(:class:`choreo.ranking.Measures`).

Like :mod:`choreo.render`, drawing uses a private :class:`matplotlib.figure.Figure` with the Agg
canvas and never touches pyplot's global state.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from threadpoolctl import threadpool_limits

from .ranking import RankResult

__all__ = ["mds_embedding", "ranking_figure", "write_ranking_figure", "METHOD_TITLES"]

#: Panel titles per method, as in the paper's Figure 6 caption.
METHOD_TITLES = {"quality": "(a) quality only", "pagerank": "(b) PageRank + similarity",
                 "divrank": "(c) DivRank"}


def mds_embedding(distance: np.ndarray, seed: int = 0, max_iter: int = 300) -> np.ndarray:
    """``(n, 2)`` plane coordinates (Eq. 9 distance units) whose distances approximate ``distance (n, n)``.

    Metric MDS (``sklearn.manifold.MDS``, precomputed dissimilarities, classical-MDS start, so
    ``seed`` only matters for ties); deterministic for a given ``seed``.
    """
    from sklearn.manifold import MDS

    D = np.asarray(distance, dtype=float)
    if D.ndim != 2 or D.shape[0] != D.shape[1]:
        raise ValueError(f"mds_embedding needs a square distance matrix, got shape {D.shape}")
    if not np.all(np.isfinite(D)) or np.any(D < 0):
        raise ValueError("mds_embedding: distances must be finite and >= 0")
    n = D.shape[0]
    if n < 3:
        return np.column_stack([D[0] if n else np.zeros(0), np.zeros(n)])
    D = 0.5 * (D + D.T)
    np.fill_diagonal(D, 0.0)
    mds = MDS(n_components=2, metric="precomputed", metric_mds=True, init="classical_mds", n_init=1,
              max_iter=max_iter, random_state=seed)
    # One BLAS thread: SMACOF's products are small (n x n, n x 2); on a busy 2-core machine the
    # threads' barriers made it ten times slower than one thread (measured, n = 1000).
    with threadpool_limits(1):
        return np.asarray(mds.fit_transform(D), dtype=float)


def _title(result: RankResult) -> str:
    m = result.measures
    name = METHOD_TITLES.get(result.method, result.method)
    return (f"{name}\nquality (mean P) {m.quality:.3g}   diversity {m.diversity:.3g}\n"
            f"coverage {m.coverage:.3g}   clusters {m.clusters_touched}/{m.n_clusters}")


def ranking_figure(embedding: np.ndarray, results: Sequence[RankResult], *, title: str | None = None,
                   panel_size: float = 4.2, dpi: int = 100) -> Figure:
    """Figure 6 layout: one panel per ``results`` entry (typically quality, PageRank, DivRank).

    ``embedding (n, 2)`` from :func:`mds_embedding`; each result ranks the same ``n`` candidates.
    Dots are coloured by the first result's P (cost: dark = low = better) between its 2nd and
    98th percentiles, on a log scale when they are more than 10x apart (a few candidates with
    P > 100 would otherwise leave every typical one black); the top-k of each panel is ringed in
    red and numbered 1..k.  Returns the figure (Agg canvas attached).
    """
    X = np.asarray(embedding, dtype=float)
    if X.ndim != 2 or X.shape[1] != 2:
        raise ValueError(f"embedding must be (n, 2), got shape {X.shape}")
    if not results:
        raise ValueError("ranking_figure needs at least one ranking")
    for r in results:
        if r.plausibility.shape != (X.shape[0],):
            raise ValueError(f"the {r.method} ranking has {r.plausibility.shape[0]} candidates, the embedding "
                             f"{X.shape[0]}")
    P = results[0].plausibility
    k = len(results)
    fig = Figure(figsize=(panel_size * k + 0.9, panel_size + 1.1), dpi=dpi, facecolor="white", layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, k, squeeze=False, sharex=True, sharey=True)[0]
    lo, hi = np.percentile(P, [2, 98]) if P.size > 1 else (float(P.min()), float(P.min()) + 1.0)
    log = bool(lo > 0 and hi > 10 * lo)
    norm = LogNorm(lo, hi) if log else Normalize(lo, hi if hi > lo else lo + 1)
    dots = None
    for ax, r in zip(axes, results):
        dots = ax.scatter(X[:, 0], X[:, 1], c=P, cmap="Greys_r", norm=norm, s=9, linewidths=0, alpha=0.85,
                          zorder=1)
        t = r.top
        ax.scatter(X[t, 0], X[t, 1], s=70, facecolors="none", edgecolors="#d62728", linewidths=1.4, zorder=3)
        for rank, i in enumerate(t, start=1):
            ax.annotate(str(rank), (X[i, 0], X[i, 1]), xytext=(3, 3), textcoords="offset points",
                        fontsize=7, color="#d62728", weight="bold", zorder=4)
        ax.set_title(_title(r), fontsize=8)
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=6)
        ax.grid(True, lw=0.3, alpha=0.4)
    cbar = fig.colorbar(dots, ax=list(axes), shrink=0.8)
    cbar.set_label("plausibility cost P (lower is better" + ("; log scale)" if log else ")"), fontsize=7)
    cbar.ax.tick_params(labelsize=6)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def write_ranking_figure(embedding: np.ndarray, results: Sequence[RankResult], path: str | os.PathLike, *,
                         title: str | None = None, dpi: int = 100) -> Path:
    """:func:`ranking_figure` written as a PNG to ``path`` (folders created); returns the path."""
    fig = ranking_figure(embedding, results, title=title, dpi=dpi)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", facecolor="white")
    return path
