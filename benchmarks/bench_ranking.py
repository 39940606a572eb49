"""Ranking 1000 candidates: quality only, PageRank and DivRank side by side (paper §5, Figure 6).

For every shipped example except the random fight: generate ``--n`` candidates (or reuse a
``choreo generate`` folder given with ``--from NAME=DIR``), build the Eq. 9 distance matrix once,
rank with the three methods, print the four measures of each top-10 (quality = mean P, lower is
better; diversity, higher is better; coverage, lower is better; clusters touched), time the
distance matrix and a re-rank with new weights (the paper's 'ranking graph construction' and
'ranking' rows of Table 3 are printed beside them), and write the Figure 6 picture to
``--out``.  Examples the database cannot generate are reported with the reason.

    .venv/bin/python benchmarks/bench_ranking.py [--n 1000] [--from three_people=DIR] [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import describe  # noqa: E402

PAPER = {"three_people": (2.663, 0.361), "tournament": (7.863, 0.422), "payback": (9.306, 0.357),
         "movie": (5.503, 0.350)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--from", dest="reuse", action="append", default=[], help="NAME=DIR of existing candidates")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    ap.add_argument("--only", action="append", default=None, help="example names to run")
    ap.add_argument("--workers", type=int, default=2, help="processes for generation (the candidates do not depend on it)")
    args = ap.parse_args()

    from choreo import config
    from choreo.database import load_or_build
    from choreo.preprocess import load_or_build as preprocess
    from choreo.rankplot import mds_embedding, write_ranking_figure
    from choreo.ranking import PlausibilityWeights, Ranker, candidates_from_generate
    from choreo.spec import Vocabulary, load_scene
    from choreo.synthesis import SynthesisError, generate, write

    print(describe())
    db, _ = load_or_build(config.data_path(), config.cache_path())
    pre = preprocess(db, config.cache_path())
    vocab = Vocabulary.from_database(db)
    reuse = dict(item.split("=", 1) for item in args.reuse)
    args.out.mkdir(parents=True, exist_ok=True)
    names = args.only or ["three_people", "payback", "tournament", "movie"]
    examples = Path(__file__).resolve().parents[1] / "examples"
    for name in names:
        print(f"\n== {name}")
        if name in reuse:
            folder = Path(reuse[name])
        else:
            scene = load_scene(examples / f"{name}.yaml", vocab)
            try:
                t = time.perf_counter()
                result = generate(scene, db, pre.graph, pre.paths, n=args.n, seed=args.seed, workers=args.workers)
                print(f"generated {args.n} candidates in {time.perf_counter() - t:.1f} s ({args.workers} workers)")
            except SynthesisError as e:
                print(f"cannot be generated from this database: {e}")
                continue
            folder = write(result, args.out / f"{name}_candidates")
        cands = candidates_from_generate(folder, pre.paths, db)
        t = time.perf_counter()
        ranker = Ranker(cands, pre.affinity)
        t_graph = time.perf_counter() - t
        results = {}
        for m in ("quality", "pagerank", "divrank"):
            results[m] = ranker.rank(m, top=10)
        reranks = []
        for w in (PlausibilityWeights(collision=6.0, diversity=0.5), PlausibilityWeights(spatial_energy=4.0),
                  PlausibilityWeights(collision=1.0, residual_spatial=4.0), PlausibilityWeights(temporal_energy=2.0),
                  PlausibilityWeights(diversity=3.0)):
            t = time.perf_counter()
            ranker.rank("divrank", top=10, weights=w)
            reranks.append(time.perf_counter() - t)
        ms = 1000 * np.array(reranks)
        print(f"{cands.n} candidates; distance matrix + graph {t_graph:.3f} s, DivRank re-rank with new weights "
              f"median {np.median(ms):.1f} ms (5 weightings, {ms.min():.1f}-{ms.max():.1f}); paper (8 cores): "
              f"ranking graph {PAPER[name][0]} s, ranking {PAPER[name][1]} s")
        print(f"{'method':<10}{'quality':>10}{'diversity':>11}{'coverage':>10}{'clusters':>10}")
        for m, r in results.items():
            ms = r.measures
            print(f"{m:<10}{ms.quality:>10.4f}{ms.diversity:>11.4f}{ms.coverage:>10.4f}"
                  f"{ms.clusters_touched:>6d}/{ms.n_clusters}")
        d, q, p = results["divrank"].measures, results["quality"].measures, results["pagerank"].measures
        print(f"DivRank more diverse than both: {d.diversity > max(q.diversity, p.diversity)}; better coverage than "
              f"both: {d.coverage < min(q.coverage, p.coverage)}; mean quality within 25% of quality-only: "
              f"{d.quality <= 1.25 * q.quality}")
        emb = mds_embedding(ranker.distance, seed=0)
        pic = write_ranking_figure(emb, [results["quality"], results["pagerank"], results["divrank"]],
                                   args.out / f"figure6_{name}.png", title=name)
        print(f"wrote {pic}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
