"""Run time against error: the fronts of phi_J, of G(theta) and of the quartic crossover delta_c.

    python studies/fronts.py phi [--quick]      # phi_J front  -> RESULTS.md `fronts_phi`, docs/figures/front_phi.png
    python studies/fronts.py G [--quick]        # G(theta) front -> `fronts_G`, docs/figures/front_G.png
    python studies/fronts.py quartic [--quick]  # delta_c front -> `fronts_quartic`, docs/figures/front_quartic.png
    python studies/fronts.py peers [--quick]    # minimization peers (scipy, jax-md) -> `fronts_peers`

Every setting is one marker: x = wall time of one evaluation (best of a few repeats, this machine, the
other settings measured in the same run), y = its error against the reference named in the table.
docs/fronts.md reads the fronts and chooses the defaults.
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "XLA_FLAGS"):
    os.environ.setdefault(_v, "1" if _v != "XLA_FLAGS" else "--xla_cpu_multi_thread_eigen=false")

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import matplotlib
import mpmath as mp
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from enumjam import catalog as CAT
from enumjam import potentials as P
from enumjam import refine as R
from enumjam.classify import contact_graph, graph_from_edges, same_graph
from enumjam.contacts import analyze
from enumjam.fire import FireParams
from enumjam.mechanics import compression as CP
from enumjam.mechanics import elastic as E
from enumjam.mechanics.modes import quartic_analysis
from enumjam.mechanics.shear import shear_modulus
from enumjam.protocols import jam
from enumjam.report import machine, table
from enumjam.report import write_section as _write_section

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
FLOOR = 1e-120          # an error of exactly 0 is drawn here


RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "RESULTS.md"


def write_section(name: str, markdown: str) -> None:
    """Rewrite the block <!-- name --> of benchmarks/RESULTS.md (the fronts are tables there)."""
    _write_section(RESULTS, name, markdown)


def timed(f, *args, repeat=1, **kw):
    """(f(*args, **kw), best wall time of ``repeat`` calls)."""
    out, best = None, np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = f(*args, **kw)
        best = min(best, time.perf_counter() - t)
    return out, best


def figure(path, points, xlabel, ylabel, title, hlines=(), zoom=None):
    """points: {label: (times, errors)}; one numbered marker per setting at (median time, median error),
    bars to the smallest and largest error; the legend (right) names each number.  ``zoom`` = (ymin, ymax,
    xmax): a second panel (left) with the settings whose median falls in that window.  The data go to
    the same path with suffix .json, so that ``--replot`` redraws the figure without measuring again."""
    path.with_suffix(".json").write_text(json.dumps(
        {"points": {k: [list(map(float, t)), list(map(float, e))] for k, (t, e) in points.items()},
         "xlabel": xlabel, "ylabel": ylabel, "title": title, "hlines": list(hlines), "zoom": zoom}, indent=0))
    if zoom:
        fig, (az, ax) = plt.subplots(1, 2, figsize=(16, 6.5), gridspec_kw={"width_ratios": [1, 1.3]})
        sub = {k: v for k, v in points.items() if zoom[0] <= np.median(v[1]) <= zoom[1]
               and np.median(v[0]) <= zoom[2]}
        _panel(az, sub, list(points), xlabel, ylabel, "zoom: float64 settings", hlines, legend=False)
        az.set_ylim(zoom[0] / 3, zoom[1] * 3)
    else:
        fig, ax = plt.subplots(figsize=(13, 6.5))
    _panel(ax, points, list(points), xlabel, ylabel, title, hlines, legend=True)
    fig.subplots_adjust(wspace=0.25)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)


def _panel(ax, points, order, xlabel, ylabel, title, hlines, legend):
    cmap = plt.get_cmap("tab20")
    marks = "osD^v<>ph*X"
    for lab, (ts, es) in points.items():
        i = order.index(lab)
        ts, es = np.asarray(ts, float), np.maximum(np.asarray(es, float), FLOOR)
        t, e = np.median(ts), np.median(es)
        ax.errorbar([t], [e], yerr=[[e - es.min()], [es.max() - e]], fmt=marks[(i // 20) % len(marks)],
                    color=cmap(i % 20), ms=6, capsize=3, label=f"{i + 1}: {lab}")
        ax.annotate(str(i + 1), (t, e), textcoords="offset points", xytext=(4, 3), fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    for y, lab in hlines:
        ax.axhline(y, ls=":", color="grey", lw=1)
        ax.annotate(lab, (0.01, y), xycoords=("axes fraction", "data"), fontsize=8, va="bottom", color="grey",
                    annotation_clip=True)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    if legend:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)


def summary_rows(points, ref_name):
    rows = []
    for lab, (ts, es) in points.items():
        es = np.asarray(es, float)
        rows.append([lab, len(es), f"{np.median(ts) * 1e3:.3g}", f"{np.median(es):.1e}", f"{es.max():.1e}", ref_name])
    return rows


# ------------------------------------------------------------------ phi_J
def phi_cells(quick):
    out = []
    for bc in ("pbc", "fxw", "flw"):
        for n in ((4,) if quick else (4, 8)):
            cat = CAT.load(ROOT / "catalog" / bc / f"N{n}.json")
            ids = sorted(e["id"] for e in cat["packings"])[: (1 if quick else 2)]
            out += [(bc, n, cat, i) for i in ids]
    return out


def phi_front(quick=False):
    ftols = (1e-8, 1e-10, 1e-12, 1e-13) if quick else (1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14)
    pts = defaultdict(lambda: ([], []))
    notes, detail = [], []
    jam("pbc", 2, 1.4, 0)                                              # compile
    for bc, n, cat, pid in phi_cells(quick):
        e = CAT.entry(cat, pid)
        ref_cell = CAT.entry_cell(cat, pid)
        ref = R.jamming_point(ref_cell, dps=100)                        # the reference, from the catalog state
        pt = cat["p_target"]
        tag = f"{bc} N={n} #{pid} ({e['stability']})"
        g_ref = graph_from_edges(n, e["labels"], e["graph"], bc != "pbc")

        def add(lab, t, val, ref=ref, tag=tag):
            pts[lab][0].append(t)
            pts[lab][1].append(float(abs(mp.mpf(val) - ref)))
            detail.append((lab, tag, t, pts[lab][1][-1]))
        for ftol in ftols:
            r, t = timed(jam, bc, n, cat["ratio"], e["seed"], p_target=pt, fire=FireParams(ftol=ftol))
            if r.status != 0:
                notes.append(f"{tag}: FIRE ftol {ftol:g} ends in status {r.status} (max |F| {r.max_force:.1e})")
                continue
            net = analyze(r.cell, with_hessian=False)
            if not same_graph(contact_graph(r.cell, net), g_ref):
                notes.append(f"{tag}: FIRE ftol {ftol:g} jams another packing (contact graph differs; "
                             f"N_c {net.n_contacts})")
                continue
            add(f"FIRE ftol {ftol:g}", t, r.cell.phi())
            rf, t1 = timed(R.refine, r.cell, pt, net=net, repeat=3)
            add(f"FIRE {ftol:g} + Newton", t + t1, rf.phi)
            pf, t2 = timed(R.phi_j_float, r.cell, pt, net=net, repeat=3)
            add(f"FIRE {ftol:g} + Richardson", t + t2, pf)
            if ftol != 1e-13:
                continue                                               # the default FIRE state only
            for pr in (1e-9, 1e-11):
                try:
                    pf, t3 = timed(R.phi_j_float, r.cell, pr, net=net, repeat=3)
                    add(f"FIRE 1e-13 + Richardson at p={pr:g}", t + t3, pf)
                except Exception as ex:  # noqa: BLE001
                    notes.append(f"{tag}: Richardson at {pr:g}: {type(ex).__name__}")
            for dps in (30, 40, 50, 60, 100):
                pj, t4 = timed(R.jamming_point, r.cell, dps=dps, net=net)
                add(f"FIRE 1e-13 + mpmath {dps} digits", t + t4, pj)
        print(f"  phi: {tag} done", file=sys.stderr, flush=True)
    pts = dict(pts)
    big = [d for d in detail if ("Richardson" in d[0] and d[3] > 1e-9)
           or ("mpmath" in d[0] and d[3] > 10.0 ** -(int(d[0].split()[-2]) - 11))]
    notes += [f"{lab} on {tag}: error {err:.1e}" for lab, tag, _, err in big]
    figure(FIG / "front_phi.png", pts, "wall time per evaluation, jam included [s]",
           "|phi_J - phi_J(100 digits)| (packing fraction)",
           "phi_J: time against error (median over packings, bars to the worst)",
           hlines=((1e-9, "classification needs 1e-9"), (1e-40, "40 catalog digits")), zoom=(1e-16, 1e-2, 0.2))
    rows = summary_rows(pts, "jamming_point(dps=100) of the catalog state")
    cells = ", ".join(f"{bc} N={n} #{pid}" for bc, n, _, pid in phi_cells(quick))
    md = (f"## fronts: phi_J ({machine()})\n\n`python studies/fronts.py phi{' --quick' if quick else ''}`. "
          f"Packings: {cells} (catalog states; each re-jammed from its catalog seed with the paper protocol "
          f"at p_t = 1e-7 and the FIRE tolerance shown; Newton = `refine` at p_t, Richardson = `phi_j_float`, "
          f"mpmath = `jamming_point`). Time: the jam plus the step named; figure docs/figures/front_phi.png.\n\n"
          + table(["setting", "packings", "median ms", "median error", "max error", "reference"], rows)
          + ("\n\n" + "\n".join(f"- {s}" for s in notes) if notes else ""))
    return md


# ------------------------------------------------------------------ G(theta)
G_CASES = (("fxw", 4, 1, 0.37, 1e-4), ("pbc", 8, 0, 1.1, 1e-5), ("flw", 8, 3, 0.37, 1e-6))


def mp_reference_G(mc, theta, dps=50):
    """G(theta) of linear response (Eq. 1 of elastic.py) at the state refined in mpmath (refine, dps 50)
    with the contact network and the pressure held: the residual force of the float64 state removed."""
    rf = R.refine(mc, P.pressure(mc), "mp", dps=dps)          # granular pressure, as refine's equation
    c = rf.cell
    c.free[:] = mc.free
    return float(E.elastic(c, prepared=True).G(theta)[0]), float(rf.residuals[-1])


def G_linear(mc, theta):
    return E.elastic(mc, prepared=True).G(theta)[0]


def G_front(quick=False):
    pts = defaultdict(lambda: ([], []))
    notes = []
    cases = G_CASES[:1] if quick else G_CASES
    for bc, n, seed, theta, p in cases:
        cell = jam(bc, n, 1.4, seed).cell
        st = CP.compress_series(cell, [1e-7, p])[-1]
        mc = E.mechanics_cell(st.cell)
        E.relax(mc)
        G_ref, res = mp_reference_G(mc, theta)
        notes.append(f"{bc} N={n} seed {seed}, theta={theta}, p={p:g}: G_ref = {G_ref:.15g} (mp residual {res:.1e})")

        def add(lab, t, g, G_ref=G_ref):
            pts[lab][0].append(t)
            pts[lab][1].append(abs(g - G_ref) / abs(G_ref))
        g, t = timed(G_linear, mc, theta, repeat=20)
        add("linear (float64, FIRE + polish)", t, g)
        raw = E.mechanics_cell(st.cell)
        E.relax(raw, newton=0)
        g, t = timed(G_linear, raw, theta, repeat=20)
        add("linear (float64, FIRE 1e-13 only)", t, g)
        shear_modulus(mc, theta, prepared=True)                       # compile
        dgs = (1e-9, 1e-7, 1e-5) if quick else (1e-9, 1e-8, 1e-7, 1e-6, 1e-5)
        for dg in dgs:
            for cen in (True, False):
                r, t = timed(shear_modulus, mc, theta, dgamma=dg, prepared=True, centered=cen, repeat=2)
                add(f"shear dg {dg:g} {'centred' if cen else 'one-sided'} (FIRE + Newton)", t, r.G)
        for ftol in (1e-9, 1e-11, 1e-13):
            for dg in (1e-7, 1e-5):
                r, t = timed(shear_modulus, mc, theta, dgamma=dg, fire=FireParams(ftol=ftol), newton=0,
                             prepared=True, repeat=2)
                add(f"shear dg {dg:g} centred, FIRE {ftol:g} only", t, r.G)
        print(f"  G: {bc} N={n} done", file=sys.stderr, flush=True)
    pts = dict(pts)
    figure(FIG / "front_G.png", pts, "wall time per evaluation of G(theta) at one (theta, p) [s]",
           "|G - G_ref| / |G_ref|", "G(theta): time against error (median over 3 cells, bars to the worst)",
           hlines=((1e-6, "1e-6"),))
    rows = summary_rows(pts, "linear response at the mp-refined state")
    md = (f"## fronts: G(theta) ({machine()})\n\n`python studies/fronts.py G{' --quick' if quick else ''}`. "
          f"Cells compressed (protocol 2) from a paper-protocol jam to p; every vertex clamped; shear = "
          f"`shear_modulus` with 10 steps; reference: linear response evaluated at the state refined by "
          f"`refine(..., 'mp', dps=50)` at the cell's own granular pressure (residual force removed), not an "
          f"mpmath linear response. Figure docs/figures/front_G.png.\n\n"
          + table(["setting", "cells", "median ms", "median rel. error", "max rel. error", "reference"], rows)
          + "\n\n" + "\n".join(f"- {s}" for s in notes))
    return md


# ------------------------------------------------------------------ quartic crossover
def quartic_front(quick=False):
    cat = CAT.load(ROOT / "catalog" / "flw" / "N4.json")
    hyp = [e["id"] for e in cat["packings"] if e["stability"] == "hypostatic"][: (1 if quick else 2)]
    pts = defaultdict(lambda: ([], []))
    notes = []
    for pid in hyp:
        cell = CAT.entry_cell(cat, pid)
        ref = quartic_analysis(cell, deltas=np.geomspace(1e-10, 1e-2, 161), dps=60)
        dref = [q["delta_c"] for q in ref["quartic_modes"]]
        notes.append(f"flw N=4 #{pid}: reference (161 deltas, 60 digits) delta_c = "
                     + ", ".join(f"{d:.10g}" for d in dref))
        for k in ((11, 41) if quick else (11, 21, 41, 81)):
            for dps in ((20, 50) if quick else (20, 25, 30, 50)):
                rec, t = timed(quartic_analysis, cell, deltas=np.geomspace(1e-10, 1e-2, k), dps=dps)
                dc = [q["delta_c"] for q in rec["quartic_modes"]]
                if len(dc) != len(dref):
                    notes.append(f"#{pid} {k} deltas, {dps} digits: {len(dc)} quartic modes, reference {len(dref)}")
                    continue
                err = max(abs(a - b) / b for a, b in zip(dc, dref))
                pts[f"{k} deltas, {dps} digits"][0].append(t)
                pts[f"{k} deltas, {dps} digits"][1].append(err)
        print(f"  quartic: #{pid} done", file=sys.stderr, flush=True)
    pts = dict(pts)
    figure(FIG / "front_quartic.png", pts, "wall time of quartic_analysis [s]",
           "|delta_c - delta_c,ref| / delta_c,ref", "quartic crossover delta_c: time against error",
           hlines=((1e-2, "1 %"),))
    rows = summary_rows(pts, "161 deltas in [1e-10, 1e-2], 60 digits")
    md = (f"## fronts: quartic crossover ({machine()})\n\n`python studies/fronts.py quartic"
          f"{' --quick' if quick else ''}`. `quartic_analysis` of hypostatic flw N=4 catalog packings, deltas "
          f"log-spaced in [1e-10, 1e-2]; delta_c = sqrt(a/b) of the fit dU = a delta^2 + b delta^4. Figure "
          f"docs/figures/front_quartic.png.\n\n"
          + table(["setting", "packings", "median ms", "median rel. error", "max rel. error", "reference"], rows)
          + "\n\n" + "\n".join(f"- {s}" for s in notes))
    return md


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("front", choices=("phi", "G", "quartic", "peers"))
    ap.add_argument("--quick", action="store_true", help="fewer cells and settings")
    ap.add_argument("--no-write", action="store_true", help="do not touch RESULTS.md")
    ap.add_argument("--replot", action="store_true", help="redraw the figure from its saved .json only")
    a = ap.parse_args(argv)
    FIG.mkdir(parents=True, exist_ok=True)
    if a.replot:
        name = {"phi": "front_phi", "G": "front_G", "quartic": "front_quartic", "peers": "front_minimize"}[a.front]
        src = FIG / f"{name}.json"
        if not src.exists():
            print(f"fronts: no saved data {src}; run the front first", file=sys.stderr)
            return 2
        d = json.loads(src.read_text())
        figure(FIG / f"{name}.png", {k: tuple(v) for k, v in d.pop("points").items()}, **d)
        return 0
    if a.front == "peers":
        from front_peers import peers_front
        md = peers_front(a.quick)
    else:
        md = {"phi": phi_front, "G": G_front, "quartic": quartic_front}[a.front](a.quick)
    print(md)
    if not a.no_write:
        write_section(f"fronts_{a.front}", md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
