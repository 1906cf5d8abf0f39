"""The paper's single-cell and lock-in figures redrawn from enumjam's data (Zhang et al., Phys. Rev. E
108, 034901 (2023)), with the paper's axes and panel layout.

* ``docs/figures/paper_n4_lambda.png`` -- Fig. fourparticle_sm: (top) G_c(theta) against p for one
  rattler-free N = 4 packing per boundary, colour = theta; (bottom) lambda_c(theta) = dG_c/dp against
  theta/pi for every rattler-free N = 4 packing of ``catalog/<bc>/N4.json``, symbols = enumjam's
  lambda, lines = the paper's fit lambda_a sin(4 (theta - theta_0)) + lambda_dc.
* ``docs/figures/paper_stiffness.png`` -- Fig. boundarystiffness: lambda_c(theta) of one packing at
  eps_pb/eps_pp (fxw) or eps_bb/eps_pp (flw) = 0.1, 1, 10, 100, and lambda_dc, lambda_a against the
  stiffness for every rattler-free N = 4 packing (`enumjam.mechanics.compression.with_stiffness`, then
  `modulus_study`).
* ``docs/figures/paper_lockin.png`` -- Fig. truss_lockin: (a) G(theta) against p of a 6 x 6 assembly of
  one N = 4 flw catalog packing at eps_pb = 1, eps_bb = 0.1 (outer vertices clamped), (b) lambda(theta)
  of 2 x 2 .. 8 x 8 assemblies against the single cell at eps_bb = 0.05 and 0.1, (c) F_xy - gamma of
  every cell of the 6 x 6 assembly during the shear protocol at p = 1e-7 (`enumjam.tessellation`, the
  library of ``studies/lockin.py``); one row per rest-length reading.

flw cells above onset depend on the reading of the rest lengths (docs/model.md, protocol 2): ``--rest``
``fixed`` (L0 kept, lambda fitted against the total pressure), ``scaled`` (L0 shrinks with the
compression, granular pressure) or ``both`` (default: one flw panel, or one row of the lock-in
figure, per reading).

Draw everything (649 s of wall time on a loaded 2-core machine, 510 s of it the two 64-cell assemblies):

    python studies/paper_figures.py

One figure, or a cheaper lock-in:

    python studies/paper_figures.py --only n4 --rest fixed
    python studies/paper_figures.py --only lockin --sizes 2,4,6

Prints the numbers behind each figure (lambda ranges, convergence with eps_bb, lock-in rms).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from enumjam import catalog as CAT
from enumjam import tessellation as T
from enumjam.errors import EnumjamError
from enumjam.mechanics.compression import (
    RESTS,
    check_rest,
    fit_lambda,
    modulus_study,
    pressure_grid,
    theta_grid,
    usable_pressures,
    with_stiffness,
)
from enumjam.plot import plt

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
BCS = ("pbc", "fxw", "flw")
# the paper's symbols: blue circles, red crosses, purple triangles, magenta squares, yellow diamonds,
# green left triangles
STYLE = [("o", "tab:blue"), ("x", "tab:red"), ("^", "tab:purple"), ("s", "m"), ("D", "goldenrod"),
         ("<", "tab:green"), ("v", "k")]
UNITS = r"($\epsilon_{pp}/\sigma_s^2$)"
LAMBDA = r"$\lambda_c = dG_c/dp$ (dimensionless)"
DPI = 120


def rattler_free(cat):
    return [e for e in sorted(cat["packings"], key=lambda e: e["id"]) if int(e["n_rattlers"]) == 0]


def sinusoid(theta, res):
    """The paper's three-parameter fit evaluated on a fine grid."""
    return res["lambda_a"] * np.sin(4 * (theta - res["theta_0"])) + res["lambda_dc"]


def positive_fraction(lam) -> float:
    return float((np.asarray(lam) > 0).mean())


def readings(bc, rests):
    """The rest-length readings a boundary is drawn under (only flw has springs)."""
    return list(rests) if bc == "flw" else ["-"]


def study(cell, th, pr, rest):
    return modulus_study(cell, th, pr, rest="fixed" if rest == "-" else rest)


def set_pressure_axis(ax, p) -> None:
    """Log axis; symlog with a linear part below 1e-7 when a pressure is <= 0 (the total pressure of a
    free-standing flw cell vanishes at onset, docs/model.md)."""
    if np.min(p) > 0:
        ax.set_xscale("log")
    else:
        ax.set_xscale("symlog", linthresh=1e-7)
        ax.set_xlim(left=min(0.0, float(np.min(p))) - 1e-8)


def pressure_label(res) -> str:
    kind = res.get("pressure_kind", "granular")
    return f"{kind} pressure $p$ {UNITS}"


# ------------------------------------------------------------------ Fig. fourparticle_sm
def fig_n4(cats, rests, th, pr, path):
    cols = [(bc, r) for bc in BCS for r in readings(bc, rests)]
    res, summary = {}, []
    for bc, r in cols:
        for e in rattler_free(cats[bc]):
            res[(bc, r, e["id"])] = study(CAT.entry_cell(cats[bc], e["id"]), th, pr, r)
    fig, axs = plt.subplots(2, len(cols), figsize=(4.2 * len(cols), 7.4), squeeze=False)
    fine = np.linspace(0, np.pi / 2, 400)
    for k, (bc, r) in enumerate(cols):
        ents = rattler_free(cats[bc])
        # top: G_c(theta) against p for one packing (the paper: pbc cfg 1 = isostatic, fxw cfg 4, flw cfg 5)
        pick = next((e for e in ents if e["stability"] == ("isostatic" if bc == "pbc" else "hypostatic")),
                    ents[0]) if bc != "fxw" else ents[0]
        R = res[(bc, r, pick["id"])]
        G = np.asarray(R["G"])
        ok = usable_pressures(R)
        pf = np.asarray(R.get("pressure_fit", R["pressures"]))
        ax = axs[0, k]
        cmap = plt.cm.jet
        for j in range(len(th)):
            c = cmap(j / max(1, len(th) - 1))
            ax.plot(pf[ok], G[ok, j], "-o", ms=2.5, lw=0.8, color=c)
            if (~ok).any():
                ax.plot(pf[~ok], G[~ok, j], "x", ms=5, color=c)
        set_pressure_axis(ax, pf)
        if (~ok).any():             # the fitted states set the scale; excluded ones may lie far off
            lo, hi = G[ok].min(), G[ok].max()
            ax.set_ylim(lo - 0.08 * (hi - lo), hi + 0.08 * (hi - lo))
        ax.set_xlabel(pressure_label(R))
        ax.set_ylabel(r"$G_c(\theta)$ " + UNITS)
        tag = f"{bc}" + (f", rest = {r}" if r != "-" else "")
        note = " (x: saddle / rearranged, not fitted)" if (~ok).any() else ""
        ax.set_title(f"({'abcdefg'[k]}) {tag}: id {pick['id']} ({pick['stability']}){note}", fontsize=8)
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, th[-1] / np.pi))
        fig.colorbar(sm, ax=ax, label=r"$\theta/\pi$")
        # bottom: lambda_c(theta) of every rattler-free packing with the paper's sinusoid
        ax = axs[1, k]
        for i, e in enumerate(ents):
            R = res[(bc, r, e["id"])]
            m, c = STYLE[i % len(STYLE)]
            if R["lambda"] is None:
                continue
            lam = np.asarray(R["lambda"])
            ax.plot(th / np.pi, lam, m, ms=4, color=c, mfc="none" if m not in "x" else None,
                    label=f"id {e['id']} ($N_c$={e['n_contacts']}, R$^2$={R['fit_r2']:.2f})")
            ax.plot(fine / np.pi, sinusoid(fine, R), "-", lw=0.8, color=c)
            summary.append(f"n4 {tag} id {e['id']}: lambda in [{lam.min():.4g}, {lam.max():.4g}], "
                           f"lambda > 0 at {positive_fraction(lam):.2f} of the angles, lambda_dc "
                           f"{R['lambda_dc']:.4g}, lambda_a {R['lambda_a']:.4g}, theta_0/pi "
                           f"{R['theta_0'] / np.pi:.4f}, R^2 {R['fit_r2']:.3f}, fitted against "
                           f"{R.get('pressure_kind', 'granular')} p, {R['n_used']} pressures")
        ax.axhline(0, ls="--", color="k", lw=0.7)
        ax.set_xlabel(r"$\theta/\pi$")
        ax.set_ylabel(LAMBDA)
        ax.set_title(f"({'abcdefghij'[len(cols) + k]}) {tag}: symbols enumjam, lines paper's sinusoid", fontsize=8)
        ax.legend(fontsize=6)
    fig.suptitle(f"N = 4 cells of the committed catalog: G_c(theta, p) by linear response, {len(th)} angles, "
                 f"{len(pr)} pressures {pr[0]:.0e}..{pr[-1]:.0e} (paper Fig. fourparticle_sm)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return summary


# ------------------------------------------------------------------ Fig. boundarystiffness
def fig_stiffness(cats, rests, values, th, pr, fxw_id, flw_id, path):
    rows = [("fxw", "-", "eps_pb", fxw_id)] + [("flw", r, "eps_bb", flw_id) for r in rests]
    data, summary = {}, []
    for bc, r, name, _ in rows:
        for e in rattler_free(cats[bc]):
            cell = CAT.entry_cell(cats[bc], e["id"])
            for v in values:
                try:
                    data[(bc, r, e["id"], v)] = study(with_stiffness(cell, **{name: v}), th, pr, r)
                except EnumjamError as exc:       # reported, drawn as a gap
                    data[(bc, r, e["id"], v)] = {"failed": str(exc)}
                    summary.append(f"stiffness {bc} {r} id {e['id']} {name}={v:g}: {exc}")
    fig, axs = plt.subplots(len(rows), 3, figsize=(12.5, 3.6 * len(rows)), squeeze=False)
    fine = np.linspace(0, np.pi / 2, 400)
    sym = {"eps_pb": r"\epsilon_{pb}", "eps_bb": r"\epsilon_{bb}"}
    for row, (bc, r, name, ex) in enumerate(rows):
        ids = [e["id"] for e in rattler_free(cats[bc])]
        ex = ex if ex in ids else ids[0]
        tag = bc + (f", rest = {r}" if r != "-" else "")
        letters = "abcdefghijkl"[3 * row:3 * row + 3]
        ax = axs[row, 0]
        cmap = plt.cm.plasma(np.linspace(0, 0.85, len(values)))
        for (m, _), v, c in zip(STYLE, values, cmap):
            R = data[(bc, r, ex, v)]
            if "failed" in R or R["lambda"] is None:
                continue
            ax.plot(th / np.pi, R["lambda"], m, ms=3.5, color=c, label=f"${sym[name]}/\\epsilon_{{pp}}$ = {v:g}")
            ax.plot(fine / np.pi, sinusoid(fine, R), "-", lw=0.7, color=c)
        ax.axhline(0, ls="--", color="k", lw=0.7)
        ax.set_xlabel(r"$\theta/\pi$")
        ax.set_ylabel(LAMBDA)
        ax.set_title(f"({letters[0]}) {tag}, id {ex}", fontsize=8)
        ax.legend(fontsize=6)
        for k, (key, lab) in enumerate((("lambda_dc", r"\lambda_{c,dc}"), ("lambda_a", r"\lambda_{c,a}"))):
            ax = axs[row, 1 + k]
            for i, pid in enumerate(ids):
                m, c = STYLE[i % len(STYLE)]
                y = [np.nan if "failed" in data[(bc, r, pid, v)] or data[(bc, r, pid, v)][key] is None
                     else data[(bc, r, pid, v)][key] for v in values]
                ax.plot(values, y, "-" + m, ms=4, lw=0.8, color=c, mfc="none" if m != "x" else None,
                        label=f"id {pid}")
            ax.set_xscale("log")
            ax.axhline(0, ls="--", color="k", lw=0.5)
            ax.set_xlabel(f"${sym[name]}/\\epsilon_{{pp}}$")
            ax.set_ylabel(f"${lab}$ (dimensionless)")
            ax.set_title(f"({letters[1 + k]}) {tag}", fontsize=8)
            ax.legend(fontsize=6)
        if bc == "flw" and r == "scaled":
            for ax in axs[row]:
                ax.set_yscale("symlog", linthresh=1.0)
        for pid in ids:
            lams = {v: np.asarray(data[(bc, r, pid, v)]["lambda"]) for v in values
                    if "failed" not in data[(bc, r, pid, v)] and data[(bc, r, pid, v)]["lambda"] is not None}
            txt = "; ".join(f"{v:g}: dc {data[(bc, r, pid, v)]['lambda_dc']:.4g}, a "
                            f"{data[(bc, r, pid, v)]['lambda_a']:.4g}, max {lams[v].max():.4g}" for v in lams)
            hi = [v for v in values if v in lams][-2:]
            conv = (np.abs(lams[hi[1]] - lams[hi[0]]).max() / np.abs(lams[hi[1]]).max()
                    if len(hi) == 2 else float("nan"))
            summary.append(f"stiffness {tag} id {pid} ({name}): {txt}; max|lam({hi[-1]:g}) - lam({hi[0]:g})|"
                           f"/max|lam({hi[-1]:g})| = {conv:.3f}")
    fig.suptitle(f"Boundary stiffness (paper Fig. boundarystiffness): N = 4 catalog packings re-balanced at each "
                 f"stiffness, {len(th)} angles, {len(pr)} pressures {pr[0]:.0e}..{pr[-1]:.0e}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return summary


# ------------------------------------------------------------------ Fig. truss_lockin
def lockin_data(cell, sizes, th, pr, rest):
    """Assemblies of ``cell`` at eps_bb = 0.1 and the single cell at eps_bb = 0.05, 0.1 under one
    reading, each lambda refitted over the pressures at which no curve has a rearranged or unstable
    state (G(p) curves above 1e-3, docs/findings_n4.md, so every curve is fitted over the same range)."""
    res, summary = {}, []
    for e in (0.05, 0.1):
        res[f"single {e:g}"] = T.single_cell_sweep(cell, pr, th, eps_bb=e, rest=rest)
    for n in sizes:
        t0 = time.perf_counter()
        res[n] = T.modulus_sweep(T.build(cell, n, eps_bb=0.1), pr, th, rest=rest)
        summary.append(f"lockin rest={rest} {n * n} cells: {res[n]['n_used']} of {len(pr)} pressures usable, "
                       f"rearranged at {[x['pressure'] for x in res[n]['rearrangements']]}, unstable at "
                       f"{[x['pressure'] for x in res[n]['unstable']]}, {time.perf_counter() - t0:.0f} s")
    common = np.ones(len(pr), dtype=bool)
    for r in res.values():
        for x in r["rearrangements"] + r["unstable"]:
            common[x["index"]:] = False
    lam = {k: fit_lambda(r["pressure_fit"], r["G"], common)[1] if common.sum() >= 2 else None
           for k, r in res.items()}
    return res, lam, common, summary


def fig_lockin(cat, pid, sizes, th, pr, rests, path):
    cell = CAT.entry_cell(cat, pid)
    summary = []
    n_a = 6 if 6 in sizes else sizes[-1]
    fig, axs = plt.subplots(len(rests), 3, figsize=(15, 4.3 * len(rests)), squeeze=False)
    for row, rest in enumerate(rests):
        res, lam, common, lines = lockin_data(cell, sizes, th, pr, rest)
        summary += lines
        R = res[n_a]
        G = np.asarray(R["G"])
        pf = np.asarray(R["pressure_fit"])
        ok = usable_pressures(R)
        ax = axs[row, 0]
        for j in range(len(th)):
            c = plt.cm.jet(j / max(1, len(th) - 1))
            ax.plot(pf[ok], G[ok, j], "-o", ms=2.5, lw=0.8, color=c)
            ax.plot(pf[~ok], G[~ok, j], "x", ms=5, color=c)
        set_pressure_axis(ax, pf)
        ax.set_xlabel(pressure_label(R))
        ax.set_ylabel(r"$G(\theta)$ " + UNITS)
        bad = [x["pressure"] for x in R["rearrangements"] + R["unstable"]]
        ax.set_title(f"({'ad'[row]}) rest = {rest}: {n_a * n_a} cells, flw id {pid}, $\\epsilon_{{bb}}$ = 0.1"
                     + (f" (x: rearranged, p_t = {', '.join(f'{b:.0e}' for b in bad)})" if bad else ""), fontsize=8)
        sm = plt.cm.ScalarMappable(cmap=plt.cm.jet, norm=plt.Normalize(0, th[-1] / np.pi))
        fig.colorbar(sm, ax=ax, label=r"$\theta/\pi$")
        ax = axs[row, 1]
        for (m, c), n in zip(STYLE, sizes):
            if lam[n] is not None:
                ax.plot(th / np.pi, lam[n], "-" + m, ms=4, lw=0.8, color=c, label=f"$\\mathcal{{N}}_c$ = {n * n}")
        for (m, c), e in zip(STYLE[4:], (0.05, 0.1)):
            if lam[f"single {e:g}"] is not None:
                ax.plot(th / np.pi, lam[f"single {e:g}"], "--" + m, ms=4, lw=0.8, color=c,
                        label=f"single cell, $\\epsilon_{{bb}}$ = {e:g}")
        ax.axhline(0, ls="--", color="k", lw=0.5)
        ax.set_xlabel(r"$\theta/\pi$")
        ax.set_ylabel(r"$\lambda(\theta) = dG/dp$ (dimensionless)")
        ax.set_title(f"({'be'[row]}) rest = {rest}: fitted against the {R['pressure_kind']} pressure over "
                     f"p_t = {pr[0]:.0e}..{pr[common][-1]:.0e} (no rearrangement anywhere)", fontsize=8)
        ax.legend(fontsize=6)
        for n in sizes:
            if lam[n] is not None and lam["single 0.05"] is not None:
                d05, d1 = (np.sqrt(np.mean((lam[n] - lam[f"single {e:g}"]) ** 2)) for e in (0.05, 0.1))
                summary.append(f"lockin rest={rest} {n * n} cells over the {int(common.sum())} common pressures: "
                               f"rms(lambda - single eps_bb=0.05) = {d05:.4f}, rms(lambda - single 0.1) = {d1:.4f}, "
                               f"lambda in [{lam[n].min():+.4f}, {lam[n].max():+.4f}], lambda > 0 at "
                               f"{positive_fraction(lam[n]):.2f} of the angles")
        ax = axs[row, 2]
        if row > 0:                 # the onset state, hence F_xy - gamma at 1e-7, is the same under both
            ax.axis("off")
            continue
        sh = T.shear_protocol(R["states"][0].cell, 0.0, n_steps=10, dgamma=5e-9)
        for c in range(R["states"][0].cell.n_cells):
            ax.plot(sh["gamma"][1:], sh["nonaffine"][:, c], "-", lw=0.8)
        ax.set_xlabel(r"applied simple shear strain $\gamma$")
        ax.set_ylabel(r"$\mathcal{F}_{xy} - \gamma$ (dimensionless)")
        ax.set_title(f"(c) {n_a * n_a} cells at onset (p = {pr[0]:.0e}, either reading), theta = 0:\n"
                     "shear protocol, one line per cell", fontsize=8)
        ax.ticklabel_format(axis="both", style="sci", scilimits=(0, 0))
        na = np.abs(sh["nonaffine"][-1])
        summary.append(f"lockin nonaffine {n_a * n_a} cells at gamma = {sh['gamma'][-1]:.1e}: max |F_xy - gamma| = "
                       f"{na.max():.2e} ({na.max() / sh['gamma'][-1]:.1e} of gamma); G_shear = {sh['G']:.6e}")
    fig.suptitle("Lock-in (paper Fig. truss_lockin): assemblies of one N = 4 flw catalog packing, eps_pb = 1, "
                 f"outer vertices clamped, {len(th)} angles, {len(pr)} pressures", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return summary


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Draw everything: python studies/paper_figures.py")
    ap.add_argument("--rest", default="both", help="flw rest lengths above onset: fixed, scaled or both")
    ap.add_argument("--only", default="n4,stiffness,lockin", help="figures to draw (comma list)")
    ap.add_argument("--theta-steps", type=int, default=32, help="angles j pi/(2K) of the single-cell panels")
    ap.add_argument("--pressures", type=int, default=11, help="log-spaced pressures 1e-7..1e-2 (single cells)")
    ap.add_argument("--stiffness", default="0.1,1,10,100", help="eps_pb / eps_bb values (units eps_pp)")
    ap.add_argument("--fxw-id", type=int, default=1, help="fxw packing of panel (a) of the stiffness figure")
    ap.add_argument("--flw-id", type=int, default=2, help="flw packing of the stiffness and lock-in figures")
    ap.add_argument("--sizes", default="2,4,6,8", help="assembly sizes n (n x n cells) of the lock-in figure")
    ap.add_argument("--lockin-pressures", type=int, default=6, help="pressures 1e-7..1e-2 of the assemblies")
    ap.add_argument("--lockin-theta-steps", type=int, default=16)
    args = ap.parse_args(argv)
    try:
        rests = list(RESTS) if args.rest == "both" else [check_rest(args.rest)]
        only = set(args.only.split(","))
        if not only <= {"n4", "stiffness", "lockin"}:
            raise EnumjamError(f"--only takes n4, stiffness, lockin, got {args.only!r}")
        values = [float(v) for v in args.stiffness.split(",")]
        sizes = [int(v) for v in args.sizes.split(",")]
        th, pr = theta_grid(args.theta_steps), pressure_grid(1e-7, 1e-2, args.pressures)
        th_l, pr_l = theta_grid(args.lockin_theta_steps), pressure_grid(1e-7, 1e-2, args.lockin_pressures)
        cats = {bc: CAT.load(ROOT / "catalog" / bc / "N4.json") for bc in BCS}
    except (EnumjamError, ValueError) as exc:
        print(f"paper_figures: {exc}", file=sys.stderr)
        return 2
    FIG.mkdir(parents=True, exist_ok=True)
    lines, t0 = [], time.perf_counter()
    if "n4" in only:
        t = time.perf_counter()
        lines += fig_n4(cats, rests, th, pr, FIG / "paper_n4_lambda.png")
        lines.append(f"paper_n4_lambda.png: {time.perf_counter() - t:.0f} s")
    if "stiffness" in only:
        t = time.perf_counter()
        lines += fig_stiffness(cats, rests, values, th, pr, args.fxw_id, args.flw_id, FIG / "paper_stiffness.png")
        lines.append(f"paper_stiffness.png: {time.perf_counter() - t:.0f} s")
    if "lockin" in only:
        t = time.perf_counter()
        lines += fig_lockin(cats["flw"], args.flw_id, sizes, th_l, pr_l, rests, FIG / "paper_lockin.png")
        lines.append(f"paper_lockin.png: {time.perf_counter() - t:.0f} s")
    lines.append(f"total {time.perf_counter() - t0:.0f} s")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
