"""Motion editing against an earlier commit, both in one process, interleaved.

This machine's speed drifts by 10-40 % within an hour, so timing two versions in separate runs
compares the machine as much as the code.  Here the baseline's ``choreo.editing`` (and what it
imports) is taken from ``--against REV`` (``_baseline.py``), imported under another package
name beside the working tree's, and both edit the same real candidates (inputs captured from
``choreo.synthesis.generate`` of an example) in alternating rounds; the best round of each is
the figure (the least disturbed), every round is printed.  Each version runs with its own
default ``EditConfig``, so a baseline without newer rows is timed doing less.

    .venv/bin/python benchmarks/bench_editing.py --against 5b04982 [--example three_people] [--n 20] [--rounds 5]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _baseline import baseline_module  # noqa: E402
from _machine import describe  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def capture_edits(example: str, n: int, seed: int):
    """The ``(tracks, interactions)`` of ``n`` real candidates of ``examples/<example>.yaml``."""
    from choreo import config, synthesis
    from choreo.database import load_or_build
    from choreo.preprocess import load_or_build as preprocess
    from choreo.spec import Vocabulary, load_scene

    db, _ = load_or_build(config.data_path(), config.cache_path())
    pre = preprocess(db, config.cache_path())
    scene = load_scene(REPO / "examples" / f"{example}.yaml", Vocabulary.from_database(db))
    calls = []
    real = synthesis.edit

    def spy(tracks, interactions, cfg):
        calls.append((tracks, interactions))
        return real(tracks, interactions, cfg)

    synthesis.edit = spy
    try:
        synthesis.generate(scene, db, pre.graph, pre.paths, n=n, seed=seed, workers=1)
    finally:
        synthesis.edit = real
    return calls


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="git revision of the baseline (e.g. a commit id)")
    ap.add_argument("--example", default="three_people")
    ap.add_argument("--n", type=int, default=20, help="candidates edited per round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    from threadpoolctl import threadpool_limits

    from choreo import editing as current

    print(describe())
    calls = capture_edits(args.example, args.n, args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        base = baseline_module(args.against, Path(tmp), "editing")
        versions = [(f"baseline {args.against}", base), ("working tree", current)]
        inputs = {}
        for name, mod in versions:
            inputs[name] = [([mod.Track(t.name, t.ground, t.times, t.positions) for t in tracks],
                             [mod.Interaction(**vars(it)) for it in interactions]) for tracks, interactions in calls]
        times: dict[str, list[float]] = {name: [] for name, _ in versions}
        with threadpool_limits(1):  # as generate's workers run
            for name, mod in versions:  # warm-up
                mod.edit(*inputs[name][0], mod.EditConfig())
            for _ in range(args.rounds):
                for name, mod in versions:
                    cfg = mod.EditConfig()
                    t = time.perf_counter()
                    for tracks, interactions in inputs[name]:
                        mod.edit(tracks, interactions, cfg)
                    times[name].append(1000 * (time.perf_counter() - t) / len(calls))
    frames = sum(t.n_frames for t in calls[0][0])
    print(f"\nmotion editing, {args.example}: {len(calls)} candidates ({frames} frames and "
          f"{len(calls[0][1])} interactions in the first), {args.rounds} interleaved rounds, ms per edit")
    for name, ts in times.items():
        print(f"  {name:24s} best {min(ts):7.1f}   rounds: {' '.join(f'{x:.1f}' for x in ts)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
