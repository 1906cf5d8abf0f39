"""Stress tests of numerical stability (jamming, refinement, linear response, rejection checks).

    python studies/stress_stability.py            # default run (~2.5 min on 2 shared cores)
    python studies/stress_stability.py --quick    # N <= 8, 1 seed (~1.5 min)
    python studies/stress_stability.py --seeds 5  # more seeds per setting

Prints four tables and rewrites the ``stress_stability`` section of studies/RESULTS.md.
Nothing under enumjam/ is changed; docs/stability.md interprets the numbers.

A. `enumjam.protocols.jam` (paper protocol unless marked ``fast``) over seeds at extreme settings,
   one factor at a time around (ratio 1.4, eps_pb = eps_bb = 1, p_t = 1e-7) plus four corners;
   N = 2, 4, 8, 16 (ratio 1: 2, 3, 5, 8, 16).  pbc has no walls, fxw no springs: settings that only
   change those stiffnesses are skipped there.  Per setting (all boundaries and N pooled): status
   counts (STATUS), rejections (reached the target but `analyze(...).stable` is False), median FIRE
   steps, the smallest contact overlap and the smallest gap of a non-touching pair (ambiguous:
   gap < 1e-9), and for FIRE failures the float64 force floor at the failing state (the median of
   max |F(x (1 + 2.2e-16 xi)) - F(x)| over free DOFs) against ftol = 1e-13.
B. `enumjam.refine` on one seed of every accepted packing with N <= 8: float64 and mpmath (dps 30)
   residual floors, Newton failures (final residual > 1e-6 p_t or above the starting residual),
   a contact network changed by the refinement, phi(p_t) float64 vs mp, phi_J from
   `phi_j_float` vs `jamming_point` (default p_start = 1e-7) vs `jamming_point` started at the
   cell's own pressure, and the smallest non-trivial Hessian eigenvalue lambda_1 and lambda_max/lambda_1.
C. `enumjam.mechanics.elastic` on a few packings: G(0) and C from the FIRE state (no polish),
   after Newton polishing, after refinement; with a residual force injected (|F| = 1e-13..1e-9);
   after translating the whole cell by (1e3, 1e3); min_eig of the reduced Hessian.
D. Inputs the code should reject or warn about, and what it does.
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections import Counter, defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

import mpmath as mp  # noqa: E402
import numpy as np  # noqa: E402

from enumjam import potentials as P  # noqa: E402
from enumjam import refine as R  # noqa: E402
from enumjam.cell import square_cell  # noqa: E402
from enumjam.contacts import analyze  # noqa: E402
from enumjam.errors import EnumjamError  # noqa: E402
from enumjam.mechanics import elastic as E  # noqa: E402
from enumjam.protocols import STATUS, jam  # noqa: E402
from enumjam.report import machine, table, write_section  # noqa: E402

RESULTS = Path(__file__).with_name("RESULTS.md")

BCS = ("pbc", "fxw", "flw")
# name: (ratio, eps_pb, eps_bb, p_target, protocol)
SETTINGS = {
    "base": (1.4, 1.0, 1.0, 1e-7, "paper"),
    "base fast": (1.4, 1.0, 1.0, 1e-7, "fast"),
    "p 1e-10": (1.4, 1.0, 1.0, 1e-10, "paper"),
    "p 1e-3": (1.4, 1.0, 1.0, 1e-3, "paper"),
    "ratio 1.0": (1.0, 1.0, 1.0, 1e-7, "paper"),
    "ratio 2.0": (2.0, 1.0, 1.0, 1e-7, "paper"),
    "pb 1e-2": (1.4, 1e-2, 1.0, 1e-7, "paper"),
    "pb 1e2": (1.4, 1e2, 1.0, 1e-7, "paper"),
    "pb 1e2 fast": (1.4, 1e2, 1.0, 1e-7, "fast"),
    "bb 1e-2": (1.4, 1.0, 1e-2, 1e-7, "paper"),
    "bb 1e2": (1.4, 1.0, 1e2, 1e-7, "paper"),
    "soft, p 1e-10": (1.4, 1e-2, 1e-2, 1e-10, "paper"),
    "stiff, p 1e-10": (1.4, 1e2, 1e2, 1e-10, "paper"),
    "r2 pb1e2 bb1e-2 p1e-3": (2.0, 1e2, 1e-2, 1e-3, "paper"),
    "r1 pb1e-2 bb1e2 p1e-10": (1.0, 1e-2, 1e2, 1e-10, "paper"),
}
FTOL = 1e-13
AMBIGUOUS = 1e-9


def applies(bc, s):
    """Skip settings that only change stiffnesses the boundary does not have."""
    ratio, epb, ebb, p, proto = s
    base = SETTINGS["base"]
    if bc == "pbc" and (epb != 1.0 or ebb != 1.0) and (ratio, p) == (base[0], base[3]):
        return False
    if bc == "fxw" and ebb != 1.0 and (ratio, epb, p) == (base[0], base[1], base[3]):
        return False
    return True


def sizes(ratio, quick):
    ns = (2, 3, 5, 8, 16) if ratio == 1.0 else (2, 4, 8, 16)
    return tuple(n for n in ns if n <= 8) if quick else ns


def force_floor(cell, trials=8, seed=0):
    """Median over relative 1-ulp perturbations of x of the change of max |F_free|."""
    rng = np.random.default_rng(seed)
    x = cell.x
    _, F0 = P.energy_forces(cell, x)
    out = []
    for _ in range(trials):
        _, F = P.energy_forces(cell, x * (1 + 2.2e-16 * rng.standard_normal(len(x))))
        out.append(np.abs(F - F0)[cell.free].max())
    return float(np.median(out))


def e(v, d=1):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-" if v is None else ("inf" if v > 0 else "nan")
    return f"{v:.{d}e}"


# ------------------------------------------------------------------ A. jamming
def part_a(seeds, quick, log):
    recs = []
    t0 = time.perf_counter()
    for name, s in SETTINGS.items():
        ratio, epb, ebb, p, proto = s
        for bc in BCS:
            if not applies(bc, s):
                continue
            for n in sizes(ratio, quick):
                for seed in range(seeds):
                    r = jam(bc, n, ratio, seed, p_target=p, eps_pb=epb, eps_bb=ebb, protocol=proto)
                    rec = dict(setting=name, bc=bc, n=n, seed=seed, status=r.status, steps=r.n_fire_steps,
                               sec=r.seconds, cell=r.cell, p=p, xmax=float(np.abs(r.cell.x).max()))
                    if r.status == 0:
                        net = analyze(r.cell)
                        ev = net.eigenvalues
                        rec.update(net=net, stable=net.stable, stability=net.stability,
                                   min_ov=net.min_overlap, min_gap=net.min_gap,
                                   lam1=float(ev[0]) if len(ev) else None,
                                   loaded=len(net.loaded_rattlers), nr=net.n_rattlers)
                    else:
                        rec.update(fmax=r.max_force, pfail=r.pressure, floor=force_floor(r.cell))
                    recs.append(rec)
        log(f"  A {name:24s} done ({time.perf_counter() - t0:6.1f} s)")
    rows = []
    for name in SETTINGS:
        rs = [r for r in recs if r["setting"] == name]
        st = Counter(r["status"] for r in rs)
        ok = [r for r in rs if r["status"] == 0]
        rej = [r for r in ok if not r["stable"]]
        fails = [r for r in rs if r["status"] == 3]
        floorlim = [r for r in fails if r["floor"] > 0.3 * FTOL and r["fmax"] < 30 * r["floor"]]
        gaps = [r["min_gap"] for r in ok]
        ovs = [r["min_ov"] / r["p"] for r in ok if r["min_ov"] > 0]
        amb = sum(g < AMBIGUOUS for g in gaps)
        rows.append([name, len(rs), " ".join(f"{k}:{v}" for k, v in sorted(st.items())),
                     f"{len(rej)}/{len(ok)}", f"{int(np.median([r['steps'] for r in rs])):d}",
                     f"{max(r['steps'] for r in rs):d}",
                     e(min(ovs)) if ovs else "-", e(min(gaps)) if gaps else "-", amb,
                     f"{len(floorlim)}/{len(fails)}",
                     e(float(np.median([r['xmax'] for r in rs])), 0),
                     f"{sum(r['sec'] for r in rs):.1f}"])
    hdr = ["setting", "jams", "status counts", "rejected/ok", "median steps", "max steps",
           "min overlap / p_t", "min gap", "gap < 1e-9", "floor-limited / FIRE fails", "median max|x|", "s"]
    return recs, hdr, rows


def fail_detail(recs):
    hdr = ["setting", "bc", "N", "seed", "status", "max F at stop", "p at stop", "float64 F floor", "max|x|"]
    rows = [[r["setting"], r["bc"], r["n"], r["seed"], r["status"], e(r["fmax"]), e(r["pfail"]),
             e(r["floor"]), f"{r['xmax']:.0f}"] for r in recs if r["status"] != 0]
    return hdr, rows


def reject_detail(recs):
    hdr = ["setting", "bc", "N", "seed", "stable", "stability", "lambda_1", "loaded rattlers", "rattlers",
           "min overlap", "min gap"]
    rows = [[r["setting"], r["bc"], r["n"], r["seed"], r["stable"], r["stability"], e(r["lam1"]), r["loaded"], r["nr"],
             e(r["min_ov"]), e(r["min_gap"])]
            for r in recs if r["status"] == 0 and (not r["stable"] or r["min_gap"] < AMBIGUOUS)]
    return hdr, rows


# ------------------------------------------------------------------ B. refinement
def part_b(recs, log, max_n=8, dps=30):
    rows = []
    t0 = time.perf_counter()
    seen = set()
    for r in recs:
        key = (r["setting"], r["bc"], r["n"])
        if r["status"] != 0 or not r["stable"] or r["n"] > max_n or key in seen:
            continue
        seen.add(key)
        c, net, p = r["cell"], r["net"], r["p"]
        out = dict(setting=r["setting"], bc=r["bc"], n=r["n"], seed=r["seed"], stab=net.stability,
                   lam1=r["lam1"], cond=float(net.eigenvalues[-1] / net.eigenvalues[0]))
        try:
            rf = R.refine(c, p, net=net)
            out["res0"], out["res64"], out["it64"] = rf.residuals[0], rf.residuals[-1], len(rf.residuals)
            n2 = analyze(rf.cell, with_hessian=False)
            out["netchg"] = (n2.n_contacts != net.n_contacts) or (n2.rattlers != net.rattlers)
            rm = R.refine(c, p, "mp", dps=dps, net=net)
            out["resmp"] = float(rm.residuals[-1])
            out["dphi"] = abs(float(rm.phi) - rf.phi)
            out["dphi_fire"] = abs(c.phi() - float(rm.phi))
            pj = R.jamming_point(c, dps=dps, net=net)
            pf = R.phi_j_float(c, p, net=net)
            out["dJ"] = abs(float(pj) - pf)
            if net.n_contacts < net.n_dof:       # hypostatic: continuation from the cell's own p
                pj2 = R.jamming_point(c, dps=dps, net=net, p_start=p)
                out["dJ_own"] = abs(float(pj2) - pf)
                out["dJ_mp"] = abs(float(pj2) - float(pj))
        except Exception as ex:  # noqa: BLE001 - reported, not hidden
            out["error"] = f"{type(ex).__name__}: {str(ex)[:60]}"
        scale = max(c.eps_pp, c.eps_pb, c.eps_bb)   # the float64 force floor grows with the stiffness
        out["fail64"] = ("res64" in out) and (out["res64"] > max(1e-6 * p, 1e-13 * scale) or out["res64"] > out["res0"])
        out["failmp"] = ("resmp" in out) and out["resmp"] > 10.0 ** (-(dps - 8))
        rows.append(out)
    log(f"  B {len(rows)} packings refined ({time.perf_counter() - t0:6.1f} s)")
    return rows


def b_tables(rows):
    agg = defaultdict(list)
    for o in rows:
        agg[(o["setting"], o["stab"] == "hypostatic")].append(o)
    hdr = ["setting", "hypostatic", "cells", "errors", "f64 Newton fails", "mp Newton fails", "net changed",
           "max f64 res",
           "max f64 res / p_t", "max mp res", "max |phi64-phimp|", "max |phi_FIRE-phi|", "max |phiJ64-phiJmp|",
           "max |phiJ64-phiJmp(own p)|", "min lambda_1", "max cond"]
    out = []
    for (name, hyp), os_ in agg.items():
        p = SETTINGS[name][3]
        g = lambda k: [o[k] for o in os_ if k in o]  # noqa: E731
        mx = lambda k: e(max(g(k))) if g(k) else "-"  # noqa: E731
        out.append([name, "yes" if hyp else "no", len(os_), sum("error" in o for o in os_),
                    sum(o["fail64"] for o in os_), sum(o.get("failmp", False) for o in os_),
                    sum(o.get("netchg", False) for o in os_),
                    mx("res64"), e(max(g("res64")) / p) if g("res64") else "-", mx("resmp"), mx("dphi"),
                    mx("dphi_fire"), mx("dJ"), mx("dJ_own"), e(min(g("lam1"))), e(max(g("cond")))])
    worst_hdr = ["setting", "bc", "N", "seed", "stability", "f64 res (start -> end)", "mp res", "|phiJ64 - phiJmp|",
                 "own p", "lambda_1", "error"]
    worst = [[o["setting"], o["bc"], o["n"], o["seed"], o["stab"],
              f"{e(o.get('res0'))} -> {e(o.get('res64'))}", e(o.get("resmp")), e(o.get("dJ")), e(o.get("dJ_own")),
              e(o["lam1"]), o.get("error", "")]
             for o in rows if o["fail64"] or o.get("failmp") or o.get("dJ", 0) > 1e-9 or "error" in o
             or o.get("netchg")]
    return hdr, out, worst_hdr, worst


# ------------------------------------------------------------------ C. linear response
def G0(el):
    return float(el.G(0.0)[0])


def part_c(recs, log):
    t0 = time.perf_counter()
    picks = [("base", "fxw", 8), ("base", "pbc", 8), ("base", "flw", 8), ("p 1e-10", "flw", 4),
             ("p 1e-10", "fxw", 8), ("pb 1e2 fast", "fxw", 8), ("ratio 1.0", "fxw", 8)]
    rows = []
    rng = np.random.default_rng(1)
    for name, bc, n in picks:
        cand = [r for r in recs if (r["setting"], r["bc"], r["n"]) == (name, bc, n) and r["status"] == 0
                and r["stable"]]
        if not cand:
            continue
        r = cand[0]
        cell, p = r["cell"], r["p"]
        o = dict(case=f"{name} {bc} N={n} s{r['seed']}", stab=r["stability"])
        # reference: refined (float64 Newton on the fixed network) then prepared and polished
        ref = E.mechanics_cell(R.refine(cell, p).cell)
        E.newton_polish(ref)
        el_ref = E.elastic(ref, prepared=True)
        g_ref = G0(el_ref)
        o["G"] = g_ref
        o["min_eig"] = el_ref.min_eig
        _, Fr = P.energy_forces(ref)
        o["F_ref"] = float(np.abs(Fr[ref.free]).max())
        # FIRE state, no polish
        raw = E.mechanics_cell(cell)
        _, F = P.energy_forces(raw)
        o["F_raw"] = float(np.abs(F[raw.free]).max())
        o["d_raw"] = abs(G0(E.elastic(raw, prepared=True)) - g_ref) / abs(g_ref)
        pol = raw.copy()
        o["F_pol"] = E.newton_polish(pol)
        el_pol = E.elastic(pol, prepared=True)
        o["d_pol"] = abs(G0(el_pol) - g_ref) / abs(g_ref)
        o["dC_pol"] = float(np.abs(el_pol.C - el_ref.C).max() / np.abs(el_ref.C).max())
        # injected residual force: x -> x + delta u, |F| ~ target
        fidx = np.flatnonzero(ref.free)
        H = P.hessian(ref, free_only=False)[np.ix_(fidx, fidx)]
        u = rng.standard_normal(len(fidx))
        u /= np.linalg.norm(u)
        sens = {}
        for tgt in (1e-13, 1e-11, 1e-9):
            delta = tgt / max(np.abs(H @ u).max(), 1e-300)
            c2 = ref.copy()
            x = c2.x
            x[fidx] += delta * u
            c2.set_x(x)
            _, F2 = P.energy_forces(c2)
            try:
                dG = abs(G0(E.elastic(c2, prepared=True)) - g_ref) / abs(g_ref)
            except EnumjamError:        # the displaced state's Hessian is singular: no modulus
                dG = float("nan")
            sens[tgt] = (float(np.abs(F2[c2.free]).max()), dG)
        o["inj"] = sens
        # translation by (1e3, 1e3): elastic() re-centres walled cells, prepared=True does not
        sh = cell.copy()
        sh.pos = np.ascontiguousarray(sh.pos + 1e3)
        if sh.nv:
            sh.verts = np.ascontiguousarray(sh.verts + 1e3)
        o["d_shift"] = abs(G0(E.elastic(sh)) - G0(E.elastic(cell))) / abs(g_ref)
        shp = ref.copy()
        shp.pos = np.ascontiguousarray(shp.pos + 1e3)
        if shp.nv:
            shp.verts = np.ascontiguousarray(shp.verts + 1e3)
        _, F3 = P.energy_forces(shp)
        o["F_shift"] = float(np.abs(F3[shp.free]).max())
        o["d_shift_prep"] = abs(G0(E.elastic(shp, prepared=True)) - g_ref) / abs(g_ref)
        o["dp_shift"] = abs(P.pressure(shp) - P.pressure(ref)) / P.pressure(ref)
        o["F_shift_pol"] = E.newton_polish(shp)
        o["d_shift_pol"] = abs(G0(E.elastic(shp, prepared=True)) - g_ref) / abs(g_ref)
        rows.append(o)
    log(f"  C {len(rows)} cells ({time.perf_counter() - t0:6.1f} s)")
    hdr = ["case", "stability", "G(0)", "min_eig", "max F: FIRE / polished / refined", "dG/G no polish",
           "dG/G polished", "dC polished", "dG/G at injected |F| 1e-13, 1e-11, 1e-9",
           "shift 1e3: max F / dp/p / dG/G prepared / after polish", "dG/G elastic() of shifted cell"]
    out = [[o["case"], o["stab"], f"{o['G']:.6e}", e(o["min_eig"]),
            f"{e(o['F_raw'])} / {e(o['F_pol'])} / {e(o['F_ref'])}", e(o["d_raw"]), e(o["d_pol"]), e(o["dC_pol"]),
            ", ".join(e(v[1]) for v in o["inj"].values()),
            f"{e(o['F_shift'])} / {e(o['dp_shift'])} / {e(o['d_shift_prep'])} / {e(o['d_shift_pol'])}",
            e(o["d_shift"])] for o in rows]
    return hdr, out


# ------------------------------------------------------------------ D. reject or warn
def probe(fn):
    """Run fn; return 'raises X: msg', 'warns: msg' or its own description of a silent result."""
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        try:
            res = fn()
        except EnumjamError as ex:
            return f"rejects (EnumjamError: {str(ex)[:70]})"
        except Exception as ex:  # noqa: BLE001
            return f"crashes ({type(ex).__name__}: {str(ex)[:70]})"
    if w:
        return f"warns ({str(w[0].message)[:60]}); {res}"
    return f"silent: {res}"


def part_d(recs, log):
    t0 = time.perf_counter()
    rows = []
    # 1. a load-bearing chain: two disks in a row between two fxw walls (buckling saddle)
    L = 1.999
    h = (1 + L) / 6                       # force balance of the chain: (1 - r) = (1 - h / R) / R
    chain = square_cell("fxw", np.array([0.5, 0.5]), np.array([[h, L / 2], [L - h, L / 2]]), L)

    def d1():
        net = analyze(chain)
        el = E.elastic(chain)
        return (f"analyze.stable={net.stable} (loaded rattlers {net.loaded_rattlers}); elastic() strips them "
                f"silently: min_eig={el.min_eig:.1e}, G(0)={G0(el):.1e}")

    def d1b():
        c = chain.copy()
        c.clamp_vertices()
        elp = E.elastic(c, prepared=True)
        return f"min_eig={elp.min_eig:.2e}, G(0)={G0(elp):.3e}"
    rows.append(["elastic(prepared=True) of the same chain (singular reduced Hessian)", probe(d1b)])
    rows.append(["elastic() of an unstable state (2-disk chain between fxw walls)", probe(d1)])
    # 2. Gauss-Newton without a line search on hypostatic flw cells at low p (float64 and mp)
    c4 = jam("flw", 4, 1.4, 0, p_target=1e-10).cell
    c8 = jam("flw", 8, 1.4, 0, p_target=1e-10).cell
    rows.append(["float64 refine(p=5e-11) of jam('flw', 4, 1.4, 0, p_target=1e-10)",
                 probe(lambda: "residuals " + ", ".join(f"{h:.1e}" for h in R.refine(c4, 5e-11).residuals)
                       + " returned, no flag")])
    rows.append(["mp refine(p=1e-10, dps=30) of jam('flw', 8, 1.4, 0, p_target=1e-10)",
                 probe(lambda: "residuals " + ", ".join(mp.nstr(h, 2) for h in R.refine(c8, 1e-10, "mp", 30).residuals)
                       + " (tol 1e-22) returned, no flag")])

    def d3():
        pj = R.jamming_point(c4, dps=30)
        pj2 = R.jamming_point(c4, dps=30, p_start=1e-10)
        return f"default p_start=1e-7: phi_J={mp.nstr(pj, 12)}; p_start=1e-10: {mp.nstr(pj2, 12)}"
    rows.append(["jamming_point of jam('flw', 4, 1.4, 0, p_target=1e-10)", probe(d3)])
    # 3. refine of an unjammed (dilute) cell: no contacts
    dil = square_cell("fxw", np.array([0.5, 0.7]), np.array([[1.0, 1.0], [3.0, 3.0]]), 4.0)
    rows.append(["refine() of an unjammed cell (no contacts)",
                 probe(lambda: f"phi={R.refine(dil, 1e-7).phi:.4f}, residuals {R.refine(dil, 1e-7).residuals}")])
    # 4. refine far from the cell's pressure: the fixed network treats contacts as two-sided springs
    for bc, n, seed, pt in (("fxw", 8, 1, 1e-2), ("pbc", 8, 0, 1e-2)):
        c = jam(bc, n, 1.4, seed).cell

        def d4(c=c, pt=pt):
            rf = R.refine(c, pt)
            n0, n1 = analyze(c, with_hessian=False), analyze(rf.cell)
            return (f"residual {rf.residuals[-1]:.1e}; overlapping contacts {n0.n_contacts} -> {n1.n_contacts}, "
                    f"analyze(result).stable={n1.stable}; not checked by refine")
        rows.append([f"refine(p={pt:g}) of jam('{bc}', {n}, 1.4, {seed}) (jammed at 1e-7)", probe(d4)])
    # 6. validation of jam's inputs
    rows.append(["jam(p_target=1e-16)", probe(lambda: f"status {jam('pbc', 2, 1.4, 0, p_target=1e-16).status}")])
    rows.append(["jam(p_target=1.0)", probe(lambda: jam("pbc", 2, 1.4, 0, p_target=1.0).status)])
    rows.append(["jam(eps_pb=1e6)", probe(lambda: (lambda r: f"status {r.status} ({STATUS[r.status]}), "
                                                  f"{r.n_fire_steps} steps")(jam("fxw", 4, 1.4, 0, eps_pb=1e6)))])
    rows.append(["jam_loop status 3: which FIRE failure?", "silent: fire_run's code (1 max_steps, 2 uphill, "
                 "3 non-finite) is dropped by jam_loop; JamResult has only max_force"])
    log(f"  D {len(rows)} probes ({time.perf_counter() - t0:6.1f} s)")
    return ["probe", "outcome"], rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N <= 8 and one seed")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per (setting, bc, N) (default 3)")
    ap.add_argument("--no-write", action="store_true", help="do not touch RESULTS.md")
    a = ap.parse_args()
    seeds = a.seeds or (1 if a.quick else 3)
    T = time.perf_counter()

    def log(s):
        print(s, flush=True)

    # warm the JIT caches so compile time is not charged to the first setting
    jam("pbc", 2, 1.4, 0, protocol="fast")
    recs, ha, ra = part_a(seeds, a.quick, log)
    hf, rf = fail_detail(recs)
    hr, rr = reject_detail(recs)
    rb = part_b(recs, log)
    hb, tb, hw, tw = b_tables(rb)
    hc, tc = part_c(recs, log)
    hd, td = part_d(recs, log)
    total = time.perf_counter() - T
    md = [f"## stress_stability: numerical stability stress tests ({machine()})",
          f"`python studies/stress_stability.py{' --quick' if a.quick else ''}"
          f"{' --seeds %d' % a.seeds if a.seeds else ''}`: {seeds} seed(s) per (setting, boundary, N), "
          f"{len(recs)} jams, {total:.0f} s total. Interpretation: docs/stability.md.",
          "", "### A. jamming (status 0 ok, 1 bisection exhausted, 2 too many compressions, 3 FIRE did not converge)",
          "", table(ha, ra),
          "", "FIRE failures (status != 0): state at the stop; 'float64 F floor' is the force noise of a 1-ulp "
          "perturbation of x, to compare with ftol = 1e-13.", "", table(hf, rf) if rf else "none",
          "", "Rejected (target reached, `analyze(...).stable` False) or ambiguous (min gap < 1e-9):", "",
          table(hr, rr) if rr else "none",
          "", "### B. refinement (one seed per setting, boundary and N <= 8; mp at dps 30)", "", table(hb, tb),
          "", "Cases with a float64 Newton failure, a changed network, an error, or "
          "|phi_J(float64) - phi_J(mp)| > 1e-9:",
          "", table(hw, tw) if tw else "none",
          "", "### C. linear response (G(0) relative to the refined + polished state)", "",
          "'nan' at an injected force: the displaced state's Hessian over the free DOFs is singular (a floppy mode), "
          "so it has no modulus.", "",
          table(hc, tc),
          "", "### D. bad-conditioning inputs", "", table(hd, td)]
    md = "\n".join(md)
    print("\n" + md)
    if not a.no_write:
        write_section(RESULTS, "stress_stability", md)
        print(f"\nwrote the stress_stability section of {RESULTS}")


if __name__ == "__main__":
    main()
