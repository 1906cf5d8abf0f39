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
def sweep_point(cell, kw, pr, th, split_bb=False, rest="fixed"):
    key0 = network_key(cell)
    try:
        c = with_stiffness(cell, **kw)
    except EnumjamError as exc:   # reported, not fatal
        return {"failed": str(exc)}
    preserved = network_key(c)[:2] == key0[:2]
    states, G, me, rearr, S, pf = study(c, pr, th, rest)
    use = (~rearr) & (me > 0)
    ft = lam_fits(pf, G, use, th)
    out = {"preserved": preserved, "rearr": int(rearr.sum()), "unstable": int((me <= 0).sum()), "ft": ft,
           "p": P.pressure(c)}
    if split_bb:   # springs act only on the clamped vertices: G = G_gran + eps_bb g_bb exactly
        for s in states:
            s.cell.eps_bb = 0.0
        Gg, _ = G_map(states, th, "linear")
        out["gran"] = lam_fits(pf, Gg, use, th)
        out["bb_per_eps"] = (ft["lam"] - out["gran"]["lam"]) / c.eps_bb
        out["G0bb_per_eps"] = (ft["G0"] - out["gran"]["G0"]) / c.eps_bb
        phi = np.array([s.phi for s in states])
        out["dlnphi"] = linear_fit(pf[use], np.log(phi[use]))[1]
    return out


SPRING_TEXT = {
    "scaled": "The walls stay at their rest length (L0 scales with the compression), so the spring part of G "
              "is eps_bb x (affine stretch of the walls)^2 / A and grows as 1/A: lambda_bb ~ g_bb0 d ln phi/dp "
              "(compare the last two columns).",
    "fixed": "L0 keeps its onset value, so the clamped walls are compressed with the cell and carry a "
             "compressive stress ~ eps_bb x strain; lambda is fitted against the total pressure, which then "
             "grows with eps_bb as well (the last two columns compare d lambda/d eps_bb with g_bb0 d ln phi/dp; "
             "they need not agree under this reading).",
}


def part4(cats, md, values, rests=("fixed", "scaled")):
    """The stiffness sweeps: fxw once (no springs), flw under every reading of ``rests``.

    Returns ({rest: {(bc, id, value): record}}, pressures, thetas); the fxw records are shared."""
    pr = pressure_grid(1e-7, 1e-2, 11)
    th = theta_grid(32)
    sw_r = {r: {} for r in rests}
    for e in rattler_free(cats["fxw"]):
        cell = CAT.entry_cell(cats["fxw"], e["id"])
        for v in values:
            rec = sweep_point(cell, {"eps_pb": v}, pr, th, rest=rests[0])
            for r in rests:
                sw_r[r][("fxw", e["id"], v)] = rec
    for r in rests:
        for e in rattler_free(cats["flw"]):
            cell = CAT.entry_cell(cats["flw"], e["id"])
            for v in values:
                sw_r[r][("flw", e["id"], v)] = sweep_point(cell, {"eps_bb": v}, pr, th, split_bb=True, rest=r)
    md.append("## 4. Boundary stiffness (paper Fig. boundarystiffness)\n")
    md.append("`with_stiffness` re-balances the catalog entry at the new stiffness (expand, re-jam to 1e-7 with "
              "the boundary as loaded), then protocol 2 and `linear` G at 32 angles, 11 pressures; lambda fitted "
              "over the stable, non-rearranged states 1e-7..1e-2. fxw: eps_pb/eps_pp varied (eps_bb irrelevant, "
              "vertices fixed); flw: eps_bb/eps_pp varied at eps_pb = 1, under each reading of the rest lengths "
              "(`fixed`: lambda against the total pressure; `scaled`: against the granular one). 'net kept': the "
              "onset contact network survived the re-balancing. 'lam>0': fraction of the 32 angles with "
              "lambda > 0.\n")
    for bc, name, rr in [("fxw", "eps_pb", rests[0])] + [("flw", "eps_bb", r) for r in rests]:
        sw = sw_r[rr]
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
        md.append(f"### {bc}: {name}/eps_pp" + (f", rest lengths `{rr}`" if bc == "flw" else "") + "\n")
        if bc == "flw":
            md.append("With every vertex clamped the springs see only the affine motion of the vertices, so "
                      "G = G_gran + eps_bb g_bb(theta, p) exactly at fixed geometry; 'granular' = G with the "
                      "spring energy switched off on the same states (fitted against the same pressure), "
                      "d lambda/d eps_bb = (lambda - lambda_gran)/eps_bb; g_bb0(theta) = the spring part of G0 per "
                      "unit eps_bb. " + SPRING_TEXT[rr] + "\n")
        md.append(table(hdr, rows))
        md.append("")
        md.append(f"{name} {values[-2]:g} -> {values[-1]:g}: " + "; ".join(convergence(sw, bc, cats, values))
                  + ".\n")
    if len(rests) == 2 and "fixed" in rests:
        rows = []
        for e in rattler_free(cats["flw"]):
            for v in values:
                row = [e["id"], f(v, "g")]
                for rr in rests:
                    r = sw_r[rr][("flw", e["id"], v)]
                    if "failed" in r:
                        row += ["failed"] + ["-"] * 4
                        continue
                    ft = r["ft"]
                    row += [f(ft["ldc"], ".4g"), f(ft["la"], ".4g"), f(ft["lam"].min(), ".4g"),
                            f(ft["lam"].max(), ".4g"), f"{(ft['lam'] > 0).mean():.2f}"]
                rows.append(row)
        md.append("### flw eps_bb sweep: both readings side by side\n")
        md.append(table(["id", "eps_bb"] + [f"{c} ({rr})" for rr in rests
                                            for c in ("lambda_dc", "lambda_a", "min lambda", "max lambda", "lam>0")],
                        rows))
        md.append("")
    print("\n".join(md[-12:]))
    return sw_r, pr, th


def convergence(sw, bc, cats, values):
    """lambda_dc and lambda_a at the two largest stiffnesses, per packing (text)."""
    conv = []
    for e in rattler_free(cats[bc]):
        ra, rb = sw[(bc, e["id"], values[-2])], sw[(bc, e["id"], values[-1])]
        if "failed" in ra or "failed" in rb:
            conv.append(f"id {e['id']}: re-jam failed")
            continue
        a, b = ra["ft"], rb["ft"]
        conv.append(f"id {e['id']}: lambda_dc {a['ldc']:.4g} -> {b['ldc']:.4g}, lambda_a {a['la']:.4g} -> "
                    f"{b['la']:.4g}")
    return conv


def fig_stiffness(sw_r, cats, values, path):
    rests = list(sw_r)
    panels = [("fxw", r"\epsilon_{pb}", rests[0])] + [("flw", r"\epsilon_{bb}", r) for r in rests]
    fig, axs = plt.subplots(len(panels), 3, figsize=(10.5, 3.0 * len(panels)))
    th = theta_grid(32)
    letters = "abcdefghijkl"
    for row, (bc, name, rest) in enumerate(panels):
        sw = sw_r[rest]
        tag = "" if bc == "fxw" else f", rest `{rest}`"
        ids = [e["id"] for e in rattler_free(cats[bc])]
        ex = ids[0]
        ax = axs[row, 0]
        cols = plt.cm.plasma(np.linspace(0, 0.85, len(values)))
        for v, c in zip(values, cols):
            if "failed" not in sw[(bc, ex, v)]:
                ax.plot(th / np.pi, sw[(bc, ex, v)]["ft"]["lam"], "-o", ms=2, lw=0.8, color=c, label=f"{v:g}")
        ax.axhline(0, ls="--", color="k", lw=0.7)
        ax.set_xlabel(r"$\theta/\pi$")
        ax.set_ylabel(r"$\lambda_c(\theta)$ (dimensionless)")
        if rest == "scaled" and bc == "flw":     # lambda grows ~ eps_bb: spans decades
            ax.set_yscale("symlog", linthresh=1.0)
        ax.set_title(f"({letters[3 * row]}) {bc} id {ex}{tag}: legend ${name}/\\epsilon_{{pp}}$", fontsize=8)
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
            if rest == "scaled" and bc == "flw":
                ax.set_yscale("symlog", linthresh=0.1)
            ax.set_xlabel(f"${name}/\\epsilon_{{pp}}$")
            ax.set_ylabel(f"${lab}$ (dimensionless)")
            ax.set_title(f"({letters[3 * row + 1 + k]}) {bc}{tag}" +
                         (" (dashed: granular part only)" if bc == "flw" else ""), fontsize=8)
            ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def verdicts(res2, alt, sw_r, values, th, fl_ids):
    """One line per flw statement of the paper: which reading of the rest lengths reproduces it."""
    out = ["\n### The paper's flw statements under the two readings (computed by this run)\n"]
    big, prev = values[-1], values[-2]

    def at(sw, pid, v):
        r = sw[("flw", pid, v)]
        return None if "failed" in r else r["ft"]

    for rest in alt:
        both = [pid for pid, r in alt[rest].items() if (r["st"]["lam"] > 0).any() and (r["st"]["lam"] < 0).any()]
        out.append(f"* \"cells with FLW can possess lambda > 0 as well as lambda < 0\" (eps_bb = 1), rest `{rest}`: "
                   f"{len(both)} of {len(alt[rest])} rattler-free flw packings have both signs "
                   f"({'reproduced' if both else 'not reproduced'}).")
    for rest, sw in sw_r.items():
        fa = [(pid, at(sw, pid, prev), at(sw, pid, big)) for pid in fl_ids]
        fa = [(pid, a, b) for pid, a, b in fa if a is not None and b is not None]
        rel = [max(abs(b["ldc"] - a["ldc"]), abs(b["la"] - a["la"])) / max(abs(b["ldc"]), abs(b["la"]), 1e-300)
               for _, a, b in fa]
        allneg = [pid for pid, _, b in fa if (b["lam"] < 0).all()]
        conv = bool(rel) and max(rel) < 0.1
        out.append(f"* \"lambda converges at large eps_bb\", rest `{rest}`: max relative change of "
                   f"(lambda_dc, lambda_a) from eps_bb = {prev:g} to {big:g} is "
                   f"{max(rel) if rel else float('nan'):.2g} over {len(fa)} packings "
                   f"({'reproduced' if conv else 'not reproduced'}: < 0.1 counts as converged).")
        out.append(f"* \"lambda < 0 for all theta at large eps_bb for all N = 4 FLW configurations\", rest "
                   f"`{rest}`: {len(allneg)} of {len(fa)} at eps_bb = {big:g} "
                   f"({'reproduced' if fa and len(allneg) == len(fa) else 'not reproduced'}).")
    return out
