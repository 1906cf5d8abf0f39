"""The paper's N dependence: Fig. hyperhypoprob (P(hyper), P(hypo) vs N) and Fig. posprob (P_+ vs N).

    PYTHONPATH=. python studies/survey_figures.py [--catalog-dir catalog] [--cache FILE] [--doc docs/survey.md]

N = 2..8 from the committed catalogs (catalog/<bc>/N<n>.json): every distinct packing weighted by its
``count`` (accepted samples that landed in it), P_+ over the rattler-free packings with lambda(theta)
computed here by `enumjam.survey.mechanics_record` (the survey's own definition: protocol 2 over the
survey's pressures, linear response, rearranged and saddle states left out, 5-term Fourier
interpolant positive somewhere in [0, pi/2)).  N = 10..16 from catalog/survey/<bc>/N<n>.json.
Every point carries its 95 % Wilson interval (binomial in the number of sampled cells).

flw P_+ is drawn under both rest readings (docs/model.md, protocol 2): `scaled` (the catalog points and
catalog/survey) and `fixed` (the catalog points again, and catalog/survey-fixed where it exists).

Writes docs/figures/survey_hyperhypo.png, docs/figures/survey_posprob.png and the table between the
markers of docs/survey.md.  Per-packing mechanics of the catalogs are cached in --cache (keyed by
boundary, N, id and phi_J), so a rerun only analyses new packings.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from enumjam import catalog as C
from enumjam.errors import EnumjamError
from enumjam.survey import mechanics_record, wilson

ROOT = Path(__file__).resolve().parent.parent
BCS = ("pbc", "fxw", "flw")
CAT_NS = (2, 4, 6, 8)
SURVEY_NS = (10, 12, 14, 16)
STYLE = {"pbc": ("tab:blue", "o", "PBC"), "fxw": ("tab:red", "x", "FXW"), "flw": ("m", "^", "FLW (rest scaled)"),
         "flw-fixed": ("tab:green", "v", "FLW (rest fixed)")}
FIXED = "flw-fixed"    # flw P_+ under the rest reading `fixed` (catalog N <= 8, catalog/survey-fixed N >= 10)
BEGIN, END = "<!-- survey-table: begin (studies/survey_figures.py) -->", "<!-- survey-table: end -->"


def catalog_point(cat: dict, cache: dict, pressures, theta_steps: int, rest: str = "scaled") -> dict:
    """Counts of the catalog ensemble: iso / hyper / hypo / rattler over accepted samples, P_+ over
    the rattler-free ones with a lambda fit (each packing analysed once, weighted by its count) under
    the flw rest reading ``rest`` (it changes nothing for pbc and fxw)."""
    from enumjam.mechanics.compression import theta_grid

    # the paper pass's ensemble: packings only the discovery pass found (count 0) carry no weight
    P = [e for e in cat["packings"] if e["count"] > 0]
    W = sum(e["count"] for e in P)
    k = {"p_iso": 0, "p_hyper": 0, "p_hypo": 0, "p_rattler": 0}
    kpos = wfit = 0
    thetas = theta_grid(theta_steps)
    for e in P:
        w = e["count"]
        k["p_" + {"isostatic": "iso", "hyperstatic": "hyper", "hypostatic": "hypo"}[e["stability"]]] += w
        if e["n_rattlers"] > 0:
            k["p_rattler"] += w
            continue
        key = f"{cat['bc']}/{cat['n']}/{e['id']}/{e['phi_J'][:20]}" + ("" if rest == "scaled" else f"/{rest}")
        if key not in cache:
            try:
                cache[key] = mechanics_record(C.entry_cell(cat, e["id"]), pressures, thetas, rest)
            except EnumjamError as exc:
                cache[key] = {"mech": "failed", "why": str(exc)[:80]}
        m = cache[key]
        if m.get("mech") == "ok":
            wfit += w
            kpos += w * bool(m["pos"])
    out = {"source": "catalog", "samples": cat["samples"], "accepted": W}
    for name, v in k.items():
        out[name + "_counts"] = [v, W]
    out["p_plus_counts"] = [kpos, wfit]
    out["classes"] = len(P)             # distinct packings of the paper pass
    return out


def survey_point(doc: dict) -> dict:
    out = {"source": "survey", "samples": doc["samples"], "accepted": doc["accepted"], "classes": doc["classes"],
           "rest_used": doc.get("rest_used")}
    for name in ("p_iso", "p_hyper", "p_hypo", "p_rattler", "p_plus"):
        out[name + "_counts"] = doc[name + "_counts"]
    return out


def value(pt, name):
    k, n = pt[name + "_counts"]
    lo, hi = wilson(k, n)
    return (k / n if n else np.nan), lo, hi


def errorbars(ax, data, bc, name, label=True):
    c, m, lab = STYLE[bc]
    if name != "p_plus":            # onset statistics do not depend on the flw rest reading
        lab = lab.split(" (")[0]
    ns = sorted(n for (b, n) in data if b == bc and data[b, n][name + "_counts"][1] > 0)
    if not ns:
        return
    v = np.array([value(data[bc, n], name) for n in ns])
    dx = {"pbc": -0.15, "fxw": 0.0, "flw": 0.15, FIXED: 0.3}[bc]
    ax.errorbar(np.array(ns) + dx, v[:, 0], yerr=[v[:, 0] - v[:, 1], v[:, 2] - v[:, 0]], color=c, marker=m,
                mfc="none" if m != "x" else c, ms=6, capsize=3, lw=1, label=lab if label else None)


def figures(data, fig_dir: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    panels = ((ax[0], "p_hyper", "hyperstatic ($N_c > N_d$)"), (ax[1], "p_hypo", "hypostatic ($N_c < N_d$)"))
    for a, name, title in panels:
        for bc in BCS:
            errorbars(a, data, bc, name)
        a.set_title(title)
        a.set_xlabel("number of disks $N$")
        a.axvline(9, color="0.6", ls=":", lw=1)
        a.text(8.8, 1.02, "catalog", ha="right", va="bottom", fontsize=8, color="0.4")
        a.text(9.2, 1.02, "survey", ha="left", va="bottom", fontsize=8, color="0.4")
        a.set_xticks(CAT_NS + SURVEY_NS)
        a.set_ylim(-0.03, 1.08)
        a.legend(fontsize=8)
    ax[0].set_ylabel(r"probability ${\cal P}(N)$")
    fig.tight_layout()
    fig.savefig(fig_dir / "survey_hyperhypo.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    for bc in BCS + (FIXED,):
        errorbars(ax, data, bc, "p_plus")
    ax.axvline(9, color="0.6", ls=":", lw=1)
    ax.text(8.8, 1.0, "catalog", ha="right", va="bottom", fontsize=8, color="0.4")
    ax.text(9.2, 1.0, "survey", ha="left", va="bottom", fontsize=8, color="0.4")
    ax.set_xlabel("number of disks $N$")
    ax.set_ylabel(r"${\cal P}_+$ (cells with $\lambda_c(\theta) > 0$ somewhere)")
    ax.set_xticks(CAT_NS + SURVEY_NS)
    ax.set_ylim(-0.03, 1.05)
    ax.legend(fontsize=8, loc="upper right", bbox_to_anchor=(1.0, 0.92))
    fig.tight_layout()
    fig.savefig(fig_dir / "survey_posprob.png", dpi=120)
    plt.close(fig)


def table(data) -> str:
    rows = [("| bc | N | source | samples (accepted) | classes | P(iso) | P(hyper) | P(hypo) | P(rattler) | "
             "P_+ (cells fitted) |"), "|---|---|---|---|---|---|---|---|---|---|"]

    def f(pt, name):
        v, lo, hi = value(pt, name)
        return "-" if np.isnan(v) else f"{v:.3f} [{lo:.3f}, {hi:.3f}]"

    for bc in BCS + (FIXED,):
        for n in CAT_NS + SURVEY_NS:
            if (bc, n) not in data:
                continue
            pt = data[bc, n]
            src = pt["source"] + (f", rest {pt['rest_used']}" if pt.get("rest_used") not in (None, "none") else "")
            if bc == FIXED and pt["source"] == "catalog":
                src += ", rest fixed (P_+ only)"
            name = "flw" if bc == FIXED else bc
            rows.append(f"| {name} | {n} | {src} | {pt['samples']} ({pt['accepted']}) | {pt['classes']} | "
                        f"{f(pt, 'p_iso')} | {f(pt, 'p_hyper')} | {f(pt, 'p_hypo')} | {f(pt, 'p_rattler')} | "
                        f"{f(pt, 'p_plus')} ({pt['p_plus_counts'][1]}) |")
    return "\n".join(rows)


def main(argv=None):
    from enumjam.mechanics.compression import parse_pressures

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--catalog-dir", type=Path, default=ROOT / "catalog")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/enumjam_survey_figures_cache.json"))
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "survey.md")
    ap.add_argument("--fig-dir", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--pressures", default="1e-7:1e-2:11")
    ap.add_argument("--theta-steps", type=int, default=16)
    args = ap.parse_args(argv)
    cache = json.loads(args.cache.read_text()) if args.cache.exists() else {}
    settings = {"pressures": args.pressures, "theta_steps": args.theta_steps}
    if cache.get("_settings") != settings:
        cache = {"_settings": settings}
    pressures = parse_pressures(args.pressures)
    data = {}
    t0 = time.time()
    for bc in BCS:
        for n in CAT_NS:
            f = args.catalog_dir / bc / f"N{n}.json"
            if f.exists():
                data[bc, n] = catalog_point(C.load(f), cache, pressures, args.theta_steps)
                args.cache.write_text(json.dumps(cache))
                print(f"{bc} N={n}: catalog, {time.time() - t0:.0f} s", flush=True)
        for n in SURVEY_NS:
            f = args.catalog_dir / "survey" / bc / f"N{n}.json"
            if f.exists():
                data[bc, n] = survey_point(json.loads(f.read_text()))
    for n in CAT_NS:                        # flw P_+ under the other rest reading
        f = args.catalog_dir / "flw" / f"N{n}.json"
        if f.exists():
            data[FIXED, n] = catalog_point(C.load(f), cache, pressures, args.theta_steps, rest="fixed")
            args.cache.write_text(json.dumps(cache))
            print(f"flw N={n}: catalog, rest fixed, {time.time() - t0:.0f} s", flush=True)
    for n in SURVEY_NS:
        f = args.catalog_dir / "survey-fixed" / "flw" / f"N{n}.json"
        if f.exists():
            data[FIXED, n] = survey_point(json.loads(f.read_text()))
    figures(data, args.fig_dir)
    tab = table(data)
    print(tab)
    if args.doc.exists():
        text = args.doc.read_text()
        if BEGIN in text and END in text:
            stamp = (f"Written by `PYTHONPATH=. python studies/survey_figures.py` on {time.strftime('%Y-%m-%d %H:%M')} "
                     "UTC from the files present then; [lo, hi] = 95 % Wilson interval.")
            text = text[:text.index(BEGIN) + len(BEGIN)] + "\n" + stamp + "\n\n" + tab + "\n" + text[text.index(END):]
            args.doc.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
