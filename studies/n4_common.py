"""Shared by the N=4 findings study (studies/findings_n4.py): paths, the paper's configuration
labels, the compression study of one packing and small helpers.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from enumjam.fourier import fourier_fit
from enumjam.mechanics.compression import (
    G_map,
    compress_series,
    fit_lambda,
    fit_sinusoid,
    pressure_kind,
)
from enumjam.mechanics.elastic import elastic, mechanics_cell

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FIG = DOCS / "figures"
BCS = ("pbc", "fxw", "flw")
DPI = 110


# ------------------------------------------------------------------ helpers
def paper_config(bc, e):
    """The paper's configuration number where N_c / N' identify it (Fig. fourparticle_config)."""
    nc, nr = e["n_contacts"], e["n_rattlers"]
    if bc == "pbc":
        return {7: "1", 8: "2", 9: "3"}.get(nc, "?")
    if bc == "fxw":
        return {1: "5", 2: "6"}.get(nr, "1-4")
    if nr:
        return "7"
    return "6" if e["stability"] == "hyperstatic" else "1-5"


def positive_ranges(theta, lam):
    """theta/pi intervals (grid points) where lambda > 0, as text."""
    pos = np.asarray(lam) > 0
    if not pos.any():
        return "none"
    if pos.all():
        return "all"
    t = np.asarray(theta) / np.pi
    out, j, n = [], 0, len(t)
    while j < n:
        if pos[j]:
            k = j
            while k + 1 < n and pos[k + 1]:
                k += 1
            out.append(f"{t[j]:.3f}-{t[k]:.3f}")
            j = k + 1
        else:
            j += 1
    return ", ".join(out)


def min_eig(state):
    return elastic(mechanics_cell(state.cell), prepared=True).min_eig


def lam_fits(pr, G, use, th):
    G0, lam, q = fit_lambda(pr, G, use)
    la, th0, ldc, r2 = fit_sinusoid(th, lam)
    c5, _, r2_5 = fourier_fit(th, lam)           # 1, cos 2t, sin 2t, cos 4t, sin 4t
    fit = G0[None, :] + lam[None, :] * pr[:, None]
    dev = float(np.abs((G - fit)[use]).max() / np.abs(G[use]).max())
    return {"G0": G0, "lam": lam, "1mR2": q, "la": la, "th0": th0, "ldc": ldc, "r2": r2, "c5": c5,
            "r2_5": r2_5, "dev": dev}


def shown(path: Path) -> str:
    """A path as the report shows it: relative to the repository when inside it."""
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


def rattler_free(cat):
    return [e for e in sorted(cat["packings"], key=lambda e: e["id"]) if int(e["n_rattlers"]) == 0]


# ------------------------------------------------------------------ 2. G(theta, p) and lambda(theta)
def study(cell, pr, th, rest="fixed"):
    """Protocol 2 to the granular targets ``pr`` under the flw reading ``rest``; G(theta, p) by `linear`.

    Returns (states, G, min eigenvalues, rearranged, total stress, pf): ``pf`` is the pressure the fits
    use, the one `pressure_kind` names (total pp + pb + bb for flw under ``fixed``, else granular)."""
    states = compress_series(cell, pr, rest=rest)
    G, Cs = G_map(states, th, "linear")
    me = np.array([min_eig(s) for s in states])
    rearr = np.array([s.rearranged for s in states])
    S = np.array([s.stress_total for s in states])
    kind = pressure_kind(cell, rest)
    pf = np.array([s.pressure_total if kind == "total" else s.pressure for s in states])
    return states, G, me, rearr, S, pf


MARK = ["o", "x", "^", "s", "D", "<", ">", "v"]
