"""`enumjam modes`: vibrational modes and quartic modes of one packing (paper Appendix A)."""
from __future__ import annotations

from ..errors import EnumjamError
from ..validate import range_values
from .common import check_plot, dps_int, emit_json, log_range, nonempty_text, positive_float

MAX_DELTA = 1.0     # largest --delta-range amplitude, in small-disk diameters along a unit mode


def add_source_args(p) -> None:
    """--catalog FILE --id K, or --cell FILE (the JSON that `enumjam jam --json` prints)."""
    p.add_argument("--catalog", type=nonempty_text, metavar="FILE",
                   help="catalog file, or a committed catalog's name such as fxw/N4")
    p.add_argument("--id", type=int, metavar="K", help="packing id in the catalog")
    p.add_argument("--cell", type=nonempty_text, metavar="FILE",
                   help="a cell JSON (enumjam jam --json) instead of a catalog entry")


def load_source(args):
    """(cell, label) from --catalog/--id or --cell; one-line EnumjamError otherwise."""
    if args.cell and args.catalog:
        raise EnumjamError("give either --cell FILE or --catalog FILE --id K, not both")
    if args.cell:
        from ..io import load_cell
        return load_cell(args.cell), str(args.cell)
    if args.catalog:
        if args.id is None:
            raise EnumjamError("--catalog needs --id K (the packing id)")
        from .. import catalog as C
        from ..library import resolve
        cat = C.load(resolve(args.catalog))
        return C.entry_cell(cat, args.id), f"{args.catalog} id {args.id}"
    raise EnumjamError("give --catalog FILE --id K or --cell FILE")


def publish(args, rec, fields, save_plot, title) -> bool:
    """The common tail of the one-packing commands: add ``fields`` to ``rec`` (in their order, after
    the keys already there), write ``--plot`` with ``save_plot(rec, path, title=title)``, print the
    record for ``--json``.  True when the JSON was printed (the caller then prints nothing else)."""
    rec.update(fields)
    if args.plot:
        save_plot(rec, args.plot, title=title)
    if args.json:
        emit_json(rec)
        return True
    return False


def register(sub):
    p = sub.add_parser("modes", help="eigenmodes and quartic modes of one packing",
                       description="Dynamical-matrix eigenvalues over the free DOFs (rattlers removed, "
                                   "rigid-body modes projected out) and Delta U(delta) scans in mpmath.")
    add_source_args(p)
    p.add_argument("--all", action="store_true", help="scan every non-trivial mode, not only the small ones")
    p.add_argument("--small", type=positive_float, default=1e-3,
                   help="scan modes with eigenvalue below this")
    p.add_argument("--delta-range", type=log_range, default="1e-10:1e-2:41", metavar="LO:HI:K",
                   help="log-spaced perturbation amplitudes along each unit mode, in small-disk diameters "
                        "(0 < LO < HI <= 1, K >= 3)")
    p.add_argument("--dps", type=dps_int, default=50, help="mpmath digits (>= 20)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", type=nonempty_text, metavar="FILE.png",
                   help="eigenvalues and Delta U(delta) (paper Fig. A)")
    return p


def parse_range(text: str):
    """--delta-range LO:HI:K -> K log-spaced amplitudes (`enumjam.validate.range_values`), with LO < HI,
    K >= 3 (the fits need three points) and HI <= MAX_DELTA."""
    import numpy as np

    try:
        lo, hi, k = range_values(text, example="1e-10:1e-2:41")
    except EnumjamError as e:
        raise EnumjamError(f"--delta-range {e}") from None
    if not lo < hi or k < 3:
        raise EnumjamError(f"--delta-range needs LO < HI and at least 3 points, got {text!r}")
    if hi > MAX_DELTA:
        raise EnumjamError(f"--delta-range {text}: HI is at most {MAX_DELTA:g} (a displacement of one small-disk "
                           f"diameter along a unit mode already moves disks past their neighbours)")
    return np.geomspace(lo, hi, k)


def run(args):
    from ..mechanics.modes import quartic_analysis

    if args.plot:
        check_plot(args.plot)
    deltas = parse_range(args.delta_range)
    cell, label = load_source(args)
    rec = quartic_analysis(cell, deltas, small=args.small, scan_all=args.all,
                           dps=args.dps)
    if publish(args, rec, {"source": label}, save_modes_plot, f"{cell.bc} N={cell.n} ({label})"):
        return 0
    print(f"{label}: {cell.bc} N={cell.n}, N_c = {rec['n_contacts']}, N_d = {rec['n_dof']} ({rec['stability']}), "
          f"rattlers {rec['rattlers']}")
    print(f"  {rec['n_zero']} rigid-body zero modes projected out; {len(rec['eigenvalues'])} non-trivial eigenvalues, "
          f"smallest {rec['eigenvalues'][0]:.4e}" if rec["eigenvalues"] else "  no non-trivial modes")
    print(f"  quartic modes: {rec['n_quartic']} (N_d - N_c = {rec['expected_quartic']})")
    for q in rec["quartic_modes"]:
        print(f"    mode {q['mode']}: lambda = {q['eigenvalue']:.4e}, exponent {q['exponent_small']:.3f} -> "
              f"{q['exponent_large']:.3f}, delta_c = {q['delta_c']:.3e}")
    return 0


def save_modes_plot(rec: dict, path, title=None) -> None:
    """(a) sorted eigenvalues (zero modes included), (b) Delta U(delta) at the resolved amplitudes
    (`mechanics.modes.scan_mode`) with slope-2 and slope-4 guides."""
    import numpy as np

    from ..plot import plt, save_figure  # the Agg backend

    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3.6))
    zero = np.abs(rec["zero_eigenvalues"])
    ev = np.asarray(rec["eigenvalues"])
    allev = np.concatenate([np.maximum(zero, 1e-30), ev])
    idx = np.arange(1, len(allev) + 1)
    a.semilogy(idx[:len(zero)], allev[:len(zero)], "o", color="0.5", label="rigid body")
    qm = {q["mode"] for q in rec["quartic_modes"]}
    colors = plt.cm.viridis(np.linspace(0, 0.9, max(len(rec["scanned"]), 1)))
    cmap = {s["mode"]: colors[i] for i, s in enumerate(rec["scanned"])}
    for i, lam in enumerate(ev):
        a.semilogy(len(zero) + i + 1, max(lam, 1e-30), "s" if i in qm else "o",
                   color=cmap.get(i, "k"), ms=7 if i in qm else 5)
    from matplotlib.ticker import MaxNLocator
    a.xaxis.set_major_locator(MaxNLocator(integer=True))
    a.set_xlabel("mode index i (rigid-body modes first)")
    a.set_ylabel(r"eigenvalue $\lambda^M_i$ [$\epsilon_{pp}/\sigma_s^2$]")
    from matplotlib.lines import Line2D
    a.legend(handles=[Line2D([], [], ls="", marker="o", color="0.5", label="rigid body (projected out)"),
                      Line2D([], [], ls="", marker="s", color="k", label="quartic mode"),
                      Line2D([], [], ls="", marker="o", color="k", label="other modes")], fontsize=6)
    a.set_title("(a) eigenvalues", fontsize=9)
    d = np.asarray(rec["deltas"])
    first = None            # (delta, Delta U) of the first mode's first resolved amplitude
    for s in rec["scanned"]:
        du = np.asarray(s["dU"])
        ok = np.asarray(s.get("resolved", np.ones(len(d), bool)), dtype=bool)   # the fitted amplitudes only
        b.loglog(d[ok], np.abs(du[ok]), "-o" if s["quartic"] else "-", ms=3, color=cmap[s["mode"]],
                 label=f"mode {s['mode']}" + (" (quartic)" if s["quartic"] else ""))
        if first is None and ok.any():
            first = (d[ok][0], abs(du[ok][0]))
    if first is not None:
        dd = d[d >= first[0]]
        b.loglog(dd, first[1] * (dd / first[0]) ** 2, "k--", lw=0.8, label="slope 2")
        b.loglog(dd[len(dd) // 2:], 1e-1 * (dd[len(dd) // 2:]) ** 4, "k-.", lw=0.8, label="slope 4")
    b.set_xlabel(r"amplitude $\delta$ along the unit eigenvector [$\sigma_s$]")
    b.set_ylabel(r"$\Delta U$ [$\epsilon_{pp}$]")
    b.set_title("(b) energy along eigenvectors", fontsize=9)
    if len(rec["scanned"]) <= 8:
        b.legend(fontsize=6)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=150)
