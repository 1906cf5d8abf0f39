"""Does leaving the rattlers' contacts out of the stability test change any verdict?

    python studies/rattler_contacts.py [--seeds 300] [--n 6 8] [--no-write]

`enumjam.contacts.analyze` tests a packing with its rattlers removed together with their contacts
(`contacts.packing_eigenvalues`; docs/model.md, "Mechanically stable").  A test that removed only the
rattlers' rows and columns of the Hessian kept the stiffness eps / sigma^2 of a rattler's residual touch
on the disk it rests on.  For every boundary and N, this jams ``--seeds`` seeds with the paper protocol
and with the discovery search of the current sampler without its restarts (`discover.discover`; the
restarts themselves consult the test), and prints per (boundary, N, protocol) the end states that reached
p_t, how many of them have a rattler touching a disk or wall, and how many verdicts the two tests give
differently (each such state on its own line: seed and both smallest eigenvalues); the table also
goes to the ``rattler_contacts`` section of studies/RESULTS.md (unless ``--no-write``).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


def compare(bc: str, n: int, protocol: str, seeds, version: int | None = None) -> dict:
    """The two tests on the end states of ``seeds`` (``version``: the discovery sampler's, None the
    current one)."""
    from enumjam import potentials as P
    from enumjam.contacts import analyze, is_stable, packing_eigenvalues
    from enumjam.discover import discover
    from enumjam.protocols import jam

    states = touching = 0
    changed = []
    for seed in seeds:
        res = jam(bc, n, seed=seed) if protocol == "paper" else discover(bc, n, seed=seed, version=version)
        if not res.ok:
            continue
        net = analyze(res.cell)
        states += 1
        rat = set(net.rattlers)
        it = P.interactions(res.cell, 0.0)
        touching += any(j in rat or k in rat for j, k in it.pp_ij) or any(j in rat for j in it.pb_jab[:, 0])
        counted, _ = packing_eigenvalues(res.cell, net.rattlers, it)
        old = is_stable(res.cell.n - len(rat), net.loaded_rattlers, counted)
        if old != net.stable:
            changed.append((seed, float(counted[0]), float(net.eigenvalues[0])))
    return {"bc": bc, "n": n, "protocol": protocol, "states": states, "touching": touching, "changed": changed}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=300)
    ap.add_argument("--n", type=int, nargs="+", default=[6, 8])
    ap.add_argument("--no-write", action="store_true", help="do not touch studies/RESULTS.md")
    args = ap.parse_args(argv)
    if args.seeds < 1 or any(n < 1 or n > 64 for n in args.n):
        print("rattler_contacts.py: --seeds >= 1 and 1 <= --n <= 64", file=sys.stderr)
        return 2
    lines = ["| bc | N | protocol | end states at p_t | with a rattler touching | verdicts changed |",
             "|---|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    for bc in ("pbc", "fxw", "flw"):
        for n in args.n:
            for protocol in ("paper", "discover"):
                r = compare(bc, n, protocol, range(args.seeds))
                row = (bc, n, protocol, r["states"], r["touching"], len(r["changed"]))
                rows = ["| " + " | ".join(map(str, row)) + " |"]
                rows += [f"|  | seed {seed} | | smallest eigenvalue {old:.3g} with the rattler's contacts, "
                         f"{new:.3g} without | | |" for seed, old, new in r["changed"]]
                print("\n".join(rows), flush=True)
                lines += rows
    if not args.no_write:
        from enumjam.report import machine, write_section
        head = (f"## rattler_contacts: the stability test with and without the rattlers' contacts ({machine()})\n"
                f"`python studies/rattler_contacts.py --seeds {args.seeds} --n {' '.join(map(str, args.n))}`: "
                f"seeds 0..{args.seeds - 1}, the paper protocol and the discovery search without its restarts. "
                f"Interpretation: docs/stability.md.\n\n")
        write_section(RESULTS, "rattler_contacts", head + "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
