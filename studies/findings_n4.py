"""The paper's single-cell results checked on every N=4 packing of the catalog.

1. `linear` against `shear` G_c(theta) at p = 1e-7, 1e-5, 1e-3 for every rattler-free packing; G(theta)
   from the rotated C(0) (with the prestress term of docs/mechanics.md, Eq. E3) against direct G.
2. G_c(theta) against p (11 pressures 1e-7..1e-2, 32 angles, `linear`), rearrangements and the stability
   of every compressed state, lambda_c(theta) with fit quality over several pressure ranges, the
   sinusoid fit (lambda_a, theta_0, lambda_dc) and the period-pi components.
3. Quartic modes of every packing (hypostatic flw: N_d - N_c of them; isostatic/hyperstatic none).
4. Boundary-stiffness sweeps: eps_pb/eps_pp for fxw, eps_bb/eps_pp for flw (paper Fig. boundarystiffness).
5. `enumjam tessellate` on the catalog entries of the hypostatic rattler-free flw packings, and
   `enumjam analyze` on the three catalogs (companion files checked).

Writes docs/findings_n4.md and docs/figures/n4_*.png; prints the tables.

    python studies/findings_n4.py [--pbc FILE] [--fxw FILE] [--flw FILE] [--skip-cli]

Catalog defaults: catalog/<bc>/N4.json.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from n4_cli import part5
from n4_common import (
    BCS,
    DOCS,
    DPI,
    FIG,
    MARK,
    ROOT,
    lam_fits,
    paper_config,
    positive_ranges,
    rattler_free,
    shown,
    study,
)
from n4_quartic import fig_quartic, part3
from n4_stiffness import fig_stiffness, part4, verdicts

from enumjam import catalog as CAT
from enumjam.mechanics.compression import (
    compress_series,
    modulus_study,
    pressure_grid,
    theta_grid,
)
from enumjam.mechanics.elastic import C33_closed_form, elastic, mechanics_cell, relax, rotate_C, rotated_stress_yy
from enumjam.mechanics.shear import linear_fit, shear_modulus
from enumjam.plot import plt
from enumjam.report import machine, table
from enumjam.report import num as f


# ------------------------------------------------------------------ 1. linear vs shear, C(0) rotation
def part1(cats, md, rest="fixed"):
    P3 = [1e-7, 1e-5, 1e-3]
    th16, th8 = theta_grid(16), theta_grid(8)
    rows, crow = [], []
    worst = {"scale": 0.0, "point": 0.0, "one_sided": 0.0, "C": 0.0, "C_shear": 0.0}
    for bc in BCS:
        cat = cats[bc]
        for e in rattler_free(cat):
            states = compress_series(CAT.entry_cell(cat, e["id"]), P3, rest=rest)
            for s in states:
                mc = mechanics_cell(s.cell)
                relax(mc)
                el = elastic(mc, prepared=True)
                Gl = el.G(th16)
                sh = [shear_modulus(mc, t, prepared=True) for t in th16]
                Gs = np.array([r.G for r in sh])
                Go = np.array([shear_modulus(mc, t, prepared=True, centered=False).G for t in th16[::2]])
                scale = np.abs(Gl).max()
                d = np.abs(Gs - Gl)
                mask = np.abs(Gl) > 0.01 * scale
                e_scale = d.max() / scale
                e_point = (d[mask] / np.abs(Gl[mask])).max()
                e_one = np.abs(Go - Gl[::2]).max() / scale
                q = max(r.one_minus_r2 for r in sh)
                chg = sum(r.network_changed for r in sh)
                rows.append([bc, e["id"], f"{s.target:.0e}", f(scale, ".4g"), f(e_scale, ".1e"),
                             f(e_point, ".1e"), f"{mask.sum()}/{len(th16)}", f(e_one, ".1e"), f(q, ".0e"), chg])
                worst["scale"] = max(worst["scale"], e_scale)
                worst["point"] = max(worst["point"], e_point)
                worst["one_sided"] = max(worst["one_sided"], e_one)
                # C(0) rotated (paper App. B) + prestress vs direct G (Eq. E2) and vs shear, 8 angles
                GC = el.G_from_C(th8)
                GD = el.G(th8)
                C33 = np.array([rotate_C(el.C, t)[2, 2] for t in th8])
                closed = np.abs(C33_closed_form(el.C, th8) - C33).max() / scale
                eC = np.abs(GC - GD).max() / scale
                eCs = np.abs(GC - Gs[::2]).max() / scale
                noP = np.abs(C33 - GD).max()
                sy = np.abs(rotated_stress_yy(el.stress, th8)).max()
                worst["C"] = max(worst["C"], eC)
                worst["C_shear"] = max(worst["C_shear"], eCs)
                crow.append([bc, e["id"], f"{s.target:.0e}", f(eC, ".1e"), f(eCs, ".1e"), f(closed, ".1e"),
                             f(noP, ".2e"), f(noP / sy if sy > 0 else np.nan, ".6f"), f(noP / s.pressure, ".3f"),
                             f(s.pressure_total / s.pressure, ".3f")])
    hdr = ["bc", "id", "p", "max_th abs(G)", "max abs(dG)/max abs(G)", "pointwise max rel (abs(G) > 1% of max)",
           "angles in pointwise", "one-sided paper protocol /max abs(G)", "max 1-R^2 (shear fit)",
           "network changed"]
    md.append("## 1. `linear` against `shear`, and G(theta) from the rotated C(0)\n")
    md.append("16 angles theta = j pi/32. `shear`: 10 steps of d gamma = 5e-9 centred on gamma = 0 (library "
              "default), FIRE + Newton per step, linear fit of Sigma(gamma). Error measured as max over theta of "
              "|G_shear - G_linear| divided by the cell's G scale max_theta |G_linear| (column 5); pointwise "
              "|dG|/|G| over the angles where |G| exceeds 1 % of that scale (column 6; G(theta) crosses zero "
              "for some cells). Column 8: the paper's one-sided protocol (gamma = 0..10 d gamma) at 8 angles.\n")
    md.append(table(hdr, rows))
    md.append(f"\nWorst over all {len(rows)} (packing, pressure) pairs: scale-relative {worst['scale']:.1e}, "
              f"pointwise {worst['point']:.1e}, one-sided protocol {worst['one_sided']:.1e}.\n")
    md.append("G(theta) from C(0) (Green-strain Voigt stiffness at theta = 0) rotated by the paper's R(theta) "
              "(Appendix B) plus the prestress term, G = C33(theta) - Sigma'_yy(theta), against the direct "
              "linear-response G(theta) (Eq. E2, from D) and against `shear`, 8 angles theta = j pi/16; "
              "'closed form' checks the paper's Eq. (c33_rot) against the matrix rotation; the last two "
              "columns give what the paper's rule G = C33(theta) without the prestress term misses "
              "(max over theta |C33 - G|, that divided by max_theta |Sigma'_yy(theta)| of the total stress, and by the "
              "granular pressure p); last column the total (pp + pb + bb) pressure over p: for flw at 1e-7 it "
              "vanishes (the catalog state is force-balanced with free vertices), so there G = C33 exactly.\n")
    md.append(table(["bc", "id", "p", "abs(G_C - G_direct)/max abs(G)", "abs(G_C - G_shear)/max abs(G)",
                     "closed form vs R^T C R", "max abs(C33 - G)", "/ max abs(Sigma'_yy)", "/ p",
                     "p_total / p"], crow))
    md.append(f"\nWorst: rotated C(0) vs direct {worst['C']:.1e}, vs shear {worst['C_shear']:.1e}.\n")
    print("\n".join(md[-5:]))
    return worst


def part2(cats, md, rests=("fixed",)):
    """G(theta, p) and lambda fits of every rattler-free packing; flw under every reading of ``rests``.

    Returns (res, alt, pr, th): ``res[(bc, id)]`` under the first reading, ``alt[rest][id]`` the flw
    records under each reading (the first included)."""
    pr = pressure_grid(1e-7, 1e-2, 11)
    th = theta_grid(32)
    res, alt = {}, {r: {} for r in rests}
    rows_a, rows_b, rows_c, rows_d = [], [], [], []
    jobs = [(bc, rests[0]) for bc in BCS if bc != "flw"] + [("flw", r) for r in rests]
    for bc, rest in jobs:
        cat = cats[bc]
        for e in rattler_free(cat):
            cell = CAT.entry_cell(cat, e["id"])
            states, G, me, rearr, S, pf = study(cell, pr, th, rest)
            lib = modulus_study(cell, th, pr, "linear", rest=rest, states=states)
            use_lib = ~rearr
            stable = me > 0
            use_st = use_lib & stable
            use_low = use_st & (pr <= 1e-4 * (1 + 1e-9))
            fl = lam_fits(pf, G, use_lib, th)
            fs = lam_fits(pf, G, use_st, th)
            fw = lam_fits(pf, G, use_low, th)
            # period-pi part predicted from the stress anisotropy (exact, docs/mechanics.md)
            _, d1, _ = linear_fit(pf[use_st], 0.5 * (S[use_st, 0, 0] - S[use_st, 1, 1]))
            _, d2, _ = linear_fit(pf[use_st], S[use_st, 0, 1])
            lam_libpkg = np.array(lib["lambda"])
            rec = {"G": G, "me": me, "rearr": rearr, "all": fl, "st": fs, "low": fw, "pf": pf,
                   "lib_json": lib, "pi_stress": (d1, d2), "entry": e, "rest": rest}
            if bc == "flw":
                alt[rest][e["id"]] = rec
                if rest != rests[0]:
                    continue
            res[(bc, e["id"])] = rec
            rows_a.append([bc, e["id"], paper_config(bc, e), e["stability"], int(rearr.sum()),
                           int((~stable).sum()), ", ".join(f"{p:.0e}" for p in pr[~stable]) or "-",
                           f(me.min(), ".2e"), f(np.abs(lam_libpkg - fs["lam"]).max(), ".0e")])
            rows_b.append([bc, e["id"], f(fl["1mR2"].max(), ".1e"), f(fs["1mR2"].max(), ".1e"),
                           f(np.median(fs["1mR2"]), ".1e"), f(fw["1mR2"].max(), ".1e"), f(np.median(fw["1mR2"]), ".1e"),
                           f(fs["dev"], ".1e"), f(fw["dev"], ".1e"),
                           f(np.abs(fs["lam"] - fw["lam"]).max() / np.abs(fw["lam"]).max(), ".2f")])
            for tag, ft in (("stable 1e-7..1e-2", fs), ("p <= 1e-4", fw)):
                c5 = ft["c5"]
                rows_c.append([bc, e["id"], tag, f(ft["la"], ".4g"), f(ft["th0"] / np.pi, ".4f"), f(ft["ldc"], ".4g"),
                               f(ft["r2"], ".4f"), f(np.hypot(c5[1], c5[2]), ".4g"), f(c5[1], ".4g"), f(c5[2], ".4g"),
                               ("< 1e-12" if 1 - ft["r2_5"] < 1e-12 else f(1 - ft["r2_5"], ".1e"))])
            c5 = fs["c5"]
            rows_d.append([bc, e["id"], paper_config(bc, e), f(fs["lam"].min(), ".4g"), f(fs["lam"].max(), ".4g"),
                           f"{(fs['lam'] > 0).mean():.2f}", positive_ranges(th, fs["lam"]),
                           f"{(fw['lam'] > 0).mean():.2f}", positive_ranges(th, fw["lam"]),
                           f(max(abs(c5[1] - d1), abs(c5[2] - d2)), ".0e")])
            if (~stable).any() or rearr.any():
                rec["note"] = True
    md.append("## 2. G_c(theta) against p, lambda_c(theta)\n")
    md.append(f"Protocol 2 (every vertex clamped, affine compression, disk-only FIRE + Newton) from the catalog "
              f"entry at 1e-7 to the 11 pressures {pr[0]:.0e}..{pr[-1]:.0e} (log-spaced), `linear` G at 32 angles "
              f"theta = j pi/64. 'rearranged': contact network differs from onset (library detection). "
              f"'unstable': the smallest eigenvalue of the disk Hessian (rattlers removed, rigid modes "
              f"projected out) of the compressed state is negative, i.e. the state reached is a saddle, not a "
              "packing; the library flags these states (`unstable` in the JSON of `modulus`) and leaves them "
              "out of its fits. Last column: |lambda of `modulus_study` - "
              f"our fit over the same pressures (non-rearranged, smallest eigenvalue > 0)| (two tests of "
              "stability and two fits agreeing).\n")
    md.append(table(["bc", "id", "paper cfg", "stability", "rearranged states", "unstable states", "at p",
                     "min eig over p", "lib vs ours"], rows_a))
    md.append("\n**Linearity of G in p.** 1 - R^2 of G = G0 + lambda p per angle (worst angle): over every "
              "non-rearranged pressure (saddles included), over the stable ones (the library's `lambda`), "
              "over the stable ones with p <= 1e-4; 'max dev' = max |G - fit| / max |G| over the fitted points; "
              "the last column max_theta |lambda(stable full) - lambda(p <= 1e-4)| / max |lambda(p <= 1e-4)|. "
              "The worst-angle 1 - R^2 is large where lambda(theta) ~ 0 (G hardly varies with p, R^2 is then "
              "meaningless): the median over the 32 angles and 'max dev' are the fair measures.\n")
    md.append(table(["bc", "id", "1-R^2 non-rearranged", "1-R^2 stable 1e-7..1e-2", "median", "1-R^2 p<=1e-4",
                     "median",
                     "max dev full", "max dev p<=1e-4", "lambda full vs low"], rows_b))
    md.append("\n**Sinusoid fits.** lambda(theta) = lambda_a sin(4(theta - theta_0)) + lambda_dc (paper, 3 "
              "parameters, R^2 given) and the 5-term fit with the period-pi part a2 cos 2theta + b2 sin 2theta "
              "(amplitude A_pi = hypot(a2, b2)); 1 - R^2 of the 5-term fit shows that nothing else is there.\n")
    md.append(table(["bc", "id", "pressures", "lambda_a", "theta_0/pi", "lambda_dc", "R^2 (3-par)", "A_pi",
                     "a2 (cos 2t)", "b2 (sin 2t)", "1-R^2 (5-term)"], rows_c))
    md.append("\n**Sign of lambda.** Over the stable states 1e-7..1e-2 (the paper's range) and over p <= 1e-4; "
              "fraction of the 32 angles with lambda > 0 and the theta/pi ranges (grid points). Last column: "
              "the fitted period-pi coefficients against d/dp[(Sxx - Syy)/2] and d/dp[Sxy] of the total stress "
              "(the prestress prediction, max abs difference).\n")
    md.append(table(["bc", "id", "paper cfg", "min lambda", "max lambda", "frac > 0 (full)", "theta/pi with "
                     "lambda > 0 (full)", "frac > 0 (p<=1e-4)", "theta/pi, p<=1e-4", "period-pi vs stress"], rows_d))
    if len(rests) > 1:
        md.append(both_readings_table(cats, alt, th, rests))
    print("\n".join(md[-9:]))
    return res, alt, pr, th


def both_readings_table(cats, alt, th, rests):
    """The flw lambda fits of section 2 under each reading of the rest lengths, side by side."""
    rows = []
    for e in rattler_free(cats["flw"]):
        row = [e["id"], paper_config("flw", e), e["stability"]]
        for r in rests:
            ft = alt[r][e["id"]]["st"]
            row += [f(ft["ldc"], ".4g"), f(ft["la"], ".4g"), f(ft["lam"].min(), ".4g"), f(ft["lam"].max(), ".4g"),
                    positive_ranges(th, ft["lam"])]
        rows.append(row)
    hdr = ["id", "paper cfg", "stability"] + [f"{c} ({r})" for r in rests for c in
                                              ("lambda_dc", "lambda_a", "min lambda", "max lambda",
                                               "theta/pi with lambda > 0")]
    return ("\n**flw under both readings of the rest lengths** (eps_bb = 1 as in the catalog, stable states "
            "1e-7..1e-2; `fixed`: lambda against the total pressure, `scaled`: against the granular one). "
            "Sections 1 and 3 and the tables above use the first reading, `" + rests[0] + "`.\n\n"
            + table(hdr, rows))


def fig_G_p(res, pr, th, picks, path):
    fig, axs = plt.subplots(1, 3, figsize=(11.5, 3.4), layout="constrained")
    cols = plt.cm.coolwarm(np.linspace(0, 1, len(th)))
    for ax, key in zip(axs, picks):
        r = res[key]
        G = r["G"]
        bad = (r["me"] <= 0) | r["rearr"]
        for j in range(len(th)):
            pf = r["pf"]
            ax.semilogx(pf[~bad], G[~bad, j], "-o", color=cols[j], lw=0.8, ms=2)
            if bad.any():
                ax.semilogx(pf[bad], G[bad, j], "x", color=cols[j], ms=4)
        ax.set_xlabel(("total" if r["lib_json"]["pressure_kind"] == "total" else "granular")
                      + r" pressure $p$ ($\epsilon_{pp}/\sigma_s^2$)")
        ax.set_ylabel(r"$G_c(\theta)$ ($\epsilon_{pp}/\sigma_s^2$)")
        e = r["entry"]
        ax.set_title(f"{key[0]} id {key[1]} (paper cfg {paper_config(key[0], e)}), {e['stability']}"
                     + (", x: unstable" if bad.any() else ""), fontsize=8)
        if bad.any():
            lo, hi = G[~bad].min(), G[~bad].max()
            ax.set_ylim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
    sm = plt.cm.ScalarMappable(cmap=plt.cm.coolwarm, norm=plt.Normalize(0, th[-1] / np.pi))
    fig.colorbar(sm, ax=list(axs), label=r"$\theta/\pi$", fraction=0.02)
    fig.suptitle(r"$G_c(\theta)$ vs $p$, linear response (flw: rest `" + res[picks[-1]]["rest"] + "`)", fontsize=9)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig_lambda(res, alt, th, path):
    panels = [(bc, None) for bc in BCS if bc != "flw"] + [("flw", r) for r in alt]
    fig, axs = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.4))
    tt = np.linspace(0, 0.5, 200)
    for ax, (bc, rest) in zip(axs, panels):
        recs = ({k: res[k] for k in res if k[0] == bc} if rest is None
                else {("flw", pid): r for pid, r in alt[rest].items()})
        keys = list(recs)
        for i, k in enumerate(keys):
            ft = recs[k]["st"]
            (ln,) = ax.plot(th / np.pi, ft["lam"], MARK[i % len(MARK)], ms=3.5, mfc="none", label=f"id {k[1]}")
            c5 = ft["c5"]
            t = tt * np.pi
            ax.plot(tt, c5[0] + c5[1] * np.cos(2 * t) + c5[2] * np.sin(2 * t) + c5[3] * np.cos(4 * t)
                    + c5[4] * np.sin(4 * t), "-", lw=0.7, color=ln.get_color())
            ax.plot(tt, ft["la"] * np.sin(4 * (t - ft["th0"])) + ft["ldc"], ":", lw=0.7, color=ln.get_color())
        ax.axhline(0, ls="--", color="k", lw=0.7)
        ax.set_xlabel(r"$\theta/\pi$")
        ax.set_ylabel(r"$\lambda_c(\theta) = dG_c/dp$ (dimensionless)")
        ax.set_title(f"{bc}" + (f", rest `{rest}` ({'total' if rest == 'fixed' else 'granular'} p)" if rest else "")
                     + ": stable states 1e-7..1e-2", fontsize=8)
        if bc == "pbc":
            ax.set_yscale("symlog", linthresh=1.0)
        ax.legend(fontsize=6, ncol=2)
    fig.suptitle(r"$\lambda_c(\theta)$; solid: 5-term fit (with period $\pi$), dotted: paper's sinusoid", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


# ------------------------------------------------------------------ main
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for bc in BCS:
        ap.add_argument(f"--{bc}", default=str(ROOT / "catalog" / bc / "N4.json"), metavar="FILE",
                        help=f"{bc} N=4 catalog (default catalog/{bc}/N4.json)")
    ap.add_argument("--stiffness", default="0.1,0.3,1,3,10,30,100", help="eps/eps_pp values of section 4")
    ap.add_argument("--skip-cli", action="store_true", help="skip section 5 (subprocess runs)")
    ap.add_argument("--rest", choices=("fixed", "scaled", "both"), default="both",
                    help="flw rest lengths above onset (docs/model.md, protocol 2); sections 1, 3, 5 and the "
                         "main tables use the first of `both` (fixed)")
    args = ap.parse_args(argv)
    rests = ("fixed", "scaled") if args.rest == "both" else (args.rest,)
    FIG.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    paths = {bc: Path(getattr(args, bc)) for bc in BCS}
    cats = {bc: CAT.load(paths[bc]) for bc in BCS}
    values = [float(v) for v in args.stiffness.split(",")]
    md = ["# N=4 findings: the paper's single-cell results on every packing\n",
          f"Written by `python studies/findings_n4.py --rest {args.rest}` ({machine()}). Catalogs: "
          + ", ".join(f"`{shown(paths[bc])}` ({len(cats[bc]['packings'])} packings, "
                      f"{cats[bc].get('samples', '?')} samples)" for bc in BCS)
          + ". Units eps_pp, sigma_s. 'paper cfg' = the paper's configuration number in Fig. fourparticle_config "
            "where N_c and N' identify it (otherwise the range it must be in). Rattler-free packings only in "
            "sections 1, 2, 4 (as the paper).\n"]
    summary_at = len(md)
    md.append("")   # placeholder for the summary
    timings = {}
    t = time.perf_counter()
    w1 = part1(cats, md, rests[0])
    timings["1"] = time.perf_counter() - t
    t = time.perf_counter()
    res2, alt, pr, th = part2(cats, md, rests)
    picks = [("pbc", [e["id"] for e in rattler_free(cats["pbc"]) if e["stability"] == "isostatic"][0])]
    fx = max((k for k in res2 if k[0] == "fxw"), key=lambda k: (res2[k]["st"]["lam"] > 0).mean())
    fl = [k for k in res2 if k[0] == "flw" and res2[k]["entry"]["stability"] == "hypostatic"][0]
    picks += [fx, fl]
    fig_G_p(res2, pr, th, picks, FIG / "n4_G_vs_p.png")
    fig_lambda(res2, alt, th, FIG / "n4_lambda_theta.png")
    md.append(f"Figures: `figures/n4_G_vs_p.png` (G vs p for {', '.join(f'{a} id {b}' for a, b in picks)}), "
              "`figures/n4_lambda_theta.png` (lambda vs theta/pi, every rattler-free packing).\n")
    md.append("![G vs p](figures/n4_G_vs_p.png)\n\n![lambda vs theta](figures/n4_lambda_theta.png)\n")
    timings["2"] = time.perf_counter() - t
    t = time.perf_counter()
    ok3, fig_rec = part3(cats, md)
    fig_quartic(fig_rec, FIG / "n4_quartic.png")
    md.append(f"\n![quartic modes](figures/n4_quartic.png)\n\nFigure `figures/n4_quartic.png`: flw id {fig_rec[0]}, "
              "every non-trivial mode scanned.\n")
    timings["3"] = time.perf_counter() - t
    t = time.perf_counter()
    sw_r, _, _ = part4(cats, md, values, rests)
    fig_stiffness(sw_r, cats, values, FIG / "n4_stiffness.png")
    md.append("![boundary stiffness](figures/n4_stiffness.png)\n")
    timings["4"] = time.perf_counter() - t
    problems = []
    if not args.skip_cli:
        t = time.perf_counter()
        problems = part5(cats, paths, md, res2)
        timings["5"] = time.perf_counter() - t

    # ---------------------------------------------------------------- data-driven summary
    S = ["## Summary (computed by this run)\n"]
    S.append(f"* linear vs shear: worst |dG| / max_theta |G| = {w1['scale']:.1e} over every rattler-free packing "
             f"and p = 1e-7, 1e-5, 1e-3 (target 1e-6); pointwise where |G| > 1 % of its scale {w1['point']:.1e}; "
             f"the paper's one-sided protocol {w1['one_sided']:.1e}. Rotated C(0) + prestress vs direct G: "
             f"{w1['C']:.1e} (vs shear {w1['C_shear']:.1e}).")
    unst = {k: pr[res2[k]["me"] <= 0].tolist() for k in res2 if (res2[k]["me"] <= 0).any()}
    rear = {k: int(res2[k]["rearr"].sum()) for k in res2 if res2[k]["rearr"].any()}
    S.append(f"* Rearrangements (contact changes) along compression to 1e-2: "
             f"{rear or 'none in any packing'}; compressed states that are not stable (negative Hessian "
             f"eigenvalue): {({f'{a} id {b}': v for (a, b), v in unst.items()}) or 'none'}.")
    worst_full = max(res2.values(), key=lambda r: r["st"]["1mR2"].max())
    worst_low = max(r["low"]["1mR2"].max() for r in res2.values())
    med_full = max(np.median(r["st"]["1mR2"]) for r in res2.values())
    med_low = max(np.median(r["low"]["1mR2"]) for r in res2.values())
    dev_full = max(r["st"]["dev"] for r in res2.values())
    dev_low = max(r["low"]["dev"] for r in res2.values())
    S.append(f"* G linear in p: over the stable states 1e-7..1e-2 worst-angle 1 - R^2 = "
             f"{worst_full['st']['1mR2'].max():.2e} "
             f"(id {worst_full['entry']['id']} of {worst_full['lib_json']['bc']}), "
             f"worst median over angles {med_full:.1e}, max |G - fit| / max |G| = {dev_full:.1e}; over p <= 1e-4: "
             f"{worst_low:.1e}, {med_low:.1e}, {dev_low:.1e}.")
    r3 = [r["st"]["r2"] for r in res2.values()]
    r5 = [1 - r["st"]["r2_5"] for r in res2.values()]
    S.append(f"* lambda(theta): R^2 of the paper's period-pi/2 sinusoid {min(r3):.3f}..{max(r3):.4f}; with the "
             f"period-pi terms added (exactly the stress anisotropy) 1 - R^2 <= {max(max(r5), 1e-16):.0e}.")
    for bc in BCS:
        ks = [k for k in res2 if k[0] == bc]
        S.append(f"* {bc}: " + "; ".join(
            f"id {k[1]} (cfg {paper_config(bc, res2[k]['entry'])}) lambda > 0 at "
            f"{positive_ranges(th, res2[k]['st']['lam'])} [p <= 1e-4: {positive_ranges(th, res2[k]['low']['lam'])}]"
            for k in ks) + ".")
    S.append(f"* Quartic modes: n_quartic = N_d - N_c for every packing of every boundary: {'yes' if ok3 else 'NO'}.")
    fl_ids = [e["id"] for e in rattler_free(cats["flw"])]
    big = values[-1]
    for rest, sw in sw_r.items():
        okb = [pid for pid in fl_ids if "failed" not in sw[("flw", pid, big)]]
        allneg = [pid for pid in okb if (sw[("flw", pid, big)]["ft"]["lam"] < 0).all()]
        S.append(f"* flw at eps_bb = {big:g}, rest `{rest}`: lambda < 0 for all theta in ids {allneg or 'none'} "
                 f"of {okb}; lambda_dc = " + ", ".join(f"{sw[('flw', pid, big)]['ft']['ldc']:.3g}" for pid in okb)
                 + ".")
    S += verdicts(res2, alt, sw_r, values, th, fl_ids)
    fails = sorted({f"{a} id {b} at {v:g}: {r['failed']}" for sw in sw_r.values()
                    for (a, b, v), r in sw.items() if "failed" in r})
    if fails:
        S.append("* Boundary-stiffness re-balancing failed (`with_stiffness`, see Bugs): " + "; ".join(fails) + ".")
    if problems:
        S.append("* CLI problems: " + "; ".join(problems))
    S.append(f"* Run time {time.perf_counter() - t0:.0f} s (sections: " +
             ", ".join(f"{k}: {v:.0f} s" for k, v in timings.items()) + ").\n")
    md[summary_at] = "\n".join(S)
    (DOCS / "findings_n4.md").write_text("\n".join(md) + "\n" + NOTES)
    print("\n".join(S))
    print(f"wrote {DOCS / 'findings_n4.md'} and docs/figures/n4_*.png")
    return 0


NOTES = r"""
## Discussion: where the results differ from the paper (written from the run of 2026-12-15, both readings)

The tables above are regenerated by every run; this section was written from the run on the committed
10^4-sample N=4 catalogs (`python studies/findings_n4.py`, default `--rest both`, 239-315 s on the
shared machine). Paper
configurations are identified by N_c and N' where possible: pbc id 1 = cfg 1 (isostatic, N_c = 7),
id 0 = cfg 2 (N_c = 8), id 2 = cfg 3 (N_c = 9); fxw ids 0, 2 = cfgs 5, 6 (rattlers); flw id 1 = cfg 6
(hyperstatic, N_c = 13), id 0 = cfg 7 (rattler). The four rattler-free fxw and five hypostatic flw
packings cannot be matched one-to-one to the paper's numbering from the text alone. flw rest lengths
above onset (docs/model.md, protocol 2): `fixed` (default; onset L0 kept, lambda fitted against the total
pp + pb + bb pressure) and `scaled` (L0 shrinks with the compression, lambda against the granular
pressure). pbc and fxw have no springs: the two readings coincide there.

1. **linear vs shear** meets the 1e-6 target relative to the cell's G scale (worst 1.4e-7) at every
   angle, pressure and boundary. Pointwise (where |G| > 1 % of the scale) the worst is 7.9e-6 (pbc id 1,
   G close to zero at some angles): an absolute float64 error ~1e-9 there. The paper's one-sided protocol
   reaches 3.4e-6 of the scale. G from the rotated C(0) equals the direct G to 4e-14 **only with the
   prestress term**; the paper's rule G = C33(theta) misses it.
2. **G linear in p?** Not over 1e-7..1e-2. Up to p = 1e-4 the median 1 - R^2 over angles is <= 4.6e-6;
   over the full range it reaches 1.7e-2 (pbc id 2) and G leaves the straight line by up to 11 % of its
   scale, so the full-range slope and the slope at p <= 1e-4 differ (pbc id 2: lambda_dc -20.0 vs -10.4;
   pbc id 1: -13.3 vs -9.2). No contact change in any rattler-free packing up to 1e-2; **pbc id 1
   (cfg 1) loses stability at 1e-2** (min Hessian eigenvalue -3.9e-3): that saddle is left out of the
   fits (`unstable`), by the library and by this study's fit over the stable states, which 'lib vs ours'
   and section 5's 'max abs dlambda' compare.
3. **lambda sinusoidal with period pi/2?** Approximately: lambda(theta) holds exactly five Fourier terms,
   the paper's three and a period-pi part equal to d/dp of the total stress anisotropy (agreement
   <= 2e-13); its amplitude A_pi is comparable to lambda_a in several cells (fxw id 1: 0.56 vs 0.57;
   flw id 2 under `fixed`: 0.28 vs 0.28). R^2 of the paper's 3-parameter fit 0.79..1.0000.
4. **pbc lambda < 0?** Yes for cfg 1 (id 1) and cfg 3 (id 2) at every angle, and cfg 2 (id 0) has
   lambda > 0 for theta/pi = 0.172-0.297: the paper's "except configuration 2 in 0.2 <~ theta/pi <~ 0.3".
5. **fxw and flw with lambda > 0 ranges?** fxw: one of four (id 1: theta/pi = 0.031-0.109 and
   0.406-0.484); ids 3, 4, 5 have lambda < 0 at every angle. flw at eps_bb = 1 depends on the reading:
   under `fixed` only id 2 has a (narrow) positive range, theta/pi = 0.469-0.484, the other five are
   negative at every angle; under `scaled` all six have positive ranges (the table "flw under both
   readings" above). The paper's "FXW and FLW can possess lambda > 0 as well as lambda < 0" holds under
   both readings, in the paper's sense (some cells, some angles); its "large theta ranges" for flw holds
   only under `scaled`.
6. **Quartic modes** (onset, independent of the reading): as the paper. Every hypostatic flw packing
   (ids 0, 2-6) has exactly N_d - N_c = 1 quartic mode, eigenvalue 1.4-2.9e-7, exponent 2.000 then
   3.86-3.91 beyond delta_c = 1.7-1.9e-3; isostatic and hyperstatic packings show none.
7. **eps_pb sweep (fxw)**: as the paper. lambda_dc and lambda_a converge (30 -> 100: changes <= 1.3 %),
   and id 1 keeps a finite range of lambda > 0 in the stiff limit (the paper's cfg 4, probably).
8. **eps_bb sweep (flw)**: **the reading decides.** Under `fixed` lambda converges at large eps_bb
   (30 -> 100: lambda_dc within 5 %, e.g. id 1 -0.704 -> -0.739; lambda_a changes by up to 0.04 in
   absolute value) and lambda < 0 at every angle for all six rattler-free packings at eps_bb >= 3:
   the paper's "lambda < 0 for all theta at large eps_bb for all N=4 FLW configurations, like PBC" and
   its convergence are **reproduced**. Under `scaled` lambda grows in proportion to eps_bb
   (eps_bb = 100: lambda_dc = 16-42, lambda > 0 at every angle), because the spring stiffness
   eps_bb / L0^2 grows as L0 shrinks with the compression: **not reproduced**. The granular part of G
   (springs switched off on the same states) does not depend on eps_bb under `scaled`; under `fixed` it
   does, since the compressed springs load the walls.
9. **Tessellation from the catalog** (`enumjam tessellate`, default `fixed`): runs for every hypostatic
   rattler-free flw packing with the right counts; the 3x3 assemblies of ids 3, 4, 5 rearrange at
   p = 1e-2 (2, 8 and 2 of the 9 cells), reported and left out of the fits; lambda of the assemblies is
   within rms 0.006-0.015 of the single cell at eps_bb = 0.05 when no pressure is dropped, 0.06-0.08 when
   the 1e-2 point is dropped (G is curved: item 2). The lock-in study under both readings is
   docs/tessellation_results.md.

## Bugs found by this study earlier, and fixed in enumjam

* Unstable compressed states (saddles with the onset contact network) were used silently; now
  `compress_series` tests every state and `modulus` / `analyze` report them under `unstable` and leave
  them out of the fits (tests/test_mechanics.py::test_saddle_states_are_flagged_and_left_out_of_fits).
* Re-balancing at eps_bb = 100 failed (FIRE time step too large for stiff springs); FIRE time steps are
  now scaled by the stiffest interaction (`fire.params_for`).
"""


if __name__ == "__main__":
    sys.exit(main())
