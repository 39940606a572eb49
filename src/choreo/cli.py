"""The ``choreo`` command.  Thin: parses arguments, calls the library, prints.

Library modules never print or exit; everything a user sees is formatted here.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from . import __version__
from .bvh import BVHError, read_bvh

_out = Console()
_err = Console(stderr=True)


def _bvh_info(args: argparse.Namespace) -> int:
    try:
        bvh = read_bvh(args.file, strict=not args.lenient)
    except BVHError as e:
        if args.json:
            print(json.dumps({"file": str(args.file), "error": str(e), "line": e.line}))
        else:
            _err.print(f"[red]error[/red]: {escape(str(e))}", highlight=False, soft_wrap=True)
        return 2
    sk = bvh.skeleton
    info = {
        "file": str(args.file),
        # End Sites are the leaves without channels; a joint written with CHANNELS 0 is still a joint
        "joints": [n for n, c, leaf in zip(sk.names, bvh.channels, sk.leaves) if c or not leaf or n == sk.names[0]],
        "end_sites": int(sum(1 for c, leaf in zip(bvh.channels, sk.leaves) if not c and leaf)),
        "channels": int(bvh.data.shape[1]),
        "frames": bvh.n_frames,
        "frame_time": bvh.frame_time,
        "fps": round(bvh.fps, 4),
        "duration_s": round(bvh.n_frames * bvh.frame_time, 4),
        "warnings": list(bvh.warnings),
    }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    t = Table(title=escape(str(args.file)), show_header=False)
    t.add_row("joints", escape(f"{len(info['joints'])}: " + ", ".join(info["joints"])))
    t.add_row("end sites", str(info["end_sites"]))
    t.add_row("channels", str(info["channels"]))
    t.add_row("frames", str(info["frames"]))
    t.add_row("fps", f"{info['fps']:g} (frame time {bvh.frame_time:g} s)")
    t.add_row("duration", f"{info['duration_s']:.3f} s")
    for w in info["warnings"]:
        t.add_row("warning", escape(w))
    _out.print(t)
    return 0


def _load_db(args: argparse.Namespace, rebuild: bool = False):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from . import config
    from .database import BuildOptions, load_or_build
    from .sources import SourceError

    data = config.data_path(args.data)
    if data.exists() and not data.is_dir():
        raise SystemExit(_fail(f"data folder {data} is a file; pass --data with the folder that holds the BVH files"))
    if not data.is_dir():
        raise SystemExit(_fail(f"data folder {data} does not exist; pass --data DIR or set CHOREO_DATA"))
    options = BuildOptions(include_noncommercial=not args.no_noncommercial)
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TextColumn("{task.fields[label]}"), TimeElapsedColumn(), console=_err, transient=True,
                  disable=not _err.is_terminal) as bar:
        task = bar.add_task("building database", total=None, label="")

        def progress(done: int, total: int, label: str) -> None:
            bar.update(task, completed=done, total=total, label=label)

        try:
            db, report = load_or_build(data, config.cache_path(args.cache), options, progress=progress,
                                       rebuild=rebuild)
        except SourceError as e:
            raise SystemExit(_fail(f"cannot build the database from {data}: {e}"))
        except OSError as e:  # the cache folder: a file in its place, no permission ...
            raise SystemExit(_fail(f"cannot use the cache folder {config.cache_path(args.cache)}: {e}; "
                                   "pass --cache with a folder you can write"))
    if db.n_frames == 0:
        for e in db.errors[:10]:
            _err.print(f"[yellow]not loaded[/yellow]: {escape(e['file'])}: {escape(e['reason'])}", soft_wrap=True,
                       highlight=False)
        found = sum(1 for f in data.rglob("*") if f.suffix.lower() == ".bvh")
        why = " (above" + (", or left out by --no-noncommercial)" if args.no_noncommercial else ")")
        raise SystemExit(_fail(f"no motion could be loaded from {data}: " + (
            f"none of its {found} .bvh file(s) could be used{why}" if found else "it holds no .bvh files")))
    if "cache_problem" in report:
        _err.print(f"[yellow]cache not used[/yellow]: {escape(report['cache_problem'])} -- rebuilt it", soft_wrap=True)
    return db, report


def _preprocess(args: argparse.Namespace, db, rebuild: bool = False):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from . import config
    from .preprocess import load_or_build

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.fields[label]}"),
                  TimeElapsedColumn(), console=_err, transient=True, disable=not _err.is_terminal) as bar:
        task = bar.add_task("preprocessing", total=3, label="")

        def progress(done: int, total: int, label: str) -> None:
            bar.update(task, completed=done, total=total, label=label)

        pre = load_or_build(db, config.cache_path(args.cache), progress=progress, rebuild=rebuild)
    for name, r in pre.report.items():
        if "cache_problem" in r:
            _err.print(f"[yellow]{name} cache not used[/yellow]: {escape(r['cache_problem'])} -- rebuilt it",
                       soft_wrap=True)
    return pre


def _fail(msg: str) -> int:
    _err.print(f"[red]error[/red]: {escape(msg)}", highlight=False, soft_wrap=True)
    return 2


def _db_build(args: argparse.Namespace) -> int:
    import time

    t0 = time.perf_counter()
    db, report = _load_db(args, rebuild=args.rebuild)
    dt = time.perf_counter() - t0
    info = db.info()
    verb = "loaded from cache" if report["status"] == "loaded" else "built"
    _out.print(f"database {verb} in {dt:.1f} s: {info['files']} files, {info['frames']} frames "
               f"({info['seconds']:.0f} s at {info['fps']:g} fps), {len(db.clips)} clips, "
               f"{len(info['verbs'])} verbs; cache {report['cache_dir']}", highlight=False)
    for e in info["errors"]:
        _err.print(f"[yellow]not loaded[/yellow]: {escape(e['file'])}: {escape(e['reason'])}", soft_wrap=True, highlight=False)
    if args.no_preprocess:
        return 0
    pre = _preprocess(args, db, rebuild=args.rebuild)
    pinfo = pre.info()
    for name in ("graph", "paths", "affinity"):
        r = pre.report[name]
        _out.print(f"{name} {'loaded from cache' if r['status'] == 'loaded' else 'built'} in {r['seconds']:.1f} s",
                   highlight=False)
    g, p = pinfo["graph"], pinfo["paths"]
    _out.print(f"motion graph: {g['transitions']} transitions, {g['scc_frames']} frames strongly connected, "
               f"{g['clips_alive']}/{g['clips']} event clips connected; connecting paths for "
               f"{p.get('pairs_with_paths', '?')} clip pairs", highlight=False)
    return 0


def _db_info(args: argparse.Namespace) -> int:
    db, _ = _load_db(args)
    info = db.info()
    if not args.no_preprocess:
        info.update(_preprocess(args, db).info())
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    t = Table(title="choreo motion database", show_header=False)
    for k in ("files", "frames", "fps", "seconds", "idle_seconds"):
        t.add_row(k, str(info[k]))
    t.add_row("skeleton", f"{len(info['skeleton'])} joints")
    t.add_row("sources", ", ".join(f"{k}: {v}" for k, v in info["sources"].items()))
    t.add_row("verbs", "\n".join(f"{v}: " + ", ".join(f"{r} {n}" for r, n in roles.items())
                                 for v, roles in info["verbs"].items()))
    t.add_row("pairs", f"captured {info['pairs']['captured']}, composed {info['pairs']['composed']}")
    t.add_row("synthetic", f"{info['synthetic']['clips']} clips, {info['synthetic']['frames']} frames")
    t.add_row("licences", escape("\n".join(info["licences"])))
    for name in ("graph", "paths", "affinity"):
        if name in info:
            t.add_row(name, escape(", ".join(f"{k}: {v}" for k, v in info[name].items())))
    t.add_row("errors", escape("\n".join(f"{e['file']}: {e['reason']}" for e in info["errors"]) or "none"))
    t.add_row("warnings", escape("\n".join(info["warnings"]) or "none"))
    _out.print(t)
    return 0


def _main_job(args: argparse.Namespace) -> int:
    """The README's main job: database, preprocessing, candidates of the three-person example,
    DivRank, and the top scenes exported (BVH, GLB, GIF preview, contact sheet) into ``--out``."""
    import time

    from .spec import Vocabulary, check_spec
    from .synthesis import SynthesisError, generate, write

    if (bad := _bad_workers(args)) is not None:
        return bad
    out = _output_folder(Path(args.out))
    stages: list[tuple[str, float]] = []
    t = time.perf_counter()
    db, report = _load_db(args)
    info = db.info()
    stages.append((f"database ({report['status']})", time.perf_counter() - t))
    t = time.perf_counter()
    pre = _preprocess(args, db)
    info.update(pre.info())
    stages.append(("preprocessing (graph, paths, affinity)", time.perf_counter() - t))
    (out / "database.json").write_text(json.dumps(info, indent=2), encoding="utf-8")
    _out.print(f"[bold]database[/bold]: {info['files']} files, {info['seconds']:.0f} s of motion, {len(db.clips)} clips, "
               f"{len(info['verbs'])} verbs; motion graph {info['graph']['clips_alive']}/{info['graph']['clips']} "
               f"clips connected", highlight=False)

    vocab = Vocabulary.from_database(db)
    examples = Path(__file__).resolve().parents[2] / "examples"
    result = None
    for spec_path in (examples / "three_people.yaml", examples / "small" / "greeting.yaml"):
        text = spec_path.read_text(encoding="utf-8")
        scene, problems = check_spec(text, vocab)
        if problems:
            _print_problems(str(spec_path), problems)
            continue
        t = time.perf_counter()
        with _bar(f"generating {scene.name}", args.n) as progress:
            try:
                result = generate(scene, db, pre.graph, pre.paths, n=args.n, seed=args.seed, progress=progress,
                                  workers=args.workers)
            except SynthesisError as e:
                _err.print(f"[yellow]{escape(spec_path.name)} cannot be generated from this database[/yellow]: "
                           f"{escape(str(e))}", soft_wrap=True, highlight=False)
                continue
        stages.append((f"generate {args.n} candidates of {scene.name}", time.perf_counter() - t))
        break
    if result is None:
        return _fail("no example scene could be generated from this database")
    cand_dir = write(result, out / "candidates")
    t = time.perf_counter()
    ranked, _ = rank_candidates(db, pre, cand_dir, "divrank", max(args.top, 10), _parse_weights(None),
                                out / "ranking.png")
    stages.append(("ranking (quality, PageRank, DivRank) + Figure 6", time.perf_counter() - t))
    (out / "ranking.json").write_text(json.dumps(ranked.to_json(), indent=1), encoding="utf-8")
    t = time.perf_counter()
    for d in _clear_outputs(sorted(p for p in out.glob("top*") if p.name[3:].isdigit())):
        _err.print(f"[yellow]left as it is[/yellow]: {escape(str(d))} holds files choreo does not write, so "
                   "earlier scenes in it were not removed", soft_wrap=True, highlight=False)
    top = list(enumerate(ranked.top[: args.top], 1))
    written: list[Path] = [out / "database.json", out / "ranking.png", out / "ranking.json"]
    written += _export_top((result, db, pre.paths, text, out), top, args.workers)
    stages.append((f"export top {len(top)} (BVH, GLB, GIF, PNG)", time.perf_counter() - t))
    for p in written:
        _out.print(f"wrote {escape(str(p))}", highlight=False)
    tt = Table(title="main job", show_header=True)
    tt.add_column("stage")
    tt.add_column("seconds", justify="right")
    for name, sec in stages:
        tt.add_row(escape(name), f"{sec:.1f}")
    _out.print(tt)
    return 0


#: What :func:`_export_one` reads in a forked export worker: (result, db, paths, spec text, out folder).
_EXPORT_CONTEXT: tuple | None = None

#: The main job's files per top scene; the GIF (a few seconds a scene) is a job of its own.
_EXPORT_JOBS = (("gif",), ("bvh", "glb", "png"))


def _export_one(job: tuple[int, int, tuple[str, ...]]) -> dict[str, list[Path]]:
    from .export import export_scene
    from .scenes import scene_motion

    assert _EXPORT_CONTEXT is not None, "export worker started without its context"
    result, db, paths, text, out = _EXPORT_CONTEXT
    rank, idx, formats = job
    scene_m = scene_motion(result, int(idx), db, paths, text, {"rank": rank, "ranking": "divrank"})
    return {fmt: export_scene(scene_m, fmt, out / f"top{rank}") for fmt in formats}


def _export_top(context: tuple, ranked: list[tuple[int, int]], workers: int) -> list[Path]:
    """Export the ranked scenes ``(rank, candidate)`` (BVH, GLB, GIF, PNG each, into
    ``out/top<rank>``) with up to ``workers`` forked processes; returns the files written, scene
    by scene in rank order, each scene's in the order BVH, GLB, GIF, PNG."""
    import multiprocessing

    global _EXPORT_CONTEXT
    jobs = [(r, idx, fmts) for r, idx in ranked for fmts in _EXPORT_JOBS]
    w = min(workers, len(jobs))
    _EXPORT_CONTEXT = context
    try:
        if w <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            done = [_export_one(j) for j in jobs]
        else:
            with multiprocessing.get_context("fork").Pool(w) as pool:
                done = pool.map(_export_one, jobs, chunksize=1)
    finally:
        _EXPORT_CONTEXT = None
    files: dict[int, dict[str, list[Path]]] = {}
    for (r, _, _), d in zip(jobs, done):
        files.setdefault(r, {}).update(d)
    return [p for r, _ in ranked for fmt in ("bvh", "glb", "gif", "png") for p in files[r][fmt]]


def _bar(label: str, total: int):
    from contextlib import contextmanager

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    @contextmanager
    def cm():
        with Progress(TextColumn(f"[bold]{escape(label)}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      console=_err, transient=True, disable=not _err.is_terminal) as bar:
            task = bar.add_task(label, total=total)
            yield lambda done, tot, *_: bar.update(task, completed=done, total=tot)

    return cm()


def _vocabulary(args: argparse.Namespace):
    from .spec import Vocabulary

    db, _ = _load_db(args)
    return Vocabulary.from_database(db)


def _print_problems(where: str, problems) -> None:
    _err.print(f"[red]{len(problems)} problem{'s' if len(problems) != 1 else ''}[/red] in {escape(where)}:",
               highlight=False)
    for p in problems:
        _err.print(f"  {escape(str(p))}", highlight=False, soft_wrap=True)


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as e:
        raise SystemExit(_fail(f"cannot read {path}: it is not UTF-8 text (byte {e.object[e.start]:#04x} at "
                               f"position {e.start}); save it as UTF-8"))
    except OSError as e:
        raise SystemExit(_fail(f"cannot read {path}: {e.strerror or e}"))


#: A YAML spec, whatever its file is called: a top-level ``characters:`` or ``events:`` key.
_YAML_KEY = re.compile(r"^(characters|events)[ \t]*:", re.M)


def _is_yaml_spec(path: Path, text: str) -> bool:
    """Whether ``path`` holds a YAML spec (by its suffix, else by a top-level spec key) rather
    than a plain-text script."""
    return path.suffix.lower() in (".yaml", ".yml") or bool(_YAML_KEY.search(text))


def _check_file(path: Path, vocab):
    """``(scene, problems)`` of a YAML spec or a plain-text script file."""
    from .script import parse_script
    from .spec import check_spec

    text = _read_text(path)
    if _is_yaml_spec(path, text):
        return check_spec(text, vocab)
    return parse_script(text, vocab, name=path.stem)  # one clause a sentence


def _spec_check(args: argparse.Namespace) -> int:
    from .spec import _count, scene_to_yaml

    scene, problems = _check_file(args.file, _vocabulary(args))
    if problems:
        _print_problems(str(args.file), problems)
        return 1
    n_edges = sum(max(len(c) - 1, 0) for c in scene.chains.values())
    _out.print(f"{escape(str(args.file))}: ok -- {_count(len(scene.characters), 'character')}, "
               f"{_count(len(scene.events), 'event')}, {_count(n_edges, 'edge')}", highlight=False)
    if args.show:
        print(scene_to_yaml(scene), end="")
    return 0


def _spec_show(args: argparse.Namespace) -> int:
    from .script import parse_script, script_to_spec
    from .spec import scene_to_yaml

    text = _read_text(args.file)
    if _is_yaml_spec(args.file, text):
        return _fail(f"{args.file} is a YAML spec, not a script; 'choreo spec check {args.file} --show' checks "
                     "it and prints it")
    parsed = script_to_spec(text, name=args.file.stem)
    print(scene_to_yaml(parsed.spec), end="")
    vocab = _vocabulary(args)
    _, problems = parse_script(text, vocab, name=args.file.stem)
    if problems:
        _print_problems(str(args.file), problems)
        return 1
    return 0


def _load_scene(args: argparse.Namespace, db):
    from .spec import Vocabulary

    scene, problems = _check_file(args.spec, Vocabulary.from_database(db))
    if problems:
        _print_problems(str(args.spec), problems)
        raise SystemExit(1)
    return scene


def _generate(args: argparse.Namespace) -> int:
    import time
    from dataclasses import replace

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from .synthesis import SynthesisConfig, SynthesisError, generate, write

    if (bad := _bad_workers(args)) is not None:
        return bad
    _output_folder(args.out)
    t0 = time.perf_counter()
    db, _ = _load_db(args)
    scene = _load_scene(args, db)
    pre = _preprocess(args, db)
    config = SynthesisConfig()
    if args.samples is not None:
        config = replace(config, samples_per_cycle=args.samples)
    t_prep = time.perf_counter() - t0
    with Progress(TextColumn("[bold]generating"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[label]}"),
                  TimeElapsedColumn(), console=_err, transient=True, disable=not _err.is_terminal) as bar:
        task = bar.add_task("generate", total=args.n, label="")

        def progress(done: int, total: int, label: str = "") -> None:
            bar.update(task, completed=done, total=total, label=label)

        try:
            result = generate(scene, db, pre.graph, pre.paths, n=args.n, seed=args.seed, config=config,
                              progress=progress, workers=args.workers)
        except SynthesisError as e:
            return _fail(str(e))
    try:
        out = write(result, args.out)
    except OSError as e:
        return _fail(f"cannot write the candidates into {args.out}: {e}")
    for stale in [out / "ranking.png", *out.glob("rank_*.json")]:  # views of the candidates written before
        stale.unlink(missing_ok=True)
    if (out / "export").is_dir():
        _err.print(f"[yellow]note[/yellow]: {escape(str(out / 'export'))} holds exports of earlier candidates",
                   soft_wrap=True, highlight=False)
    _out.print(f"{result.n} candidates of {escape(scene.name)} written to {escape(str(out))} "
               f"(database and preprocessing {t_prep:.1f} s)", highlight=False)
    t = Table(title="time (s), paper Table 3 rows", show_header=True)
    t.add_column("stage")
    t.add_column("seconds", justify="right")
    for k, v in result.timing.items():
        t.add_row(k.replace("_", " "), f"{v:.3f}")
    _out.print(t)
    return 0


def _parse_weights(text: str | None):
    from dataclasses import fields

    from .ranking import PlausibilityWeights

    if not text:
        return PlausibilityWeights()
    # the preference term needs the user's preferences, which only the ranking API takes
    names = {f.name for f in fields(PlausibilityWeights)} - {"preference"}
    values = {}
    for item in text.split(","):
        key, sep, val = item.partition("=")
        key = key.strip()
        if not sep or key not in names:
            raise SystemExit(_fail(f"--weights {text!r}: expected name=value pairs with names among "
                                   f"{', '.join(sorted(names))}"))
        if key in values:
            raise SystemExit(_fail(f"--weights {text!r}: {key} is given twice"))
        try:
            values[key] = float(val)
        except ValueError:
            raise SystemExit(_fail(f"--weights: {val!r} for {key} is not a number"))
    try:
        weights = PlausibilityWeights(**values)
    except ValueError as e:
        raise SystemExit(_fail(str(e)))
    if not weights.vector().any():
        raise SystemExit(_fail(f"--weights {text!r}: every weight is 0, so every scene would cost the same; "
                               "give at least one weight above 0"))
    return weights


def _load_generated(args: argparse.Namespace, directory: Path):
    from .synthesis import load

    if not (directory / "summary.json").exists():
        raise SystemExit(_fail(f"{directory} holds no generated candidates (summary.json); run 'choreo generate' first"))
    db, _ = _load_db(args)
    try:
        result = load(directory)
    except (OSError, ValueError, KeyError) as e:
        raise SystemExit(_fail(f"cannot read the candidates in {directory}: {e}"))
    if result.database_key != db.key:
        raise SystemExit(_fail(f"the candidates in {directory} were made with database {result.database_key}, "
                               f"the current one is {db.key}: pass the --data and --no-noncommercial they were "
                               "made with, or generate them again"))
    pre = _preprocess(args, db)
    return db, pre, result


def rank_candidates(db, pre, directory: Path, method: str, top: int, weights, picture: Path | None):
    """Rank the candidates of a generate folder; optionally write the Figure 6 picture."""
    from .rankplot import mds_embedding, write_ranking_figure
    from .ranking import Ranker, candidates_from_generate

    cands = candidates_from_generate(directory, pre.paths, db)
    ranker = Ranker(cands, pre.affinity)
    results = {m: ranker.rank(m, top=min(top, cands.n), weights=weights) for m in ("quality", "pagerank", "divrank")}
    if picture is not None:
        emb = mds_embedding(ranker.distance, seed=0)
        write_ranking_figure(emb, [results["quality"], results["pagerank"], results["divrank"]], picture)
    return results[method], results


def _rank(args: argparse.Namespace) -> int:
    import os

    weights = _parse_weights(args.weights)
    db, pre, _ = _load_generated(args, args.dir)
    writable = os.access(args.dir, os.W_OK | os.X_OK)
    picture = args.dir / "ranking.png" if writable else None
    try:
        result, _ = rank_candidates(db, pre, args.dir, args.method, args.top, weights, picture)
    except (ValueError, OSError) as e:
        return _fail(f"cannot rank the candidates in {args.dir}: {e}")
    record = result.to_json()
    if writable:
        (args.dir / f"rank_{args.method}.json").write_text(json.dumps(record, indent=1), encoding="utf-8")
    else:
        _err.print(f"[yellow]{escape(str(args.dir))} is read-only[/yellow]: ranking.png and rank_{args.method}.json "
                   "not written", soft_wrap=True, highlight=False)
    if args.json:
        print(json.dumps(record, indent=1))
        return 0
    t = Table(title=f"top {len(result.top)} by {args.method}")
    for col in ("rank", "candidate", "P (cost)", "score"):
        t.add_column(col, justify="right")
    for r, i in enumerate(result.top, 1):
        t.add_row(str(r), str(int(result.top_ids[r - 1])), f"{result.plausibility[i]:.4f}", f"{result.scores[i]:.5f}")
    _out.print(t)
    m = result.measures
    _out.print(f"quality (mean P) {m.quality:.4f}; diversity {m.diversity:.4f}; coverage {m.coverage:.4f} "
               f"(lower is better); clusters touched {m.clusters_touched}/{m.n_clusters}", highlight=False)
    if picture is not None:
        _out.print(f"wrote {escape(str(picture))}", highlight=False)
    return 0


def _export(args: argparse.Namespace) -> int:
    from .export import export_scene
    from .scenes import scene_motion
    from .spec import scene_to_yaml

    db, pre, result = _load_generated(args, args.dir)
    if not 0 <= args.scene < result.n:
        return _fail(f"--scene {args.scene}: the folder has candidates 0..{result.n - 1}")
    # the sidecar's spec: the scene as YAML, with the pseudo idle events generation inserted
    scene = scene_motion(result, args.scene, db, pre.paths, scene_to_yaml(result.scene))
    out = args.out if args.out is not None else args.dir / "export"
    try:
        written = export_scene(scene, args.format, out)
    except (RuntimeError, ValueError) as e:  # ffmpeg missing for mp4, a file where a folder goes ...
        return _fail(str(e))
    except OSError as e:
        return _fail(f"cannot write {out}: {e}")
    for p in written:
        _out.print(f"wrote {escape(str(p))}", highlight=False)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="choreo", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"choreo {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    bvh = sub.add_parser("bvh", help="inspect BVH files").add_subparsers(dest="bvh_command", required=True)
    info = bvh.add_parser("info", help="joints, frames, fps and duration of a BVH file")
    info.add_argument("file", type=_path)
    info.add_argument("--json", action="store_true", help="print JSON")
    info.add_argument("--lenient", action="store_true",
                      help="accept a 'Frames:' count that disagrees with the data rows (reads every row)")
    info.set_defaults(func=_bvh_info)

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--data", type=_path_arg, help="motion-capture folder (default: $CHOREO_DATA or ../shared/mocap beside the checkout)")
    common.add_argument("--cache", type=_path_arg, help="cache folder (default: $CHOREO_CACHE or .cache/ in the checkout)")
    common.add_argument("--no-noncommercial", action="store_true",
                        help="leave out non-commercial data (Bandai Namco, CC BY-NC 4.0)")
    db = sub.add_parser("db", help="build and inspect the motion database").add_subparsers(dest="db_command", required=True)
    b = db.add_parser("build", parents=[common], help="build the database (cached; rebuilt only when inputs change)")
    b.add_argument("--rebuild", action="store_true", help="ignore the cache and build from scratch")
    b.add_argument("--no-preprocess", action="store_true",
                   help="only the database: skip the motion graph, connecting paths and affinity matrix")
    b.set_defaults(func=_db_build)
    i = db.add_parser("info", parents=[common], help="figures of the database (builds it first if needed)")
    i.add_argument("--json", action="store_true", help="print JSON")
    i.add_argument("--no-preprocess", action="store_true",
                   help="leave out the graph, paths and affinity sections (no preprocessing)")
    i.set_defaults(func=_db_info)

    spec = sub.add_parser("spec", help="check scene specifications and scripts").add_subparsers(
        dest="spec_command", required=True)
    c = spec.add_parser("check", parents=[common],
                        help="validate a scene spec (.yaml) or a plain-text script against the database; "
                             "every problem with its path; exit 1 if any")
    c.add_argument("file", type=_path)
    c.add_argument("--show", action="store_true", help="print the checked scene as YAML")
    c.set_defaults(func=_spec_check)
    sh = spec.add_parser("show", parents=[common],
                         help="parse a plain-text script and print the YAML spec it produced (then its problems)")
    sh.add_argument("file", type=_path)
    sh.set_defaults(func=_spec_show)

    g = sub.add_parser("generate", parents=[common],
                       help="generate candidate scenes for a scene spec (.yaml) or plain-text script")
    g.add_argument("spec", type=_path)
    g.add_argument("-n", type=_int_in(1, 1_000_000, " candidates"), default=1000,
                   help="number of candidates (default 1000)")
    g.add_argument("--seed", type=_int_in(0), default=0, help="random seed (same inputs and seed, same output)")
    g.add_argument("--out", type=_path, required=True, help="output folder")
    g.add_argument("--samples", type=_int_in(1, 10_000_000, " samples per cycle"), default=None,
                   help="samples per cycle (default 10,000, paper §4); above 10,000 they are spread over "
                        "passes of 10,000 and the pass that closes the cycles best is kept")
    g.add_argument("--workers", type=int, default=_default_workers(),
                   help="processes sharing the candidates (default: the CPU count; the output does not depend on it)")
    g.set_defaults(func=_generate)

    r = sub.add_parser("rank", parents=[common], help="rank generated candidates (quality, PageRank, DivRank)")
    r.add_argument("dir", type=_path, help="a folder written by 'choreo generate'")
    r.add_argument("--method", choices=("divrank", "pagerank", "quality"), default="divrank")
    r.add_argument("--top", type=_int_in(1, what=" scenes"), default=10, help="scenes to list (default 10)")
    r.add_argument("--weights", help="plausibility weights, e.g. collision=5,diversity=0 (paper defaults otherwise)")
    r.add_argument("--json", action="store_true", help="print JSON")
    r.set_defaults(func=_rank)

    x = sub.add_parser("export", parents=[common], help="export one generated scene")
    x.add_argument("dir", type=_path, help="a folder written by 'choreo generate'")
    x.add_argument("--scene", type=_int_in(0), required=True, help="candidate index")
    x.add_argument("--format", choices=("bvh", "glb", "gif", "mp4", "png"), required=True)
    x.add_argument("--out", type=_path, default=None,
                   help="output folder or file (default DIR/export)")
    x.set_defaults(func=_export)

    m = sub.add_parser("main", parents=[common], help="the main job: build the database and write results to --out")
    m.add_argument("--out", type=_path_arg, default="out", help="output folder (default: out/)")
    m.add_argument("-n", type=_int_in(1, 1_000_000, " candidates"), default=1000,
                   help="candidates to generate (default 1000)")
    m.add_argument("--seed", type=_int_in(0), default=0, help="random seed (default 0)")
    m.add_argument("--top", type=_int_in(1, 100, " scenes"), default=5, help="top scenes to export (default 5)")
    m.add_argument("--workers", type=int, default=_default_workers(), help="processes for generation (default: CPU count)")
    m.set_defaults(func=_main_job)
    return p


def _path_arg(text: str) -> str:
    """An argparse type: a path that is not empty (``--cache ''`` fell back to the project's own
    cache and pruned it; ``--out ''`` wrote into the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give a folder or file name")
    return text


def _path(text: str) -> Path:
    """An argparse type: :func:`_path_arg` as a ``Path``."""
    return Path(_path_arg(text))


def _int_in(lo: int, hi: int | None = None, what: str = ""):
    """An argparse type: an integer in ``lo..hi`` (argparse reports anything else, exit 2,
    before any work starts)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if v < lo or (hi is not None and v > hi):
            span = f"between {lo:,} and {hi:,}" if hi is not None else f"{lo} or more"
            raise argparse.ArgumentTypeError(f"{v}: give {span}{what}")
        return v
    return parse


def _output_folder(path: Path, what: str = "--out") -> Path:
    """``path`` as a folder that exists and can be written into, checked before any work
    (generating 1000 candidates and then failing to write them loses minutes); exits 2 otherwise."""
    import os

    if path.exists() and not path.is_dir():
        raise SystemExit(_fail(f"{what} {path}: is a file; give a folder"))
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SystemExit(_fail(f"{what} {path}: cannot create the folder ({e.strerror or e})"))
    if not os.access(path, os.W_OK | os.X_OK):
        raise SystemExit(_fail(f"{what} {path}: cannot write into this folder (permission denied); give another"))
    return path




def _clear_outputs(folders) -> list[Path]:
    """Delete earlier results before new ones are written into the same place (a ``top3/`` of
    an earlier run beside this run's ``top1``, two scenes in one ``top1/``): folders holding only
    files choreo writes go, with their files; anything else is kept and returned (the caller
    warns)."""
    import shutil

    from .export import FORMATS

    ours = (*FORMATS.values(), ".json")  # the exports and their sidecars
    kept = []
    for d in folders:
        if not d.is_dir():
            continue
        if all(f.is_file() and f.suffix.lower() in ours for f in d.iterdir()):
            shutil.rmtree(d)
        else:
            kept.append(d)
    return kept


def _bad_workers(args: argparse.Namespace) -> int | None:
    """The error exit for a ``--workers`` outside 1..256, or None."""
    if not 1 <= args.workers <= 256:
        return _fail(f"--workers {args.workers}: give between 1 and 256 processes")
    return None


def _default_workers() -> int:
    import os

    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        _err.print("interrupted")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
