"""Benchmark of the mechanics of single cells .

1. G_c at one (theta, p) of an N=4 fxw packing: the quasistatic `shear` protocol against step size
   d gamma and relaxation (FIRE tolerance, with or without Newton polish), and `linear` response;
   time against error (relative to linear response, itself checked against shear to 1e-7 in the tests).
2. The whole G(theta, p) map, 32 angles x 11 pressures, of an N=8 packing with `linear`
   (compression along the family and the G evaluation timed apart).

Run: PYTHONPATH=. python benchmarks/bench_mechanics.py [--quick]; rewrites its section of benchmarks/RESULTS.md.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from _results import machine, table, write_section

from enumjam.fire import FireParams
from enumjam.mechanics import compression as CP
from enumjam.mechanics import elastic as E
from enumjam.mechanics.shear import shear_modulus
from enumjam.protocols import jam


def best_time(f, repeat=3):
    out, best = None, np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return out, best


def shear_table(theta=0.37, p=1e-4, quick=False):
    cell = jam("fxw", 4, seed=1).cell
    st = CP.compress_series(cell, [1e-7, p])[-1]
    mc = E.mechanics_cell(st.cell)
    E.relax(mc)
    el, t_lin = best_time(lambda: E.elastic(mc, prepared=True).G(theta)[0], 20)
    G_ref = el
    rows = [["linear", "-", "-", f"{G_ref:.12f}", "(reference)", f"{t_lin * 1e3:.3f}", "1"]]
    shear_modulus(mc, theta, prepared=True)       # compile
    variants = []
    for dg in (5e-9, 5e-8, 5e-7, 5e-6):
        variants.append((dg, "FIRE ftol 1e-13 + Newton", FireParams(), 4))
    for ftol in (1e-10, 1e-12, 1e-13):
        variants.append((5e-9, f"FIRE ftol {ftol:g}", FireParams(ftol=ftol), 0))
    variants.append((5e-6, "FIRE ftol 1e-13", FireParams(), 0))
    if quick:
        variants = variants[:2] + variants[4:5]
    best = None
    variants.insert(1, (5e-9, "FIRE ftol 1e-13 + Newton, one-sided (paper)", FireParams(), 4))
    for dg, relax, fire, newton in variants:
        cen = "one-sided" not in relax
        r, t = best_time(lambda dg=dg, fire=fire, newton=newton, cen=cen: shear_modulus(
            mc, theta, dgamma=dg, fire=fire, newton=newton, prepared=True, centered=cen), 2)
        err = abs(r.G - G_ref) / abs(G_ref)
        rows.append([f"shear ({relax})", f"{dg:g}", f"{r.one_minus_r2:.1e}", f"{r.G:.12f}", f"{err:.1e}",
                     f"{t * 1e3:.1f}", f"{t / t_lin:.0f}"])
        if err < 1e-6 and (best is None or t < best[1]):
            best = (err, t)
    md = (f"G_c(theta={theta}, p={p:g}) of fxw N=4 seed 1; error relative to linear response; 10 shear "
          f"steps each, centred on gamma = 0 unless marked one-sided.\n\n"
          + table(["method", "d gamma", "1 - R^2", "G", "rel. error", "ms", "x linear"], rows))
    return md, t_lin, best


def map_table(quick=False):
    res = jam("flw", 8, seed=3)
    cell = res.cell
    th = CP.theta_grid(32)
    pr = CP.pressure_grid(1e-7, 1e-2, 11)
    CP.modulus_study(cell, th, pr[:2])             # compile / warm caches
    t0 = time.perf_counter()
    states = CP.compress_series(cell, pr)
    t1 = time.perf_counter()
    G, _ = CP.G_map(states, th, "linear")
    t2 = time.perf_counter()
    use = np.array([not s.rearranged for s in states])
    _, lam, _ = CP.fit_lambda(pr, G, use) if use.sum() >= 2 else (None, None, None)
    fit = CP.fit_sinusoid(th, lam) if lam is not None else None
    rows = [["compression to 11 pressures (protocol 2)", f"{(t1 - t0) * 1e3:.0f}"],
            ["G(theta, p): 11 Hessians x 32 angles (linear)", f"{(t2 - t1) * 1e3:.1f}"],
            ["total", f"{(t2 - t0) * 1e3:.0f}"]]
    md = (f"flw N=8 seed 3 ({sum(~use)} rearranged pressures of 11); "
          + (f"lambda in [{lam.min():.3g}, {lam.max():.3g}], lambda_a = {fit[0]:.3g}, lambda_dc = {fit[2]:.3g}."
             if lam is not None else "no fit") + "\n\n" + table(["step", "ms"], rows))
    return md, t2 - t1, t2 - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    md1, t_lin, best = shear_table(quick=a.quick)
    md2, t_G, t_all = map_table(quick=a.quick)
    ratio = best[1] / t_lin if best else float("nan")
    summary = (f"Targets: 32x11 map under 0.5 s -> G evaluation {t_G * 1e3:.1f} ms, with compression "
               f"{t_all * 1e3:.0f} ms; linear >= 1000x faster than shear at equal or better error -> "
               f"fastest shear run with error < 1e-6 is {ratio:.0f}x slower than one linear call "
               f"(Hessian, solve and C for a single (theta, p)); amortized over the 32 angles of the map "
               f"one linear G costs {t_G / 352 * 1e3:.3f} ms, {best[1] / (t_G / 352):.0f}x less than shear."
               if best else "")
    md = f"## bench_mechanics ({machine()})\n\n{md1}\n\n{md2}\n\n{summary}\n"
    print(md)
    write_section("bench_mechanics", md)


if __name__ == "__main__":
    main()
