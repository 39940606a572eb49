"""The MDS map and the Figure 6 picture of a ranking."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from matplotlib.image import imread
from scipy.spatial.distance import cdist

from choreo import ranking as R
from choreo.rankplot import mds_embedding, ranking_figure, write_ranking_figure


def test_mds_recovers_planar_distances():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(60, 2)) * [3.0, 1.0]
    D = cdist(pts, pts)
    X = mds_embedding(D, seed=0)
    assert X.shape == (60, 2)
    assert cdist(X, X) == pytest.approx(D, abs=1e-3)
    assert np.array_equal(X, mds_embedding(D, seed=0))  # deterministic


def test_mds_rejects_bad_input():
    with pytest.raises(ValueError, match="square"):
        mds_embedding(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="finite"):
        mds_embedding(np.full((3, 3), np.nan))


def _ranked(seed=0, n=80):
    rng = np.random.default_rng(seed)
    C = 16
    f = rng.random((C, 2))
    A = cdist(f, f) / np.sqrt(2)
    nc = rng.integers(0, C, size=(n, 3, 2))
    ep = rng.normal(size=(n, 2, 4))
    metrics = {name: rng.gamma(2.0, 1.0, n) for name in R.METRICS}
    cands = R.CandidateSet(nc, ep, metrics, ids=np.arange(100, 100 + n))
    r = R.Ranker(cands, A)
    return r, [r.rank(m, top=10) for m in ("quality", "pagerank", "divrank")]


def test_figure6_png_has_three_panels_with_measures(tmp_path):
    r, results = _ranked()
    X = mds_embedding(r.distance, seed=1)
    fig = ranking_figure(X, results, title="synthetic")
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 3
    for ax, res in zip(panels, results):
        title = ax.get_title()
        assert f"{res.measures.quality:.3g}" in title and f"{res.measures.coverage:.3g}" in title
        assert f"clusters {res.measures.clusters_touched}/{res.measures.n_clusters}" in title
        labels = sorted(int(t.get_text()) for t in ax.texts)
        assert labels == list(range(1, 11))  # the top 10, numbered
    path = write_ranking_figure(X, results, tmp_path / "sub" / "figure6.png", title="synthetic", dpi=60)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = imread(path)
    assert img.shape[1] > 2.5 * img.shape[0]  # three square-ish panels side by side
    assert img[..., :3].std() > 0.05  # something was drawn


def test_figure_checks_sizes():
    r, results = _ranked()
    with pytest.raises(ValueError, match="embedding"):
        ranking_figure(np.zeros((80, 3)), results)
    with pytest.raises(ValueError, match="candidates"):
        ranking_figure(np.zeros((79, 2)), results)


def test_colours_tell_typical_candidates_apart_despite_outliers():
    # most costs between 1 and 5, a few above 100 (as on real candidate sets): the typical
    # candidates must not all come out one shade
    r, results = _ranked()
    n = len(results[0].plausibility)
    rng = np.random.default_rng(2)
    P = rng.uniform(1.0, 5.0, n)
    P[rng.choice(n, 3, replace=False)] = [150.0, 300.0, 900.0]
    res = [dataclasses.replace(results[0], plausibility=P)]
    fig = ranking_figure(mds_embedding(r.distance, seed=1), res)
    dots = fig.axes[0].collections[0]
    shade = dots.to_rgba(np.percentile(P, [10, 90]))[:, 0]
    assert shade[1] - shade[0] > 0.25  # grey levels of the 10th and 90th percentile costs
    assert "log scale" in fig.axes[-1].get_ylabel()

