"""Drawings of cells and assemblies (matplotlib, Agg backend).

Disks are shaded by size (light: small, sigma_s = 1; dark: large), rattlers grey, contacts red lines
from a disk centre to the centre of the disk (or periodic image) it touches, or to the touching point
on a wall; walls black; the periodic box dashed, with the images that reach into the view faded.

A periodic contact (j, k, n1, n2) pairs disk j with the image of k at x_k - (n1 a1 + n2 a2)
(`enumjam.potentials.pairs.pp_list_pbc`: the branch vector is r_j - r_k + (n1 a1 + n2 a2) in the raw
coordinates), so each drawn segment has the contact's length sigma_jk (1 - overlap).  Periodic
disks are drawn wrapped into the box; a contact that crosses the box edge is drawn at both ends.
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon

SMALL, LARGE, RATTLER, CONTACT = "#9ecae1", "#3182bd", "#bdbdbd", "#d62728"
CONTACT_GID = "contact"     # gid of every contact segment (tests read them back)


def save_figure(fig, path, **kw) -> None:
    """Write ``fig`` to ``path`` through a temporary file renamed into place, so that a reader, or a
    kill mid-write, never leaves half an image; close the figure.  The format is the extension's (none:
    matplotlib's ``savefig.format``, whose extension is appended, as ``savefig`` does); missing folders
    are made; the file gets the mode a new file gets (umask), or the mode of the file it replaces.  An
    existing file of that name is replaced and said so on stderr (never silently).  A file object is
    handed to ``savefig`` as it is."""
    import os
    import shutil
    import sys
    import tempfile
    from pathlib import Path

    if not isinstance(path, (str, os.PathLike)):
        try:
            fig.savefig(path, **kw)
        finally:
            plt.close(fig)
        return
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if not fmt:
        fmt = matplotlib.rcParams["savefig.format"]
        path = path.with_name(f"{path.name}.{fmt}")
    existed = path.exists()
    path.parent.mkdir(parents=True, exist_ok=True)     # `validate.check_output` found it can be made
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        if existed:
            shutil.copymode(path, tmp)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            fd = None
            fig.savefig(fh, format=fmt, **kw)
        os.replace(tmp, path)
    finally:
        if fd is not None:
            os.close(fd)
        if os.path.exists(tmp):
            os.unlink(tmp)
        plt.close(fig)
    if existed:
        print(f"--plot: replaced the existing {path}", file=sys.stderr)


def wrap_periodic(cell):
    """Disk centres wrapped into the periodic box and the whole lattice shifts m that did it."""
    L = cell.lattice
    frac = np.linalg.solve(L, cell.pos.T).T
    m = np.floor(frac + 1e-12)
    return cell.pos - m @ L.T, m


def _image_shifts(cell, reach: float):
    """Lattice translations whose images can come within ``reach`` of the box (heights |det L|/|a|)."""
    L = cell.lattice
    det = abs(np.linalg.det(L))
    k = [int(np.ceil(reach * np.linalg.norm(L[:, 1 - i]) / det)) for i in (0, 1)]
    return [i * L[:, 0] + j * L[:, 1] for i in range(-k[0], k[0] + 1) for j in range(-k[1], k[1] + 1)]


def contact_segments(cell, net) -> list:
    """Every contact as ((x0, y0), (x1, y1), expected length): pp to the touched image, pb to the wall."""
    segs = []
    if cell.periodic:
        pos, _ = wrap_periodic(cell)
        L = cell.lattice
        for j, k, n1, n2, ov in net.pp:
            img = n1 * L[:, 0] + n2 * L[:, 1]
            sig = cell.radii[j] + cell.radii[k]
            d = cell.pos[j] - cell.pos[k] + img           # branch vector r_j - (image of k)
            a = pos[j]
            segs.append((a, a - d, sig * (1 - ov)))
            b = pos[k]
            if not np.allclose(b, a - d):                 # the contact crosses the box edge: other end too
                segs.append((b, b + d, sig * (1 - ov)))
    else:
        for j, k, _, _, ov in net.pp:
            segs.append((cell.pos[j], cell.pos[k], (cell.radii[j] + cell.radii[k]) * (1 - ov)))
    for j, wall, _, ov in net.pb:
        c, i = divmod(wall, 4)
        a = cell.verts[cell.cell_verts[c, i]]
        b = cell.verts[cell.cell_verts[c, (i + 1) % 4]]
        e = b - a
        t = np.clip(np.dot(cell.pos[j] - a, e) / np.dot(e, e), 0, 1)
        segs.append((cell.pos[j], a + t * e, cell.radii[j] * (1 - ov)))
    return segs


def draw_cell(ax, cell, net=None, shade=None, vertex_colors=None, contacts: bool = True):
    """Draw ``cell`` on ``ax``; ``shade`` optionally maps a cell index to a face colour.

    With ``net`` (a `ContactNetwork`) rattlers are grey and, unless ``contacts`` is False, contacts
    red.  Returns the contact segments drawn (see `contact_segments`)."""
    rat = set(net.rattlers) if net is not None else set()
    rmin, rmax = cell.radii.min(), cell.radii.max()
    disk_cell = np.repeat(np.arange(cell.n_cells), np.diff(cell.cell_start))
    if cell.periodic:
        pos, _ = wrap_periodic(cell)
        L = cell.lattice
        corners = np.array([[0, 0], L[:, 0], L[:, 0] + L[:, 1], L[:, 1]])
        lo, hi = corners.min(axis=0) - rmax, corners.max(axis=0) + rmax
        shifts = _image_shifts(cell, 2 * rmax)
        ax.add_patch(Polygon(corners, closed=True, fill=False, ls="--", lw=1.2, color="k", zorder=4))
    else:
        pos = cell.pos
        lo, hi = cell.verts.min(axis=0) - rmax, cell.verts.max(axis=0) + rmax
        shifts = [np.zeros(2)]
    for j, (p, r) in enumerate(zip(pos, cell.radii)):
        if j in rat:
            fc = RATTLER
        elif shade is not None:
            fc = shade(int(disk_cell[j]))
        else:
            fc = SMALL if r <= rmin + 1e-12 else LARGE
        for s in shifts:
            q = p + s
            if s.any() and ((q + r < lo).any() or (q - r > hi).any()):
                continue                                   # image entirely outside the view
            ax.add_patch(Circle(q, r, fc=fc, ec="k", lw=0.6, alpha=1.0 if not s.any() else 0.3, zorder=1))
    segs = contact_segments(cell, net) if (net is not None and contacts) else []
    for a, b, _ in segs:
        ax.plot([a[0], b[0]], [a[1], b[1]], color=CONTACT, lw=1.5, solid_capstyle="round", zorder=3,
                gid=CONTACT_GID)
    for c in range(len(cell.cell_verts)):
        poly = cell.verts[cell.cell_verts[c]]
        ax.add_patch(Polygon(poly, closed=True, fill=False, lw=1.5, color="k", zorder=4))
    if cell.nv:
        cols = vertex_colors if vertex_colors is not None else ["k"] * cell.nv
        ax.scatter(cell.verts[:, 0], cell.verts[:, 1], c=cols, s=14, zorder=5)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    return segs


def legend_handles(cell, net=None, ratio: float | None = None) -> list:
    """Legend entries of a cell drawing: disk shades, rattlers, contacts, walls or periodic box."""
    r = np.unique(np.round(2 * cell.radii, 12))
    h = [Patch(fc=SMALL, ec="k", label=rf"small disk, $\sigma$ = {r[0]:g}")]
    if len(r) > 1:
        h.append(Patch(fc=LARGE, ec="k", label=rf"large disk, $\sigma$ = {r[-1]:g}"))
    if net is not None:
        if net.rattlers:
            h.append(Patch(fc=RATTLER, ec="k", label="rattler"))
        h.append(Line2D([], [], color=CONTACT, lw=1.5, label="contact"))
    if cell.periodic:
        h.append(Line2D([], [], color="k", ls="--", lw=1.2, label="periodic box"))
        h.append(Patch(fc=SMALL, ec="k", alpha=0.3, label="periodic image"))
    else:
        h.append(Line2D([], [], color="k", lw=1.5, label="wall" if cell.bc == "fxw" else "wall spring"))
    return h


def cell_title(cell, net, prefix: str | None = None) -> str:
    """``prefix`` then phi, the granular pressure p (eps_pp / sigma_s^2), N_c / N_d and stability."""
    from .potentials import pressure

    lines = [prefix] if prefix else []
    lines.append(rf"$\phi$ = {cell.phi():.6f},  p = {pressure(cell):.2e} $\epsilon/\sigma_s^2$")
    if net is not None:
        ok = "stable" if net.stable else "NOT stable"
        lines.append(f"$N_c$ = {net.n_contacts}, $N_d$ = {net.n_dof}, $N_r$ = {net.n_rattlers}: "
                     f"{net.stability}, {ok}")
    return "\n".join(lines)


def save_cell_plot(cell, net, path, title=None):
    """One cell with its legend and a title of ``title``, phi, p, N_c, N_d, N_r and stability."""
    fig, ax = plt.subplots(figsize=(4.6, 5.4))
    draw_cell(ax, cell, net)
    ax.set_title(cell_title(cell, net, title), fontsize=9)
    fig.legend(handles=legend_handles(cell, net), loc="lower center", ncol=2, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    save_figure(fig, path, dpi=150, bbox_inches="tight")
