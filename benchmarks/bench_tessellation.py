"""Cost of G(theta) of tessellated assemblies against the number of cells, on the one mechanics stack.

For n x n assemblies of one hypostatic N=4 flw packing (eps_bb = 0.1) at p = 1e-7: the build
(copies, FIRE with outer vertices clamped, re-jam to 1e-7), then G(theta) at 16 angles by linear
response (`enumjam.mechanics.elastic.elastic`: one sparse Hessian, one factorisation, 4 solves) with
the dense reduced solve and the sparse LU solve as peers in the same run (their ratio, and their
agreement), and, up to 16 cells, by the quasistatic shear protocol at one angle (centred, 10 steps of
5e-9, FIRE + Newton) against linear response.

    PYTHONPATH=. python benchmarks/bench_tessellation.py [--max-size 8]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from _results import machine, table, write_section

from enumjam import tessellation as T
from enumjam.mechanics import elastic as E
from enumjam.mechanics import solve as S
from enumjam.mechanics.shear import shear_modulus


def best_of(fn, k=3):
    out, best = None, float("inf")
    for _ in range(k):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def linear(mc, th, sparse: bool):
    """G(theta) with the sparse threshold forced one way (both modules read SPARSE_DOFS)."""
    old = S.SPARSE_DOFS
    S.SPARSE_DOFS = E.SPARSE_DOFS = 0 if sparse else 10 ** 9
    try:
        el = E.elastic(mc, prepared=True)
        return el.solver, el.G(th)
    finally:
        S.SPARSE_DOFS = E.SPARSE_DOFS = old


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-size", type=int, default=8)
    args = ap.parse_args(argv)
    cell, seed = T.hypostatic_packing(4, eps_bb=0.1)
    th = T.theta_grid(16)
    mc2 = E.mechanics_cell(T.build(cell, 2).cell)
    linear(mc2, th, True)                      # compile the kernels
    rows = []
    for n in [s for s in (2, 4, 6, 8, 16) if s <= args.max_size]:
        t0 = time.perf_counter()
        asm = T.build(cell, n)
        t_build = time.perf_counter() - t0
        mc = E.mechanics_cell(asm.cell)
        k = 3 if n <= 8 else 1
        t_dense, (_, Gd) = best_of(lambda mc=mc: linear(mc, th, False), k)
        t_sparse, (_, Gs) = best_of(lambda mc=mc: linear(mc, th, True), k)
        agree = float(np.abs(Gs - Gd).max() / np.abs(Gd).max())
        t_sh, gs = "-", "-"
        if n <= 4:
            t1 = time.perf_counter()
            r = shear_modulus(mc, th[3], n_steps=10, dgamma=5e-9, fire=T.assembly_fire(mc), prepared=True)
            t_sh = f"{time.perf_counter() - t1:.2f}"
            gs = f"{abs(r.G - Gs[3]) / abs(Gs[3]):.1e}"
        rows.append([n * n, asm.cell.n, mc.n_free(), f"{t_build:.2f}", f"{t_dense:.3f}", f"{t_sparse:.3f}",
                     f"{t_dense / t_sparse:.2f}", f"{agree:.1e}", t_sh, gs, f"{Gs[0]:.6e}"])
        print(rows[-1], flush=True)
    md = (f"G(theta) of n x n assemblies of one hypostatic N=4 flw packing (seed {seed}, eps_bb = 0.1) at "
          f"p = 1e-7 with `enumjam.mechanics.elastic` (Hessian, factorisation, 16 angles; best of 3 up to "
          f"64 cells): the dense reduced solve and the sparse LU solve in the same run, their time ratio "
          f"and max relative difference of G; `shear`: one angle, centred, 10 steps of 5e-9 (FIRE + "
          f"Newton), relative difference from linear response. The default switches to sparse above "
          f"{S.SPARSE_DOFS} free DOFs. Machine: {machine()}.\n\n"
          + table(["cells", "disks", "free DOFs", "build s", "dense 16 angles s", "sparse 16 angles s",
                   "dense / sparse", "|sparse - dense|/G", "shear 1 angle s", "|shear - linear|/G", "G(0)"],
                  rows))
    write_section("bench_tessellation", md)
    print(md)


if __name__ == "__main__":
    main()
