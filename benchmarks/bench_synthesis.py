"""Scene synthesis on the default database: the paper's Table 3 and Table 4 protocols.

Table 3: for the three-person example, ``n`` candidates (default 1000) with the default 10,000
samples per cycle; prints the breakdown (cycle ordering, pruning, motion selection, motion
editing, ...) beside the paper's figures for the same example (Xeon E5-2680, 8 cores).

Table 4: mean spatial and temporal Laplacian energy per frame over all candidates and over the
best 8 (lowest ``spatial + temporal`` energy), for 1, 100, 1,000, 10,000 and 100,000 samples per
cycle (``--samples`` to choose), each with the same seed, beside the paper's numbers; then the
standard error of each all-candidate mean and the medians (a row's candidates are another sample
of scenes: a step between rows is resolved only where it exceeds the standard errors).  Our
energies are second differences of edited root trajectories per frame (m², s²), so their
scale differs from the paper's; the trend across sample counts is what compares.

    .venv/bin/python benchmarks/bench_synthesis.py [--n 1000] [--table4-n 200] [--samples 1,100,1000,10000,100000] [--workers 2]

``--against REV`` instead times whole candidates (selection, assembly, editing, metrics) of the
working tree against commit ``REV``'s package in one process, one worker, alternating rounds of
``--ab-n`` candidates (``_baseline.py``): this machine's speed drifts too much between runs for
separate runs to compare code.

    .venv/bin/python benchmarks/bench_synthesis.py --against REV [--ab-n 60] [--rounds 3] [--example three_people]

``--wall-against REV`` runs Table 3's generation (``--n`` candidates, ``--workers``) of ``REV``'s
package and of the working tree alternately, each run in a fresh process (as a user's first
``generate`` runs: tables built, compiled code loaded, workers forked), and prints each side's
``total`` (the wall clock of Table 3) per round.  The first use of ``REV``'s package compiles its
kernels (untimed, about 20 s).

    .venv/bin/python benchmarks/bench_synthesis.py --wall-against REV [--n 1000] [--workers 2] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _baseline import baseline_module  # noqa: E402
from _machine import describe  # noqa: E402

PAPER_TABLE3 = {"cycle_ordering": 0.014, "pruning": 0.255, "motion_selection": 252.907, "motion_editing": 78.376}
PAPER_TABLE4 = {1: (0.69220, 0.01923, 0.38662, 0.00499), 100: (0.22817, 0.00295, 0.05972, 0.00075),
                1000: (0.11445, 0.00092, 0.02875, 0.00032), 10000: (0.06182, 0.00038, 0.00802, 0.00008),
                100000: (0.03002, 0.00020, 0.00592, 0.00005)}


def against(rev: str, n: int, rounds: int, example: str) -> int:
    """Whole candidates of the working tree and of ``rev``, alternating, one worker, one BLAS thread."""
    import tempfile

    from threadpoolctl import threadpool_limits

    print(describe())
    with tempfile.TemporaryDirectory() as tmp:
        sides = {}
        for label, load in ((f"baseline {rev}", lambda m: baseline_module(rev, Path(tmp), m)),
                            ("working tree", lambda m: __import__(f"choreo.{m}", fromlist=["_"]))):
            config, database, preprocess, spec, synthesis = (load(m) for m in
                                                             ("config", "database", "preprocess", "spec", "synthesis"))
            db, _ = database.load_or_build(config.data_path(), config.cache_path())
            pre = preprocess.load_or_build(db, config.cache_path())
            path = Path(__file__).resolve().parents[1] / "examples" / f"{example}.yaml"
            scene = spec.load_scene(path, spec.Vocabulary.from_database(db))
            sides[label] = (synthesis, scene, db, pre)
        times: dict[str, list[float]] = {k: [] for k in sides}
        stages: dict[str, list[dict[str, float]]] = {k: [] for k in sides}
        with threadpool_limits(1):  # as generate's workers run
            for synthesis, scene, db, pre in sides.values():  # warm-up (and compiled loops loaded)
                synthesis.generate(scene, db, pre.graph, pre.paths, n=3, seed=1, workers=1)
            for r in range(rounds):
                for label, (synthesis, scene, db, pre) in sides.items():
                    t = time.perf_counter()
                    out = synthesis.generate(scene, db, pre.graph, pre.paths, n=n, seed=100 + r, workers=1)
                    times[label].append(1000 * (time.perf_counter() - t) / n)
                    stages[label].append({k: 1000 * v / n for k, v in out.timing.items()})
    print(f"\nwhole candidates, {example}, {n} per round, {rounds} interleaved rounds, one worker, ms per candidate")
    for label, ts in times.items():
        best = int(np.argmin(ts))
        parts = ", ".join(f"{k} {stages[label][best].get(k, 0.0):.1f}"
                          for k in ("motion_selection", "assembly", "motion_editing", "pruning"))
        print(f"  {label:24s} best {min(ts):6.1f} ({parts})   rounds: {' '.join(f'{x:.1f}' for x in ts)}")
    return 0


_WALL_CHILD = r"""
import json, sys, time
from pathlib import Path
from choreo import config, database, kernels, preprocess, spec, synthesis
db, _ = database.load_or_build(config.data_path(), config.cache_path())
pre = preprocess.load_or_build(db, config.cache_path())
scene = spec.load_scene(Path(sys.argv[1]), spec.Vocabulary.from_database(db))
n, workers = int(sys.argv[2]), int(sys.argv[3])
if n == 0:  # compile or load the kernels only
    kernels.warm_up()
    sys.exit(0)
r = synthesis.generate(scene, db, pre.graph, pre.paths, n=n, seed=0, workers=workers)
print(json.dumps(r.timing))
"""


def wall_against(rev: str, n: int, workers: int, rounds: int, example: str) -> int:
    """Table 3's generation of ``rev`` and of the working tree, alternating, each in a fresh process."""
    import tempfile

    from choreo import config

    print(describe())
    repo = Path(__file__).resolve().parents[1]
    path = repo / "examples" / f"{example}.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        archive = Path(tmp) / "src.tar"
        with archive.open("wb") as f:
            subprocess.run(["git", "-C", str(repo), "archive", "--format=tar", rev, "src/choreo"], stdout=f, check=True)
        with tarfile.open(archive) as tar:
            tar.extractall(tmp, filter="data")
        env = dict(os.environ, CHOREO_DATA=str(config.data_path()), CHOREO_CACHE=str(config.cache_path()))
        sides = {f"baseline {rev}": str(Path(tmp) / "src"), "working tree": str(repo / "src")}

        def run(src: str, count: int) -> dict[str, float]:
            done = subprocess.run([sys.executable, "-c", _WALL_CHILD, str(path), str(count), str(workers)],
                                  env=dict(env, PYTHONPATH=src), capture_output=True, text=True)
            if done.returncode != 0:
                raise SystemExit(f"{src}: generation failed:\n{done.stderr[-2000:]}")
            return json.loads(done.stdout.strip().splitlines()[-1]) if count else {}

        for src in sides.values():  # kernels compiled (REV's: once, into the temporary folder) or loaded
            run(src, 0)
        timing: dict[str, list[dict[str, float]]] = {k: [] for k in sides}
        for _ in range(rounds):
            for label, src in sides.items():
                timing[label].append(run(src, n))
    print(f"\nTable 3 generation, {example}, {n} candidates, {workers} workers, {rounds} alternating rounds, "
          "a fresh process each: total s (CPU s summed over the workers: selection, assembly, editing, pruning)")
    for label, ts in timing.items():
        rows = "   ".join(f"{t['total']:.2f} ({t['motion_selection']:.2f}, {t['assembly']:.2f}, "
                           f"{t['motion_editing']:.2f}, {t['pruning']:.2f})" for t in ts)
        print(f"  {label:24s} best {min(t['total'] for t in ts):6.2f}   rounds: {rows}")
    return 0


def _standard_error(x: np.ndarray) -> float:
    """Standard error of the mean of the finite values of ``x`` (NaN for fewer than two)."""
    x = x[np.isfinite(x)]
    return float(np.std(x, ddof=1) / np.sqrt(len(x))) if len(x) > 1 else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="candidates for Table 3")
    ap.add_argument("--table4-n", type=int, default=200, help="candidates per sample count for Table 4")
    ap.add_argument("--samples", default="1,100,1000,10000,100000")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-table3", action="store_true")
    ap.add_argument("--workers", type=int, default=2, help="processes for generation (baseline: 1 worker, same run)")
    ap.add_argument("--baseline-n", type=int, default=200, help="candidates of the 1-worker baseline")
    ap.add_argument("--against", metavar="REV", help="time whole candidates against this commit instead (see above)")
    ap.add_argument("--ab-n", type=int, default=60, help="candidates per round with --against")
    ap.add_argument("--rounds", type=int, default=3, help="rounds with --against / --wall-against")
    ap.add_argument("--example", default="three_people", help="example with --against / --wall-against")
    ap.add_argument("--wall-against", metavar="REV",
                    help="Table 3's generation against this commit, alternating fresh processes (see above)")
    args = ap.parse_args()
    if args.against:
        return against(args.against, args.ab_n, args.rounds, args.example)
    if args.wall_against:
        return wall_against(args.wall_against, args.n, args.workers, args.rounds, args.example)

    from choreo import config
    from choreo.database import load_or_build
    from choreo.preprocess import load_or_build as preprocess
    from choreo.spec import Vocabulary, load_scene
    from choreo.synthesis import SynthesisConfig, generate

    print(describe())
    t = time.perf_counter()
    db, _ = load_or_build(config.data_path(), config.cache_path())
    pre = preprocess(db, config.cache_path())
    print(f"database + preprocessing (cached after the first run): {time.perf_counter() - t:.1f} s")
    spec = Path(__file__).resolve().parents[1] / "examples" / "three_people.yaml"
    scene = load_scene(spec, Vocabulary.from_database(db))

    if not args.skip_table3:
        t = time.perf_counter()
        result = generate(scene, db, pre.graph, pre.paths, n=args.n, seed=args.seed, workers=args.workers)
        wall = time.perf_counter() - t
        print(f"\nTable 3, three_people, {args.n} candidates, 10,000 samples per cycle, {args.workers} workers "
              f"(wall {wall:.1f} s; per-candidate rows are CPU seconds summed over the workers)")
        print(f"{'stage':<22}{'choreo s':>12}{'paper s':>12}")
        for k, v in result.timing.items():
            paper = PAPER_TABLE3.get(k)
            print(f"{k:<22}{v:>12.3f}{(f'{paper:.3f}' if paper is not None else '-'):>12}")
        print(f"{'paper total':<22}{'':>12}{334.576:>12.3f}")
        if args.workers > 1:
            nb = min(args.n, args.baseline_n)
            t = time.perf_counter()
            generate(scene, db, pre.graph, pre.paths, n=nb, seed=args.seed, workers=1)
            base = time.perf_counter() - t
            t = time.perf_counter()
            generate(scene, db, pre.graph, pre.paths, n=nb, seed=args.seed, workers=args.workers)
            par = time.perf_counter() - t
            print(f"baseline, same run, first {nb} candidates: 1 worker {base:.1f} s ({1000 * base / nb:.0f} ms per "
                  f"candidate), {args.workers} workers {par:.1f} s ({1000 * par / nb:.0f} ms per candidate)")

    print(f"\nTable 4, three_people, {args.table4_n} candidates per row (paper: 1000), mean energy per frame")
    print(f"{'samples':>8}{'all spatial':>14}{'all temporal':>14}{'top8 spatial':>14}{'top8 temporal':>14}"
          f"{'seconds':>9}   paper (all s, all t, top8 s, top8 t)")
    spread = []
    for s in [int(x) for x in args.samples.split(",")]:
        t = time.perf_counter()
        r = generate(scene, db, pre.graph, pre.paths, n=args.table4_n, seed=args.seed,
                     config=SynthesisConfig(samples_per_cycle=s), workers=args.workers)
        sec = time.perf_counter() - t
        sp = np.array([m.get("spatial_energy", np.nan) for m in r.metrics], float)
        tp = np.array([m.get("temporal_energy", np.nan) for m in r.metrics], float)
        best = np.argsort(sp + tp)[:8]
        paper = PAPER_TABLE4.get(s)
        print(f"{s:>8}{np.nanmean(sp):>14.3e}{np.nanmean(tp):>14.3e}{np.nanmean(sp[best]):>14.3e}"
              f"{np.nanmean(tp[best]):>14.3e}{sec:>9.1f}   {paper if paper else '-'}", flush=True)
        spread.append((s, *(_standard_error(x) for x in (sp, tp)), np.nanmedian(sp), np.nanmedian(tp)))
    # each row's candidates are another sample of scenes: a step between rows is resolved only
    # where it exceeds the rows' standard errors
    print("\nTable 4's all-candidate columns: standard error of each mean, and the medians")
    print(f"{'samples':>8}{'spatial SE':>14}{'temporal SE':>14}{'spatial p50':>14}{'temporal p50':>14}")
    for s, *v in spread:
        print(f"{s:>8}" + "".join(f"{x:>14.3e}" for x in v))
    return 0


if __name__ == "__main__":
    sys.exit(main())
