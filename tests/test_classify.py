"""Classification: symmetric images of a packing are one class; equal graphs with different phi_J are not.

The packings are the committed catalog's N=4 entries (fixtures in conftest.py), refined at p_t = 1e-7."""
import copy

import numpy as np
import pytest

from enumjam.classify import apply_transform, canonical_transform, contact_graph, graph_edges, same_graph
from enumjam.contacts import analyze
from enumjam.io import cell_to_dict
from enumjam.refine import phi_j_float
from enumjam.sampling import Classifier


def describe(cell):
    net = analyze(cell)
    G = contact_graph(cell, net)
    return {"seed": 0, "status": "ok", "phi_J": phi_j_float(cell, 1e-7, net=net), "edges": graph_edges(G),
            "labels": [G.nodes[j]["label"] for j in range(cell.n)], "cell": cell_to_dict(cell),
            "n_contacts": net.n_contacts}, G


def transformed(cell, op, perm):
    """Apply a symmetry of the square (rotation by op[0]*90 deg, reflection op[1]) and relabel disks."""
    c = cell.copy()
    k, reflect = op
    c.rotate(-k * np.pi / 2)
    if reflect:
        cx = c.center()
        c.pos[:, 0] = 2 * cx[0] - c.pos[:, 0]
        if c.nv:
            c.verts[:, 0] = 2 * cx[0] - c.verts[:, 0]
            c.verts = c.verts[[1, 0, 3, 2]].copy()          # keep the walls counter-clockwise
            if len(c.rest):
                c.rest = c.rest[[0, 3, 2, 1]].copy()
        else:
            c.lattice = np.diag([-1.0, 1.0]) @ c.lattice
    c.pos = c.pos[perm].copy()
    c.radii = c.radii[perm].copy()
    if c.periodic:                                   # back to a right-handed square box
        L = abs(c.lattice[0, 0]) + abs(c.lattice[0, 1])
        c.lattice = np.eye(2) * L
        c.pos = np.mod(c.pos, L)
    return c


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
@pytest.mark.parametrize("op", [(1, False), (2, True), (3, True), (0, True)])
def test_rotated_reflected_relabelled_packing_is_the_same_class(bc, op, catalog_cell, catalog_ids):
    cell = catalog_cell(bc, 4, catalog_ids(bc, 4, n_rattlers=0)[0])
    rec, G = describe(cell)
    perm = np.array([1, 0, 3, 2])                     # swap the two small and the two large disks
    other = transformed(cell, op, perm)
    rec2, G2 = describe(other)
    assert same_graph(G, G2)
    assert rec2["phi_J"] == pytest.approx(rec["phi_J"], rel=1e-12)
    entry = {"id": 0, "labels": rec["labels"], "graph": rec["edges"], "vertices": rec["cell"]["vertices"],
             "phi_J_float": rec["phi_J"]}
    assert Classifier([entry]).match(rec2) == 0
    # both land on the same canonical representative
    ta, tb = canonical_transform(cell), canonical_transform(other)
    pa = np.array(apply_transform(cell, list(cell.x), cell.lattice.ravel().tolist(), list(cell.rest), ta)[0])
    pb = np.array(apply_transform(other, list(other.x), other.lattice.ravel().tolist(), list(other.rest), tb)[0])
    assert np.allclose(pa, pb, atol=1e-9)


def test_same_graph_different_phi_j_are_kept_apart(catalog_cell, catalog_ids):
    cell = catalog_cell("fxw", 4, catalog_ids("fxw", 4, n_rattlers=0)[0])
    rec, _ = describe(cell)
    entry = {"id": 7, "labels": rec["labels"], "graph": rec["edges"], "vertices": rec["cell"]["vertices"],
             "phi_J_float": rec["phi_J"]}
    clf = Classifier([entry])
    assert clf.match(rec) == 7
    shifted = copy.deepcopy(rec)
    shifted["phi_J"] = rec["phi_J"] * (1 + 1e-7)      # same contact graph, another jamming density
    assert clf.match(shifted) is None


def test_different_graphs_are_different_classes(catalog_cell, catalog_ids):
    a = catalog_cell("pbc", 4, catalog_ids("pbc", 4, stability="hyperstatic")[0])
    b = catalog_cell("pbc", 4, catalog_ids("pbc", 4, stability="isostatic")[0])
    ra, Ga = describe(a)
    rb, Gb = describe(b)
    assert ra["n_contacts"] != rb["n_contacts"] and not same_graph(Ga, Gb)
    clf = Classifier([{"id": 0, "labels": ra["labels"], "graph": ra["edges"], "vertices": ra["cell"]["vertices"],
                       "phi_J_float": ra["phi_J"]}])
    assert clf.match(rb) is None


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_distinct_catalog_entries_are_distinct_classes(bc, catalog_cell, catalog_ids):
    """Every two N=4 catalog entries differ in contact graph or in phi_J (recomputed from the cells)."""
    recs = [describe(catalog_cell(bc, 4, pid)) for pid in catalog_ids(bc, 4)]
    for i in range(len(recs)):
        for j in range(i):
            (ri, Gi), (rj, Gj) = recs[i], recs[j]
            assert not same_graph(Gi, Gj) or abs(ri["phi_J"] - rj["phi_J"]) > 1e-9 * ri["phi_J"]
