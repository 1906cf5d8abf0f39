"""Drawings of cells and assemblies (matplotlib, Agg backend): disks shaded by size, rattlers grey,
contacts as red lines, walls black, periodic boxes dashed with the images that reach into the box."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

SMALL, LARGE, RATTLER = "#9ecae1", "#3182bd", "#bdbdbd"


def draw_cell(ax, cell, net=None, shade=None, vertex_colors=None):
    """Draw ``cell`` on ``ax``; ``shade`` optionally maps a cell index to a face colour."""
    rat = set(net.rattlers) if net is not None else set()
    rmin = cell.radii.min()
    shifts = [np.zeros(2)]
    if cell.periodic:
        a1, a2 = cell.lattice[:, 0], cell.lattice[:, 1]
        shifts = [i * a1 + j * a2 for i in (-1, 0, 1) for j in (-1, 0, 1)]
        box = np.array([[0, 0], a1, a1 + a2, a2])
        ax.add_patch(Polygon(box, closed=True, fill=False, ls="--", lw=1.2, color="k"))
    disk_cell = np.repeat(np.arange(cell.n_cells), np.diff(cell.cell_start))
    for j, (p, r) in enumerate(zip(cell.pos, cell.radii)):
        if j in rat:
            fc = RATTLER
        elif shade is not None:
            fc = shade(int(disk_cell[j]))
        else:
            fc = SMALL if r <= rmin + 1e-12 else LARGE
        for s in shifts:
            ax.add_patch(Circle(p + s, r, fc=fc, ec="k", lw=0.6, alpha=1.0 if not s.any() else 0.35))
    if net is not None:
        for j, k, n1, n2, _ in net.pp:
            pj = cell.pos[j]
            pk = cell.pos[k] + (n1 * cell.lattice[:, 0] + n2 * cell.lattice[:, 1] if cell.periodic else 0)
            ax.plot([pj[0], pk[0]], [pj[1], pk[1]], color="r", lw=1.5)
        for j, wall, kind, _ in net.pb:
            c, i = divmod(wall, 4)
            a = cell.verts[cell.cell_verts[c, i]]
            b = cell.verts[cell.cell_verts[c, (i + 1) % 4]]
            e = b - a
            t = np.clip(np.dot(cell.pos[j] - a, e) / np.dot(e, e), 0, 1)
            q = a + t * e
            ax.plot([cell.pos[j][0], q[0]], [cell.pos[j][1], q[1]], color="r", lw=1.5)
    for c in range(len(cell.cell_verts)):
        poly = cell.verts[cell.cell_verts[c]]
        ax.add_patch(Polygon(poly, closed=True, fill=False, lw=1.5, color="k"))
    if cell.nv:
        cols = vertex_colors if vertex_colors is not None else ["k"] * cell.nv
        ax.scatter(cell.verts[:, 0], cell.verts[:, 1], c=cols, s=14, zorder=5)
    pts = cell.verts if cell.nv else np.array([[0, 0], cell.lattice[:, 0] + cell.lattice[:, 1]])
    lo, hi = pts.min(axis=0) - cell.radii.max(), pts.max(axis=0) + cell.radii.max()
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def save_cell_plot(cell, net, path, title=None):
    fig, ax = plt.subplots(figsize=(4, 4))
    draw_cell(ax, cell, net)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
