"""A case deck whose hand mesh lives in a shared include and whose own mesh stays inline."""

import numpy as np

from gripcomfort.deck import read, render
from gripcomfort.deck.model import Card, Deck, ElementBlock


def test_shared_mesh_include_and_inline_mesh_read_back_as_one_model(tmp_path):
    hand = Deck(name="hand", node_ids=np.array([1, 2, 3, 4]),
                node_x=np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.5]]),
                elements=[ElementBlock("TETRA4", 2, np.array([1]), np.array([[1, 2, 3, 4]]))])
    case = Deck(name="case", node_ids=np.array([11, 12, 13]),
                node_x=np.array([[5, 0, 0], [6, 0, 0], [5, 1, 0.25]]),
                elements=[ElementBlock("SH3N", 4, np.array([7]), np.array([[11, 12, 13]]),
                                       {"Phi": np.zeros(1), "Thick": np.ones(1)})],
                cards=[Card("/PART", 4, "OBJECT", {"prop_ID": 1, "mat_ID": 1})])
    d1, d2 = tmp_path / "cases" / "A", tmp_path / "cases" / "B"
    inc = "../../meshes/hand.inc"
    paths = render(case, d1, "A", mesh_include=inc, shared_mesh=hand)
    render(case, d2, "B", mesh_include=inc, shared_mesh=hand)
    assert paths[2].resolve() == (tmp_path / "meshes" / "hand.inc").resolve()
    back = read(d1 / "A_0000.rad")
    assert sorted(back.node_ids.tolist()) == [1, 2, 3, 4, 11, 12, 13]
    order = np.argsort(back.node_ids)
    np.testing.assert_array_equal(back.node_x[order][-1], [5, 1, 0.25])
    assert {(b.kind, b.part) for b in back.elements} == {("TETRA4", 2), ("SH3N", 4)}
    assert back.find("/PART", 4)[0].title == "OBJECT"


def test_a_mesh_include_known_to_be_current_is_neither_rendered_nor_touched(tmp_path):
    """`write_mesh=False` (the matrix's second case of one posture): the starter and engine are
    written, the include is left as the first case wrote it, and the deck reads back whole."""
    hand = Deck(name="hand", node_ids=np.array([1, 2, 3, 4]),
                node_x=np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.5]]),
                elements=[ElementBlock("TETRA4", 2, np.array([1]), np.array([[1, 2, 3, 4]]))])
    case = Deck(name="case", cards=[Card("/PART", 4, "OBJECT", {"prop_ID": 1, "mat_ID": 1})])
    inc = "../../meshes/hand.inc"
    first = render(case, tmp_path / "cases" / "A", "A", mesh_include=inc, shared_mesh=hand)
    before = (first[2].read_bytes(), first[2].stat().st_mtime_ns)
    moved = Deck(name="hand", node_ids=hand.node_ids, node_x=hand.node_x + 1.0,
                 elements=hand.elements)
    paths = render(case, tmp_path / "cases" / "B", "B", mesh_include=inc, shared_mesh=moved,
                   write_mesh=False)
    assert paths[2].resolve() == first[2].resolve()
    assert (paths[2].read_bytes(), paths[2].stat().st_mtime_ns) == before
    assert sorted(read(paths[0]).node_ids.tolist()) == [1, 2, 3, 4]
