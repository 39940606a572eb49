"""Scene synthesis (paper §4): motion cascade, pruning, motion selection per cycle, candidates.

Two parts: tiny hand-made cascades whose pruning can be worked out on paper (fake database
records and a hand-made transition table), and the real database with examples/three_people.yaml.
"""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from choreo import ground as gr
from choreo import synthesis
from choreo.paths import PathTable
from choreo.spec import Event, Scene
from choreo.synthesis import (
    SynthesisConfig, SynthesisError, build_cascade, closure_errors, generate, load, place_nodes, prune,
    pruned_cascade, rebuild_candidate, select_motions, write,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


# --------------------------------------------------------------------------- hand-made cascades


def fake_db(clips: list[tuple[str, str, str]], pairs: list[tuple[str, str]], verb_of_pair: dict[str, str]):
    """Database records for clips ``(id, verb, role)``, each 10 frames long, standing at the origin
    facing +Z; pairs ``(active id, responsive id)`` placed face to face 1 m apart."""
    n = len(clips)
    recs = [{"id": i, "verb": v, "role": r, "phrases": {}, "contacts": [], "start": 10 * k, "stop": 10 * k + 10}
            for k, (i, v, r) in enumerate(clips)]
    prs = [{"active": a, "responsive": r, "verb": verb_of_pair[a], "transform": [0.0, 1.0, np.pi],
            "time_offset": 0, "active_contact": 5, "responsive_contact": 5, "active_part": "right_hand",
            "responsive_part": "head", "contact_distance": 0.05, "captured": False} for a, r in pairs]
    return SimpleNamespace(
        clips=recs, pairs=prs, fps=30.0, key="fake",
        clip_start=np.array([c["start"] for c in recs]), clip_stop=np.array([c["stop"] for c in recs]),
        ground=np.zeros((10 * n, 3)),
    )


def fake_paths(db, links: list[tuple[str, str]]) -> PathTable:
    """A transition table with one straight 1 m, 1 s path for each ``(from clip, to clip)`` link."""
    C = len(db.clips)
    idx = {c["id"]: i for i, c in enumerate(db.clips)}
    counts = np.zeros((C, C), np.int64)
    for a, b in links:
        counts[idx[a], idx[b]] = 1
    P = int(counts.sum())
    return PathTable(
        fps=30.0, time_limit=4.0, max_paths=300, max_branches=8, clip_first=db.clip_start.astype(np.int64),
        clip_last=db.clip_stop.astype(np.int64) - 1,
        pair_ptr=np.concatenate([[0], np.cumsum(counts.reshape(-1))]).astype(np.int64),
        branches=np.zeros(P, np.int32), steps=np.full(P, 30, np.int32),
        transform=np.tile(np.array([0.0, 1.0, 0.0], np.float32), (P, 1)), trans_ptr=np.zeros(P + 1, np.int64),
        trans=np.zeros(0, np.int32), trans_src=np.zeros(0, np.int64), trans_dst=np.zeros(0, np.int64),
        complete_below=np.full(C, 9, np.int64),
    )


def scene_of(events: list[Event], name: str = "tiny") -> Scene:
    characters = tuple(dict.fromkeys(c for e in events for c in e.participants))
    return Scene(name, characters, tuple(events), {c: tuple(e.id for e in events if c in e.participants)
                                                   for c in characters})


def cycle_case(extra_links: list[tuple[str, str]] = ()):
    """Figure 3 in small: Ann punches Bob (event X), Ann bows (M), Ann kicks Bob (Y); Bob goes
    straight from X to Y.  One cycle X -Ann- M -Ann- Y -Bob- X.

    Candidates: X has pairs x1, x2, x3 (Ann's clip xa_i, Bob's xr_i); M bows m1, m2; Y one kick
    pair per Bob reaction y1, y2.  Ann: xa1 -> m1, xa2 -> m2, xa3 -> m1, m1 -> ya1, m2 -> ya2.
    Bob: xr1 -> yr2, xr2 -> yr1, xr3 -> yr1.  Every candidate has a partner on every edge (arc
    consistent), but around the cycle only x3 - m1 - y1 closes: x1 reaches y1 through Ann and y2
    through Bob, x2 the other way round.  So pruning keeps x3, m1, y1 only.
    """
    clips = [("xa1", "punch", "active"), ("xa2", "punch", "active"), ("xa3", "punch", "active"),
             ("xr1", "punch", "responsive"), ("xr2", "punch", "responsive"), ("xr3", "punch", "responsive"),
             ("m1", "bow", "single"), ("m2", "bow", "single"),
             ("ya1", "kick", "active"), ("ya2", "kick", "active"),
             ("yr1", "kick", "responsive"), ("yr2", "kick", "responsive")]
    pairs = [("xa1", "xr1"), ("xa2", "xr2"), ("xa3", "xr3"), ("ya1", "yr1"), ("ya2", "yr2")]
    db = fake_db(clips, pairs, {"xa1": "punch", "xa2": "punch", "xa3": "punch", "ya1": "kick", "ya2": "kick"})
    links = [("xa1", "m1"), ("xa2", "m2"), ("xa3", "m1"), ("m1", "ya1"), ("m2", "ya2"),
             ("xr1", "yr2"), ("xr2", "yr1"), ("xr3", "yr1"), *extra_links]
    scene = scene_of([Event("X", "punch", ("Ann",), ("Bob",)), Event("M", "bow", ("Ann",)),
                      Event("Y", "kick", ("Ann",), ("Bob",))])
    return db, fake_paths(db, links), scene


def alive_clips(cascade, node: int) -> set[tuple[str, ...]]:
    nd = cascade.nodes[node]
    return {tuple(cascade_db_ids[int(c)] for c in nd.clips[k]) for k in np.flatnonzero(cascade.masks[node])}


cascade_db_ids: dict[int, str] = {}


def test_pruning_keeps_only_the_cycle_feasible_combination():
    db, paths, scene = cycle_case()
    cascade_db_ids.clear()
    cascade_db_ids.update({i: c["id"] for i, c in enumerate(db.clips)})
    cas = build_cascade(scene, db, paths, SynthesisConfig(pseudo=None))
    assert [nd.K for nd in cas.nodes] == [3, 2, 2]
    pruned = prune(cas)
    assert alive_clips(pruned, 0) == {("xa3", "xr3")}
    assert alive_clips(pruned, 1) == {("m1",)}
    assert alive_clips(pruned, 2) == {("ya1", "yr1")}


def test_pruning_removes_dead_ends_and_propagates():
    # Every pair closes the cycle here (Bob reaches both reactions) except that xa2's bow m2 has
    # no way on (m2 -> ya2 is missing): m2 is a dead end (Figure 3c), so x2 loses its only bow.
    db, _, scene = cycle_case()
    cascade_db_ids.clear()
    cascade_db_ids.update({i: c["id"] for i, c in enumerate(db.clips)})
    links = [("xa1", "m1"), ("xa2", "m2"), ("xa3", "m1"), ("m1", "ya1"), ("m1", "ya2"),
             ("xr1", "yr1"), ("xr1", "yr2"), ("xr2", "yr1"), ("xr3", "yr1"), ("xr3", "yr2")]
    pruned = prune(build_cascade(scene, db, fake_paths(db, links), SynthesisConfig(pseudo=None)))
    assert alive_clips(pruned, 0) == {("xa1", "xr1"), ("xa3", "xr3")}
    assert alive_clips(pruned, 1) == {("m1",)}
    assert alive_clips(pruned, 2) == {("ya1", "yr1"), ("ya2", "yr2")}


def test_selection_on_the_hand_made_cycle_composes_the_walk_by_hand():
    # Clips stand still at their take's origin for 10 frames (0.3 s from first to last frame),
    # every path walks 1 m straight ahead in 1 s, pairs stand face to face 1 m apart.  Only
    # x3 - m1 - y1 survives pruning, so selection must pick it.  By hand: Ann walks 1 m to M and
    # 1 m more to Y, so Y's frame is 2 m ahead of X's and Bob should stand 3 m ahead; Bob starts
    # 1 m ahead facing back and walks 1 m towards Ann's start: residual 3 m, no turn.  Times: Ann
    # 0.3 + 1 + 0.3 + 1 = 2.6 s to Y, Bob 0.3 + 1 = 1.3 s: residual 1.3 s.
    db, paths, scene = cycle_case()
    cas = prune(build_cascade(scene, db, paths, SynthesisConfig(pseudo=None)))
    sel = select_motions(cas, np.random.default_rng(1), SynthesisConfig(pseudo=None, samples_per_cycle=50))
    assert list(sel.node_choice) == [int(np.flatnonzero(m)[0]) for m in cas.masks]
    err = closure_errors(cas, sel.node_choice, sel.path)
    assert err[0, 1] == pytest.approx(3.0, abs=1e-9)
    assert err[0, 2] == pytest.approx(0.0, abs=1e-9)
    assert err[0, 3] == pytest.approx(1.3, abs=1e-9)
    assert err[0, 0] == pytest.approx(3.0 + 0.38 * 1.3, abs=1e-9)
    assert sel.closure[0] == pytest.approx(err[0])
    # placement from X at the origin: M along Ann's edge (1 m ahead, 1.3 s later), Y along Bob's
    # (Bob ends 1 m behind Ann's start, so Y's frame -- Ann's place in Y -- is 1 m further back)
    W, tau = place_nodes(cas, sel.node_choice, sel.path)
    assert W[0] == pytest.approx([0.0, 0.0, 0.0])
    assert W[1] == pytest.approx([0.0, 1.0, 0.0], abs=1e-9)
    assert W[2] == pytest.approx([0.0, -1.0, 0.0], abs=1e-9)
    assert tau == pytest.approx([0.0, 1.3, 1.3])


def test_impossible_spec_names_the_event_and_the_edge():
    db, _, scene = cycle_case()
    # Ann's bows cannot be left at all: nothing connects M to the kick.
    links = [("xa1", "m1"), ("xa2", "m2"), ("xa3", "m1"), ("xr1", "yr1"), ("xr2", "yr2"), ("xr3", "yr1")]
    cas = build_cascade(scene, db, fake_paths(db, links), SynthesisConfig(pseudo=None))
    with pytest.raises(SynthesisError) as err:
        prune(cas)
    msg = str(err.value)
    assert "event 'M'" in msg or "event 'Y'" in msg
    assert "Ann's edge M -> Y" in msg
    assert "impossible with this database" in msg


def test_event_without_matching_clips_is_a_clear_error():
    db, paths, _ = cycle_case()
    scene = scene_of([Event("X", "punch", ("Ann",), ("Bob",)), Event("J", "jump", ("Ann",))])
    with pytest.raises(SynthesisError, match=r"event 'J' \(jump, Ann\): the database has no clips of verb 'jump'"):
        build_cascade(scene, db, paths, SynthesisConfig(pseudo=None))


def test_group_formation_is_a_circle_facing_its_centre():
    clips = [("b1", "bow", "single"), ("b2", "bow", "single")]
    db = fake_db(clips, [], {})
    paths = fake_paths(db, [])
    scene = scene_of([Event("all", "bow", ("A", "B", "C", "D"))])
    cas = build_cascade(scene, db, paths, SynthesisConfig(pseudo=None, formation_spacing=1.2))
    nd = cas.nodes[0]
    assert nd.K == 2 ** 4 and nd.m == 4
    g = gr.to_ground(gr.Transform2D(nd.S.r[0], nd.S.p[0]))  # (4, 3)
    pts = g[:, :2]
    side = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
    assert side == pytest.approx([1.2] * 4)
    centre = pts.mean(axis=0)
    facing = np.stack([np.sin(g[:, 2]), np.cos(g[:, 2])], axis=1)  # (x, z) of heading
    to_centre = (centre - pts) / np.linalg.norm(centre - pts, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", facing, to_centre) == pytest.approx([1.0] * 4)
    assert g[0] == pytest.approx([0.0, 0.0, 0.0])


def test_group_clip_that_cannot_be_left_is_reported_with_the_character():
    clips = [("b1", "bow", "single"), ("b2", "bow", "single"), ("w1", "wave", "single")]
    db = fake_db(clips, [], {})
    paths = fake_paths(db, [("b1", "w1")])  # nothing leaves b2, and only b1 leads to the wave
    scene = scene_of([Event("all", "bow", ("A", "B")), Event("w", "wave", ("B",)), Event("w2", "wave", ("A",))])
    cas = build_cascade(scene, db, paths, SynthesisConfig(pseudo=None))
    assert cas.nodes[0].K == 1  # (b1, b1): b2 can never be left
    db2 = fake_db(clips, [], {})
    with pytest.raises(SynthesisError, match=r"none of the 2 'bow' clips A could play can be left towards event 'w2'"):
        build_cascade(scene, db2, fake_paths(db2, []), SynthesisConfig(pseudo=None))


# --------------------------------------------------------------------------- the real database

TRIO = """
name: trio
characters: [A, B, C]
events:
  - {id: hello, verb: bow, subjects: [A, B, C]}
  - {id: a1, verb: call, subjects: [A]}
  - {id: b1, verb: guide, subjects: [B]}
  - {id: c1, verb: wave, subjects: [C]}
  - {id: cheer, verb: raise_hands, subjects: [A, B, C]}
"""


@pytest.fixture(scope="module")
def real(real_database):
    return real_database


def _scene(real, source):
    from choreo.spec import Vocabulary, load_scene

    return load_scene(source, Vocabulary.from_database(real[0]))


#: three_people's event graph (10 events, 13 edges, 4 cycles) with verbs the default database
#: connects today: one punch pair (it needs idle bridge nodes), two-person group events.
THREE_PLAYABLE = """
name: three_playable
characters: [John, David, Mike]
events:
  - {id: bow_all, verb: bow, subjects: [John, David, Mike]}
  - {id: taunt, verb: call, subjects: [Mike]}
  - {id: jab, verb: punch, subjects: [Mike], objects: [John]}
  - {id: kick_back, verb: guide, subjects: [John, Mike]}
  - {id: stop_it, verb: guide, subjects: [David]}
  - {id: slash, verb: wave, subjects: [Mike, David]}
  - {id: knockdown, verb: jump, subjects: [David, Mike]}
  - {id: cheer, verb: raise_hands, subjects: [David]}
  - {id: leave, verb: bye, subjects: [John]}
  - {id: final_bow, verb: bow, subjects: [David]}
"""

#: Two-person verbs without objects: each subject plays the active half of a captured pair
#: alone (a punch in the air, two sparring kicks), beside a pair event.
IN_THE_AIR = """
name: in_the_air
characters: [Ann, Ben]
events:
  - {id: shadow, verb: punch, subjects: [Ann]}
  - {id: toss, verb: throw, subjects: [Ben]}
  - {id: greet, verb: bow, subjects: [Ann, Ben]}
  - {id: spar, verb: kick, subjects: [Ann, Ben]}
  - {id: jab, verb: punch, subjects: [Ben], objects: [Ann]}
"""

SCENES = {**{name: EXAMPLES / f"{name}.yaml" for name in ("three_people", "payback", "tournament", "movie")},
          "three_playable": THREE_PLAYABLE, "trio": TRIO, "in_the_air": IN_THE_AIR}


@pytest.fixture(scope="module", params=sorted(SCENES))
def generated(real, request, tmp_path_factory):
    """50 edited candidates of a real scene (1,000 samples a cycle), written and loaded back;
    every shipped example except the random fight, and two smaller scenes."""
    db, graph, paths = real
    scene = _scene(real, SCENES[request.param])
    config = SynthesisConfig(samples_per_cycle=1000)
    t = time.perf_counter()
    result = generate(scene, db, graph, paths, n=50, seed=7, config=config, workers=2)
    seconds = time.perf_counter() - t
    out = write(result, tmp_path_factory.mktemp(request.param))
    return scene, result, load(out), out, seconds


def test_every_scripted_event_happens_with_its_verb_roles_and_order(real, generated):
    db, _, paths = real
    scene, result, loaded, _, _ = generated
    for i in range(loaded.n):
        chars = rebuild_candidate(loaded, i, db, paths)
        for name in scene.characters:
            rc = chars[name]
            # the character's own events (its chain) in order; pseudo idle nodes may sit between
            ids = [eid for eid, _, _ in rc.clips]
            assert [x for x in ids if x in scene.chains[name]] == list(scene.chains[name])
            last = -1
            for eid, clip, off in rc.clips:
                ev = loaded.scene.event(eid)
                rec = db.clips[clip]
                assert rec["verb"] == ("idle" if ev.verb == "idle" else ev.verb)
                role = ev.role_of(name)
                assert rec["role"] == ("single" if role == "idle" else role)
                a, b = int(db.clip_start[clip]), int(db.clip_stop[clip])
                np.testing.assert_array_equal(rc.frames[off:off + b - a], np.arange(a, b))
                assert off > last
                last = off + (b - a) - 1
            assert rc.motion.n_frames > 0 and np.isfinite(rc.motion.root_positions).all()
        for v, ev in enumerate(loaded.scene.events):  # pairs: the two clips were paired in the database
            if ev.verb != "idle" and len(ev.participants) == 2 and ev.objects:
                a, r = (db.clips[int(c)]["id"] for c in loaded.node_clips[v][i])
                assert any(p["active"] == a and p["responsive"] == r for p in db.pairs)


def test_editing_removes_what_selection_left(generated):
    _, result, _, _, _ = generated
    before = np.array([m["closure"] for m in result.metrics])
    after = np.array([m["closure_edited"] for m in result.metrics])
    assert np.median(after) < 0.01 * np.median(before)
    assert all(m["residuals_after"]["eq7_time"]["max"] < 0.02 for m in result.metrics)


def test_editing_keeps_planted_feet_planted(generated):
    # editing closes metres of mismatch; characters must not glide to do it (measured at 1,000
    # samples a cycle: movie 6 %, payback 1.3 %, the rest under 0.5 % of planted foot-steps slide
    # faster than 0.3 m/s; 40 % and 25 % with the Laplacian alone)
    _, result, _, _, _ = generated
    share = np.array([m["foot_slide_share"] for m in result.metrics])
    speed = np.array([m["foot_slide"] for m in result.metrics])
    assert share.mean() < 0.15 and np.median(speed) < 0.2


def test_rebuilt_edited_trajectories_are_the_stored_edits(real, generated):
    db, _, paths = real
    _, result, loaded, _, _ = generated
    plain = rebuild_candidate(loaded, 3, db, paths, edited=False)
    edited = rebuild_candidate(loaded, 3, db, paths)
    C = len(loaded.scene.characters)
    for c, name in enumerate(loaded.scene.characters):
        lo, hi = loaded.edit_ptr[3 * C + c], loaded.edit_ptr[3 * C + c + 1]
        off = loaded.edit_offsets[lo:hi]
        np.testing.assert_allclose(edited[name].ground[:, :2] - plain[name].ground[:, :2], off[:, :2], atol=1e-5)
        np.testing.assert_allclose(edited[name].times - plain[name].times, loaded.edit_dt[lo:hi], atol=1e-5)


def test_more_samples_per_cycle_close_cycles_better(real):
    """Table 4's trend, measured: the mean closure error after selection falls with the number of
    samples per cycle (no editing needed to see it)."""
    db, _, paths = real
    scene = _scene(real, TRIO)
    config = SynthesisConfig()
    _, cas = pruned_cascade(scene, db, paths, config)
    means = {}
    for samples in (1, 100, 3000):
        errs = [select_motions(cas, np.random.default_rng(np.random.SeedSequence([5, samples, i])), config,
                               samples=samples).closure[:, 0].mean() for i in range(40)]
        means[samples] = float(np.mean(errs))
    assert means[100] < 0.5 * means[1]
    assert means[3000] < means[100]


def test_samples_beyond_one_pass_go_to_independent_passes_and_the_best_is_kept(real):
    """With more samples than ``pass_samples``, selection makes several passes over the cycles
    from the same generator and keeps the one whose Eq. 3 errors sum least: its first pass is
    the single pass of ``pass_samples`` samples, so asking for more never closes worse."""
    db, _, paths = real
    scene = _scene(real, THREE_PLAYABLE)
    config = SynthesisConfig(pass_samples=200)
    _, cas = pruned_cascade(scene, db, paths, config)
    gains = []
    for i in range(6):
        passes = np.random.default_rng(i)
        singles = [select_motions(cas, passes, config, samples=200) for _ in range(3)]
        sel = select_motions(cas, np.random.default_rng(i), config, samples=600)
        totals = [s.closure[:, 0].sum() for s in singles]
        best = singles[int(np.argmin(totals))]
        np.testing.assert_array_equal(sel.node_choice, best.node_choice)
        np.testing.assert_array_equal(sel.path, best.path)
        np.testing.assert_array_equal(sel.closure, best.closure)
        assert sel.closure[:, 0].sum() <= totals[0]
        gains.append(totals[0] - sel.closure[:, 0].sum())
    assert max(gains) > 0  # the later passes do win sometimes
    # an uneven split: 201 samples in two passes of 101 and 100, drawn one after the other
    passes = np.random.default_rng(9)
    a, b = select_motions(cas, passes, config, samples=101), select_motions(cas, passes, config, samples=100)
    sel = select_motions(cas, np.random.default_rng(9), config, samples=201)
    best = a if a.closure[:, 0].sum() <= b.closure[:, 0].sum() else b
    np.testing.assert_array_equal(sel.node_choice, best.node_choice)
    with pytest.raises(ValueError, match="pass_samples"):
        SynthesisConfig(pass_samples=0)


def test_a_pass_that_fails_is_skipped_and_only_all_failing_raises(real, monkeypatch):
    import choreo.synthesis as synthesis

    db, _, paths = real
    scene = _scene(real, THREE_PLAYABLE)
    config = SynthesisConfig(pass_samples=100)
    _, cas = pruned_cascade(scene, db, paths, config)
    real_pass, calls, fail = synthesis._select_pass, [], {1}  # the 1-based passes that fail

    def flaky(cascade, rng, cfg, N, timing):
        calls.append(N)
        if len(calls) in fail:
            raise SynthesisError(f"pass {len(calls)} failed")
        return real_pass(cascade, rng, cfg, N, timing)

    monkeypatch.setattr(synthesis, "_select_pass", flaky)
    sel = select_motions(cas, np.random.default_rng(4), config, samples=300)
    assert calls == [100, 100, 100] and np.isfinite(sel.closure).all()
    calls.clear()
    fail.update({2, 3})
    with pytest.raises(SynthesisError, match="pass 3 failed"):
        select_motions(cas, np.random.default_rng(4), config, samples=300)


@pytest.mark.parametrize("name", ["three_people", "payback", "tournament"])
def test_compiled_re_pruning_keeps_exactly_the_arc_consistent_candidates(real, name):
    """Selection's re-pruning (the compiled AC-3 of ``_fix``) against the numpy one pruning uses:
    after deciding random nodes of a real cascade (its masks randomly thinned too), the same
    candidates survive at every node, or both find a node left without any; unchanged masks
    keep their identity (the sampler's tables are cached by it)."""
    import choreo.synthesis as synthesis

    db, _, paths = real
    scene = _scene(real, EXAMPLES / f"{name}.yaml")
    _, cas = pruned_cascade(scene, db, paths, SynthesisConfig())
    rng = np.random.default_rng(11)
    V = cas.graph.n_nodes
    outcomes = set()
    for trial in range(80):
        keep = (1.0, 0.7, 0.3, 0.1)[trial // 20]  # share of each node's candidates kept (its first always)
        base = [m & (rng.random(len(m)) < keep) | (m & (np.cumsum(m) == 1)) for m in cas.masks]
        nodes = sorted(rng.choice(V, size=int(rng.integers(1, 4)), replace=False).tolist())
        choice = np.full(V, -1, np.int64)
        for n in nodes:
            choice[n] = rng.choice(np.flatnonzero(base[n]))
        expected = list(base)
        for n in nodes:
            expected[n] = np.zeros_like(base[n])
            expected[n][choice[n]] = True
        killer = synthesis._arc_consistency(cas, expected, start=nodes)
        got = list(base)
        try:
            synthesis._fix(cas, got, choice, nodes)
        except synthesis._Failed:
            assert killer is not None
            outcomes.add("emptied")
            continue
        assert killer is None
        outcomes.add("kept")
        for n in range(V):
            np.testing.assert_array_equal(got[n], expected[n])
            if n not in nodes and np.array_equal(got[n], base[n]):
                assert got[n] is base[n]
    assert outcomes == {"kept", "emptied"}


def test_assembled_trajectories_close_exactly_as_sampled(real):
    """The node-frame closure of the sampler is what the assembled characters really do."""
    db, graph, paths = real
    from choreo.synthesis import assemble_candidate, track_closure

    scene = _scene(real, THREE_PLAYABLE)  # 4 cycles, relays, backward steps, a pair, bridges
    config = SynthesisConfig(samples_per_cycle=500, run_editing=False, positions=False)
    _, cas = pruned_cascade(scene, db, paths, config)
    for i in range(3):
        sel = select_motions(cas, np.random.default_rng(i), config)
        cand = assemble_candidate(db, graph, paths, cas, sel, config)
        measured = track_closure(cas, sel.node_choice, cand.plans, [t.ground for t in cand.tracks],
                                 [t.times for t in cand.tracks])
        np.testing.assert_allclose(measured, sel.closure, atol=1e-5)


def test_same_seed_same_bytes_and_candidates_do_not_depend_on_n(real, tmp_path):
    db, graph, paths = real
    scene = _scene(real, TRIO)
    config = SynthesisConfig(samples_per_cycle=300)
    a = write(generate(scene, db, graph, paths, n=4, seed=11, config=config), tmp_path / "a")
    b = write(generate(scene, db, graph, paths, n=4, seed=11, config=config), tmp_path / "b")
    for name in ("candidates.npz", "summary.json"):
        assert hashlib.sha256((a / name).read_bytes()).digest() == hashlib.sha256((b / name).read_bytes()).digest()
    few = load(write(generate(scene, db, graph, paths, n=2, seed=11, config=config), tmp_path / "c"))
    full = load(a)
    np.testing.assert_array_equal(few.node_choice, full.node_choice[:2])
    np.testing.assert_array_equal(few.path, full.path[:2])
    other = load(write(generate(scene, db, graph, paths, n=2, seed=12, config=config), tmp_path / "d"))
    assert not np.array_equal(other.path, full.path[:2])



_SIGNATURES_AFTER_GENERATE = """
import sys
from numba.core.registry import CPUDispatcher
from choreo import config, kernels
from choreo.database import load_or_build
from choreo.preprocess import load_or_build as preprocess
from choreo.spec import Vocabulary, load_scene
from choreo.synthesis import SynthesisConfig, generate

def signatures():
    return {n: len(f.signatures) for n, f in vars(kernels).items() if isinstance(f, CPUDispatcher)}

db, _ = load_or_build(config.data_path(), config.cache_path())
pre = preprocess(db, config.cache_path())
kernels.warm_up()
before = signatures()
for name in sys.argv[1:]:
    scene = load_scene(name, Vocabulary.from_database(db))
    generate(scene, db, pre.graph, pre.paths, n=2, seed=0, config=SynthesisConfig(samples_per_cycle=200), workers=1)
print({n: (before[n], k) for n, k in signatures().items() if k != before[n]})
"""


def test_warm_up_compiles_every_kernel_signature_generation_uses(real):
    # generate loads the compiled loops once before it forks (kernels.warm_up); a signature it
    # left out would be compiled again by every worker.  A fresh process: this one's other tests
    # compile signatures of their own
    import subprocess
    import sys

    names = [str(SCENES[n]) for n in ("three_people", "tournament")]
    done = subprocess.run([sys.executable, "-c", _SIGNATURES_AFTER_GENERATE, *names], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "{}", f"compiled after warm_up (signatures before, after): {done.stdout}"


def test_candidates_do_not_depend_on_the_number_of_workers(real, tmp_path):
    db, graph, paths = real
    scene = _scene(real, TRIO)
    config = SynthesisConfig(samples_per_cycle=300)
    one = generate(scene, db, graph, paths, n=5, seed=4, config=config, workers=1)
    two = generate(scene, db, graph, paths, n=5, seed=4, config=config, workers=2)
    a, b = write(one, tmp_path / "one"), write(two, tmp_path / "two")
    assert hashlib.sha256((a / "candidates.npz").read_bytes()).digest() == \
        hashlib.sha256((b / "candidates.npz").read_bytes()).digest()
    assert one.metrics == two.metrics
    assert two.info["workers"] == 2 and one.info["workers"] == 1
    with pytest.raises(ValueError, match="workers"):
        generate(scene, db, graph, paths, n=2, seed=4, config=config, workers=0)


def test_a_worker_error_or_death_stops_generate_with_a_clear_error(real, monkeypatch):
    # workers are forked, so a patched _candidate is theirs too
    db, graph, paths = real
    scene = _scene(real, TRIO)
    config = SynthesisConfig(samples_per_cycle=200)
    real_candidate = synthesis._candidate

    def failing(ctx, i):
        if i == 7:
            raise SynthesisError("candidate 7 failed")
        return real_candidate(ctx, i)

    monkeypatch.setattr(synthesis, "_candidate", failing)
    with pytest.raises(SynthesisError, match="candidate 7 failed"):
        generate(scene, db, graph, paths, n=12, seed=4, config=config, workers=2)

    def dying(ctx, i):
        if i == 7:
            os._exit(3)  # as if the kernel had killed it for memory
        return real_candidate(ctx, i)

    monkeypatch.setattr(synthesis, "_candidate", dying)
    with pytest.raises(RuntimeError, match=r"worker stopped \(exit code 3\)"):
        generate(scene, db, graph, paths, n=12, seed=4, config=config, workers=2)
    seen = []
    monkeypatch.setattr(synthesis, "_candidate", real_candidate)
    result = generate(scene, db, graph, paths, n=12, seed=4, config=config, workers=2,
                      progress=lambda done, total, what: seen.append(done))
    assert result.n == 12 and seen == sorted(seen) and seen[-1] == 12

def test_idle_bridge_connects_events_without_a_direct_path():
    # The bow can only be left into the idle clip, and the wave only entered from it: one idle
    # bridge node (a pseudo event) goes between them, and the scene becomes possible.
    clips = [("b1", "bow", "single"), ("w1", "wave", "single"), ("i1", "idle", "single")]
    db = fake_db(clips, [], {})
    paths = fake_paths(db, [("b1", "i1"), ("i1", "w1")])
    scene = scene_of([Event("b", "bow", ("A",)), Event("w", "wave", ("A",))])
    with pytest.raises(SynthesisError, match="Ann|A's"):
        prune(build_cascade(scene, db, paths, SynthesisConfig(pseudo=None)))
    full, cas = pruned_cascade(scene, db, paths, SynthesisConfig())
    assert full.chains["A"] == ("b", "A.bridge1", "w")
    assert full.event("A.bridge1").pseudo and full.event("A.bridge1").verb == "idle"
    assert [int(m.sum()) for m in cas.masks] == [1, 1, 1]


def test_groups_that_never_interact_are_placed_apart(real):
    # two pairs that never meet: each is its own tree of the placement forest, rooted at the
    # world origin; they are set side by side, group_spacing apart, and never collide
    from choreo.synthesis import assemble_candidate

    db, graph, paths = real
    scene = _scene(real, """
name: two_groups
characters: [A, B, C, D]
events:
  - {verb: shake_hands, subjects: [A, B]}
  - {verb: punch, subjects: [C], objects: [D]}
  - {verb: wave, subjects: [A]}
  - {verb: kick, subjects: [D], objects: [C]}
""")
    config = SynthesisConfig(samples_per_cycle=200)
    full, cascade = pruned_cascade(scene, db, paths, config, np.random.SeedSequence(3))
    group = {"A": 0, "B": 0, "C": 1, "D": 1}
    for seed in range(5):
        sel = select_motions(cascade, np.random.default_rng(seed), config)
        cand = assemble_candidate(db, graph, paths, cascade, sel, config)
        res = cand.edited
        names = [t.name for t in cand.tracks]
        assert not any(group[names[p.i]] != group[names[p.j]] for p in res.interpenetrations)
        xs = {g: np.concatenate([res.ground[c][:, 0] for c, n in enumerate(names) if group[n] == g]) for g in (0, 1)}
        assert xs[1].min() - xs[0].max() > 1.0  # side by side along +X (2 m between footprints)


def test_contact_poses_stay_as_captured_so_punches_land(real):
    # a contact 5 frames into a clip lay inside the 8-frame blend from the transition before it:
    # its pose was blended, Eq. 6 and Eq. 8 then disagreed and ~40 % of these candidates ended
    # with fists 0.13-0.19 m off target; assembly now fades such a blend out before the contact
    db, graph, paths = real
    events = "".join(f"  - {{verb: punch, subjects: [{a}], objects: [{b}]}}\n"
                      for a, b in [("X", "Y"), ("Y", "X")] * 4)
    scene = _scene(real, f"name: chain\ncharacters: [X, Y]\nevents:\n{events}")
    result = generate(scene, db, graph, paths, n=16, seed=1, config=SynthesisConfig(samples_per_cycle=1000), workers=2)
    worst = max(m["residuals_after"]["eq8_distance"]["max"] for m in result.metrics)
    assert worst < 0.005
