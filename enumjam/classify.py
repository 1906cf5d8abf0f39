"""Distinct packings: contact-graph isomorphism (networkx) with phi_J as the cross-check.

Graph of a packing (docs/model.md, "Distinct packings"):
* one node per disk, labelled by its size class ('S'/'L', or 'D' when monodisperse) and, for rattlers,
  marked as such (rattlers have no edges, but how many and which sizes rattle is part of the packing);
* walled cells: four wall nodes 'w0'..'w3' joined in their cyclic order by 'ring' edges, so that an
  isomorphism can only relabel the walls by a symmetry of the square (the dihedral group D4);
* one edge per touching pair with its multiplicity 'mult' (pbc: the number of touching image pairs, a
  disk's contacts with its own images as a self-loop) and kind 'pp', 'pb' or 'corner'.
Two packings are the same class when their graphs are isomorphic (labels and edge attributes matching)
and their jamming packing fractions agree to ``PHI_RTOL``: the graph alone cannot tell apart two
periodic packings that use different images with the same multiplicities, phi_J can.

The canonical representative puts a packing in a canonical orientation: of the 8 symmetries of the
square (and for pbc every translation bringing a disk to the origin) the one whose sorted disk
coordinates are lexicographically smallest; disks sorted by (size, x, y); walled cells keep their
vertices counter-clockwise with vertex 0 the lower-left one.
"""
from __future__ import annotations

import networkx as nx
import numpy as np

PHI_RTOL = 1e-9

# the dihedral group of the square as integer 2x2 matrices: rotations by k*90 degrees, then reflected
_ROT = [np.array([[1, 0], [0, 1]]), np.array([[0, -1], [1, 0]]), np.array([[-1, 0], [0, -1]]),
        np.array([[0, 1], [-1, 0]])]
D4 = _ROT + [r @ np.array([[1, 0], [0, -1]]) for r in _ROT]


def size_labels(radii: np.ndarray) -> list:
    if np.ptp(radii) < 1e-12:
        return ["D"] * len(radii)
    rmin = radii.min()
    return ["S" if r < rmin + 1e-9 else "L" for r in radii]


def contact_graph(cell, net) -> nx.Graph:
    """The labelled contact graph of a packing (see module docstring)."""
    G = nx.Graph()
    lab = size_labels(cell.radii)
    rat = set(net.rattlers)
    for j in range(cell.n):
        G.add_node(j, label=lab[j] + ("r" if j in rat else ""))
    if cell.nv:
        for i in range(4):
            G.add_node(f"w{i}", label="wall")
        for i in range(4):
            G.add_edge(f"w{i}", f"w{(i + 1) % 4}", kind="ring", mult=1)
    for j, k, *_ in net.pp:
        if G.has_edge(j, k):
            G[j][k]["mult"] += 1
        else:
            G.add_edge(j, k, kind="pp", mult=1)
    for j, wall, kind, _ in net.pb:
        w = f"w{wall % 4}"
        kd = "pb" if kind == 0 else "corner"
        if G.has_edge(j, w):
            G[j][w]["mult"] += 1
        else:
            G.add_edge(j, w, kind=kd, mult=1)
    return G


def graph_hash(G: nx.Graph) -> str:
    """Weisfeiler-Lehman hash: equal for isomorphic graphs (a cheap pre-filter)."""
    H = G.copy()
    for u, v, d in H.edges(data=True):
        d["wl"] = f"{d['kind']}{d['mult']}"
    for _, d in H.nodes(data=True):
        d["wl"] = d["label"]
    return nx.weisfeiler_lehman_graph_hash(H, node_attr="wl", edge_attr="wl", iterations=4)


def _nm(a, b):
    return a["label"] == b["label"]


def _em(a, b):
    return a["kind"] == b["kind"] and a["mult"] == b["mult"]


def same_graph(G1: nx.Graph, G2: nx.Graph) -> bool:
    return nx.is_isomorphic(G1, G2, node_match=_nm, edge_match=_em)


def graph_edges(G: nx.Graph) -> list:
    """JSON form of a contact graph: [a, b, kind, mult] for every non-ring edge."""
    out = []
    for u, v, d in G.edges(data=True):
        if d["kind"] != "ring":
            out.append([u, v, d["kind"], d["mult"]])
    return out


def graph_from_edges(n: int, labels: list, edges: list, walled: bool) -> nx.Graph:
    G = nx.Graph()
    for j in range(n):
        G.add_node(j, label=labels[j])
    if walled:
        for i in range(4):
            G.add_node(f"w{i}", label="wall")
        for i in range(4):
            G.add_edge(f"w{i}", f"w{(i + 1) % 4}", kind="ring", mult=1)
    for u, v, kind, mult in edges:
        G.add_edge(u, v, kind=kind, mult=mult)
    return G


# ------------------------------------------------------------------ canonical orientation
WRAP_TOL = 1e-7


def wrap(z, L):
    """Wrap into [0, L), a coordinate within WRAP_TOL * L below L counting as 0 (rounding ties)."""
    z = np.mod(z, L)
    z[z > L * (1 - WRAP_TOL)] -= L
    return z


def wrap_scalar(v, L):
    v = v % L
    return v - L if v > L * (1 - WRAP_TOL) else v
def canonical_transform(cell):
    """The symmetry bringing ``cell`` to its canonical orientation.

    Returns (M, shift, order, vperm): new position of disk order[i] is M @ (x - c) + shift, with c the
    vertex centroid (walled) or the origin (pbc); vperm lists the old vertex index of each new vertex.
    For pbc, positions are then wrapped into the box [0, L)^2.
    """
    lab = np.array([0 if s in ("S", "D") else 1 for s in size_labels(cell.radii)])
    best = None
    if cell.periodic:
        L = cell.lattice[0, 0]
        for M in D4:
            y = cell.pos @ M.T
            for ref in range(cell.n):
                shift = -y[ref]
                z = wrap(y + shift, L)
                order = np.lexsort((np.round(z[:, 1] / L, 7), np.round(z[:, 0] / L, 7), lab))
                key = tuple(np.round(np.column_stack([lab[order], z[order] / L]), 7).ravel())
                if best is None or key < best[0]:
                    best = (key, M, shift, order, None)
        return best[1:]
    c = cell.verts.mean(axis=0)
    for M in D4:
        v = (cell.verts - c) @ M.T
        y = (cell.pos - c) @ M.T
        perm = [0, 1, 2, 3] if round(np.linalg.det(M)) > 0 else [0, 3, 2, 1]   # keep counter-clockwise
        v = v[perm]
        start = int(np.argmin(v[:, 0] + v[:, 1] + 1e-9 * v[:, 0]))               # lower-left vertex first
        vperm = [perm[(start + i) % 4] for i in range(4)]
        order = np.lexsort((np.round(y[:, 1], 7), np.round(y[:, 0], 7), lab))
        key = tuple(np.round(np.column_stack([lab[order], y[order]]), 7).ravel())
        if best is None or key < best[0]:
            best = (key, M, -np.zeros(2), order, vperm)
    return best[1:]


def apply_transform(cell, values_x: list, lattice: list, rest: list, transform):
    """Apply a canonical transform exactly (any number type: float or mpf) to refined values.

    ``values_x`` is the DOF vector [pos, verts]; returns (positions, vertices, rest) as nested lists.
    """
    M, shift, order, vperm = transform
    n = cell.n
    P = [(values_x[2 * j], values_x[2 * j + 1]) for j in range(n)]
    V = [(values_x[2 * (n + v)], values_x[2 * (n + v) + 1]) for v in range(cell.nv)]
    if cell.periodic:
        L = lattice[0]
        pos = []
        for j in order:
            x, y = P[j]
            nx_ = M[0, 0] * x + M[0, 1] * y + shift[0]
            ny_ = M[1, 0] * x + M[1, 1] * y + shift[1]
            pos.append([wrap_scalar(nx_, L), wrap_scalar(ny_, L)])
        return pos, [], list(rest)
    cx = sum(v[0] for v in V) / len(V)
    cy = sum(v[1] for v in V) / len(V)

    def tr(p):
        x, y = p[0] - cx, p[1] - cy
        return [M[0, 0] * x + M[0, 1] * y, M[1, 0] * x + M[1, 1] * y]

    pos = [tr(P[j]) for j in order]
    verts = [tr(V[v]) for v in vperm]
    new_rest = []
    if len(rest):
        # old spring s joins old vertices s and s+1; new spring i joins vperm[i], vperm[i+1]
        for i in range(4):
            a, b = vperm[i], vperm[(i + 1) % 4]
            s = a if (a + 1) % 4 == b else b
            new_rest.append(rest[s])
    return pos, verts, new_rest
