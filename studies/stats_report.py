"""The report of the catalog statistics study (studies/catalog_statistics.py): the markdown tables,
the claims checked against the paper and the figures (paper Figs. hyperhypoprob and posprob).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from stats_common import BCS, NS, PAPER_COUNTS, POS_TOL, STABS

NOTES = """* Weights: `count` = samples of the generator that landed in the class; P(.) = sum of counts over the
  accepted samples (`samples - rejected - failed`).  Stability and N_c - N_d use N' = N - N_r (docs/model.md,
  `analytic/maxwell.py`), so packings with rattlers do enter section 1 (as in the paper's Fig. hyperhypoprob)
  but not section 2 (as the paper's mechanics).
* Usable pressures: not rearranged (companion `rearrangements`) and not a saddle (companion `unstable`,
  column 'saddle-excluded cells').  Example: pbc N=4 id 1 has a saddle at p = 1e-2 (`enumjam modulus
  --catalog catalog/pbc/N4.json --id 1 --json`: `unstable`, min eigenvalue -3.9e-3).
* Abscissa: every fit here is against the companion's `pressure_fit`, the pressure its own fits use (the
  total pressure, granular + springs, for flw under `fixed` rest lengths, else the measured granular
  pressure); the target pressures only select the points (p <= 1e-4 below).
* `lambda_onset` of the companion is the fit over the usable pressures within a factor 100 of the lowest
  one, i.e. p <= 1e-5 on the default 11-point grid, not p <= 1e-4; the `low` column is therefore our own
  refit from the companion's G(theta, p) over p <= 1e-4 (1e-7 .. 1e-4, 7 points when none is excluded).
* theta range: the paper's [0, pi/2).  lambda(theta) is not pi/2-periodic (period-pi prestress part,
  docs/mechanics.md), so the range matters; the 5-term interpolant is exact to the residual quoted above."""


# --------------------------------------------------------------------------------------- output
def f3(x):
    return "-" if x is None or (isinstance(x, float) and np.isnan(x)) else f"{x:.3f}"


def markdown(cats, S, M, meta):
    L = ["# Catalog ensemble statistics (paper Figs. hyperhypoprob and posprob)", "",
         f"Written by `studies/catalog_statistics.py` ({meta['when']}, {meta['cmd']}); run time "
         f"{meta['seconds']:.0f} s. Every distinct packing is weighted by its `count`, i.e. probabilities over "
         "the accepted samples of the catalog's paper-protocol pass (rejected / failed samples are not in the "
         "ensemble; packings found only by the discovery pass have count 0 and are left out, so `distinct`, "
         "singletons and Chao1 are the paper pass's). Catalog files are read as they are at run time: "
         "**complete** / **partial** = the file's own completeness test (on its discovery pass where it has "
         "one) passes / fails, or its paper pass had not finished (samples < samples_requested).", ""]
    L += ["## 1. Contact statistics (Fig. hyperhypoprob)", "",
          "| bc | N | file | samples (accepted / rejected / failed) | distinct | paper distinct "
          "| iso / hyper / hypo (distinct) "
          "| P(iso) | P(hyper) | P(hypo) | P(rattler) | singletons | Chao1 |",
          "|" + "---|" * 13]
    for bc in BCS:
        for n in NS:
            info = cats[bc, n]
            if "cat" not in info:
                L.append(f"| {bc} | {n} | {info['status']} | - | - | {PAPER_COUNTS.get((bc, n), '-')} "
                         "| - | - | - | - | - | - | - |")
                continue
            s = S[bc, n]
            c = s["completeness"]
            L.append(f"| {bc} | {n} | {info['status']} | {s['weight']} / {s['rejected']} / {s['failed']} "
                     f"(of {s['samples_requested']}) | {s['distinct']} | {PAPER_COUNTS.get((bc, n), '-')} | "
                     f"{s['n_isostatic']} / {s['n_hyperstatic']} / {s['n_hypostatic']} | {f3(s['P_isostatic'])} | "
                     f"{f3(s['P_hyperstatic'])} | {f3(s['P_hypostatic'])} | {f3(s['P_rattler'])} | "
                     f"{c.get('singletons')} | {c.get('chao1', float('nan')):.1f} |")
    L += ["", "P(N_c) (contact number at onset, rattlers excluded from N_c as in the catalog) and "
          "P(N_c - N_d) (N_d = Maxwell count with N' = N - N_r):", "",
          "| bc | N | P(N_c) | P(N_c - N_d) |", "|---|---|---|---|"]
    for bc in BCS:
        for n in NS:
            if (bc, n) not in S:
                continue
            s = S[bc, n]
            L.append(f"| {bc} | {n} | " + ", ".join(f"{k}: {v:.3f}" for k, v in s["P_Nc"].items()) + " | "
                     + ", ".join(f"{k:+d}: {v:.3f}" for k, v in s["P_excess"].items()) + " |")
    L += ["", "![structure](figures/stats_structure.png)", "", "![contacts](figures/stats_contacts.png)", ""]
    L += ["## 2. P_+ (Fig. posprob)", "",
          f"lambda_c(theta) from `enumjam analyze` (linear response, {meta['settings']['theta_steps']} angles "
          f"theta = j pi/{2 * meta['settings']['theta_steps']}, pressures {meta['settings']['pressures']}); "
          "`low` = own refit over the usable pressures p <= 1e-4, `onset` = the companion's `lambda_onset` "
          "(p <= 1e-5), `full` = the companion's `lambda` (1e-7..1e-2, the paper's definition). "
          "A cell counts as positive when the 5-term Fourier interpolant of lambda(theta) exceeds "
          f"{POS_TOL:g} max|lambda| somewhere in [0, pi/2). P_+ is the count-weighted fraction of the analysed "
          "rattler-free cells; [lo, hi] bounds it when not every rattler-free packing was analysed "
          "(unanalysed ones taken negative / positive). 'grid' = the same on the raw theta grid. "
          "'distinct' = unweighted fraction of distinct packings.", "",
          "| bc | N | rattler-free distinct (weight) | with rattlers: distinct (weight) | analysed | coverage | "
          "P_+ low | [lo, hi] | P_+ onset | P_+ full | grid low / full | distinct + low / full | "
          "mean theta-fraction > 0 (low) | marginal: abs(max lambda) < 2% of median abs(lambda) (low/full) | "
          "saddle-excluded cells | rearranged cells | s/packing |",
          "|" + "---|" * 17]
    for bc in BCS:
        for n in NS:
            if (bc, n) not in M:
                continue
            m = M[bc, n]
            lo, on, fu = m["low"], m["onset"], m["full"]
            L.append(f"| {bc} | {n} | {m['n_free']} ({m['W_free']}) | {m['n_rattler']} ({m['W_rattler']}) | "
                     f"{lo['n']}/{m['n_free']} | {f3(lo['coverage'])} | **{f3(lo['P'])}** | "
                     f"[{f3(lo['lo'])}, {f3(lo['hi'])}] | "
                     f"{f3(on['P'])} | **{f3(fu['P'])}** | {f3(lo['P_grid'])} / {f3(fu['P_grid'])} | "
                     f"{lo['n_pos']}/{lo['n']} / {fu['n_pos']}/{fu['n']} | {f3(lo['mean_frac_theta'])} | "
                     f"{lo['n_marginal']}/{fu['n_marginal']} | {m['n_unstable_cells']} | {m['n_rearranged_cells']} | "
                     f"{m['sec_per_packing']:.2f} |")
    notes = []
    for (bc, n), m in M.items():
        if m["disagree_low_full"]:
            notes.append(f"{bc} N={n}: low and full disagree on the sign for ids {m['disagree_low_full']}")
        if m["errors"]:
            notes.append(f"{bc} N={n}: analyze errors {m['errors']}")
        if m["warnings"]:
            notes.append(f"{bc} N={n}: {m['warnings']}")
    for (bc, n), m in M.items():
        for d in ("low", "full"):
            if m[d]["super_ids"]:
                notes.append(f"{bc} N={n} ({d}): {len(m[d]['super_ids'])} of the {m[d]['n_pos']} positive cells "
                             "have the "
                             f"phi_J of an N={n // 2} packing (supercells), ids {m[d]['super_ids']}; P_+ without them "
                             f"{m[d]['P_nosuper']:.3f}")
        if m["low"]["n"] and m["low"]["n"] <= 12:
            notes.append(f"{bc} N={n}: positive ids (low) {m['low']['pos_ids']}, (full) {m['full']['pos_ids']} "
                         f"of {m['n_free']} rattler-free")
    if notes:
        L += [""] + [f"* {t}" for t in notes]
    rmax = max([m["max_fourier_resid"] for m in M.values()] or [0])
    emax = max([m["max_refit_err"] for m in M.values()] or [0])
    L += ["", f"Checks: the 5-term Fourier form reproduces lambda on the grid to {rmax:.1e} of max|lambda| "
          f"(worst packing); our refit over the usable pressures reproduces the companion's `lambda` "
          f"to {emax:.1e}.", "", "![posprob](figures/stats_posprob.png)", ""]
    if meta.get("readings"):
        L += [meta["readings"]]
    L += ["## 3. The paper's claims", ""] + [f"* {c}" for c in meta["claims"]] + [""]
    L += ["## Timing", "", meta["timing"], ""]
    L += ["## Method notes and library problems", "", NOTES, ""]
    return "\n".join(L)


def claims(cats, S, M, rest0="fixed"):
    out = []
    # hypostatic only with flw
    hyp = {(bc, n): S[bc, n]["n_hypostatic"] for (bc, n) in S}
    bad = [f"{bc} N={n}" for (bc, n), k in hyp.items() if k and bc != "flw"]
    flw = [f"N={n}: {k}" for (bc, n), k in sorted(hyp.items()) if bc == "flw"]
    out.append(("**Hypostatic packings only with flw**: " + ("yes" if not bad else f"NO ({', '.join(bad)})")
                + f" in the files read; hypostatic distinct packings with flw: {', '.join(flw)}."))
    # decreasing with N
    for bc in BCS:
        ns = [n for n in NS if (bc, n) in S]
        seq = [(n, S[bc, n]["P_hyperstatic"] + S[bc, n]["P_hypostatic"]) for n in ns]
        txt = ", ".join(f"N={n}: {v:.3f}" for n, v in seq)
        mono = all(a[1] >= b[1] for a, b in zip(seq, seq[1:]))
        zero = all(v == 0 for _, v in seq)
        sep = "; ".join(f"N={n}: hyper {S[bc, n]['P_hyperstatic']:.3f}, hypo {S[bc, n]['P_hypostatic']:.3f}"
                        for n in ns)
        trend = "zero at every N (all isostatic)" if zero else "monotone non-increasing" if mono else "NOT monotone"
        partial = ", ".join(f"N={n}" for n in ns if cats[bc, n]['status'] != 'complete') or "none"
        out.append(f"**P(hyper) + P(hypo) decreasing with N**, {bc}: {txt} -> "
                   + trend
                   + (" (only one N)" if len(seq) < 2 else "") + f" [{sep}]"
                   + "; partial files: " + partial + ".")
    # P_+ pbc N>=6
    for d in ("low", "full"):
        pb = [(n, M["pbc", n][d]) for n in NS if ("pbc", n) in M and n >= 6]
        if pb:
            txt = ", ".join(f"N={n}: {x['P']:.3f} ({x['n_pos']} of {x['n']} analysed distinct, "
                            f"bounds [{x['lo']:.3f}, {x['hi']:.3f}])"
                            for n, x in pb)
            ok = all(x["n_pos"] == 0 for _, x in pb)
            out.append(f"**P_+ = 0 for pbc, N >= 6** ({d}): {txt} -> " + ("yes (among the analysed)" if ok else "NO"))
        else:
            out.append(f"**P_+ = 0 for pbc, N >= 6** ({d}): no pbc N >= 6 data yet.")
    for bc in ("fxw", "flw"):
        for d in ("low", "full"):
            seq = [(n, M[bc, n][d]["P"]) for n in NS if (bc, n) in M and M[bc, n][d]["n"]]
            txt = ", ".join(f"N={n}: {v:.3f}" for n, v in seq)
            nz = all(v > 0 for _, v in seq)
            dec = all(a[1] >= b[1] for a, b in zip(seq, seq[1:]))
            tag = f", rest `{rest0}` (both readings: section 2)" if bc == "flw" else ""
            out.append(f"**{bc} P_+ decreasing but nonzero for N <= 8** ({d}{tag}): {txt} -> "
                       + ("nonzero" if nz else "ZERO somewhere") + ", " + ("non-increasing" if dec else "NOT monotone")
                       + ("" if len(seq) > 1 else " (only one N)") + ".")
    return out


def figures(S, M, fig_dir: Path, M_alt=None, rest0="fixed"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig_dir.mkdir(parents=True, exist_ok=True)
    mk = {"pbc": ("tab:blue", "o"), "fxw": ("tab:red", "x"), "flw": ("m", "^")}
    # structure
    fig, ax = plt.subplots(1, 4, figsize=(13, 3.2))
    for bc in BCS:
        ns = [n for n in NS if (bc, n) in S]
        if not ns:
            continue
        c, m = mk[bc]
        for k, s in enumerate(STABS):
            ax[k].plot(ns, [S[bc, n][f"P_{s}"] for n in ns], marker=m, color=c, label=bc)
        ax[3].semilogy(ns, [S[bc, n]["distinct"] for n in ns], marker=m, color=c, label=bc)
    for k, s in enumerate(STABS):
        ax[k].set_title(f"P({s})")
        ax[k].set_ylabel(f"P({s}) (count-weighted)")
        ax[k].set_ylim(-0.03, 1.03)
    ax[3].set_title("distinct packings (paper pass)")
    ax[3].set_ylabel("number of distinct packings")
    for a in ax:
        a.set_xlabel("number of disks N")
        a.set_xticks(NS)
    ax[0].legend()
    fig.tight_layout()
    fig.savefig(fig_dir / "stats_structure.png", dpi=110)
    plt.close(fig)
    # contacts: P(N_c - N_d) vs N
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.2), sharey=True)
    for k, bc in enumerate(BCS):
        ns = [n for n in NS if (bc, n) in S]
        ex = sorted({d for n in ns for d in S[bc, n]["P_excess"]})
        for d in ex:
            ax[k].plot(ns, [S[bc, n]["P_excess"].get(d, 0.0) for n in ns], marker="o", label=f"N_c-N_d={d:+d}",
                       color=plt.cm.tab10((d + 2) % 10))
        ax[k].set_title(bc)
        ax[k].set_xlabel("number of disks N")
        ax[k].set_xticks(NS)
        ax[k].legend(fontsize=7)
    ax[0].set_ylabel(r"P($N_c - N_d$) (count-weighted)")
    fig.tight_layout()
    fig.savefig(fig_dir / "stats_contacts.png", dpi=110)
    plt.close(fig)
    # posprob: flw under every reading of the rest lengths
    series = [(bc, M, bc + (f", rest {rest0}" if bc == "flw" else ""), mk[bc][0], 0.0) for bc in BCS]
    for k, (r, mm) in enumerate((M_alt or {}).items()):
        series.append(("flw", {("flw", n): v for n, v in mm.items()}, f"flw, rest {r}", "tab:green", 0.06 * (k + 1)))
    fig, ax = plt.subplots(figsize=(8.6, 4.0))
    for bc, MM, name, c, off in series:
        m = mk[bc][1]
        for d, ls, dx, mfc in (("low", "-", 0.0, c), ("full", ":", 0.12, "none")):
            ns = [n for n in NS if (bc, n) in MM and MM[bc, n][d]["n"]]
            if not ns:
                continue
            y = np.array([MM[bc, n][d]["P"] for n in ns])
            lo = np.array([MM[bc, n][d]["lo"] for n in ns])
            hi = np.array([MM[bc, n][d]["hi"] for n in ns])
            ax.errorbar(np.array(ns) + dx + off, y, yerr=[y - lo, hi - y], marker=m, color=c, ls=ls, capsize=3,
                        mfc=mfc, label=f"{name} ({'p<=1e-4' if d == 'low' else 'full range 1e-7..1e-2'})")
    ax.set_xlabel("number of disks N")
    ax.set_ylabel(r"$P_+$ = P($\lambda_c(\theta) > 0$ on some $\theta$ range)")
    ax.set_xticks(NS)
    ax.set_ylim(-0.03, 1.03)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    fig.tight_layout()
    fig.savefig(fig_dir / "stats_posprob.png", dpi=110)
    plt.close(fig)
