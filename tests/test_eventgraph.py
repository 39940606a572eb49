"""Event graph, cycle basis, cycle ordering and pseudo event nodes (paper §3–4).

Hand-made graphs whose answers are worked out in the comments, plus property tests over
random event graphs (hypothesis).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from choreo.eventgraph import (
    EventGraph, PseudoNodeConfig, fundamental_cycles, insert_pseudo_nodes, order_cycles, plan_pseudo_nodes,
)
from choreo.spec import Event, Scene, check_spec, scene_to_yaml

EXACT = PseudoNodeConfig(max_extra_nodes=0)


# --------------------------------------------------------------------------- helpers


def make_scene(events: list[tuple[str, str, tuple[str, ...], tuple[str, ...]]], name: str = "test") -> Scene:
    """Scene from ``(id, verb, subjects, objects)``; chains follow the event order."""
    evs = tuple(Event(i, v, tuple(s), tuple(o)) for i, v, s, o in events)
    characters = tuple(dict.fromkeys(c for e in evs for c in e.participants))
    chains = {c: tuple(e.id for e in evs if c in e.participants) for c in characters}
    return Scene(name, characters, evs, chains)


def bridges_by_brute_force(g: EventGraph) -> set[int]:
    """Edges whose removal adds a connected component."""
    def n_comp(keep):
        m = sparse.coo_matrix((np.ones(int(keep.sum())), (g.edge_from[keep], g.edge_to[keep])),
                              shape=(g.n_nodes, g.n_nodes))
        return connected_components(m, directed=False)[0]
    full = n_comp(np.ones(g.n_edges, bool))
    out = set()
    for e in range(g.n_edges):
        keep = np.ones(g.n_edges, bool)
        keep[e] = False
        if n_comp(keep) > full:
            out.add(e)
    return out


def gf2_rank(vectors: list[int]) -> int:
    basis: dict[int, int] = {}
    for v in vectors:
        while v:
            top = v.bit_length() - 1
            if top not in basis:
                basis[top] = v
                break
            v ^= basis[top]
    return len(basis)


def assert_valid_walk(g: EventGraph, walk) -> None:
    """A closed, simple walk whose steps agree with the graph's edges."""
    assert walk.steps and walk.steps[0].node_from == walk.start == walk.steps[-1].node_to
    nodes = walk.nodes
    assert len(set(nodes[:-1])) == len(nodes) - 1, "a cycle visits each node once"
    edges = [s.edge for s in walk.steps]
    assert len(set(edges)) == len(edges)
    for prev, s in zip(walk.steps, walk.steps[1:]):
        assert prev.node_to == s.node_from
    for s in walk.steps:
        a, b = int(g.edge_from[s.edge]), int(g.edge_to[s.edge])
        assert (s.node_from, s.node_to) == ((a, b) if s.forward else (b, a))
        assert s.character == g.edge_character[s.edge]


def assert_valid_order(g: EventGraph, order) -> None:
    """Every invariant the motion selection relies on."""
    assert len(order.cycles) == g.cycle_rank
    decided_e: set[int] = set()
    decided_n: set[int] = set()
    seen_components: set[int] = set()
    for cyc in order.cycles:
        w = cyc.walk
        assert_valid_walk(g, w)
        edges = [s.edge for s in w.steps]
        assert sorted(edges) == sorted(cyc.free_edges + cyc.fixed_edges)
        assert cyc.free_edges, "a visited cycle keeps a free path"
        assert not set(cyc.free_edges) & decided_e
        assert set(cyc.fixed_edges) <= decided_e
        assert not set(cyc.free_nodes) & decided_n
        assert set(cyc.fixed_nodes) <= decided_n
        assert set(w.nodes) == set(cyc.free_nodes) | set(cyc.fixed_nodes)
        if cyc.component not in seen_components:  # the first cycle of a component: all free
            seen_components.add(cyc.component)
            assert not cyc.fixed_edges and set(cyc.free_nodes) == set(w.nodes)
        else:
            # The walk takes its ear first: free edges are the first steps, their inner nodes free.
            k = len(cyc.free_edges)
            assert sorted(edges[:k]) == sorted(cyc.free_edges)
            assert sorted(w.nodes[1:k]) == sorted(cyc.free_nodes)
            assert w.nodes[0] in decided_n and w.nodes[k] in decided_n
        decided_e |= set(edges)
        decided_n |= set(w.nodes)
    assert decided_e == set(range(g.n_edges)) - set(order.tree_edges), "every edge on a cycle is decided"
    assert set(order.tree_edges) == bridges_by_brute_force(g)
    assert set(order.tree_nodes) == set(range(g.n_nodes)) - decided_n
    vectors = [sum(1 << s.edge for s in c.walk.steps) for c in order.cycles]
    assert gf2_rank(vectors) == len(vectors), "the cycles are independent: a basis"


def steps(walk) -> list[tuple[int, bool]]:
    return [(s.edge, s.forward) for s in walk.steps]


# --------------------------------------------------------------------------- hand-made graphs


def test_triangle_one_cycle():
    # Three characters, three two-person events: A-B, B-C, C-A.
    scene = make_scene([("ab", "shake_hands", ("A", "B"), ()), ("bc", "punch", ("B",), ("C",)),
                        ("ca", "punch", ("C",), ("A",))])
    g = EventGraph.from_scene(scene)
    assert g.events == ("ab", "bc", "ca") and g.characters == ("A", "B", "C")
    # Edges in character order: A ab->ca (0), B ab->bc (1), C bc->ca (2).
    assert g.edge_character.tolist() == [0, 1, 2]
    assert g.edge_from.tolist() == [0, 0, 1] and g.edge_to.tolist() == [2, 1, 2]
    assert (g.n_nodes, g.n_edges, g.n_components, g.cycle_rank) == (3, 3, 1, 1)
    order = order_cycles(g)
    assert_valid_order(g, order)
    (cyc,) = order.cycles
    # Start at ab, its lower edge (A's, forwards) to ca, then C's backwards to bc, B's backwards.
    assert cyc.walk.start == 0 and steps(cyc.walk) == [(0, True), (2, False), (1, False)]
    assert cyc.walk.sides == (1, 2)
    assert cyc.walk.signs.tolist() == [1, -1, -1] and cyc.walk.edges.tolist() == [0, 2, 1]
    # Relays: at ca from A to C, at bc from C to B, back at ab from B to A.
    assert cyc.walk.relays() == ((2, 0, 2), (1, 2, 1), (0, 1, 0))
    assert cyc.free_edges == (0, 1, 2) and cyc.fixed_edges == () and cyc.free_nodes == (0, 1, 2)
    assert order.tree_edges == () and order.tree_nodes == ()
    nxg = g.to_networkx()
    assert nxg.number_of_edges() == 3 and nxg.nodes[0]["participants"] == ("A", "B")
    assert nxg.edges[0, 2, 0]["character"] == "A"


def test_triangle_pseudo_nodes():
    scene = make_scene([("ab", "shake_hands", ("A", "B"), ()), ("bc", "punch", ("B",), ("C",)),
                        ("ca", "punch", ("C",), ("A",))])
    g = EventGraph.from_scene(scene)
    # Slots: ab 0, bc 1, ca 2.  A's edge ab->ca skips bc: a gap of one slot.  C starts at slot 1,
    # B ends at slot 2 of a scene 3 slots long: one pad each.
    exact = plan_pseudo_nodes(g, EXACT)
    assert exact.start.tolist() == [0, 1, 2] and exact.scene_end == 3
    assert exact.edge_nodes.tolist() == [1, 0, 0]
    assert exact.start_pad.tolist() == [0, 0, 1] and exact.end_pad.tolist() == [0, 1, 0]
    assert exact.total == 3
    # With the default, one connecting path may stand in for one event: only the pads remain.
    loose = plan_pseudo_nodes(g)
    assert loose.edge_nodes.tolist() == [0, 0, 0] and loose.total == 2
    assert plan_pseudo_nodes(g, PseudoNodeConfig(max_extra_nodes=0, pad_ends=False)).total == 1

    new = insert_pseudo_nodes(scene, EXACT)
    assert isinstance(new, Scene) and scene.chains["A"] == ("ab", "ca"), "the input is not changed"
    assert new.chains["A"] == ("ab", "A.idle1", "ca")
    assert new.chains["B"] == ("ab", "bc", "B.idle1")
    assert new.chains["C"] == ("C.idle1", "bc", "ca")
    assert [e.id for e in new.events] == ["ab", "C.idle1", "bc", "B.idle1", "A.idle1", "ca"]
    idle = new.event("A.idle1")
    assert idle.verb == "idle" and idle.pseudo and idle.participants == ("A",) and idle.roles == ("idle",)
    # The padded scene is a valid spec: its YAML reads back to the same scene.
    yaml_text = scene_to_yaml(new)
    assert "{id: A.idle1, verb: idle, subjects: [A], pseudo: true}" in yaml_text
    back, problems = check_spec(yaml_text, {"shake_hands": {"active": 1}, "punch": {"active": 1, "responsive": 1}})
    assert problems == [] and back == new
    g2 = EventGraph.from_scene(new)
    assert g2.pseudo.sum() == 3 and g2.cycle_rank == 1
    (cyc,) = order_cycles(g2).cycles
    assert cyc.walk.sides == (2, 2), "both sides of the cycle now have two steps"
    assert plan_pseudo_nodes(g2, EXACT).total == 0


def test_figure3_john_and_david():
    # Paper Figure 3: John n1 n2 n3 n5, David n1 n4 n5; n2 and n3 are two-person events with
    # partners who appear once (Mike, Tom).  One cycle, John's side 3 steps, David's 2.
    scene = make_scene([("n1", "shake_hands", ("John", "David"), ()), ("n2", "punch", ("John",), ("Mike",)),
                        ("n3", "kick", ("John",), ("Tom",)), ("n4", "wave", ("David",), ()),
                        ("n5", "punch", ("David",), ("John",))])
    g = EventGraph.from_scene(scene)
    assert g.characters == ("John", "David", "Mike", "Tom")
    assert (g.n_edges, g.cycle_rank) == (5, 1)
    order = order_cycles(g)
    assert_valid_order(g, order)
    (cyc,) = order.cycles
    # John's edges 0 (n1->n2), 1 (n2->n3), 2 (n3->n5); David's 3 (n1->n4), 4 (n4->n5).
    assert steps(cyc.walk) == [(0, True), (1, True), (2, True), (4, False), (3, False)]
    assert cyc.walk.nodes == (0, 1, 2, 4, 3, 0)
    assert cyc.walk.relays() == ((4, 0, 1), (0, 1, 0))
    # Slots n1 0, n2 1, n3 2, n5 3; David's n4 at 1 or 2 leaves one empty slot on his side.
    # Mike (in n2 only): 1 slot before, 2 after; Tom (n3): 2 before, 1 after.
    exact = plan_pseudo_nodes(g, EXACT)
    assert exact.edge_nodes[:3].sum() == 0 and exact.edge_nodes[3:].sum() == 1
    assert exact.start_pad.tolist() == [0, 0, 1, 2] and exact.end_pad.tolist() == [0, 0, 2, 1]
    assert exact.total == 7
    # One path may stand in for one event (P = 1 slot, pad capacity P + I = 2 slots).
    loose = plan_pseudo_nodes(g)
    assert loose.edge_nodes.sum() == 0 and loose.start_pad.tolist() == [0, 0, 1, 1]
    assert loose.end_pad.tolist() == [0, 0, 1, 1]
    assert plan_pseudo_nodes(g, PseudoNodeConfig(max_extra_nodes=0, pad_ends=False)).total == 1


def test_figure5_relay_backwards_cycle():
    # Paper Figure 5 / Eq. 4-5: no two forward paths share their ends, yet a generalized cycle
    # exists.  X: n1->n2, Y: n1->n4, Z: n3->n2, W: n3->n4.
    g = EventGraph.from_chains({"X": ["n1", "n2"], "Y": ["n1", "n4"], "Z": ["n3", "n2"], "W": ["n3", "n4"]},
                               events=["n1", "n2", "n3", "n4"])
    assert g.cycle_rank == 1
    order = order_cycles(g)
    assert_valid_order(g, order)
    (cyc,) = order.cycles
    # Eq. 4: T_{1,2} (T_{3,2})^-1 T_{3,4} (T_{1,4})^-1 -- forwards, backwards, forwards, backwards.
    assert cyc.walk.start == 0
    assert steps(cyc.walk) == [(0, True), (2, False), (3, True), (1, False)]
    assert cyc.walk.signs.tolist() == [1, -1, 1, -1]  # Eq. 5: t12 - t32 + t34 - t14 = 0
    # Each node is a relay: X->Z at n2, Z->W at n3, W->Y at n4, Y->X at n1.
    assert cyc.walk.relays() == ((1, 0, 2), (2, 2, 3), (3, 3, 1), (0, 1, 0))
    # Both sides have two steps and every character is there from slot 0 to 2: nothing to add.
    assert plan_pseudo_nodes(g, EXACT).total == 0


def test_two_nested_cycles():
    # s and t are three-person events (A, B, C); between them A does a1, B nothing, C c1, c2:
    # three paths s-t of 2, 1 and 3 edges (a theta): two independent cycles.
    scene = make_scene([("s", "bow", ("A", "B", "C"), ()), ("a1", "wave", ("A",), ()), ("c1", "jump", ("C",), ()),
                        ("c2", "wave", ("C",), ()), ("t", "bow", ("A", "B", "C"), ())])
    g = EventGraph.from_scene(scene)
    # Edges: A s->a1 (0), a1->t (1); B s->t (2); C s->c1 (3), c1->c2 (4), c2->t (5).
    assert (g.n_nodes, g.n_edges, g.cycle_rank) == (5, 6, 2)
    assert g.degree().tolist() == [3, 2, 2, 2, 3]
    order = order_cycles(g)
    assert_valid_order(g, order)
    # Removal: A's path (alternative: B's single edge, length 1, ear of 2) beats C's (alt 1, ear
    # of 3) and B's (alt 2).  Left: B + C, visited first; then A's path closed by B's edge.
    first, second = order.cycles
    assert first.free_edges == (2, 3, 4, 5) and first.fixed_edges == ()
    assert steps(first.walk) == [(2, True), (5, False), (4, False), (3, False)]
    assert second.free_edges == (0, 1) and second.free_nodes == (1,) and second.fixed_edges == (2,)
    assert second.fixed_nodes == (0, 4)
    assert steps(second.walk) == [(0, True), (1, True), (2, False)]
    # Sides: B 1 step vs C 3: two pseudo nodes on B's edge make both cycles balanced.
    plan = plan_pseudo_nodes(g, EXACT)
    assert plan.edge_nodes.tolist() == [0, 1, 2, 0, 0, 0] and plan.total == 3
    new = insert_pseudo_nodes(g, EXACT)
    assert isinstance(new, EventGraph) and new.n_nodes == 8 and new.cycle_rank == 2
    assert all(c.walk.sides[0] == c.walk.sides[1] for c in order_cycles(new).cycles)


def test_two_people_meeting_twice_in_a_row():
    # A and B shake hands then A punches B: two parallel edges form a 2-edge cycle.
    scene = make_scene([("x", "shake_hands", ("A", "B"), ()), ("y", "punch", ("A",), ("B",))])
    g = EventGraph.from_scene(scene)
    assert (g.n_edges, g.cycle_rank) == (2, 1)
    order = order_cycles(g)
    assert_valid_order(g, order)
    (cyc,) = order.cycles
    assert steps(cyc.walk) == [(0, True), (1, False)]
    assert cyc.walk.relays() == ((1, 0, 1), (0, 1, 0))
    (fc,) = fundamental_cycles(g)
    assert steps(fc) == [(1, True), (0, False)]
    assert plan_pseudo_nodes(g, EXACT).total == 0


def test_three_person_event_between_two_double_edges():
    # x (A, B), m (A, B, C), y (B, C): A and B go x->m, B and C go m->y.  Node m has degree 4;
    # two 2-edge cycles meet only at m (a cut vertex): closed ears.
    scene = make_scene([("x", "shake_hands", ("A", "B"), ()), ("m", "bow", ("A", "B", "C"), ()),
                        ("y", "punch", ("C",), ("B",))])
    g = EventGraph.from_scene(scene)
    # Edges: A x->m (0); B x->m (1), m->y (2); C m->y (3).
    assert g.degree().tolist() == [2, 4, 2] and g.cycle_rank == 2
    order = order_cycles(g)
    assert_valid_order(g, order)
    base, ear = order.cycles
    # Both closed ears tie (alternative 0, 2 edges); the lower edge id goes first, so is visited last.
    assert base.free_edges == (2, 3) and steps(base.walk) == [(2, True), (3, False)] and base.walk.start == 1
    assert ear.free_edges == (0, 1) and ear.fixed_edges == () and ear.fixed_nodes == (1,)
    assert ear.walk.start == 1 and steps(ear.walk) == [(0, False), (1, True)]


def test_two_edge_cut_is_never_split():
    # Three characters go a->L, two go L->R, three go R->b (characters listed so that the L->R
    # edges have the lowest ids).  Every edge is a one-edge path with an alternative of length 1;
    # the paper's rule "an alternative path exists" would allow removing L->R edge 0 first, which
    # strands edge 1 as a bridge.  The two L->R edges must close a cycle together.
    chains = {"D": ["L", "R"], "E": ["L", "R"], "A": ["a", "L"], "B": ["a", "L"], "C": ["a", "L"],
              "F": ["R", "b"], "G": ["R", "b"], "H": ["R", "b"]}
    g = EventGraph.from_chains(chains, events=["a", "L", "R", "b"])
    assert g.cycle_rank == 5
    order = order_cycles(g)
    assert_valid_order(g, order)
    (cut,) = [c for c in order.cycles if 0 in c.edges]
    assert cut.edges == (0, 1)


def test_components_trees_and_a_lone_character():
    # Component 1: A and B meet twice, then A goes on alone (a tree edge hanging off the cycle).
    # Component 2: C alone, three events (a path: no cycle).  Component 3: D's single event.
    g = EventGraph.from_chains({"A": ["p", "q", "r"], "B": ["p", "q"], "C": ["c1", "c2", "c3"], "D": ["d"]})
    assert g.n_components == 3 and g.component.tolist() == [0, 0, 0, 1, 1, 1, 2]
    assert g.cycle_rank == 5 - 7 + 3 == 1
    order = order_cycles(g)
    assert_valid_order(g, order)
    assert order.tree_edges == (1, 3, 4) and order.tree_nodes == (2, 3, 4, 5, 6)
    roots, st_ = order.placement()
    assert roots == (0, 3, 6)
    reached = set(roots)
    for s in st_:
        assert s.node_from in reached and s.node_to not in reached
        reached.add(s.node_to)
    assert reached == set(range(g.n_nodes))
    alone = EventGraph.from_chains({"A": ["e1", "e2", "e3"]})
    assert alone.cycle_rank == 0 and order_cycles(alone).cycles == ()
    assert plan_pseudo_nodes(alone, EXACT).total == 0


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"chains\['A'\]\[1\]: unknown event 'zz'"):
        EventGraph.from_chains({"A": ["e1", "zz"]}, events=["e1"])
    with pytest.raises(ValueError, match="lists event 'e1' twice"):
        EventGraph.from_chains({"A": ["e1", "e2", "e1"]})
    scene = make_scene([("ab", "shake_hands", ("A", "B"), ())])
    broken = Scene("s", scene.characters, scene.events, {"A": ("ab",), "B": ()})
    with pytest.raises(ValueError, match="'ab': participant 'B' does not have it in its chain"):
        EventGraph.from_scene(broken)
    # A before B for one character, B before A for another: no time line exists.
    loop = EventGraph.from_chains({"A": ["x", "y"], "B": ["y", "x"]})
    assert len(order_cycles(loop).cycles) == 1  # the cycle analysis does not care about time
    with pytest.raises(ValueError, match="contradict each other.*x -> y -> x|contradict each other.*y -> x -> y"):
        plan_pseudo_nodes(loop)
    with pytest.raises(ValueError, match=r"durations lacks events \['y'\]"):
        plan_pseudo_nodes(EventGraph.from_chains({"A": ["x", "y"]}), durations={"x": 1.0})
    with pytest.raises(ValueError, match="max_extra_nodes"):
        PseudoNodeConfig(max_extra_nodes=-1)


def test_duration_mode():
    # Figure 3 with expected durations (s).  John: n1 2, n2 3, n3 3, then n5; David: n1, n4 1,
    # n5.  With paths of 0..4 s John's side needs at least 6 s between n1's end and n5's start;
    # David's side spans it with two paths and n4: up to 4 + 1 + 4 = 9 s.  No pseudo node.
    g = EventGraph.from_chains({"John": ["n1", "n2", "n3", "n5"], "David": ["n1", "n4", "n5"]},
                               events=["n1", "n2", "n3", "n4", "n5"])
    d = {"n1": 2.0, "n2": 3.0, "n3": 3.0, "n4": 1.0, "n5": 2.0}
    plan = plan_pseudo_nodes(g, durations=d)
    assert plan.unit == "s" and plan.total == 0
    # Long events on John's side (10 s each): 20 s to span, David's side bridges 9 s; one idle
    # event adds a path and an idle clip, 4 + 2 = 6 s: two are needed (9 + 12 >= 20).
    d_long = dict(d, n2=10.0, n3=10.0)
    plan = plan_pseudo_nodes(g, durations=d_long)
    assert plan.edge_nodes[:3].sum() == 0 and plan.edge_nodes[3:].sum() == 2 and plan.total == 2
    assert plan.start[4] - plan.start[0] - 2.0 >= 20.0 - 1e-9
    new = insert_pseudo_nodes(g, durations=d_long)
    assert new.pseudo.sum() == 2
    # Planning the result again (the inserted idle events last 0..idle_duration) adds nothing.
    assert plan_pseudo_nodes(new, durations=d_long).total == 0


# --------------------------------------------------------------------------- random graphs


@st.composite
def event_graphs(draw, max_characters: int = 6, max_events: int = 14) -> EventGraph:
    """Random characters, random events of 1-3 participants, chains from the event order."""
    n_chars = draw(st.integers(1, max_characters))
    n_events = draw(st.integers(1, max_events))
    chains: dict[str, list[str]] = {f"c{i}": [] for i in range(n_chars)}
    events = []
    for k in range(n_events):
        size = draw(st.integers(1, min(3, n_chars)))
        who = draw(st.lists(st.integers(0, n_chars - 1), min_size=size, max_size=size, unique=True))
        events.append(f"e{k}")
        for c in who:
            chains[f"c{c}"].append(f"e{k}")
    return EventGraph.from_chains(chains, events=events)


@st.composite
def multigraphs(draw) -> EventGraph:
    """Arbitrary undirected multigraphs: each edge is a character with a two-event chain, so
    directions are arbitrary and every relay/backwards pattern occurs."""
    n = draw(st.integers(2, 9))
    pairs = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda p: p[0] != p[1]),
                          min_size=1, max_size=16))
    chains = {f"c{i}": [f"n{a}", f"n{b}"] for i, (a, b) in enumerate(pairs)}
    return EventGraph.from_chains(chains, events=[f"n{i}" for i in range(n)])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(event_graphs())
def test_ordering_invariants_on_random_event_graphs(g):
    assert_valid_order(g, order_cycles(g))
    fc = fundamental_cycles(g)
    assert len(fc) == g.cycle_rank
    for w in fc:
        assert_valid_walk(g, w)
    assert gf2_rank([sum(1 << s.edge for s in w.steps) for w in fc]) == len(fc)


@settings(max_examples=300, deadline=None)
@given(multigraphs())
def test_ordering_invariants_on_random_multigraphs(g):
    assert_valid_order(g, order_cycles(g))


@settings(max_examples=120, deadline=None)
@given(event_graphs(max_characters=5, max_events=10), st.integers(0, 2), st.booleans())
def test_pseudo_nodes_on_random_event_graphs(g, k, pad):
    config = PseudoNodeConfig(max_extra_nodes=k, pad_ends=pad)
    plan = plan_pseudo_nodes(g, config)
    new = insert_pseudo_nodes(g, config)
    assert new.n_nodes == g.n_nodes + plan.total and int(new.pseudo.sum()) == plan.total
    assert new.cycle_rank == g.cycle_rank
    for c, name in enumerate(g.characters):  # original events keep their order in every chain
        assert [new.events[n] for n in new.chains[c] if not new.pseudo[n]] == [g.events[n] for n in g.chains[c]]
    assert all(len(new.participants[n]) == 1 for n in np.flatnonzero(new.pseudo))
    assert plan_pseudo_nodes(new, config).total == 0, "inserting again adds nothing"
    if k == 0:
        for cyc in order_cycles(new).cycles:
            f, b = cyc.walk.sides
            assert f == b
    if pad:  # every character is there from the start to the end of the scene
        replan = plan_pseudo_nodes(new, config)
        for chain in new.chains:
            if not chain:
                continue
            assert replan.start[chain[0]] == 0
            assert replan.start[chain[-1]] + replan.duration[chain[-1]] == replan.scene_end


@settings(max_examples=60, deadline=None)
@given(event_graphs(max_characters=5, max_events=10), st.data())
def test_pseudo_nodes_with_durations(g, data):
    durations = {e: data.draw(st.floats(0.2, 12.0)) for e in g.events}
    plan = plan_pseudo_nodes(g, durations=durations)
    # The schedule keeps every edge's gap within what its path and idle events can bridge.
    cap = 4.0 + 2.0
    gaps = plan.start[g.edge_to] - plan.start[g.edge_from] - plan.duration[g.edge_from]
    assert np.all(gaps >= -1e-7) and np.all(gaps <= 4.0 + plan.edge_nodes * cap + 1e-6)
    new = insert_pseudo_nodes(g, durations=durations)
    assert int(new.pseudo.sum()) == plan.total
    assert plan_pseudo_nodes(new, durations=durations).total == 0


def random_fight(rng: np.random.Generator, n_chars: int = 20, n_pairs: int = 72, n_solo: int = 196) -> EventGraph:
    """A random fight shaped like the paper's (20 actors, 268 events, 320 edges)."""
    kinds = rng.permutation(np.r_[np.ones(n_pairs, int), np.zeros(n_solo, int)])
    chains: dict[str, list[str]] = {f"a{i}": [] for i in range(n_chars)}
    events = []
    for k, pair in enumerate(kinds):
        who = rng.choice(n_chars, size=2 if pair else 1, replace=False)
        events.append(f"e{k}")
        for c in who:
            chains[f"a{c}"].append(f"e{k}")
    return EventGraph.from_chains(chains, events=events)


def test_random_fight_size_and_cycles():
    # (how long ordering and planning take is benchmarked, not tested: benchmarks/bench_synthesis.py)
    g = random_fight(np.random.default_rng(4))
    assert (g.n_nodes, g.n_edges) == (268, 320)
    order = order_cycles(g)
    assert len(order.cycles) == g.cycle_rank >= 50
    assert_valid_order(g, order)
    assert plan_pseudo_nodes(g).total > 0
    assert plan_pseudo_nodes(insert_pseudo_nodes(g)).total == 0
