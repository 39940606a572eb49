"""Scene ranking (paper §5): Eq. 9-10 by hand, the prior, PageRank against networkx, DivRank against
an independent loop implementation, re-ranking without rebuilding, and the measures on two clusters."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp

from choreo import ranking as R
from choreo.ranking import (CandidateSet, DistanceConfig, PlausibilityWeights, RankConfig, Ranker,
                            divrank, pagerank, ranking_graph)

ZERO_METRICS = {name: np.zeros(3) for name in R.METRICS}

# Four database clips; a hand-made symmetric dissimilarity.
A4 = np.array([[0.0, 0.2, 0.4, 0.6],
               [0.2, 0.0, 0.5, 0.3],
               [0.4, 0.5, 0.0, 0.1],
               [0.6, 0.3, 0.1, 0.0]])


def three_scenes(metrics=None, clip_verbs=None) -> CandidateSet:
    """Node 0 has two participants, node 1 one (slot 1 unused); one event edge."""
    node_clips = np.array([[[0, 1], [2, -1]],    # a: clips {0, 1, 2}
                           [[0, 3], [0, -1]],    # b: clips {0, 3}, clip 0 twice
                           [[2, 1], [3, -1]]])   # c: clips {1, 2, 3}
    edge_paths = np.array([[[0.0, 0.0, 0.0, 1.0]],
                           [[3.0, 4.0, -3.0, 1.0]],
                           [[0.0, 0.0, 3.0, 2.0]]])
    return CandidateSet(node_clips, edge_paths, metrics or ZERO_METRICS, clip_verbs=clip_verbs,
                        ids=np.array(["a", "b", "c"]))


def test_eq9_by_hand():
    cfg = DistanceConfig(w_path=0.5, w_set=2.0)
    d = R.scene_distances(three_scenes(), A4, cfg)
    # node term: (a,b) mean(mean(A00, A13), A20) = mean(0.15, 0.4); (a,c) mean(mean(A02, A11), A23);
    # (b,c) mean(mean(A02, A31), A03)
    node = {(0, 1): 0.275, (0, 2): 0.15, (1, 2): 0.475}
    # Eq. 3 on the single edge: |v| + 1.12 |wrap dtheta| + 0.38 |dt|; (b,c): wrap(-3 - 3) = 2 pi - 6
    path = {(0, 1): 5.0 + 1.12 * 3.0, (0, 2): 1.12 * 3.0 + 0.38, (1, 2): 5.0 + 1.12 * (2 * math.pi - 6.0) + 0.38}
    # 1 - Jaccard: {0,1,2} vs {0,3}: 1 - 1/4; {0,1,2} vs {1,2,3}: 1 - 2/4; {0,3} vs {1,2,3}: 1 - 1/4
    sets = {(0, 1): 0.75, (0, 2): 0.5, (1, 2): 0.75}
    for (i, j), v in node.items():
        assert d.node[i, j] == pytest.approx(v) and d.node[j, i] == pytest.approx(v)
        assert d.path[i, j] == pytest.approx(path[(i, j)])
        assert d.set[i, j] == pytest.approx(sets[(i, j)])
        assert d.total[i, j] == pytest.approx(v + 0.5 * path[(i, j)] + 2.0 * sets[(i, j)])
    assert np.all(np.diag(d.total) == 0)
    assert d.w_path == 0.5 and d.w_set == 2.0


def test_eq9_idle_clips_leave_the_set_term_and_repeats():
    # clip 0 is an idle filler: sets become {1,2}, {3}, {1,2,3}
    cands = three_scenes(clip_verbs=["idle", "punch", "kick", "bow"])
    d = R.scene_distances(cands, A4, DistanceConfig(w_path=1.0, w_set=1.0))
    assert d.set[0, 1] == pytest.approx(1.0)
    assert d.set[0, 2] == pytest.approx(1 - 2 / 3)
    assert d.set[1, 2] == pytest.approx(1 - 1 / 3)
    keep = cands.event_clip_mask(4)
    assert R.clip_repeats(cands.node_clips, keep).tolist() == [0, 0, 0]
    assert R.clip_repeats(cands.node_clips).tolist() == [0, 1, 0]  # without verbs b repeats clip 0


def test_eq9_default_weights_balance_the_three_terms_and_epsilon():
    d = R.scene_distances(three_scenes(), A4)
    s = d.summary()
    assert s["path_mean"] == pytest.approx(s["node_mean"]) and s["set_mean"] == pytest.approx(s["node_mean"])
    assert s["node_mean"] == pytest.approx((0.275 + 0.15 + 0.475) / 3)
    iu = np.triu_indices(3, 1)
    assert d.epsilon == pytest.approx(0.05 * np.median(d.total[iu]))
    sim = R.similarity(d.total, d.epsilon)
    assert sim[0, 1] == pytest.approx(1 / (d.total[0, 1] + d.epsilon)) and sim[1, 1] == 0  # Eq. 10


def test_set_distance_matches_python_sets():
    rng = np.random.default_rng(3)
    nc = rng.integers(0, 12, size=(40, 5, 2))
    nc[:, 1, 1] = -1
    keep = rng.random(12) < 0.8
    got = R.set_distance(nc, 12, keep)
    sets = [{int(c) for c in row.ravel() if c >= 0 and keep[c]} for row in nc]
    for i in range(40):
        for j in range(40):
            u = sets[i] | sets[j]
            want = 0.0 if i == j or not u else 1 - len(sets[i] & sets[j]) / len(u)
            assert got[i, j] == pytest.approx(want)


def test_node_distance_matches_a_loop():
    rng = np.random.default_rng(4)
    A = rng.random((9, 9))
    A = (A + A.T) / 2
    np.fill_diagonal(A, 0)
    nc = rng.integers(0, 9, size=(15, 4, 3))
    nc[:, 0, 1:] = -1
    nc[:, 2, 2] = -1
    got = R.node_distance(nc, A)
    for a in range(15):
        for b in range(15):
            per_node = [np.mean([A[nc[a, v, p], nc[b, v, p]] for p in range(3) if nc[0, v, p] >= 0])
                        for v in range(4)]
            assert got[a, b] == pytest.approx(np.mean(per_node))


def test_candidate_set_errors_name_the_problem():
    good = three_scenes()
    with pytest.raises(ValueError, match="other participant slots"):
        bad = good.node_clips.copy()
        bad[1, 1, 1] = 2
        CandidateSet(bad, good.edge_paths, ZERO_METRICS)
    with pytest.raises(ValueError, match="lacks 'collision'"):
        CandidateSet(good.node_clips, good.edge_paths, {k: v for k, v in ZERO_METRICS.items() if k != "collision"})
    with pytest.raises(ValueError, match=r"metrics\['spatial_energy'\].*candidate 2"):
        CandidateSet(good.node_clips, good.edge_paths, dict(ZERO_METRICS, spatial_energy=np.array([0, 1, -1.0])))
    with pytest.raises(ValueError, match="edge_paths must be"):
        CandidateSet(good.node_clips, good.edge_paths[:, :, :3], ZERO_METRICS)
    with pytest.raises(ValueError, match="affinity matrix covers 3 clips"):
        R.scene_distances(good, A4[:3, :3])
    with pytest.raises(ValueError, match="no clip in any slot"):
        nc = good.node_clips.copy()
        nc[:, 1, 0] = -1
        CandidateSet(nc, good.edge_paths, ZERO_METRICS)


# --------------------------------------------------------------------------- plausibility and prior


def test_plausibility_normalizes_by_median_of_positive_values():
    metrics = {"spatial_energy": np.array([1.0, 2.0, 4.0]),     # median 2
               "temporal_energy": np.array([0.0, 0.0, 0.0]),    # nothing to pay
               "residual_spatial": np.array([0.5, 0.5, 0.5]),   # median 0.5 -> 1 each
               "residual_temporal": np.array([3.0, 1.0, 2.0]),  # median 2
               "collision": np.array([0.0, 0.0, 6.0])}          # median of positives 6
    r = Ranker(three_scenes(metrics), A4)
    P = r.plausibility()
    w = PlausibilityWeights()
    # repeats [0, 1, 0] -> normalized by 1
    want = (w.spatial_energy * np.array([0.5, 1, 2]) + w.residual_spatial * 1.0
            + w.residual_temporal * np.array([1.5, 0.5, 1.0]) + w.collision * np.array([0, 0, 1.0])
            + w.diversity * np.array([0, 1, 0.0]))
    assert P == pytest.approx(want)
    assert r.metric_scales["collision"] == 6.0 and r.metric_scales["temporal_energy"] == 1.0
    # the paper's defaults, written beside their source; then ours (sliding), off
    assert w.vector().tolist() == [2.0, 0.5, 2.0, 0.5, 3.0, 1.0, 0.0, 0.0]


def test_sliding_weight_ranks_gliding_scenes_down_and_is_off_by_default():
    base = {name: np.zeros(3) for name in R.METRICS}
    with_slide = dict(base, foot_slide_share=np.array([0.2, 0.0, 0.05]))  # median of positives 0.125
    plain, slid = Ranker(three_scenes(base), A4), Ranker(three_scenes(with_slide), A4)
    assert slid.plausibility() == pytest.approx(plain.plausibility())  # default: the paper's P
    w = PlausibilityWeights.parse("sliding=2")
    assert slid.plausibility(w) - plain.plausibility() == pytest.approx(2.0 * np.array([1.6, 0.0, 0.4]))
    assert slid.rank("quality", top=3, weights=w).top_ids[-1] == "a"  # the gliding one last
    with pytest.raises(ValueError, match="foot_slide_share"):
        plain.plausibility(w)


def test_prior_is_positive_normalized_and_ignores_a_common_scale():
    rng = np.random.default_rng(0)
    cost = rng.gamma(2.0, 1.0, size=200)
    for support in (0.05, 0.25, 0.8):
        p, T = R.prior_from_cost(cost, support=support)
        assert np.all(p > 0) and p.sum() == pytest.approx(1.0)
        assert np.all(np.diff(p[np.argsort(cost, kind="stable")]) <= 1e-15)  # cheaper is likelier
        assert math.exp(-np.sum(p * np.log(p))) == pytest.approx(support * 200, rel=1e-6)  # perplexity
        assert R.prior_from_cost(3.0 * cost, support=support)[0] == pytest.approx(p)
        assert R.prior_from_cost(cost + 7.0, support=support)[0] == pytest.approx(p)
        # the same prior from its temperature
        assert R.prior_from_cost(cost, temperature=T)[0] == pytest.approx(p)
    # by hand: two costs 0 and 1, spread = 1.4826 * median |c - 0.5| = 0.7413, T = 1
    p, _ = R.prior_from_cost(np.array([0.0, 1.0]), temperature=1.0)
    e = math.exp(-1 / 0.7413)
    assert p == pytest.approx([1 / (1 + e), e / (1 + e)])
    assert R.prior_from_cost(np.ones(4))[0] == pytest.approx(np.full(4, 0.25))


def test_preferences_by_verb_and_clip():
    cands = CandidateSet(three_scenes().node_clips, three_scenes().edge_paths, ZERO_METRICS,
                         clip_verbs=["bow", "punch", "kick", "punch"], clip_names=["c0", "c1", "c2", "c3"])
    r = Ranker(cands, A4)
    w = PlausibilityWeights(diversity=0.0, preference=1.0)
    # used slots per scene: a (0, 1, 2), b (0, 3, 0), c (2, 1, 3); punch = clips 1 and 3
    P = r.plausibility(w, {"punch": 3.0})
    assert P == pytest.approx([-1.0, -1.0, -2.0])
    P = r.plausibility(w, {"punch": 3.0, "c3": -3.0, 0: 1.5})  # clip entries override the verb
    assert P == pytest.approx([-(1.5 + 3.0) / 3, -(1.5 - 3.0 + 1.5) / 3, -(3.0 - 3.0) / 3])
    # a and c both play the kick once: a tie, broken by candidate index
    assert r.rank("quality", 2, w, preferences={"kick": 1.0}).top.tolist() == [0, 2]
    with pytest.raises(ValueError, match="neither a clip index, a clip id nor a verb"):
        r.plausibility(w, {"slap": 1.0})


def test_weights_parse():
    w = PlausibilityWeights.parse("collision=1.5, diversity=0")
    assert w.collision == 1.5 and w.diversity == 0.0 and w.spatial_energy == 2.0
    with pytest.raises(ValueError, match="NAME=NUMBER"):
        PlausibilityWeights.parse("colission=1")
    with pytest.raises(ValueError, match="from 0 to"):
        PlausibilityWeights(collision=-1.0)


# --------------------------------------------------------------------------- walks


def _random_similarity(rng, n):
    S = rng.random((n, n)) + 0.01
    S = (S + S.T) / 2
    np.fill_diagonal(S, 0.0)
    return S


@pytest.mark.parametrize("neighbours", [None, 4])
def test_pagerank_matches_networkx(neighbours):
    rng = np.random.default_rng(1)
    S = ranking_graph(_random_similarity(rng, 30), neighbours)
    prior = rng.random(30) + 0.1
    prior /= prior.sum()
    got, it, ok = pagerank(S, prior, damping=0.85, tol=1e-13)
    assert ok and it > 1
    G = nx.from_scipy_sparse_array(sp.csr_matrix(S)) if neighbours else nx.from_numpy_array(S)
    want = nx.pagerank(G, alpha=0.85, personalization={i: prior[i] for i in range(30)}, weight="weight",
                       tol=1e-14, max_iter=10_000)
    assert got == pytest.approx(np.array([want[i] for i in range(30)]), abs=1e-10)
    assert got.sum() == pytest.approx(1.0)


def _divrank_loops(W, prior, alpha, lam, iterations):
    """Straight from Mei, Guo and Radev's pointwise update, one loop per sum."""
    n = len(prior)
    deg = [sum(W[u][v] for v in range(n)) for u in range(n)]
    p0 = [[(alpha * W[u][v] / deg[u]) if u != v else (1 - alpha) for v in range(n)] for u in range(n)]
    pi = list(prior)
    for _ in range(iterations):
        D = [sum(p0[u][v] * pi[v] for v in range(n)) for u in range(n)]
        pi = [(1 - lam) * prior[v] + lam * sum(p0[u][v] * pi[v] / D[u] * pi[u] for u in range(n))
              for v in range(n)]
    return np.array(pi)


def test_divrank_matches_an_independent_loop_implementation():
    W = np.array([[0, 3, 1, 0, 0.5],
                  [3, 0, 2, 0, 0],
                  [1, 2, 0, 1, 0],
                  [0, 0, 1, 0, 4],
                  [0.5, 0, 0, 4, 0]], dtype=float)
    prior = np.array([0.3, 0.1, 0.2, 0.25, 0.15])
    for iterations in (1, 2, 3, 10):
        got, it, ok = divrank(W, prior, alpha=0.25, lam=0.9, tol=1e-300, max_iter=iterations)
        assert it == iterations and not ok
        assert got == pytest.approx(_divrank_loops(W.tolist(), prior.tolist(), 0.25, 0.9, iterations), abs=1e-14)
    final, it, ok = divrank(W, prior, alpha=0.25, lam=0.9, tol=1e-13, max_iter=100_000)
    assert ok
    assert final == pytest.approx(_divrank_loops(W.tolist(), prior.tolist(), 0.25, 0.9, it), abs=1e-12)
    assert final.sum() == pytest.approx(1.0)


def test_divrank_first_iteration_by_hand():
    # A triangle with unit weights and a uniform prior: p0 = alpha/2 off the diagonal, 1 - alpha on it,
    # D(u) = 1/3 for all u, so pi'(v) = (1 - lam)/3 + lam * (1/3) * sum_u p0(u, v) = 1/3: a fixed point.
    W = np.ones((3, 3)) - np.eye(3)
    pi, it, ok = divrank(W, np.full(3, 1 / 3), alpha=0.3, lam=0.8, tol=1e-15, max_iter=1)
    assert pi == pytest.approx(np.full(3, 1 / 3), abs=1e-15)
    pi, it, ok = divrank(W, np.full(3, 1 / 3), alpha=0.3, lam=0.8, tol=1e-15)
    assert ok and it <= 4  # convergence is checked every 4 iterations
    # A path 0 - 1 - 2 (unit weights), alpha = 0.5, lam = 0.5, uniform prior, one step by hand:
    # p0 rows: 0 -> (0.5, 0.5, 0); 1 -> (0.25, 0.5, 0.25); 2 -> (0, 0.5, 0.5); D = (1/3, 1/3, 1/3)
    # sum_u p0(u, v): (0.75, 1.5, 0.75) -> pi'(v) = 1/6 + 0.5 * (1/3) * that = (7/24, 10/24, 7/24)
    W = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], dtype=float)
    pi, _, _ = divrank(W, np.full(3, 1 / 3), alpha=0.5, lam=0.5, tol=1e-300, max_iter=1)
    assert pi == pytest.approx([7 / 24, 10 / 24, 7 / 24])


def test_walk_inputs_are_checked():
    S = _random_similarity(np.random.default_rng(0), 5)
    with pytest.raises(ValueError, match="positive and sum to 1"):
        pagerank(S, np.full(5, 0.3))
    bad = S.copy()
    bad[0, 0] = 1.0
    with pytest.raises(ValueError, match="zero diagonal"):
        divrank(bad, np.full(5, 0.2))
    bad = S.copy()
    bad[0, 1] += 1.0
    with pytest.raises(ValueError, match="symmetric"):
        divrank(bad, np.full(5, 0.2))


def test_ranking_graph_keeps_nearest_neighbours_symmetric():
    rng = np.random.default_rng(2)
    S = _random_similarity(rng, 20)
    G = ranking_graph(S, 3)
    assert sp.issparse(G) and abs(G - G.T).max() == 0 and G.diagonal().max() == 0
    dense = G.toarray()
    for u in range(20):
        nearest = np.argsort(-np.where(np.eye(20, dtype=bool)[u], -1, S[u]))[:3]
        assert np.all(dense[u, nearest] == S[u, nearest])  # its own 3 nearest are kept
        kept = np.flatnonzero(dense[u])
        assert all(u in np.argsort(-np.where(np.eye(20, dtype=bool)[v], -1, S[v]))[:3] or v in nearest
                   for v in kept)  # every other link is someone's nearest
    assert ranking_graph(S, None) is S or np.array_equal(ranking_graph(S, None), S)


# --------------------------------------------------------------------------- ranker and measures


def two_clusters(n_a=40, n_b=30, seed=0):
    """Cluster A uses clips 0-9, cluster B clips 10-19 (far apart in the affinity); A is a bit better."""
    rng = np.random.default_rng(seed)
    C = 20
    A = np.full((C, C), 0.9)
    A[:10, :10] = A[10:, 10:] = 0.2
    np.fill_diagonal(A, 0.0)
    n = n_a + n_b
    V, E = 4, 3
    nc = np.concatenate([rng.integers(0, 10, size=(n_a, V, 1)), rng.integers(10, 20, size=(n_b, V, 1))])
    ep = np.concatenate([rng.normal(0.0, 0.2, size=(n_a, E, 4)), rng.normal(3.0, 0.2, size=(n_b, E, 4))])
    quality = np.concatenate([rng.uniform(1.0, 1.5, n_a), rng.uniform(1.3, 1.8, n_b)])
    metrics = {name: quality.copy() for name in R.METRICS}
    label = np.repeat([0, 1], [n_a, n_b])
    return CandidateSet(nc, ep, metrics, ids=np.arange(n)), A, label


def test_diversity_ranking_covers_both_clusters_quality_only_does_not():
    cands, A, label = two_clusters()
    r = Ranker(cands, A, DistanceConfig(neighbours=10))
    q = r.rank("quality", top=10, n_clusters=2)
    d = r.rank("divrank", top=10, n_clusters=2)
    assert set(label[q.top]) == {0}
    assert set(label[d.top]) == {0, 1}
    assert d.converged
    assert q.measures.clusters_touched == 1 and d.measures.clusters_touched == 2
    assert d.measures.diversity > q.measures.diversity
    assert d.measures.coverage < q.measures.coverage
    assert q.measures.quality <= d.measures.quality  # quality-only is the best mean P by construction
    # the cut found the two clusters
    assert len(set(zip(r.cluster_labels(2), label))) == 2


def test_measures_by_hand():
    d = R.scene_distances(three_scenes(), A4, DistanceConfig(w_path=0.5, w_set=2.0)).total
    labels = np.array([1, 1, 2])
    m = R.measures(d, np.array([1.0, 2.0, 4.0]), np.array([0, 1]), labels)
    assert m.quality == pytest.approx(1.5)
    assert m.diversity == pytest.approx(d[0, 1])
    assert m.coverage == pytest.approx(min(d[2, 0], d[2, 1]) / 3)
    assert (m.clusters_touched, m.n_clusters) == (1, 2)


def test_reranking_reuses_the_distance_matrix(monkeypatch):
    calls = {"scene_distances": 0, "node_distance": 0, "path_distance": 0}
    for name in calls:
        original = getattr(R, name)

        def counted(*a, _name=name, _f=original, **k):
            calls[_name] += 1
            return _f(*a, **k)

        monkeypatch.setattr(R, name, counted)
    cands, A, _ = two_clusters()
    r = Ranker(cands, A)
    dist, graph = r.distance, r.graph
    results = [r.rank(m, weights=w) for m in R.METHODS
               for w in (PlausibilityWeights(), PlausibilityWeights(collision=0.0, spatial_energy=5.0))]
    assert calls == {"scene_distances": 1, "node_distance": 1, "path_distance": 1}
    assert r.distance is dist and r.graph is graph
    assert not np.array_equal(results[0].plausibility, results[1].plausibility)  # the weights were used


def test_rank_result_json_and_entry_point():
    cands, A, _ = two_clusters()
    res = R.rank(cands, A, "pagerank", top=5)
    js = res.to_json()
    assert js["method"] == "pagerank" and len(js["top"]) == 5
    assert [t["rank"] for t in js["top"]] == [1, 2, 3, 4, 5]
    assert js["top"][0]["id"] == int(res.top_ids[0])
    assert set(js["measures"]) == {"quality", "diversity", "coverage", "clusters_touched", "n_clusters"}
    assert res.order[:5].tolist() == res.top.tolist()
    assert np.all(np.diff(res.scores[res.order]) <= 0)
    with pytest.raises(ValueError, match="unknown ranking method"):
        R.rank(cands, A, "hits")


def test_rank_config_is_used():
    cands, A, _ = two_clusters()
    r = Ranker(cands, A)
    a = r.rank("divrank", config=RankConfig(alpha=0.25, lam=0.9))
    b = r.rank("divrank", config=RankConfig(alpha=0.9, lam=0.5))
    assert not np.allclose(a.scores, b.scores)
    assert a.config.alpha == 0.25 and b.config.lam == 0.5


def test_negligible_residuals_cost_almost_nothing():
    # motion editing leaves Eq. 6-8 residuals of ~1e-8: below the 1 mm / 1 ms floors they must not
    # become a full penalty (their own median would scale them to ~1)
    rng = np.random.default_rng(5)
    metrics = dict(ZERO_METRICS, residual_spatial=rng.uniform(1e-9, 1e-7, 3), residual_temporal=rng.uniform(0, 1e-8, 3),
                   spatial_energy=np.array([1e-10, 2e-10, 4e-10]))
    r = Ranker(three_scenes(metrics), A4)
    P = r.plausibility(PlausibilityWeights(diversity=0.0))
    assert P == pytest.approx(2.0 * np.array([0.5, 1.0, 2.0]), abs=1e-3)  # only the energy counts
    assert r.metric_scales["residual_spatial"] == R.METRIC_FLOORS["residual_spatial"]


# --------------------------------------------------------------------------- real candidates

# Two people trading punches: five two-person events, four cycles.  (examples/three_people.yaml is
# the scene the paper ranks, but today's database leaves Mike's 'taunt' -> 'jab' with no connecting
# path, so synthesis rejects it; this scene uses only verbs whose clips connect.)
DUEL = {
    "version": 1, "name": "duel", "characters": ["Tom", "Jim"],
    "events": [{"id": f"p{i}", "verb": "punch", "subjects": [a], "objects": [b]}
               for i, (a, b) in enumerate([("Tom", "Jim"), ("Jim", "Tom")] * 2 + [("Tom", "Jim")], start=1)],
}


@pytest.fixture(scope="module")
def real_candidates(tmp_path_factory):
    from choreo import affinity, config, synthesis
    from choreo.database import load_or_build
    from choreo.graph import graph_key, load_or_build_graph
    from choreo.paths import load_or_build_paths
    from choreo.spec import Vocabulary, load_scene

    cache = config.cache_path()
    db, _ = load_or_build(config.data_path(), cache)
    graph, _ = load_or_build_graph(db, cache)
    paths, _ = load_or_build_paths(db, graph, graph_key(db), cache)
    scene = load_scene(DUEL, Vocabulary.from_database(db))
    result = synthesis.generate(scene, db, graph, paths, n=200, seed=0)
    out = synthesis.write(result, tmp_path_factory.mktemp("duel"))
    return R.candidates_from_generate(out, paths, db), result, paths, affinity.affinity_matrix(db)


def test_real_candidates_adapter(real_candidates):
    cands, result, paths, A = real_candidates
    n, V, P = cands.node_clips.shape
    assert (n, V) == (200, len(result.node_clips)) and cands.edge_paths.shape == (200, result.path.shape[1], 4)
    for v, clips in enumerate(result.node_clips):
        assert np.array_equal(cands.node_clips[:, v, : clips.shape[1]], clips)
        assert np.all(cands.node_clips[:, v, clips.shape[1]:] == -1)
    t = cands.edge_paths[..., 3]
    assert np.all(t > 0) and np.all(t <= paths.time_limit + 1e-9)  # durations of real connecting paths (s)
    assert np.all(np.abs(cands.edge_paths[..., 2]) <= np.pi + 1e-6)
    for name in R.METRICS:
        assert np.all(np.isfinite(cands.metrics[name])) and np.all(cands.metrics[name] >= 0)
    assert cands.metrics["spatial_energy"].max() > 0  # the candidates were edited
    share = cands.metrics["foot_slide_share"]  # read from summary.json for the sliding weight
    assert share.shape == (200,) and np.all((share >= 0) & (share <= 1))
    assert set(cands.clip_verbs[c] for c in np.unique(cands.node_clips[cands.node_clips >= 0])) == {"punch"}


def test_real_candidates_diversity_ranking(real_candidates):
    """On real candidates (200 of a punch duel) DivRank's top-10 is more diverse and covers the
    candidates better than PageRank's, and is within a few per cent of quality-only's on both,
    with mean P within 25 % of quality-only's.  Quality-only's top-10 is nearly a random sample
    here (P varies from scene to scene with little relation to where a scene lies), so against
    it DivRank's edge is at noise level on this set -- measured 0.258 vs 0.266 diversity, 0.1670
    vs 0.1668 coverage; benchmarks/bench_ranking.py reports the issue's full comparison on
    1000 candidates of every example."""
    cands, _, _, A = real_candidates
    r = Ranker(cands, A)
    q, p, d = (r.rank(m, top=10) for m in ("quality", "pagerank", "divrank"))
    assert d.converged and p.converged
    assert d.measures.diversity > p.measures.diversity
    assert d.measures.coverage < p.measures.coverage
    assert d.measures.diversity >= 0.95 * q.measures.diversity
    assert d.measures.coverage <= 1.05 * q.measures.coverage
    assert d.measures.quality <= 1.25 * q.measures.quality
    assert d.measures.clusters_touched >= q.measures.clusters_touched
    # identical scenes are at distance 0; Eq. 9's three terms carry equal means by default
    s = r.distances.summary()
    assert s["path_mean"] == pytest.approx(s["node_mean"]) and s["set_mean"] == pytest.approx(s["node_mean"])
    flat = cands.node_clips.reshape(cands.n, -1)
    same = np.all(flat[:, None] == flat[None], axis=-1)
    assert np.all(r.distances.node[same] == 0) and np.all(r.distances.set[same] == 0)
    # re-ranking with other weights reuses the matrices and changes the order
    dist = r.distance
    again = r.rank("divrank", top=10, weights=PlausibilityWeights(collision=0.0, diversity=3.0))
    assert r.distance is dist and not np.array_equal(again.plausibility, d.plausibility)


def test_the_prior_prefers_quality_on_small_and_large_sets():
    """The prior's perplexity is RankConfig.prior_candidates (50), at most a quarter of the set:
    on 40 candidates it lies on about the best 10, not on all 40 (a uniform prior would let
    DivRank ignore quality)."""
    import math

    for n_a, n_b, want in ((20, 20, 10.0), (300, 300, 50.0)):
        cands, A, _ = two_clusters(n_a=n_a, n_b=n_b)
        r = Ranker(cands, A)
        res = r.rank("divrank", top=5)
        p = res.prior
        assert math.exp(-np.sum(p * np.log(p))) == pytest.approx(want, rel=1e-3)
        best = np.argsort(res.plausibility)[: int(want)]
        assert p[best].sum() > 0.5  # most of the prior mass on the best candidates
