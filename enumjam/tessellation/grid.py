"""Numbering of an n_rows x n_cols assembly: grid vertices, the outer boundary, release lists and the
paper's cell types (docs/tessellation.md).

Vertex id of grid point (i, j) (row i from the bottom, column j from the left) is i (n_cols + 1) + j.
The outer vertices are numbered counter-clockwise around the boundary, 0 = the bottom-left corner,
then along the bottom row to the right, up the right column, left along the top row and down the
left column (2 (n_rows + n_cols) outer vertices).  `parse_release` takes these boundary numbers;
`side_midpoints` gives the midpoints of the bottom, right, top and left sides (our reading of the
paper's mobile endpoints 1-4).
"""
from __future__ import annotations

import numpy as np

from ..errors import EnumjamError


# ====================================================================== numbering
def grid_id(i: int, j: int, n_cols: int) -> int:
    """Vertex id of grid point (row i, column j), rows from the bottom."""
    return i * (n_cols + 1) + j


def boundary_vertices(n_rows: int, n_cols: int) -> np.ndarray:
    """Vertex ids of the outer vertices, counter-clockwise from the bottom-left corner."""
    ids = [grid_id(0, j, n_cols) for j in range(n_cols)]
    ids += [grid_id(i, n_cols, n_cols) for i in range(n_rows)]
    ids += [grid_id(n_rows, j, n_cols) for j in range(n_cols, 0, -1)]
    ids += [grid_id(i, 0, n_cols) for i in range(n_rows, 0, -1)]
    return np.array(ids, dtype=np.int64)


def side_midpoints(n_rows: int, n_cols: int) -> list:
    """Boundary numbers of the midpoints of the bottom, right, top and left sides (paper's 1-4).

    For an odd number of cells along a side the vertex just left of / below the middle is taken.
    """
    return [n_cols // 2, n_cols + n_rows // 2, n_cols + n_rows + (n_cols - n_cols // 2),
            2 * n_cols + n_rows + (n_rows - n_rows // 2)]


def parse_release(text, n_rows: int, n_cols: int) -> list:
    """'1,3' (boundary numbers), 'm1'..'m4' (side midpoints), 'all', or '' -> boundary numbers."""
    if text is None or str(text).strip() == "":
        return []
    nb = 2 * (n_rows + n_cols)
    out = []
    for tok in str(text).split(","):
        tok = tok.strip().lower()
        if tok == "all":
            out.extend(range(nb))
        elif tok in ("m1", "m2", "m3", "m4"):
            out.append(side_midpoints(n_rows, n_cols)[int(tok[1]) - 1])
        else:
            try:
                b = int(tok)
            except ValueError:
                raise EnumjamError(f"--release: {tok!r} is not a boundary vertex number, m1..m4 or all") from None
            if not 0 <= b < nb:
                raise EnumjamError(f"--release: boundary vertex {b} out of range 0..{nb - 1} "
                                   f"(numbered ccw from the bottom-left corner)")
            out.append(b)
    return sorted(set(out))


def position_types(n_rows: int, n_cols: int) -> np.ndarray:
    """Cell type by distance to the outer walls (paper Fig. 1): sorted pair of the row and column
    distances to the nearest outer wall, numbered in order of first appearance of the sorted pairs."""
    keys = {}
    out = np.zeros((n_rows, n_cols), dtype=np.int64)
    pairs = sorted({tuple(sorted((min(r, n_rows - 1 - r), min(c, n_cols - 1 - c))))
                    for r in range(n_rows) for c in range(n_cols)})
    for k, p in enumerate(pairs):
        keys[p] = k
    for r in range(n_rows):
        for c in range(n_cols):
            out[r, c] = keys[tuple(sorted((min(r, n_rows - 1 - r), min(c, n_cols - 1 - c))))]
    return out
