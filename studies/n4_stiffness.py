"""Section 4 of the N=4 findings study (studies/findings_n4.py): boundary-stiffness sweeps
(paper Fig. boundarystiffness).
"""
from __future__ import annotations

import numpy as np
from n4_common import DPI, MARK, lam_fits, rattler_free, study

from enumjam import catalog as CAT
from enumjam import potentials as P
from enumjam.errors import EnumjamError
from enumjam.mechanics.compression import (
    G_map,
    network_key,
    pressure_grid,
    theta_grid,
    with_stiffness,
)
from enumjam.mechanics.shear import linear_fit
from enumjam.plot import plt
from enumjam.report import num as f
from enumjam.report import table


# ------------------------------------------------------------------ 4. boundary stiffness
def sweep_point(cell, kw, pr, th, split_bb=False):
    key0 = network_key(cell)
    try:
        c = with_stiffness(cell, **kw)
    except EnumjamError as exc:   # reported, not fatal
        return {"failed": str(exc)}
    preserved = network_key(c)[:2] == key0[:2]
    states, G, me, rearr, S = study(c, pr, th)
    use = (~rearr) & (me > 0)
    ft = lam_fits(pr, G, use, th)
    out = {"preserved": preserved, "rearr": int(rearr.sum()), "unstable": int((me <= 0).sum()), "ft": ft,
           "p": P.pressure(c)}
    if split_bb:   # springs act only on the clamped vertices: G = G_gran + eps_bb g_bb exactly
        for s in states:
            s.cell.eps_bb = 0.0
        Gg, _ = G_map(states, th, "linear")
        out["gran"] = lam_fits(pr, Gg, use, th)
        out["bb_per_eps"] = (ft["lam"] - out["gran"]["lam"]) / c.eps_bb
        out["G0bb_per_eps"] = (ft["G0"] - out["gran"]["G0"]) / c.eps_bb
        phi = np.array([s.phi for s in states])
        out["dlnphi"] = linear_fit(pr[use], np.log(phi[use]))[1]
    return out


def part4(cats, md, values):
    pr = pressure_grid(1e-7, 1e-2, 11)
    th = theta_grid(32)
    sw = {}
    for bc, name in (("fxw", "eps_pb"), ("flw", "eps_bb")):
        cat = cats[bc]
        for e in rattler_free(cat):
            cell = CAT.entry_cell(cat, e["id"])
            for v in values:
                sw[(bc, e["id"], v)] = sweep_point(cell, {name: v}, pr, th, split_bb=(bc == "flw"))
    md.append("## 4. Boundary stiffness (paper Fig. boundarystiffness)\n")
    md.append("`with_stiffness` re-balances the catalog entry at the new stiffness (expand, re-jam to 1e-7 with "
              "the boundary as loaded), then protocol 2 and `linear` G at 32 angles, 11 pressures; lambda fitted "
              "over the stable, non-rearranged states 1e-7..1e-2. fxw: eps_pb/eps_pp varied (eps_bb irrelevant, "
              "vertices fixed); flw: eps_bb/eps_pp varied at eps_pb = 1. 'net kept': the onset contact network "
              "survived the re-balancing. 'lam>0': fraction of the 32 angles with lambda > 0.\n")
    for bc, name in (("fxw", "eps_pb"), ("flw", "eps_bb")):
        rows = []
        for e in rattler_free(cats[bc]):
            for v in values:
                r = sw[(bc, e["id"], v)]
                if "failed" in r:
                    rows.append([e["id"], f(v, "g"), f"**{r['failed']}**"] + ["-"] * (9 + 8 * (bc == "flw")))
                    continue
                ft = r["ft"]
                row = [e["id"], f(v, "g"), "yes" if r["preserved"] else "**no**", r["rearr"], r["unstable"],
                       f(ft["ldc"], ".4g"), f(ft["la"], ".4g"), f(ft["th0"] / np.pi, ".4f"), f(ft["r2"], ".3f"),
                       f(ft["lam"].min(), ".4g"), f(ft["lam"].max(), ".4g"), f"{(ft['lam'] > 0).mean():.2f}"]
                if bc == "flw":
                    g = r["gran"]
                    j = int(np.argmax(r["bb_per_eps"]))
                    row += [f(g["ldc"], ".4g"), f(g["la"], ".4g"), f(g["lam"].max(), ".4g"),
                            f(r["bb_per_eps"].min(), ".4g"), f(r["bb_per_eps"].max(), ".4g"),
                            f(r["G0bb_per_eps"].min(), ".3g"), f(r["bb_per_eps"][j] / r["G0bb_per_eps"][j], ".3g"),
                            f(r["dlnphi"], ".3g")]
                rows.append(row)
        hdr = ["id", name, "net kept", "rearranged", "unstable", "lambda_dc", "lambda_a", "theta_0/pi", "R^2",
               "min lambda", "max lambda", "lam>0"]
        if bc == "flw":
            hdr += ["granular lambda_dc", "granular lambda_a", "granular max lambda",
                    "min d lambda/d eps_bb", "max d lambda/d eps_bb", "min g_bb0", "lambda_bb/g_bb0 at max",
                    "d ln phi/dp"]
        md.append(f"### {bc}: {name}/eps_pp\n")
        if bc == "flw":
            md.append("With every vertex clamped the springs see only the affine motion of the vertices, so "
                      "G = G_gran + eps_bb g_bb(theta, p) exactly at fixed geometry; 'granular' = G with the "
                      "spring energy switched off on the same states, d lambda/d eps_bb = (lambda - "
                      "lambda_gran)/eps_bb; g_bb0(theta) = the spring part of G0 per unit eps_bb. The spring "
                      "part of G is eps_bb x (affine stretch of the walls)^2 / A with the walls at their rest "
                      "length (L0 scales with the compression), so it grows as 1/A: lambda_bb ~ g_bb0 d ln phi/dp "
                      "(compare the last two columns).\n")
        md.append(table(hdr, rows))
        md.append("")
        # convergence at large stiffness
        conv = []
        for e in rattler_free(cats[bc]):
            ra, rb = sw[(bc, e["id"], values[-2])], sw[(bc, e["id"], values[-1])]
            if "failed" in ra or "failed" in rb:
                conv.append(f"id {e['id']}: re-jam failed")
                continue
            a, b = ra["ft"], rb["ft"]
            conv.append(f"id {e['id']}: lambda_dc {a['ldc']:.4g} -> {b['ldc']:.4g}, lambda_a {a['la']:.4g} -> "
                        f"{b['la']:.4g}")
        md.append(f"{name} {values[-2]:g} -> {values[-1]:g}: " + "; ".join(conv) + ".\n")
    print("\n".join(md[-12:]))
    return sw, pr, th


def fig_stiffness(sw, cats, values, path):
    fig, axs = plt.subplots(2, 3, figsize=(10.5, 6.0))
    th = theta_grid(32)
    for row, (bc, name) in enumerate((("fxw", r"\epsilon_{pb}"), ("flw", r"\epsilon_{bb}"))):
        ids = [e["id"] for e in rattler_free(cats[bc])]
        ex = ids[0]
        ax = axs[row, 0]
        cols = plt.cm.plasma(np.linspace(0, 0.85, len(values)))
        for v, c in zip(values, cols):
            if "failed" not in sw[(bc, ex, v)]:
                ax.plot(th / np.pi, sw[(bc, ex, v)]["ft"]["lam"], "-o", ms=2, lw=0.8, color=c, label=f"{v:g}")
        ax.axhline(0, ls="--", color="k", lw=0.7)
        ax.set_xlabel(r"$\theta/\pi$")
        ax.set_ylabel(r"$\lambda_c$")
        if bc == "flw":
            ax.set_yscale("symlog", linthresh=1.0)
        ax.set_title(f"({'ad'[row]}) {bc} id {ex}: ${name}/\\epsilon_{{pp}}$", fontsize=8)
        ax.legend(fontsize=6, ncol=2)
        for k, (key, lab) in enumerate((("ldc", r"\lambda_{c,dc}"), ("la", r"\lambda_{c,a}"))):
            ax = axs[row, 1 + k]
            for i, pid in enumerate(ids):
                def get(part, bc=bc, pid=pid, key=key):
                    return [sw[(bc, pid, v)][part][key] if "failed" not in sw[(bc, pid, v)] else np.nan
                            for v in values]

                (ln,) = ax.plot(values, get("ft"), "-" + MARK[i], ms=4,
                                mfc="none", lw=0.8, label=f"id {pid}")
                if bc == "flw":
                    ax.plot(values, get("gran"), "--", lw=0.8,
                            color=ln.get_color())
            ax.set_xscale("log")
            if bc == "flw":
                ax.set_yscale("symlog", linthresh=0.1)
            ax.set_xlabel(f"${name}/\\epsilon_{{pp}}$")
            ax.set_ylabel(f"${lab}$")
            ax.set_title(f"({'be'[row] if k == 0 else 'cf'[row]}) {bc}" +
                         (" (dashed: granular part only)" if bc == "flw" else ""), fontsize=8)
            ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
