"""Section 3 of the N=4 findings study (studies/findings_n4.py): quartic modes of every packing
(paper Appendix A).
"""
from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator
from n4_common import BCS, DPI, paper_config

from enumjam import catalog as CAT
from enumjam.mechanics.modes import quartic_analysis
from enumjam.plot import plt
from enumjam.report import num as f
from enumjam.report import table


# ------------------------------------------------------------------ 3. quartic modes
def part3(cats, md):
    rows = []
    ok = True
    fig_rec = None
    for bc in BCS:
        cat = cats[bc]
        for e in sorted(cat["packings"], key=lambda e: e["id"]):
            cell = CAT.entry_cell(cat, e["id"])
            hypo = e["stability"] == "hypostatic"
            q = quartic_analysis(cell, scan_all=not hypo)
            ev = np.array(q["eigenvalues"])
            nsmall = int((ev < 1e-3).sum())
            qm = q["quartic_modes"]
            good = q["n_quartic"] == q["expected_quartic"]
            ok &= good
            rows.append([bc, e["id"], paper_config(bc, e), q["stability"], q["n_contacts"], q["n_dof"],
                         q["expected_quartic"], q["n_quartic"], nsmall, len(q["scanned"]),
                         ", ".join(f(m["eigenvalue"], ".2e") for m in qm) or "-",
                         ", ".join(f(m["exponent_small"], ".3f") for m in qm) or
                         (f(min(s["exponent_small"] for s in q["scanned"]), ".3f") + "-" +
                          f(max(s["exponent_small"] for s in q["scanned"]), ".3f") if q["scanned"] else "-"),
                         ", ".join(f(m["exponent_large"], ".3f") for m in qm) or "-",
                         ", ".join(f(m["delta_c"], ".2e") for m in qm) or "-",
                         f(ev[ev >= 1e-3].min() if (ev >= 1e-3).any() else np.nan, ".3g"),
                         f(np.abs(q["zero_eigenvalues"]).max() if q["n_zero"] else 0.0, ".0e"),
                         f(q["residual_force_mp"], ".0e"), "yes" if good else "**NO**"])
            if bc == "flw" and hypo and e["n_rattlers"] == 0 and fig_rec is None:
                fig_rec = (e["id"], quartic_analysis(cell, scan_all=True))
    md.append("## 3. Quartic modes\n")
    md.append("`enumjam.mechanics.modes.quartic_analysis` on the catalog entry (flw vertices free, rattlers "
              "removed, rigid-body modes projected out, Delta U in mpmath, 50 digits, delta = 1e-10..1e-2, 41 "
              "points). Hypostatic packings: the modes with eigenvalue < 1e-3 scanned; all others: every "
              "non-trivial mode scanned (`--all`), so 'none quartic' is tested, not assumed. 'small alpha' = "
              "exponent over the first decade of delta (for non-quartic packings the range over all modes); "
              "'large alpha' = largest local exponent beyond delta_c.\n")
    md.append(table(["bc", "id", "paper cfg", "stability", "N_c", "N_d", "N_d - N_c", "quartic", "eig < 1e-3",
                     "modes scanned", "quartic eigenvalue", "small alpha", "large alpha", "delta_c",
                     "smallest quadratic eig", "max abs rigid eig", "mp residual force", "match"], rows))
    print("\n".join(md[-3:]))
    return ok, fig_rec


def fig_quartic(fig_rec, path):
    pid, rec = fig_rec
    fig, (a, b) = plt.subplots(1, 2, figsize=(8.5, 3.3))
    zero = np.abs(rec["zero_eigenvalues"])
    ev = np.asarray(rec["eigenvalues"])
    nz = len(zero)
    qm = {q["mode"] for q in rec["quartic_modes"]}
    cols = plt.cm.viridis(np.linspace(0, 0.9, len(ev)))
    a.semilogy(np.arange(1, nz + 1), np.maximum(zero, 1e-30), "o", color="0.5", label="rigid body (|.|)")
    for i, lam in enumerate(ev):
        a.semilogy(nz + i + 1, lam, "s" if i in qm else "o", color=cols[i], ms=7 if i in qm else 5)
    a.set_xlabel("mode index $i$ (sorted)")
    a.xaxis.set_major_locator(MaxNLocator(integer=True))
    a.set_ylabel(r"eigenvalue $\lambda^M_i$ ($\epsilon_{pp}/\sigma_s^2$)")
    a.legend(fontsize=7)
    a.set_title("(a) sorted eigenvalues of the dynamical matrix (square: quartic mode)", fontsize=8)
    d = np.asarray(rec["deltas"])
    for s in rec["scanned"]:
        b.loglog(d, np.abs(s["dU"]), "o-" if s["quartic"] else "-", ms=2.5, lw=0.8, color=cols[s["mode"]])
    q = [s for s in rec["scanned"] if s["quartic"]][0]
    du = np.asarray(q["dU"])
    b.loglog(d[:20], du[0] * (d[:20] / d[0]) ** 2 * 3, "k--", lw=0.9, label="slope 2")
    b.loglog(d[-14:], du[-1] * (d[-14:] / d[-1]) ** 4 * 3, "k-.", lw=0.9, label="slope 4")
    b.axvline(q["delta_c"], color="r", lw=0.6, ls=":", label=rf"$\delta_c$ = {q['delta_c']:.1e}")
    b.set_xlabel(r"displacement amplitude $\delta$ along the mode ($\sigma_s$)")
    b.set_ylabel(r"$\Delta U$ ($\epsilon_{pp}$)")
    b.legend(fontsize=7)
    b.set_title("(b) energy along the eigenvectors (squares/dots: quartic)", fontsize=8)
    fig.suptitle(f"flw N=4 id {pid} (hypostatic), catalog entry at p = 1e-7", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
