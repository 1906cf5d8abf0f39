"""Same-seed agreement: how often a discovery search from a paper seed ends in that seed's paper class.

    python studies/seed_agreement.py --bc fxw --n 8 [--seeds 300] [--version K ...] [--phi0 X ...]
                                     [--vertex-mass M ...]

The paper pass of a committed catalog records the class of every seed (catalog/<bc>/N<n>.log.jsonl).
A discovery search run from the same seed (random centres at the version's start, `discover.start_phi`,
or at each ``--phi0``) that ends in the same class shows that the search samples like the paper
protocol seed by seed; a low agreement shows that it samples another distribution (and may miss
classes that only the paper's route reaches).  End states are classified by phi at p_t (relative
1e-7) and N_c against the catalog; lost searches and states outside it count as disagreement.
``--vertex-mass`` runs the search with wall vertices of mass M (`FireParams.vertex_mass`; 1 is the
samplers' own).  Prints one line per (version, start, mass) with the median CPU ms and FIRE steps of
a search (the first search of a process, which may compile, is left out of the median).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def agreement(bc: str, n: int, seeds: int, version: int | None, phi0: float | None,
              vertex_mass: float = 1.0) -> dict:
    import time

    import numpy as np
    from screen import Screen, paper_classes

    from enumjam.cell import random_cell
    from enumjam.contacts import analyze
    from enumjam.discover import discover_cell, start_phi
    from enumjam.fire import FireParams

    path = ROOT / "catalog" / bc / f"N{n}.json"
    cat = json.loads(path.read_text())
    screen = Screen(cat)
    paper = {seed: c for seed, c in paper_classes(path).items() if c >= 0}
    same = tried = lost = 0
    cpu, steps = [], []
    fire = None if vertex_mass == 1.0 else FireParams(vertex_mass=vertex_mass)
    for seed in sorted(paper)[:seeds]:
        start = start_phi(bc, version, seed) if phi0 is None else phi0
        cell = random_cell(bc, n, cat["ratio"], seed, start)
        t = time.process_time()
        res = discover_cell(cell, version=version, fire=fire)
        cpu.append(time.process_time() - t)
        steps.append(res.n_fire_steps)
        tried += 1
        net = analyze(res.cell) if res.ok else None
        if net is None or not net.stable:
            lost += 1
            continue
        same += screen(res.cell, net) == paper[seed]
    timed = cpu[1:] or cpu
    return {"bc": bc, "n": n, "version": version, "phi0": start_phi(bc, version) if phi0 is None else phi0,
            "seeds": tried, "same": same, "lost": lost,
            "vertex_mass": vertex_mass, "cpu_ms": 1e3 * float(np.median(timed)),
            "steps": float(np.median(steps))}


def main(argv=None) -> int:
    from enumjam.discover import SAMPLERS, VERSION

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bc", required=True, choices=("pbc", "fxw", "flw"))
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--seeds", type=int, default=300)
    ap.add_argument("--version", type=int, nargs="*", default=None)
    ap.add_argument("--phi0", type=float, nargs="*", default=None, help="starts other than the version's own")
    ap.add_argument("--vertex-mass", type=float, nargs="*", default=None,
                    help="masses of the wall vertices (FireParams.vertex_mass; 1 is the samplers' own)")
    args = ap.parse_args(argv)
    if not (ROOT / "catalog" / args.bc / f"N{args.n}.json").exists():
        print(f"seed_agreement.py: no catalog catalog/{args.bc}/N{args.n}.json", file=sys.stderr)
        return 2
    versions = args.version or [VERSION[args.bc]]
    bad = [v for v in versions if v not in SAMPLERS[args.bc]]
    masses = args.vertex_mass or [1.0]
    if (bad or args.seeds < 1 or any(not 0 < p < 1 for p in args.phi0 or [])
            or any(not (m > 0 and m < float("inf")) for m in masses)):
        print(f"seed_agreement.py: no version {bad[0]} of the {args.bc} sampler" if bad else
              "seed_agreement.py: --seeds >= 1, 0 < --phi0 < 1 and --vertex-mass > 0", file=sys.stderr)
        return 2
    for v in versions:
        for p in args.phi0 or [None]:
            for m in masses:
                r = agreement(args.bc, args.n, args.seeds, v, p, m)
                mass = f", vertex mass {m:g}" if m != 1.0 else ""
                print(f"{r['bc']} N = {r['n']} version {r['version']} from phi0 = {r['phi0']:g}{mass}: {r['same']} of "
                      f"{r['seeds']} paper seeds end in their paper class ({r['lost']} lost); median "
                      f"{r['cpu_ms']:.1f} CPU ms, {r['steps']:.0f} FIRE steps a search", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
