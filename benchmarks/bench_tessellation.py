"""Cost of G(theta) of tessellated assemblies against the number of cells (issue 6).

For n x n assemblies of one hypostatic N=4 flw packing (eps_bb = 0.1) at p = 1e-7: the build
(copies, FIRE with outer vertices clamped, re-jam to 1e-7), then G(theta) at 16 angles by `linear`
(one sparse Hessian, one factorisation, 4 solves; dense Cholesky up to 200 free DOFs, sparse
SuperLU above) and, up to 64 cells, by `shear` at one angle (10 steps of 5e-9, FIRE + Newton).
Target: 64 cells x 16 angles with `linear` under 2 s.

    python benchmarks/bench_tessellation.py [--max-size 32]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._results import machine, table, write_section  # noqa: E402
from enumjam import tessellation as T  # noqa: E402


def best_of(fn, k=3):
    out, best = None, float("inf")
    for _ in range(k):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-size", type=int, default=32)
    args = ap.parse_args(argv)
    cell, seed = T.hypostatic_packing(4, eps_bb=0.1)
    th = T.theta_grid(16)
    # warm up the compiled kernels
    T.linear_response(T.build(cell, 2).cell).G(th)
    rows = []
    for n in [s for s in (2, 4, 6, 8, 16, 32) if s <= args.max_size]:
        t0 = time.perf_counter()
        asm = T.build(cell, n)
        t_build = time.perf_counter() - t0
        sparse = None
        t_lin, G = best_of(lambda: T.linear_response(asm.cell, sparse=sparse).G(th), 3 if n <= 16 else 1)
        lr = T.linear_response(asm.cell)
        t_sh, gs = ("-", None)
        if n <= 8:
            t1 = time.perf_counter()
            r = T.shear_protocol(asm.cell, th[3], n_steps=10, dgamma=5e-9)
            t_sh = f"{time.perf_counter() - t1:.2f}"
            gs = abs(r["G"] - G[3]) / abs(G[3])
        rows.append([n * n, asm.cell.n, asm.cell.n_free(), f"{t_build:.2f}", lr.solver, f"{t_lin:.3f}",
                     f"{t_lin / 16 * 1e3:.1f}", t_sh, "-" if gs is None else f"{gs:.1e}",
                     f"{G[0]:.6e}", f"{asm.build_info.get('p_jam', float('nan')):.4e}"])
        print(rows[-1], flush=True)
    md = (f"G(theta) of n x n assemblies of one hypostatic N=4 flw packing (seed {seed}, eps_bb = 0.1) at "
          f"p = 1e-7; `linear`: Hessian + factorisation + 16 angles (best of 3); `shear`: one angle, "
          f"10 steps of 5e-9 (FIRE + Newton), relative difference from `linear`. Machine: {machine()}.\n\n"
          + table(["cells", "disks", "free DOFs", "build s", "solver", "linear 16 angles s", "ms / angle",
                   "shear 1 angle s", "|shear - linear|/G", "G(0)", "p after build"], rows)
          + "\n\nTarget (64 cells x 16 angles with `linear` < 2 s): "
          + ("met" if any(r[0] == 64 and float(r[5]) < 2 for r in rows) else "not measured / not met") + ".")
    write_section("bench_tessellation", md)
    print(md)


if __name__ == "__main__":
    main()
