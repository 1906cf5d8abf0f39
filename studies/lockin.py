"""Tessellated assemblies against the paper's Figs. truss_lockin and truss_loose.

1. lambda(theta) of n x n assemblies (4, 16, 36, 64 cells; outer vertices clamped) of one hypostatic
   N=4 flw packing, eps_pb = 1, eps_bb = 0.1, against the single cell at eps_bb = 0.05 and 0.1
   (`linear`, 16 angles, pressures log-spaced 1e-7..1e-2).
2. F_xy - gamma of every cell of the 36-cell clamped assembly at p = 1e-7 (the `shear` protocol,
   theta = 0, 10 steps of 5e-9), beside the linear-response prediction.
3. G(0) against p for the 36-cell assembly with outer vertices released: none, each side midpoint
   (m1..m4 = bottom, right, top, left), m1+m3, m2+m4, all four midpoints; the configurations at
   p = 1e-2 drawn (buckling).

Writes docs/tessellation_results.md and docs/figures/tess_*.png.

Every flw quantity is computed under both readings of the rest lengths above onset (docs/model.md,
protocol 2): `fixed` (L0 kept, fits against the total pressure) and `scaled` (L0 shrinks with the
compression, fits against the granular pressure); sections 2 and 3 under the first reading given.

    python studies/lockin.py [--pressures 6] [--sizes 2,4,6,8] [--rest fixed|scaled|both]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from enumjam import tessellation as T
from enumjam.mechanics.compression import fit_lambda, usable_pressures
from enumjam.plot import draw_cell, plt
from enumjam.report import machine, table

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FIG = DOCS / "figures"


# "F_xy - gamma ~ 0": the clamped assembly shears affinely when every cell's non-affine displacement is
# below this fraction of the applied strain (the 36-cell assembly's is 1e-6..4e-6 of it, as linear response
# predicts: small but real)
NONAFFINE_TOL = 1e-3


def rms(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def verdicts(per_rest, sizes, na_rel, rest0, relres):
    """One line per statement of the paper's lock-in section: which reading reproduces it."""
    L = ["## The paper's lock-in statements under the two readings (computed by this run)\n"]
    nb = sizes[-1]
    for rest, (asm, single) in per_rest.items():
        lam = np.asarray(asm[6 if 6 in asm else nb]["lambda"])
        both = (lam > 0).any() and (lam < 0).any()
        n_ = 6 if 6 in asm else nb
        L.append(f"* \"for some theta lambda > 0, for others lambda < 0\" ({n_ * n_} cells), "
                 f"rest `{rest}`: lambda > 0 at {int((lam > 0).sum())} of {len(lam)} angles "
                 f"({'reproduced' if both else 'not reproduced'}).")
        r05 = [rms(asm[n]["lambda"], single[0.05]["lambda"]) for n in sizes]
        r1 = [rms(asm[n]["lambda"], single[0.1]["lambda"]) for n in sizes]
        half = r05[-1] < r1[-1]
        L.append(f"* \"lambda of the assembly converges to the single cell at eps_bb = 0.05 (half the assembly's)\", "
                 f"rest `{rest}`: rms(lambda - single 0.05) = {', '.join(f'{x:.4f}' for x in r05)} and "
                 f"rms(lambda - single 0.1) = {', '.join(f'{x:.4f}' for x in r1)} for "
                 f"{', '.join(str(n * n) for n in sizes)} cells (full-range fits; "
                 f"{'closer to 0.05: reproduced' if half else 'not closer to 0.05: not reproduced'}).")
        lc = single.get("lam_c")
        if lc:
            c05 = [rms(lc[f"{n * n} cells"], lc["single 0.05"]) for n in sizes]
            c1 = [rms(lc[f"{n * n} cells"], lc["single 0.1"]) for n in sizes]
            ok = c05[-1] < c1[-1] and c05[-1] <= c05[0]
            L.append(f"  Over the common pressures without any rearrangement: rms to single 0.05 = "
                     f"{', '.join(f'{x:.4f}' for x in c05)}, to single 0.1 = {', '.join(f'{x:.4f}' for x in c1)} "
                     f"({'reproduced' if ok else 'not reproduced'}).")
    L.append(f"* \"non-affine displacement F_xy - gamma ~ 0 with the outer vertices clamped\", rest `{rest0}`: "
             f"at most {na_rel:.1e} of the applied strain "
             f"({'reproduced: below' if na_rel < NONAFFINE_TOL else 'not reproduced: not below'} "
             f"{NONAFFINE_TOL:g} of it).")
    if relres and "all fixed" in relres and "error" not in relres["all fixed"]:
        g0 = np.asarray(relres["all fixed"]["G"][:, 0])
        dev = {k: float(np.max(np.abs(np.asarray(r["G"][:, 0]) - g0) / np.abs(g0)))
               for k, r in relres.items() if k != "all fixed" and "error" not in r}
        ok = dev and min(dev.values()) > 0.01
        L.append(f"* \"even a single mobile outer endpoint changes G(0) against p\", rest `{rest0}`: max relative "
                 f"deviation from all-fixed G(0) " + ", ".join(f"{k}: {v:.2f}" for k, v in dev.items())
                 + f" ({'reproduced' if ok else 'not reproduced'}: > 1 % for every release).")
    return "\n".join(L) + "\n"


def section1(cell, pressures, th, sizes, rest, md):
    """Section 1 under one reading of the rest lengths: single cells and assemblies, tables into md."""
    single = {}
    for e in (0.05, 0.1):
        s = T.single_cell_sweep(cell, pressures, th, eps_bb=e, rest=rest)
        single[e] = s
        print(rest, "single", e, s["lambda"][:3], s["rearrangements"], flush=True)
    asm_res = {}
    for n in sizes:
        t0 = time.perf_counter()
        r = T.modulus_sweep(T.build(cell, n), pressures, th, rest=rest)
        r["seconds"] = time.perf_counter() - t0
        asm_res[n] = r
        print(rest, "assembly", n, r["lambda"][:3], len(r["rearrangements"]), r["n_used"], round(r["seconds"], 1),
              flush=True)
    md.append(f"### rest lengths `{rest}` (lambda against the {asm_res[sizes[0]]['pressure_kind']} pressure)\n")
    rows = []
    for j, t in enumerate(th):
        row = [f"{t / np.pi:.4f}", f"{single[0.05]['lambda'][j]:+.4f}", f"{single[0.1]['lambda'][j]:+.4f}"]
        row += [f"{asm_res[n]['lambda'][j]:+.4f}" for n in sizes]
        rows.append(row)
    md.append(table(["theta/pi", "single eps_bb=0.05", "single eps_bb=0.1"] + [f"{n * n} cells" for n in sizes], rows))
    summ = []
    for n in sizes:
        r = asm_res[n]
        summ.append([n * n, r["n_used"], len(r["rearrangements"]),
                     "; ".join(f"p={x['pressure']:.0e}: {len(x['cells'])} cells"
                               for x in r["rearrangements"]) or "none",
                     f"{rms(r['lambda'], single[0.05]['lambda']):.4f}",
                     f"{rms(r['lambda'], single[0.1]['lambda']):.4f}",
                     f"{r['lambda_dc']:+.4f}", f"{r['lambda_a']:.4f}", f"{r['theta_0'] / np.pi:.4f}",
                     f"{np.max(r['lambda_fit_1mR2']):.1e}", f"{r['seconds']:.1f}"])
    for e in (0.05, 0.1):
        r = single[e]
        summ.append([f"1 (eps_bb={e})", r["n_used"], len(r["rearrangements"]), "none" if not r["rearrangements"] else
                     "; ".join(f"p={x['pressure']:.0e}" for x in r["rearrangements"]),
                     f"{rms(r['lambda'], single[0.05]['lambda']):.4f}",
                     f"{rms(r['lambda'], single[0.1]['lambda']):.4f}",
                     f"{r['lambda_dc']:+.4f}", f"{r['lambda_a']:.4f}", f"{r['theta_0'] / np.pi:.4f}",
                     f"{np.max(r['lambda_fit_1mR2']):.1e}", "-"])
    md.append("\n" + table(["cells", "pressures used", "rearranged states", "rearrangements",
                            "rms(lambda - single 0.05)",
                            "rms(lambda - single 0.1)", "lambda_dc", "lambda_a", "theta_0/pi", "max 1-R^2 of G(p) fits",
                            "seconds"], summ))
    # G(p) is not exactly linear over five decades, so compare also over one common range: the
    # pressures at which no assembly and no single cell has rearranged
    common = np.ones(len(pressures), dtype=bool)
    for r in list(asm_res.values()) + list(single.values()):
        for x in r["rearrangements"]:
            if x.get("during") == "compression":
                common[x["index"]:] = False
    lam_c = {}
    for key, r in [(f"{n * n} cells", asm_res[n]) for n in sizes] + [(f"single {e}", single[e]) for e in (0.05, 0.1)]:
        lam_c[key] = fit_lambda(r["pressure_fit"], r["G"], common)[1] if common.sum() >= 2 else None
    if common.sum() >= 2:
        md.append(f"\nSame fits restricted to the common pressures without any rearrangement "
                  f"(target p <= {pressures[common].max():.1e}, {int(common.sum())} pressures):\n")
        rows_c = []
        for j, t in enumerate(th):
            rows_c.append([f"{t / np.pi:.4f}"] + [f"{lam_c[k][j]:+.4f}" for k in lam_c])
        md.append(table(["theta/pi"] + list(lam_c), rows_c))
        s05, s1 = lam_c["single 0.05"], lam_c["single 0.1"]
        md.append("\n" + table(["cells", "rms(lambda - single 0.05)", "rms(lambda - single 0.1)",
                                "rms(single 0.1 - single 0.05)"],
                                [[k, f"{rms(v, s05):.4f}", f"{rms(v, s1):.4f}", f"{rms(s1, s05):.4f}"]
                                 for k, v in lam_c.items() if "cells" in k]))
    md.append("")
    single["lam_c"] = lam_c if common.sum() >= 2 else None     # fits over the common pressures
    return asm_res, single


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--pressures", type=int, default=6)
    ap.add_argument("--sizes", default="2,4,6,8")
    ap.add_argument("--theta-steps", type=int, default=16)
    ap.add_argument("--skip-release", action="store_true")
    ap.add_argument("--rest", choices=("fixed", "scaled", "both"), default="both",
                    help="flw rest lengths above onset (docs/model.md); sections 2-3 use the first")
    ap.add_argument("--release-sizes", type=int, default=6, help="n of the n x n assembly of section 3")
    args = ap.parse_args(argv)
    rests = ["fixed", "scaled"] if args.rest == "both" else [args.rest]
    rest0 = rests[0]
    FIG.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    cell, seed = T.hypostatic_packing(4, eps_bb=0.1)
    pressures = T.pressure_grid(1e-7, 1e-2, args.pressures)
    th = T.theta_grid(args.theta_steps)
    out = {"seed": seed, "theta": th, "pressures": pressures}
    md = ["# Tessellated assemblies: lock-in, non-affine motion, released outer vertices\n",
          f"Written by `python studies/lockin.py --sizes {args.sizes} --rest {args.rest}` ({machine()}). "
          "Packing: the first hypostatic, rattler-free "
          f"N=4 `flw` cell of `enumjam.protocols.jam('flw', 4, seed=s, eps_bb=0.1)` (seed {seed}), "
          f"eps_pb = 1, eps_bb = 0.1; pressures {', '.join(f'{p:.1e}' for p in pressures)}; "
          f"theta = j pi/{2 * len(th)}; `linear` method unless said.\n"]

    # ---------------------------------------------------------------- 1. lambda(theta)
    sizes = [int(v) for v in args.sizes.split(",")]
    md.append("## 1. lambda(theta): assemblies against the single cell, under both readings\n")
    md.append("lambda = dG/dp from G = G0 + lambda p fitted per angle over the pressures whose contact network "
              "equals the one at 1e-7 (all cells), against the pressure the reading names (`fixed`: total "
              "pp + pb + bb pressure; `scaled`: granular pp + pb). Single cells: the same packing, every vertex "
              "clamped, springs of stiffness eps_bb at the same geometry.\n")
    per_rest = {}
    for rest in rests:
        res_r = section1(cell, pressures, th, sizes, rest, md)
        per_rest[rest] = res_r
    asm_res, single = per_rest[rest0]
    if len(rests) == 2:
        md.append("### Both readings side by side\n")
        md.append("lambda(theta) of the largest assembly and of the single cell (eps_bb = 0.1) under each reading; "
                  "lambda_dc, lambda_a from the paper's sinusoid fit.\n")
        nb = sizes[-1]
        rows = []
        for j, t in enumerate(th):
            row = [f"{t / np.pi:.4f}"]
            for r in rests:
                row += [f"{per_rest[r][0][nb]['lambda'][j]:+.4f}", f"{per_rest[r][1][0.1]['lambda'][j]:+.4f}"]
            rows.append(row)
        md.append(table(["theta/pi"] + sum(([f"{nb * nb} cells, {r}", f"single 0.1, {r}"] for r in rests), []), rows))
        srows = []
        for r in rests:
            a, s1 = per_rest[r][0][nb], per_rest[r][1][0.1]
            srows.append([r, a["pressure_kind"], f"{a['lambda_dc']:+.4f}", f"{a['lambda_a']:.4f}",
                          f"{s1['lambda_dc']:+.4f}", f"{s1['lambda_a']:.4f}",
                          f"{rms(a['lambda'], s1['lambda']):.4f}", f"{np.mean(np.asarray(a['lambda']) > 0):.2f}"])
        md.append("\n" + table(["rest", "pressure fitted", f"lambda_dc {nb * nb} cells", f"lambda_a {nb * nb} cells",
                                 "lambda_dc single 0.1", "lambda_a single 0.1", "rms(assembly - single 0.1)",
                                 "fraction of angles with lambda > 0 (assembly)"], srows))
        out["both"] = {r: {"lambda_asm": per_rest[r][0][nb]["lambda"], "lambda_single": per_rest[r][1][0.1]["lambda"]}
                       for r in rests}
    fig, axs = plt.subplots(1, len(rests), figsize=(6 * len(rests), 4), sharey=True, squeeze=False)
    marks = {2: "o", 4: "x", 6: "^", 8: "s"}
    for ax, rest in zip(axs[0], rests):
        a_r, s_r = per_rest[rest]
        for n in sizes:
            ax.plot(th / np.pi, a_r[n]["lambda"], marker=marks.get(n, "."), ls="-", label=f"{n}x{n} = {n * n} cells")
        ax.plot(th / np.pi, s_r[0.05]["lambda"], "d--", label=r"single cell, $\epsilon_{bb}=0.05$")
        ax.plot(th / np.pi, s_r[0.1]["lambda"], "<--", label=r"single cell, $\epsilon_{bb}=0.1$")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel(r"$\theta/\pi$")
        ax.set_ylabel(r"$\lambda(\theta) = dG/dp$ (dimensionless)")
        ax.set_title(f"rest lengths `{rest}` (fit against {a_r[sizes[0]]['pressure_kind']} pressure), "
                     r"$\epsilon_{bb}=0.1$", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(FIG / "tess_lambda.png", dpi=150)
    plt.close(fig)
    fig, axs = plt.subplots(1, len(rests), figsize=(6.4 * len(rests), 4), squeeze=False)
    n_g = 6 if 6 in sizes else sizes[-1]
    sm = plt.cm.ScalarMappable(cmap=plt.cm.coolwarm, norm=plt.Normalize(0, th[-1] / np.pi))
    for ax, rest in zip(axs[0], rests):
        r36 = per_rest[rest][0][n_g]
        pf = np.asarray(r36["pressure_fit"])
        ok = np.ones(len(pf), dtype=bool)
        for x in r36["rearrangements"]:
            if x.get("during") == "compression":
                ok[x["index"]] = False
        for j in range(len(th)):
            c = plt.cm.coolwarm(th[j] / np.pi / (th[-1] / np.pi))
            ax.semilogx(pf[ok], r36["G"][ok, j], "o-", color=c, ms=3)
            ax.semilogx(pf[~ok], r36["G"][~ok, j], "x", color=c, ms=5)
        ax.set_xlabel(f"{r36['pressure_kind']} pressure p " + r"($\epsilon_{pp}/\sigma_s^2$)")
        ax.set_ylabel(r"$G(\theta)$ ($\epsilon_{pp}/\sigma_s^2$)")
        ax.set_title(f"{n_g * n_g} cells, rest `{rest}`" + (", x: rearranged (not fitted)" if (~ok).any() else ""),
                     fontsize=9)
        fig.colorbar(sm, ax=ax, label=r"$\theta/\pi$")
    fig.tight_layout()
    fig.savefig(FIG / "tess_G_p.png", dpi=150)
    plt.close(fig)
    md.append("\n![lambda](figures/tess_lambda.png) ![G(p)](figures/tess_G_p.png)\n")

    # ---------------------------------------------------------------- 2. non-affine measure
    n_na = 6 if 6 in sizes else sizes[-1]
    a36 = asm_res[n_na]["states"][0]
    t0 = time.perf_counter()
    sh = T.shear_protocol(a36.cell, 0.0, n_steps=10, dgamma=5e-9)
    lr = T.linear_response(a36.cell)
    na_lin = T.nonaffine_linear(a36.cell, lr, 0.0, sh["gamma"][1:])
    G_lin = lr.G(0.0)[0]
    fig, ax = plt.subplots(figsize=(6, 4))
    for c in range(a36.cell.n_cells):
        ax.plot(sh["gamma"][1:], sh["nonaffine"][:, c], "-", lw=0.8)
    ax.set_xlabel(r"shear strain $\gamma$")
    ax.set_ylabel(r"$F_{xy} - \gamma$ (per cell)")
    ax.set_title(f"{n_na * n_na} cells, p = 1e-7, theta = 0 (shear protocol), rest `{rest0}`, one line per cell",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(FIG / "tess_nonaffine.png", dpi=150)
    plt.close(fig)
    absna = np.abs(sh["nonaffine"][-1])
    na_max, na_use = np.asarray(asm_res[n_na]["nonaffine"]["max_abs"]), usable_pressures(asm_res[n_na])
    na_ok = float(np.nanmax(na_max[na_use])) / sh["gamma"][-1] if na_use.any() else float("nan")
    # a state without a modulus has no measure (NaN): the largest over the others
    na_bad = (float(np.nanmax(na_max[~na_use])) / sh["gamma"][-1]
              if (~na_use).any() and np.isfinite(na_max[~na_use]).any() else float("nan"))
    md.append(f"## 2. Non-affine measure at p = 1e-7 ({n_na * n_na} cells, clamped, theta = 0, rest `{rest0}`)\n")
    md.append(f"Shear protocol, 10 steps of 5e-9 (gamma up to {sh['gamma'][-1]:.1e}); "
              f"G_shear = {sh['G']:.8e}, G_linear = {G_lin:.8e} (relative difference "
              f"{abs(sh['G'] - G_lin) / abs(G_lin):.1e}), 1 - R^2 = {sh['one_minus_r2']:.1e}, "
              f"{time.perf_counter() - t0:.1f} s.\n\n"
              f"|F_xy - gamma| at gamma = {sh['gamma'][-1]:.1e} over the {a36.cell.n_cells} cells: max "
              f"{absna.max():.2e}, median {np.median(absna):.2e}, min {absna.min():.2e}; i.e. at most "
              f"{absna.max() / sh['gamma'][-1]:.2e} of the applied strain. Linear-response prediction at the same "
              f"strain: max {np.abs(na_lin[-1]).max():.2e}. Over all angles (linear response) and every pressure "
              "without a rearrangement or saddle the largest |F_xy - gamma| / gamma is "
              f"{na_ok:.2e}" + (f" ({na_bad:.2e} at the rearranged or saddle states)" if np.isfinite(na_bad) else "")
              + ".\n")
    md.append("![nonaffine](figures/tess_nonaffine.png)\n")
    out["nonaffine"] = {"gamma": sh["gamma"][1:], "F_xy_minus_gamma": sh["nonaffine"], "linear": na_lin}

    # ---------------------------------------------------------------- 3. released outer vertices
    if not args.skip_release:
        n_r = args.release_sizes
        mids = T.side_midpoints(n_r, n_r)
        cases = {"all fixed": [], "m1": [mids[0]], "m2": [mids[1]], "m3": [mids[2]], "m4": [mids[3]],
                 "m1+m3": [mids[0], mids[2]], "m2+m4": [mids[1], mids[3]], "m1-m4": list(mids)}
        relres = {}
        for name, rel in cases.items():
            t0 = time.perf_counter()
            try:
                r = T.modulus_sweep(T.build(cell, n_r, release=rel), pressures, [0.0], rest=rest0)
                r["seconds"] = time.perf_counter() - t0
                relres[name] = r
                print("release", name, r["G"][:, 0], round(r["seconds"], 1), flush=True)
            except Exception as exc:   # report, do not hide
                relres[name] = {"error": str(exc)}
                print("release", name, "failed", exc, flush=True)
        md.append(f"## 3. G(0) against p with released outer vertices ({n_r * n_r} cells, rest `{rest0}`)\n")
        md.append(f"Boundary numbers of the midpoints m1..m4 (bottom, right, top, left): {mids} (counted ccw from "
                  f"the bottom-left corner). G(0) by `linear`; the total stress divides by the current total area.\n")
        hdr = ["released"] + [f"p={p:.0e}" for p in pressures] + ["lambda(0)", "rearranged states", "seconds"]
        rows = []
        for name, r in relres.items():
            if "error" in r:
                rows.append([name] + ["-"] * len(pressures) + ["failed: " + r["error"], "-", "-"])
                continue
            rows.append([name] + [f"{g:.5e}" for g in r["G"][:, 0]]
                        + [f"{r['lambda'][0]:+.4f}" if r["lambda"] is not None else "-",
                           len(r["rearrangements"]), f"{r['seconds']:.1f}"])
        md.append(table(hdr, rows))
        fig, ax = plt.subplots(figsize=(6, 4))
        for name, r in relres.items():
            if "error" not in r:
                ax.plot(pressures, r["G"][:, 0], "o-", ms=3, label=name)
        ax.set_xscale("log")
        ax.set_xlabel(r"target granular pressure p ($\epsilon_{pp}/\sigma_s^2$)")
        ax.set_ylabel(r"$G(\theta=0)$ ($\epsilon_{pp}/\sigma_s^2$)")
        ax.set_title(f"{n_r * n_r} cells, released outer vertices, rest `{rest0}`", fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(FIG / "tess_release_G.png", dpi=150)
        plt.close(fig)
        fig, axes = plt.subplots(1, 3, figsize=(15, 5))
        for ax, name in zip(axes, ("all fixed", "m1", "m1-m4")):
            r = relres[name]
            if "error" in r:
                continue
            st = r["states"][-1]
            outer = st.outer_mask()
            draw_cell(ax, st.cell, vertex_colors=np.where(outer, "tab:blue", "tab:red"))
            v = st.cell.verts[st.released_vertices()] if st.release else np.zeros((0, 2))
            ax.scatter(v[:, 0], v[:, 1], marker="x", c="red", s=60, zorder=6)
            ax.set_title(f"released {name}, target p = {pressures[-1]:.0e}, rest `{rest0}`", fontsize=9)
            ax.legend(handles=[Line2D([], [], marker="o", ls="", color="tab:blue", label="outer vertex (clamped)"),
                               Line2D([], [], marker="o", ls="", color="tab:red", label="inner vertex (free)"),
                               Line2D([], [], marker="x", ls="", color="red", label="released outer vertex")],
                      fontsize=7, loc="upper right")
        fig.tight_layout()
        fig.savefig(FIG / "tess_release_config.png", dpi=130)
        plt.close(fig)
        md.append("\n![G(0) released](figures/tess_release_G.png)\n\n"
                  "![configurations](figures/tess_release_config.png)\n")
    md.append(verdicts(per_rest, sizes, absna.max() / sh["gamma"][-1], rest0,
                       None if args.skip_release else relres))
    md.append(f"\nTotal run time {time.perf_counter() - t_start:.0f} s.\n")
    (DOCS / "tessellation_results.md").write_text("\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
