"""`enumjam tessellate`: an n_rows x n_cols assembly of flw cells, G(theta) against p (docs/model.md protocol 4).

JSON: the fields of `enumjam modulus` (theta, pressures, G, G0, lambda, lambda_a, lambda_dc, theta_0,
fit_r2, rearrangements, method, C for linear) plus `nonaffine` (F_xy - gamma per cell and shear step at
the lowest pressure, [theta][step][cell], and max |F_xy - gamma| per [p][theta]), the counts of cells,
vertices, springs and free DOFs, and `single_cell` (lambda(theta) of the single cell at eps_bb and
eps_bb / 2, the paper's lock-in comparison).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import EnumjamError
from .common import check_plot, emit_json, log_range, nonempty_text, positive_float, positive_int, shear_steps_int


def register(sub):
    p = sub.add_parser("tessellate", help="n x n assembly of flw cells sharing walls: G(theta) vs p",
                       description="Tessellated granular metamaterial (docs/model.md protocol 4): copies of one "
                                   "flw packing (or a layout of several) sharing vertices and springs; "
                                   "outer vertices clamped unless released.")
    p.add_argument("--catalog", type=nonempty_text, metavar="FILE",
                   help="flw catalog file, or a committed one's name such as flw/N4")
    p.add_argument("--id", type=int, metavar="K", help="packing id in the catalog")
    p.add_argument("--cell", type=nonempty_text, metavar="FILE",
                   help="a cell JSON (enumjam jam --json) instead of a catalog entry")
    shape = p.add_mutually_exclusive_group(required=True)
    shape.add_argument("--layout", metavar="ROWS",
                   help="mixed assembly: catalog ids per position, rows top first separated by '/', "
                        "e.g. '3,5/5,3' (needs --catalog; replaces --id and --size/--cols)")
    shape.add_argument("--size", type=positive_int, default=None, metavar="n",
                       help="rows (and columns) of cells (at most 400 cells without --force)")
    p.add_argument("--cols", type=positive_int, default=None, metavar="m", help="columns (default: n)")
    p.add_argument("--force", action="store_true", help="allow an assembly beyond the size limit")
    p.add_argument("--release", default="", metavar="LIST",
                   help="outer vertices left free: boundary numbers counted ccw from the bottom-left corner "
                        "(0-based), m1..m4 = midpoints of the bottom/right/top/left sides, or all")
    p.add_argument("--eps-bb", type=positive_float, default=None, help="wall-spring stiffness (default: the packing's)")
    p.add_argument("--eps-pb", type=positive_float, default=None, help="disk-wall stiffness (default: the packing's)")
    p.add_argument("--theta-steps", type=positive_int, default=16, metavar="K", help="theta = j pi/(2K), j < K")
    p.add_argument("--pressures", type=log_range, default="1e-7:1e-2:6", metavar="LO:HI:K", help="log-spaced pressures")
    p.add_argument("--method", default="linear", choices=("linear", "shear"),
                   help="linear response or quasistatic shear")
    p.add_argument("--dgamma", type=positive_float, default=5e-9,
                   help="shear step (--method shear, and the strains of the non-affine measure)")
    p.add_argument("--shear-steps", type=shear_steps_int, default=10, help="number of shear steps")
    p.add_argument("--rest", default="fixed", choices=("fixed", "scaled"),
                   help="rest lengths above onset: onset L0 kept (fixed, default; fits against the total "
                        "pressure) or shrunk with the compression (scaled; granular pressure)")
    p.add_argument("--no-single", action="store_true", help="skip the single-cell lambda(theta) comparison")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", type=nonempty_text, metavar="FILE.png",
                   help="draw the assembly (and FILE_lambda.png: lambda(theta) beside the single cell's)")
    return p


def _layout(text):
    rows = [r for r in text.split("/") if r.strip()]
    try:
        lay = [[int(v) for v in r.split(",")] for r in rows]
    except ValueError:
        raise EnumjamError(f"--layout must look like '3,5/5,3' (catalog ids), got {text!r}") from None
    if len({len(r) for r in lay}) != 1:
        raise EnumjamError("--layout: every row needs the same number of cells")
    return lay[::-1]          # internal rows count from the bottom


def load_packings(args):
    """(cells dict id -> Cell, layout or None, label)."""
    if args.cell and args.catalog:
        raise EnumjamError("give either --cell FILE or --catalog FILE --id K, not both")
    if args.layout and not args.catalog:
        raise EnumjamError("--layout needs --catalog FILE")
    if args.cell:
        from ..io import load_cell
        return {0: load_cell(args.cell)}, None, str(args.cell)
    if args.catalog:
        from .. import catalog as C
        from ..library import resolve
        cat = C.load(resolve(args.catalog))
        if args.layout:
            lay = _layout(args.layout)
            ids = sorted({v for r in lay for v in r})
            return {k: C.entry_cell(cat, k) for k in ids}, lay, f"{args.catalog} layout {args.layout}"
        if args.id is None:
            raise EnumjamError("--catalog needs --id K (the packing id) or --layout")
        return {args.id: C.entry_cell(cat, args.id)}, None, f"{args.catalog} id {args.id}"
    raise EnumjamError("give --catalog FILE --id K, --catalog FILE --layout ROWS, or --cell FILE")


def run(args):
    from .. import tessellation as T
    from ..validate import check_cells

    if args.plot:
        p = Path(args.plot)
        check_plot(p, extra=(p.with_name(p.stem + "_lambda" + p.suffix),))
    cells, lay, label = load_packings(args)
    if lay is not None:
        n_rows, n_cols = len(lay), len(lay[0])
    else:
        if args.size is None:
            raise EnumjamError("--size n is required (or --layout)")
        n_rows = args.size
        n_cols = args.cols if args.cols is not None else args.size
    if n_rows < 1 or n_cols < 1:
        raise EnumjamError(f"--size/--cols must be >= 1, got {n_rows} x {n_cols}")
    if args.theta_steps < 1:
        raise EnumjamError(f"--theta-steps must be >= 1, got {args.theta_steps}")
    if args.shear_steps < 2:
        raise EnumjamError(f"--shear-steps must be >= 2, got {args.shear_steps}")
    check_cells(n_rows, n_cols, max(c.n for c in cells.values()), args.force)
    pressures = T.parse_pressures(args.pressures)
    thetas = T.theta_grid(args.theta_steps)
    release = T.parse_release(args.release, n_rows, n_cols)
    asm = T.build(cells, n_rows, n_cols, layout=lay, release=release, eps_pb=args.eps_pb, eps_bb=args.eps_bb)
    res = T.modulus_sweep(asm, pressures, thetas, method=args.method, n_steps=args.shear_steps,
                          dgamma=args.dgamma, rest=args.rest)
    states = res.pop("states")
    rec = {"source": label, "layout": asm.layout[::-1].tolist() if lay is not None else None,
           "keys": [int(k) if isinstance(k, (int, np.integer)) else str(k) for k in asm.keys],
           "release": release, "release_vertices": asm.released_vertices().tolist(),
           "eps_pp": asm.cell.eps_pp, "eps_pb": asm.cell.eps_pb, "eps_bb": asm.cell.eps_bb,
           **asm.counts(), "build": asm.build_info}
    rec.update(res)
    if not args.no_single:
        single = {}
        for key, cell in cells.items():
            row = {}
            for e in (asm.cell.eps_bb, 0.5 * asm.cell.eps_bb):
                s = T.single_cell_sweep(cell, pressures, thetas, eps_bb=e, eps_pb=args.eps_pb, rest=args.rest)
                row[f"{e:g}"] = s["lambda"]
            single[str(key)] = row
        rec["single_cell"] = single
    if args.plot:
        plot_assembly(asm, states, rec, args.plot)
    if args.json:
        emit_json(rec)
    else:
        print(f"{label}: {n_rows} x {n_cols} cells, {asm.cell.nv} vertices, {len(asm.cell.springs)} springs, "
              f"{asm.cell.n_free()} free DOFs, released {release or 'none'}")
        print(f"  method {args.method}, rest {args.rest} (lambda against the {res['pressure_kind']} pressure); "
              f"p = {', '.join(f'{p:.1e}' for p in res['pressures'])}")
        if res["lambda"] is not None:
            for t, lam, g0 in zip(thetas, res["lambda"], res["G0"]):
                print(f"  theta/pi = {t / np.pi:.4f}   G0 = {g0:.6e}   lambda = {lam:+.6f}")
        print(f"  max |F_xy - gamma| at p = {pressures[0]:.1e}: {np.max(res['nonaffine']['max_abs'][0]):.3e}")
        print(f"  rearrangements: {len(res['rearrangements'])}")
    return 0


def plot_assembly(asm, states, rec, path):
    """The paper's assembly figure at the lowest and the highest pressure: cells shaded by packing and
    position type, contacts red, clamped outer vertices blue, free inner vertices red, released outer
    vertices as red crosses (legend).  The high-pressure panel adds arrows for the non-affine
    displacement of disks and vertices from the low-pressure state (the affine part of the
    compression removed, magnified as its legend says), which the eye cannot see in the disks.
    FILE_lambda.png: lambda(theta) of the assembly beside the single cells'."""
    import matplotlib
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from .. import tessellation as T
    from ..contacts import analyze
    from ..plot import draw_cell, plt, save_figure

    ptype = T.position_types(asm.n_rows, asm.n_cols)
    kinds = {}
    for r in range(asm.n_rows):
        for c in range(asm.n_cols):
            kinds.setdefault((int(asm.layout[r, c]), int(ptype[r, c])), len(kinds))
    cmap = matplotlib.colormaps["Pastel1" if len(kinds) <= 9 else "tab20"]
    cell_kind = {asm.cell_index(r, c): kinds[(int(asm.layout[r, c]), int(ptype[r, c]))]
                 for r in range(asm.n_rows) for c in range(asm.n_cols)}
    outer = asm.outer_mask()
    vcol = np.where(outer, "tab:blue", "tab:red")
    rel = asm.released_vertices()
    ps = rec["pressure_granular"]
    show = [0, len(states) - 1] if len(states) > 1 else [0]
    fig, axes = plt.subplots(1, len(show), figsize=(5.2 * len(show), 5.6))
    axes = np.atleast_1d(axes)
    lo = states[0].cell
    for ax, i in zip(axes, show):
        c = states[i].cell
        draw_cell(ax, c, net=analyze(c, with_hessian=False), shade=lambda k: cmap(cell_kind[k] % cmap.N),
                  vertex_colors=vcol)
        if len(rel):
            v = c.verts[rel]
            ax.scatter(v[:, 0], v[:, 1], marker="x", c="red", s=60, zorder=6)
        title = f"{asm.n_rows}x{asm.n_cols} cells, p = {ps[i]:.2e}, phi = {rec['phi'][i]:.4f}"
        if i > 0:
            s_aff = np.sqrt(c.area() / lo.area())
            X0 = np.vstack([lo.pos, lo.verts])
            X1 = np.vstack([c.pos, c.verts])
            d = X1 - s_aff * X0
            dmax = float(np.abs(d).max())
            if dmax > 0:
                mag = 0.4 * float(c.radii.min()) / dmax
                ax.quiver(X1[:, 0], X1[:, 1], mag * d[:, 0], mag * d[:, 1], angles="xy", scale_units="xy",
                          scale=1.0, color="tab:green", width=0.004, zorder=7)
                ax.set_xlabel(f"green arrows: non-affine displacement since p = {ps[0]:.0e}, "
                              f"magnified x{mag:.2g}", fontsize=8)
        ax.set_title(title, fontsize=8)
    handles = [Line2D([], [], ls="", marker="o", color="tab:blue", label="outer vertex (clamped)"),
               Line2D([], [], ls="", marker="o", color="tab:red", label="inner vertex (free)"),
               Line2D([], [], color="r", lw=1.5, label="contact"),
               Patch(fc=cmap(0), ec="k", label="disks shaded by cell type")]
    if len(rel):
        handles.insert(2, Line2D([], [], ls="", marker="x", color="red", ms=8, label="released outer vertex"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    save_figure(fig, path, dpi=150)
    if rec.get("lambda") is None:
        return
    p = Path(path)
    fig, ax = plt.subplots(figsize=(5.4, 3.8))
    th = np.asarray(rec["theta"]) / np.pi
    ax.plot(th, rec["lambda"], "o-", label=f"assembly {asm.n_rows}x{asm.n_cols}")
    for key, row in (rec.get("single_cell") or {}).items():
        for e, lam in row.items():
            if lam is not None:
                ax.plot(th, lam, "--", marker="d", ms=4, label=rf"single cell {key}, $\epsilon_{{bb}}$ = {e}")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel(r"$\theta/\pi$")
    kind = rec.get("pressure_kind", "granular")
    ax.set_ylabel(rf"$\lambda(\theta) = dG/dp_{{{kind}}}$ (dimensionless)")
    ax.set_title(f"rest lengths {rec.get('rest', 'fixed')}, fits against the {kind} pressure", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, p.with_name(p.stem + "_lambda" + p.suffix), dpi=150)
