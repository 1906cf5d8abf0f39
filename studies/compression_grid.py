"""Does the grid of packing fractions a compression visits select packings?  The paper's path on shifted grids.

    python studies/compression_grid.py --bc fxw --n 8 [--seeds 5000] [--seed0 0] [--shift 0 0.5]

The paper protocol visits the same packing fractions phi0 (1 + 2e-3)^k in every sample until its first
overshoot (phi0 = 5e-4).  This study runs the paper's path -- its start, its step and its restore-and-halve
ladder, inside the discovery loop (`discover.discover_cell` with `discover.PAPER_PATH`: p_load inf, p_over
0, no loose stage, no growth, ladder; the loop that `tests/test_discover.py` checks against
`protocols.jam_cell`) -- from the
same seeds with the start shifted by a fraction ``--shift`` of the step, phi0 (1 + 2e-3)^shift, and
classifies every end state against the committed catalog by phi at p_t (relative 1e-7) and N_c.  Shift 0
is the paper protocol: on the paper pass's seeds (``--seed0 0``) its classes must be the paper log's.

Prints per shift the classes reached and the end states outside the catalog; for every pair of shifts the
seeds that end in the same class, and the classes whose counts differ most, with the two-sided binomial
probability of so uneven a split if the grid did not matter (each sample of the class equally likely to
come from either shift).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STEP = 2e-3          # the paper's d phi / phi (`discover.PAPER_PATH` steps ln(1 + STEP))


def split_p(a: int, b: int) -> float:
    """Two-sided binomial probability of a split at least as uneven as (a, b) at 1/2."""
    m, k = a + b, min(a, b)
    if m == 0:
        return 1.0
    tail = Fraction(sum(math.comb(m, i) for i in range(k + 1)), 2 ** m)    # exact: 2.0 ** m overflows
    return min(1.0, float(2 * tail))


def paper_path(bc: str, n: int, ratio: float, seed: int, shift: float):
    """The end state of the paper's path from ``seed`` with its grid shifted by ``shift`` steps."""
    from enumjam.cell import random_cell
    from enumjam.discover import PAPER_PATH, discover_cell
    from enumjam.protocols import PROTOCOLS

    cell = random_cell(bc, n, ratio, seed, PROTOCOLS["paper"] * (1.0 + STEP) ** shift)
    return discover_cell(cell, **PAPER_PATH)


def run(bc: str, n: int, seeds: int, seed0: int, shifts: list[float], progress: bool = True) -> dict:
    from screen import Screen, paper_classes

    from enumjam.contacts import analyze

    path = ROOT / "catalog" / bc / f"N{n}.json"
    cat = json.loads(path.read_text())
    screen = Screen(cat)
    ends = {s: [] for s in shifts}       # class id, -1 outside the catalog, None lost
    bar = None
    if progress:
        from enumjam.progress import progress_bar
        bar = progress_bar(total=seeds * len(shifts), desc=f"{bc} N={n} grid shifts", unit="sample")
    for seed in range(seed0, seed0 + seeds):
        for s in shifts:
            res = paper_path(bc, n, cat["ratio"], seed, s)
            net = analyze(res.cell) if res.ok else None
            if net is None or not net.stable:
                ends[s].append(None)
            else:
                c = screen(res.cell, net)
                ends[s].append(-1 if c is None else c)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return {"bc": bc, "n": n, "seeds": seeds, "seed0": seed0, "shifts": shifts, "ends": ends,
            "paper": paper_classes(path)}


def report(r: dict, rows: int = 12) -> str:
    from collections import Counter

    from enumjam.report import table

    seeds = range(r["seed0"], r["seed0"] + r["seeds"])
    out = [f"{r['bc']} N = {r['n']}, the paper's path from {r['seeds']} seeds ({r['seed0']}..) on grids shifted by "
           f"{', '.join(f'{s:g}' for s in r['shifts'])} of a step"]
    for s in r["shifts"]:
        e = r["ends"][s]
        known = [c for c in e if c is not None and c >= 0]
        line = (f"shift {s:g}: {len(set(known))} classes, {sum(c == -1 for c in e)} end states outside the catalog, "
                f"{sum(c is None for c in e)} lost")
        logged = [(c, r["paper"][seed]) for c, seed in zip(e, seeds) if seed in r["paper"] and r["paper"][seed] >= 0]
        if s == 0 and logged:
            line += f"; the paper pass's class on {sum(a == b for a, b in logged)} of its {len(logged)} seeds here"
        out.append(line)
    for i, a in enumerate(r["shifts"]):
        for b in r["shifts"][i + 1:]:
            ea, eb = r["ends"][a], r["ends"][b]
            same = sum(x == y and x is not None for x, y in zip(ea, eb))
            ca = Counter(c for c in ea if c is not None and c >= 0)
            cb = Counter(c for c in eb if c is not None and c >= 0)
            split = sorted(((split_p(ca[c], cb[c]), c) for c in set(ca) | set(cb)))
            only = sum(1 for c in set(ca) | set(cb) if not (ca[c] and cb[c]))
            out.append(f"shifts {a:g} and {b:g}: {same} of {len(ea)} seeds end in the same state; "
                       f"{only} classes reached on one grid only")
            out.append("")
            out.append(table(["class", f"shift {a:g}", f"shift {b:g}", "P(split)"],
                             [[c, ca[c], cb[c], f"{p:.2g}"] for p, c in split[:rows]]))
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bc", required=True, choices=("pbc", "fxw", "flw"))
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--seeds", type=int, default=5000)
    ap.add_argument("--seed0", type=int, default=0)
    ap.add_argument("--shift", type=float, nargs="*", default=[0.0, 0.5])
    args = ap.parse_args(argv)
    if not (ROOT / "catalog" / args.bc / f"N{args.n}.json").exists():
        print(f"compression_grid.py: no catalog catalog/{args.bc}/N{args.n}.json", file=sys.stderr)
        return 2
    if args.seeds < 1 or args.seed0 < 0 or len(args.shift) < 1 or any(not 0 <= s < 1 for s in args.shift):
        print("compression_grid.py: --seeds >= 1, --seed0 >= 0 and every --shift in [0, 1)", file=sys.stderr)
        return 2
    print(report(run(args.bc, args.n, args.seeds, args.seed0, sorted(set(args.shift)))), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
