"""How often a discovery search reaches the paper classes that a committed discovery pass never reached.

    python studies/unreached_classes.py --bc pbc --n 8 --samples 20000 [--variant NAME ...] [--seed0 S]

A discovery pass whose own completeness estimate is tiny can still miss paper classes
(`paper_classes_not_reached_by_discovery` in the catalog): its sampler cannot reach them, or reaches
them far below the paper protocol's rate.  The classes studied are the paper classes without a sample in
any discovery pass of the file, current or archived.  This study samples ``--samples`` seeds (``S``, ``S + 1``, ...;
random centres at the discovery start) with each named variant of the search (`VARIANTS`: a sampler
version, or keyword arguments of `enumjam.discover.discover_cell` on top of one), classifies each end
state against the committed catalog by phi at p_t (relative 1e-7) and N_c, and prints per unreached
class its paper count, the count the paper rate predicts, the count seen and the Poisson probability of
seeing at most that many; plus lost samples, samples outside the catalog and FIRE steps per sample.
Classification by (phi(p_t), N_c) is a screen, not the catalog's isomorphism test: a hit names a class
whose phi at the target agrees to 1e-7.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from enumjam.discover import PAPER_PATH
from enumjam.protocols import PROTOCOLS

ROOT = Path(__file__).resolve().parents[1]

# name -> (boundary, sampler version, extra keyword arguments of `discover_cell`); version "paper" is the
# paper protocol itself (`protocols.jam`), the calibration of the paper rates: run it on seeds the paper
# pass did not take (--seed0 at or above the pass's sample count).  "phi0" sets the start of the random centres
# (default: the version's own, `discover.start_phi`)
VARIANTS = {
    "pbc-paper": ("pbc", "paper", {}),
    "fxw-paper": ("fxw", "paper", {}),
    "flw-paper": ("flw", "paper", {}),
    "pbc-v2": ("pbc", 2, {}),
    "pbc-v4": ("pbc", 4, {}),
    "pbc-v5": ("pbc", 5, {}),
    "pbc-v4-from-0.3": ("pbc", 4, {"phi_slow": 0.3}),
    "pbc-v4-from-start": ("pbc", 4, {"phi_slow": 0.05}),
    "pbc-v4-phi0-5e-4": ("pbc", 4, {"phi0": 5e-4}),
    # the paper's path in the discovery loop (`discover.PAPER_PATH`): its start, its step d phi / phi = 2e-3
    # throughout, its ladder; then from a start offset by a quarter and by half of its step: the same
    # compression grid phi0 (1 + 2e-3)^k shifted for every seed
    "pbc-v4-paper-path": ("pbc", 4, {"phi0": PROTOCOLS["paper"], **PAPER_PATH}),
    "pbc-v4-paper-path-quarter": ("pbc", 4, {"phi0": PROTOCOLS["paper"] * (1 + 2e-3) ** 0.25, **PAPER_PATH}),
    "pbc-v4-paper-path-half": ("pbc", 4, {"phi0": PROTOCOLS["paper"] * (1 + 2e-3) ** 0.5, **PAPER_PATH}),
    "pbc-v4-phi0-5e-4-slow-from-0.05": ("pbc", 4, {"phi0": 5e-4, "phi_slow": 0.05}),
    "fxw-v4": ("fxw", 4, {}),
    "fxw-v4-ladder": ("fxw", 4, {"p_load": math.inf, "ftol_loose": 0.0, "ladder": True}),
    "fxw-v5": ("fxw", 5, {}),
    "flw-v3": ("flw", 3, {}),
    "flw-v3-ladder": ("flw", 3, {"p_load": math.inf, "ftol_loose": 0.0, "p_over": 0.0, "ladder": True}),
    "flw-v4": ("flw", 4, {}),
}


def poisson_cdf(k: int, mu: float) -> float:
    return float(sum(math.exp(-mu) * mu ** i / math.factorial(i) for i in range(k + 1)))


def run(bc: str, n: int, samples: int, variant: str, seed0: int = 0, progress: bool = True) -> dict:
    from screen import Screen

    from enumjam.cell import random_cell
    from enumjam.contacts import analyze
    from enumjam.discover import discover_cell, start_phi
    from enumjam.protocols import jam

    cat = json.loads((ROOT / "catalog" / bc / f"N{n}.json").read_text())
    entries = cat["packings"]
    screen = Screen(cat)
    # paper classes no discovery pass on the file (current or archived) has a sample of
    missed = {e["id"] for e in entries if e["count"] > 0
              and not any(v for k, v in e.items() if k.startswith("discover") and k.endswith("count"))}
    vbc, version, kw = VARIANTS[variant]
    kw = dict(kw)
    phi0 = kw.pop("phi0", None)
    if vbc != bc:
        raise SystemExit(f"unreached_classes.py: variant {variant} is a {vbc} search, not {bc}")
    hits = {c: 0 for c in missed}
    lost = outside = steps = 0
    bar = None
    if progress:
        from enumjam.progress import progress_bar
        bar = progress_bar(total=samples, desc=f"{bc} N={n} {variant}", unit="sample")
    t0 = time.process_time()
    for s in range(seed0, seed0 + samples):
        if version == "paper":
            res = jam(bc, n, cat["ratio"], s)
        else:
            start = start_phi(bc, version, s) if phi0 is None else phi0
            res = discover_cell(random_cell(bc, n, cat["ratio"], s, start), version=version, **kw)
        steps += res.n_fire_steps
        net = analyze(res.cell) if res.ok else None
        if bar is not None:
            bar.update(1)
        if net is None or not net.stable:
            lost += 1
            continue
        cls = screen(res.cell, net)
        if cls is None:
            outside += 1
        elif cls in hits:
            hits[cls] += 1
    if bar is not None:
        bar.close()
    rows = []
    for e in sorted((e for e in entries if e["id"] in missed), key=lambda e: e["id"]):
        mu = e["count"] / cat["samples"] * samples
        rows.append({"id": e["id"], "phi_J": e["phi_J"][:8], "paper": e["count"], "expected": mu,
                     "seen": hits[e["id"]], "p_at_most": poisson_cdf(hits[e["id"]], mu)})
    return {"bc": bc, "n": n, "variant": variant, "samples": samples, "seed0": seed0, "rows": rows, "lost": lost,
            "outside": outside, "steps": steps / samples, "cpu_s": time.process_time() - t0}


def report(r: dict) -> str:
    from enumjam.report import table

    tot_mu = sum(x["expected"] for x in r["rows"])
    tot = sum(x["seen"] for x in r["rows"])
    head = (f"{r['bc']} N = {r['n']}, variant {r['variant']}, {r['samples']} samples (seeds {r['seed0']}..): "
            f"{tot} samples of the unreached paper classes (paper rate: {tot_mu:.1f}, P(at most) "
            f"{poisson_cdf(tot, tot_mu):.2g}); {r['lost']} lost, {r['outside']} outside the catalog, "
            f"{r['steps']:.0f} FIRE steps and {1e3 * r['cpu_s'] / r['samples']:.1f} CPU ms a sample")
    body = table(["id", "phi_J", "paper samples", "expected", "seen", "P(at most seen)"],
                 [[x["id"], x["phi_J"], x["paper"], f"{x['expected']:.1f}", x["seen"], f"{x['p_at_most']:.2g}"]
                  for x in r["rows"]])
    return head + "\n\n" + body


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bc", required=True, choices=("pbc", "fxw", "flw"))
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--samples", type=int, default=20_000)
    ap.add_argument("--seed0", type=int, default=0)
    ap.add_argument("--variant", nargs="*", default=None, help=f"of {', '.join(VARIANTS)}")
    args = ap.parse_args(argv)
    path = ROOT / "catalog" / args.bc / f"N{args.n}.json"
    if not path.exists():
        print(f"unreached_classes.py: no catalog {path.relative_to(ROOT)}", file=sys.stderr)
        return 2
    names = args.variant or [v for v, (b, _, _) in VARIANTS.items() if b == args.bc]
    bad = [v for v in names if v not in VARIANTS or VARIANTS[v][0] != args.bc]
    if bad or args.samples < 1:
        print(f"unreached_classes.py: unknown {args.bc} variant {bad[0]!r}" if bad else
              "unreached_classes.py: --samples must be >= 1", file=sys.stderr)
        return 2
    for v in names:
        print(report(run(args.bc, args.n, args.samples, v, args.seed0)), flush=True)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
