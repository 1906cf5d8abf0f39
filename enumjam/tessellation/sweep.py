"""G(theta) of an assembly along its compression, by the one mechanics stack (docs/tessellation.md).

An assembly is a `Cell`, so protocol 4 is `enumjam.mechanics.compression.compress_series` on it
(outer vertices clamped unless released, inner vertices and disks relaxed; rest lengths ``fixed`` or
``scaled`` above onset, docs/model.md), G(theta) is `enumjam.mechanics.elastic.elastic` (``linear``,
sparse above `mechanics.solve.SPARSE_DOFS` free DOFs) or `enumjam.mechanics.shear.shear_modulus` (``shear``, the paper's
one-sided steps), and the non-affine measure is `enumjam.mechanics.nonaffine`.  What is particular to
assemblies lives here: the stress report with every spring once, the contact sets per cell that
say which cells rearranged, and the sweep's record.

Stress and pressure of an assembly: Sigma = (1/A) sum over all cells' pp and pb interactions of f r
+ (1/A) sum over every spring *once* of f r, A = the total area.  The compression targets the
granular pressure p = tr(Sigma_pp + Sigma_pb) / 2; the total p_tot = tr(Sigma) / 2 (it does not
vanish: the clamped outer vertices carry load) is what the fits use under ``fixed`` rest lengths
(``pressure_kind``), as for single flw cells.
"""
from __future__ import annotations

import numpy as np

from .. import potentials as P
from ..cell import Cell
from ..errors import EnumjamError
from ..fire import FireParams
from ..mechanics.compression import compress_series, lambda_fits, pressure_kind, shear_rearrangement
from ..mechanics.elastic import elastic, relax
from ..mechanics.nonaffine import nonaffine, nonaffine_linear
from ..mechanics.shear import shear_modulus
from .construct import Assembly, assembly_fire, build


def stress_report(cell: Cell) -> dict:
    """Granular pressure (the target), total stress (pp + pb + every spring once) over total area."""
    S = P.stresses(cell)
    g, tot = S["granular"], S["total"]
    return {"pressure": S["pressure"], "pressure_total": S["pressure_total"],
            "stress": [float(g[0, 0]), float(g[1, 1]), float(g[0, 1])],
            "stress_total": [float(tot[0, 0]), float(tot[1, 1]), float(tot[0, 1])],
            "area": cell.area(), "phi": cell.phi()}


def contact_sets(cell: Cell) -> list:
    """Per cell, the set of its contacts: ('pp', j, k) and ('pb', j, wall index 0..3)."""
    it = P.interactions(cell, 0.0)
    disk_cell = np.repeat(np.arange(cell.n_cells), np.diff(cell.cell_start))
    out = [set() for _ in range(cell.n_cells)]
    for (j, k) in it.pp_ij:
        out[disk_cell[j]].add(("pp", int(min(j, k)), int(max(j, k))))
    for (j, _, _), w in zip(it.pb_jab, it.pb_wall):
        out[int(w) // 4].add(("pb", int(j), int(w) % 4))
    return out


def changed_cells(before: list, after: list) -> list:
    """Indices of the cells whose contact sets differ."""
    return [c for c, (a, b) in enumerate(zip(before, after)) if a != b]


def shear_nonaffine(cell: Cell, res) -> np.ndarray:
    """(steps, C): F_xy - gamma of every cell at each shear step gamma > 0 of a `ShearResult`."""
    k0 = int(np.flatnonzero(res.gamma == 0.0)[0])
    return np.array([nonaffine(cell, res.vertices[k0], res.vertices[k], g)
                     for k, g in enumerate(res.gamma) if g > 0])


def modulus_sweep(asm: Assembly, pressures, thetas, method: str = "linear", n_steps: int = 10,
                  dgamma: float = 5e-9, fire: FireParams | None = None, rest: str = "fixed") -> dict:
    """G(theta, p) of an assembly along its compression, lambda fits, and the non-affine measure.

    Fits (`enumjam.mechanics.compression.lambda_fits`): per theta G = G0 + lambda p over the usable
    pressures (same contact network as the first one, a minimum), against the pressure named by
    ``pressure_kind``; lambda(theta) = lambda_a sin(4 (theta - theta_0)) + lambda_dc.  The non-affine
    measure F_xy - gamma (per cell, per shear step gamma_k = k dgamma) is kept in full at the first
    (lowest) pressure -- the paper's figure -- and as max |F_xy - gamma| for every (p, theta).  With
    ``linear`` it is the linear-response prediction at the same strains (exactly linear in gamma); NaN
    at a state where no modulus could be computed.  ``usable`` is the fit's mask (`State.usable`: the
    onset network, stable, and with ``shear`` no contact change during the steps; a change of a
    rattler's contacts is listed under ``rearrangements`` but does not leave the state out).
    ``C`` holds the Voigt stiffness C(0) of each state (`Elastic.C`, as `enumjam modulus`).
    """
    if method not in ("linear", "shear"):
        raise EnumjamError(f"unknown method {method!r}: choose linear or shear")
    thetas = np.asarray(thetas, float)
    pressures = np.sort(np.asarray(pressures, float))
    fire = fire or assembly_fire(asm.cell)
    kind = pressure_kind(asm.cell, rest)
    states = compress_series(asm.cell, pressures, fire=fire, rest=rest)
    G = np.zeros((len(states), len(thetas)))
    one_m_r2 = np.zeros_like(G)
    na_max = np.zeros_like(G)
    na_first = None
    rear, reports, Cs, asms = [], [], [], []
    gammas = dgamma * np.arange(1, n_steps + 1)
    first = prev = None
    for ip, s in enumerate(states):
        s.shear_changed = []
        st = asm.copy()
        st.cell = s.cell
        asms.append(st)
        reports.append(stress_report(s.cell))
        now = contact_sets(s.cell)
        first = now if first is None else first
        if changed_cells(first, now):
            rear.append({"index": ip, "pressure": s.target, "cells": changed_cells(first, now),
                         "changed_from_previous": changed_cells(prev, now) if prev else [],
                         "during": "compression"})
        prev = now
        na_p = []
        try:
            mc = s.mechanics_cell()
            el = elastic(mc, prepared=True) if method == "linear" else None
        except EnumjamError as exc:        # loaded rattlers, a singular Hessian: no modulus here
            s.stable, s.error = False, str(exc)
            G[ip] = np.nan
            na_max[ip] = np.nan            # no response measured: not an affine one
            Cs.append(np.full((3, 3), np.nan))
            na_first = np.full((len(thetas), n_steps, asm.cell.n_cells), np.nan) if ip == 0 else na_first
            continue
        if method == "linear":
            s.hessian_test(mc, el)
            G[ip] = el.G(thetas)
            Cs.append(el.C)
            na_p = [nonaffine_linear(mc, el, th, gammas) for th in thetas]
        else:
            relax(mc, fire)
            s.hessian_test(mc)
            for it, th in enumerate(thetas):
                r = shear_modulus(mc, th, dgamma=dgamma, n_steps=n_steps, fire=fire, prepared=True,
                                  centered=False)
                G[ip, it] = r.G
                one_m_r2[ip, it] = r.one_minus_r2
                na_p.append(shear_nonaffine(mc, r))
                if r.network_changed:
                    s.shear_changed.append(float(th))
            if s.shear_changed:
                rear.append(shear_rearrangement(ip, s))
        for it, na in enumerate(na_p):
            na_max[ip, it] = float(np.abs(na).max()) if na.size else 0.0
        if ip == 0:
            na_first = np.array(na_p)
    use = np.array([s.usable for s in states])
    pfit = [s.pressure_total if kind == "total" else s.pressure for s in states]
    out = {"theta": thetas, "pressures": np.array([s.target for s in states]), "G": G,
           "rearrangements": rear, "method": method, "rest": rest, "pressure_kind": kind,
           "pressure_measured": [r["pressure"] for r in reports],
           "pressure_granular": [r["pressure"] for r in reports],
           "pressure_total": [r["pressure_total"] for r in reports], "pressure_fit": pfit,
           "stress_total": [r["stress_total"] for r in reports], "phi": [r["phi"] for r in reports],
           "n_used": int(use.sum()), "usable": use.tolist(), "compression_failed": states.failed,
           "unstable": [{"index": i, "pressure": s.target, "min_eigenvalue": s.min_eig, "error": s.error}
                        for i, s in enumerate(states) if not s.stable],
           "nonaffine": {"pressure": float(pressures[0]), "gamma": gammas, "theta": thetas,
                         "F_xy_minus_gamma": na_first,     # [theta][step][cell]
                         "max_abs": na_max},                 # [p][theta]
           "states": asms}
    out.update(lambda_fits(thetas, pfit, G, use))
    if method == "linear":
        out["C"] = np.array(Cs)
    else:
        out["one_minus_r2"] = one_m_r2
    return out


def single_cell_sweep(cell: Cell, pressures, thetas, eps_bb: float | None = None, method="linear",
                      fire: FireParams | None = None, eps_pb: float | None = None, **kw) -> dict:
    """The single flw cell under the same protocol: an assembly of 1 x 1 (every vertex clamped).

    With ``eps_bb`` (``eps_pb``) the springs (walls) are given that stiffness at the same geometry
    (vertices clamped from here on, so the onset shape is kept), as `build` does for an assembly."""
    asm = build(cell, 1, 1, eps_pb=eps_pb, eps_bb=eps_bb, fire=fire)
    return modulus_sweep(asm, pressures, thetas, method=method, fire=fire, **kw)


def hypostatic_packing(n: int = 4, eps_bb: float = 0.1, eps_pb: float = 1.0, seeds=range(200)):
    """The first seed whose jammed N-disk flw cell (protocol 1) is hypostatic, stable, rattler-free;
    returns (cell, seed).  Tests and benchmarks that need a packing at a stiffness the committed
    catalogs do not hold use it."""
    from ..contacts import analyze
    from ..protocols import jam

    for s in seeds:
        r = jam("flw", n, seed=int(s), eps_pb=eps_pb, eps_bb=eps_bb)
        if not r.ok:
            continue
        net = analyze(r.cell)
        if net.stability == "hypostatic" and net.n_rattlers == 0 and net.stable:
            return r.cell, int(s)
    raise EnumjamError(f"no hypostatic rattler-free flw packing of N={n} among the seeds tried")
