"""How the discovery passes converge: packings found and Good-Turing unseen probability against samples.

    python studies/discovery_curves.py [--out docs/figures/discovery_curves.png] [--points 60]

For every committed catalog with a discovery pass, the samples of its current pass (its discovery log,
in sample order) are replayed: after the first n accepted samples, the packings reached, how many of
the paper pass's classes are among them, and the completeness estimates of `enumjam.catalog.completeness`
(singletons f1, Good-Turing P0 = f1 / n) on the counts so far.  A sample counts as its catalog class; a
repaired class's samples count in the class it was repaired into (catalog/README.md, "Unverified and
repaired classes"); rejected, failed and unverified samples are not accepted samples (as in the catalog's
own ``completeness``, which the last point of each curve reproduces).

The figure: one column per boundary; top, packings reached against discovery samples (log-log; dotted,
the paper pass's class count, which the dashed curve of paper classes reached must meet); bottom, the
Good-Turing unseen probability with the completeness threshold 1e-5 (P0 = 0, no singleton, is off the
log axis: the curve breaks there, and a triangle at the bottom marks a pass that ends so); from the end
of a pass not yet complete, its two forecasts down to the threshold (`forecasts`: dotted, the coverage
extrapolation; dashed, the power law of its curve).  Prints a table of the end points.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from discovery_rates import BCS, catalog_paths  # its sibling: the passes

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "docs" / "figures" / "discovery_curves.png"
FLOOR = 1e-7        # bottom of the Good-Turing axis


def checkpoints(n: int, points: int) -> list:
    """About ``points`` sample counts spaced evenly in log from 10 (or n) to n, n included."""
    if n <= 0:
        return []
    grid = np.unique(np.round(np.geomspace(min(10, n), n, points)).astype(int))
    return [int(k) for k in grid]


def curve(cat: dict, classes: list, points: int = 60) -> list:
    """Completeness after the first n accepted samples, at `checkpoints`: dicts with ``samples``,
    ``classes``, ``singletons``, ``good_turing_unseen``, ``chao1`` and ``paper_reached`` (paper-pass
    classes reached by then)."""
    from enumjam.catalog import accepted_classes, completeness

    acc = accepted_classes(cat, classes)
    paper = {e["id"] for e in cat["packings"] if e["count"] > 0}
    counts: dict = {}
    out = []
    done = 0
    for k in checkpoints(len(acc), points):
        for c in acc[done:k]:
            counts[c] = counts.get(c, 0) + 1
        done = k
        comp = completeness(list(counts.values()), k)
        out.append({"samples": k, "classes": comp["classes"], "singletons": comp["singletons"],
                    "good_turing_unseen": comp["good_turing_unseen"], "chao1": comp["chao1"],
                    "paper_reached": sum(1 for c in counts if c in paper)})
    return out


def forecasts(cat: dict, classes: list, points: int = 40) -> dict:
    """For a pass whose Good-Turing estimate is not below the bound, the two forecasts of how it falls
    (docs/discovery.md, *Completeness of the committed passes*) as curves from its end to where each
    crosses the bound: ``coverage`` the Chao-Jost extrapolation of its counts (`unseen_after`),
    ``power`` the line fitted through its Good-Turing curve over its last half (`power_law_fit`); a
    forecast that cannot tell is left out.  {} for a pass below the bound."""
    from enumjam import catalog as C

    if cat["completeness"]["good_turing_unseen"] < C.COMPLETE_P0:
        return {}
    acc = C.accepted_classes(cat, classes)
    counts = [e.get("discover_count", 0) for e in cat["packings"]]
    n = sum(counts)
    out = {}
    need = C.samples_to_complete(counts, n)
    if need > n:
        xs = np.geomspace(n, need, points)
        out["coverage"] = (xs, np.array([C.unseen_after(counts, n, int(k) - n) for k in xs]))
    b, a = C.power_law_fit(acc)
    law = C.power_law_samples(acc, fit=(b, a))
    if law > n:
        xs = np.geomspace(n, law, points)
        out["power"] = (xs, np.exp(a) * xs ** b)
    return out


def passes() -> list:
    """(catalog, class per discovery sample, sampler version) of every committed discovery pass."""
    from enumjam import catalog as C

    out = []
    for path in catalog_paths():
        cat = C.load(path)
        if not cat.get("discover_samples"):
            continue
        classes, version = C.pass_classes(path, cat)
        if classes:
            out.append((cat, classes, version))
    return out


def figure(rows: list, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    ns = sorted({cat["n"] for cat, *_ in rows})
    colour = {n: plt.cm.viridis(i / max(1, len(ns) - 1) * 0.85) for i, n in enumerate(ns)}
    fig, ax = plt.subplots(2, len(BCS), figsize=(13, 7.5), sharex=True, sharey="row", constrained_layout=True)
    for col, bc in enumerate(BCS):
        top, bot = ax[0, col], ax[1, col]
        for cat, cv, version, fc in (r for r in rows if r[0]["bc"] == bc):
            n = cat["n"]
            x = np.array([p["samples"] for p in cv])
            lab = f"N = {n} (version {version})"
            top.plot(x, [p["classes"] for p in cv], color=colour[n], lw=1.8, label=lab)
            n_paper = sum(1 for e in cat["packings"] if e["count"] > 0)
            if n_paper:
                top.plot(x, [p["paper_reached"] for p in cv], color=colour[n], lw=1.2, ls="--")
                top.axhline(n_paper, color=colour[n], lw=0.8, ls=":")
            gt = np.array([p["good_turing_unseen"] for p in cv], dtype=float)
            gt[gt <= 0] = np.nan
            bot.plot(x, gt, color=colour[n], lw=1.5, marker=".", ms=3, label=lab)
            for kind, ls in (("coverage", ":"), ("power", "--")):
                if kind in fc:
                    bot.plot(*fc[kind], color=colour[n], lw=1.3, ls=ls)
            if cv and cv[-1]["singletons"] == 0:      # the pass ends with no singleton: P0 = 0
                bot.plot([x[-1]], [FLOOR * 1.6], color=colour[n], marker="v", ms=8, ls="none")
        top.set_xscale("log")
        top.set_yscale("log")
        bot.set_yscale("log")
        bot.axhline(1e-5, color="k", lw=1, ls="-.")
        bot.text(12, 1.3e-5, "complete below 1e-5", fontsize=8)
        top.set_title(f"{bc}")
        bot.set_xlabel("discovery samples of the current pass")
        handles, _ = top.get_legend_handles_labels()
        handles += [Line2D([], [], color="grey", lw=1.8), Line2D([], [], color="grey", lw=1.2, ls="--"),
                    Line2D([], [], color="grey", lw=0.8, ls=":")]
        labels = [h.get_label() for h in handles[:-3]] + ["packings reached", "paper classes reached",
                                                            "paper pass: its classes"]
        top.legend(handles, labels, fontsize=7.5, loc="upper left")
        bot.legend([Line2D([], [], color="grey", marker="v", ls="none"), Line2D([], [], color="grey", ls=":"),
                    Line2D([], [], color="grey", ls="--")],
                   ["ends with no singleton (P0 = 0)", "forecast: coverage extrapolation",
                    "forecast: power law of the curve"], fontsize=7.5, loc="upper right")
        top.grid(True, which="major", alpha=0.3)
        bot.grid(True, which="major", alpha=0.3)
    ax[0, 0].set_ylabel("distinct packings reached")
    ax[1, 0].set_ylabel("Good-Turing unseen probability  f1 / n")
    ax[1, 0].set_ylim(FLOOR, 1.5)
    fig.suptitle("Convergence of the discovery passes (catalog/<bc>/N<n>.discover.log)")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp" + out.suffix)
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)


def main(argv=None) -> int:
    from enumjam.cli import _Parser
    from enumjam.report import table
    from enumjam.validate import positive_int

    ap = _Parser(prog="discovery_curves.py", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the figure (PNG)")
    ap.add_argument("--points", type=positive_int, default=60, help="checkpoints per curve")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:          # the parser's one line is printed; --help exits 0
        return int(exc.code or 0)
    if args.out.suffix.lower() != ".png":
        print(f"discovery_curves.py: --out must be a .png file, got {str(args.out)!r}", file=sys.stderr)
        return 2
    rows = [(cat, curve(cat, classes, args.points), version, forecasts(cat, classes))
            for cat, classes, version in passes()]
    figure(rows, args.out)
    body = [[cat["bc"], cat["n"], v, f"{cv[-1]['samples']:,}", cv[-1]["classes"], cv[-1]["paper_reached"],
             cv[-1]["singletons"], f"{cv[-1]['good_turing_unseen']:.1e}"] for cat, cv, v, _ in rows if cv]
    print(table(["bc", "N", "version", "accepted samples", "packings reached", "paper classes reached",
                 "singletons", "Good-Turing"], body))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
