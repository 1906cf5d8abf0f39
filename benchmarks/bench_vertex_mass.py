"""FIRE on the flexible-wall (flw) ring: steps and time against the vertex mass, and jax-md's FIRE.

    python benchmarks/bench_vertex_mass.py [--ns 8 16] [--seeds 5] [--no-write]

Start states are those of benchmarks/bench_jam.py (`start_state`: the paper-protocol cell of each
seed, compressed by 1 % in phi and perturbed by N(0, 1e-3)), relaxed to max |F| < 1e-12 by
enumjam's FIRE 2.0 (`fire_minimize`) with FireParams(vertex_mass=m) for several m, and by jax-md's
`minimize.fire_descent` (FIRE 1, velocity Verlet) with enumjam's default dt_start/dt_max/n_delay/
f_inc/f_dec/alpha_start/f_alpha, in the same run.  Also printed: lambda_max of M^-1 H at the
relaxed state, which sets the stability limit dt < 2/sqrt(lambda_max) of the integrator.
Writes the section ``bench_vertex_mass`` of benchmarks/RESULTS.md.
"""
from __future__ import annotations

import argparse

import numpy as np
from _results import machine, table, write_section
from bench_jam import jax_available, run_fire, run_jaxmd, start_state

from enumjam import potentials as P
from enumjam.fire import FireParams, fire_minimize, minimize

MASSES = (1.0, 2.0, 3.0, 4.0, 8.0)


def lambda_max(cell, mv):
    """Largest eigenvalue of M^-1 H (disk mass 1, vertex mass mv) over the free DOFs."""
    H = P.hessian(cell, free_only=False)
    m = np.ones(len(H))
    m[2 * cell.n:] = mv
    return float(np.linalg.eigvalsh(H / np.sqrt(np.outer(m, m)))[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ns", type=int, nargs="+", default=[8, 16])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--ftol", type=float, default=1e-12)
    ap.add_argument("--no-write", action="store_true")
    a = ap.parse_args(argv)
    jax_ok = jax_available()
    rows = []
    for n in a.ns:
        per = {m: ([], []) for m in MASSES}
        jx = ([], [])
        lam = {1.0: [], 3.0: []}
        for s in range(a.seeds):
            cell = start_state("flw", n, seed=s)
            for m in MASSES:
                fp = FireParams(ftol=a.ftol, vertex_mass=m)
                ts, steps, _, ok = run_fire(fire_minimize, cell, fp.array(), a.reps)
                per[m][0].append(steps if ok else np.nan)
                per[m][1].append(1e3 * float(np.median(ts)))
            if jax_ok:
                ts, steps, fm, _ = run_jaxmd(cell, a.ftol, FireParams(), a.reps)
                jx[0].append(steps if fm < a.ftol else np.nan)
                jx[1].append(1e3 * float(np.median(ts)))
            relaxed = cell.copy()
            minimize(relaxed, FireParams(ftol=a.ftol, vertex_mass=3.0))
            for m in lam:
                lam[m].append(lambda_max(relaxed, m))
            print(f"flw N={n} seed {s}: steps " + ", ".join(f"m={m:g} {per[m][0][-1]}" for m in MASSES)
                  + (f", jax-md {jx[0][-1]}" if jax_ok else ""), flush=True)
        for m in MASSES:
            rows.append([n, f"enumjam FIRE 2.0, vertex_mass = {m:g}", f"{np.median(per[m][0]):.0f}",
                         f"{np.max(per[m][0]):.0f}", f"{np.median(per[m][1]):.2f}",
                         f"{np.sum(per[m][1]):.2f}", f"{np.sum(per[m][1]) / np.sum(per[1.0][1]):.2g}"])
        if jax_ok:
            rows.append([n, "jax-md fire_descent (enumjam's parameters)", f"{np.median(jx[0]):.0f}",
                         f"{np.max(jx[0]):.0f}", f"{np.median(jx[1]):.2f}", f"{np.sum(jx[1]):.2f}",
                         f"{np.sum(jx[1]) / np.sum(per[1.0][1]):.2g}"])
        rows.append([n, "lambda_max(M^-1 H) at the minimum, m_v = 1 / 3 (median)", "", "",
                     f"{np.median(lam[1.0]):.2f} / {np.median(lam[3.0]):.2f}", "", ""])
    md = (f"flw ring, FIRE from bench_jam's start states to max |F| < {a.ftol:g}, seeds 0..{a.seeds - 1}, "
          f"{machine()}.  Command: `python benchmarks/bench_vertex_mass.py`.\n\n"
          + table(["N", "method", "median steps", "max steps", "median ms", "total ms",
                   "total time / m_v = 1"], rows))
    print(md)
    if not a.no_write:
        write_section("bench_vertex_mass", md)


if __name__ == "__main__":
    main()
