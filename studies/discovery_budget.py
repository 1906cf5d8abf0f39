"""Where a discovery sample spends its FIRE steps: the budget a faster sampler has to cut.

    python studies/discovery_budget.py [--n 8] [--seeds 21] [--dt-start DT] [--no-write]

For each boundary, ``--seeds`` seeds of the current sampler's search (`discover.discover`, its restarts
and fallback left out), traced trial by trial (the ``trace`` of `discover.discover_cell`: q, p, FIRE
steps, max |F| of every trial), with the steps of each trial given to one phase of the search:

* dilute: phi < 0.3, where the sampler takes its large growth steps and nothing is jammed yet (walled
  cells: a disk that the affine compression moves into a wall is pushed back off it);
* approach: phi >= 0.3 up to the first trial whose pressure exceeds PHASE_LOAD p_t (the small steps
  dq_slow above phi_slow belong here);
* end game: from that trial to the one before the last (the paper's ladder for pbc, the bracket and
  secant for fxw and flw);
* final: the last trial, the minimization of the state that is accepted (to the full ftol).

Prints, per boundary, the medians over the seeds of the trials and FIRE steps per sample in each phase
and their share of the sample's steps (searches that ended on a FIRE failure left out: their failing
trial has no trace line); the table also goes to the ``discovery_budget`` section of
studies/RESULTS.md (unless ``--no-write``).  The phases' steps add up to the sample's
(`tests/test_studies.py`).

``--dt-start DT`` runs the same searches with FIRE's first time step DT (`FireParams.dt_start`; the
samplers use 0.05) in every trial: FIRE needs ~24 steps of growth by f_inc = 1.1 to go from 0.05 to
dt_max = 0.5, most of the ~35 steps an approach trial takes.  Another dt_start is another sampler (other
trajectories), so this only measures what it would save; the table then goes to the screen only.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).with_name("RESULTS.md")
PHASES = ("dilute", "approach", "end game", "final")
PHI_DILUTE = 0.3       # below: dilute
PHASE_LOAD = 0.05      # a trial with p > PHASE_LOAD p_t ends the approach


def budget(bc: str, n: int, seed: int, p_target: float = 1e-7, dt_start: float | None = None) -> dict:
    """One traced search: {phase: (trials, FIRE steps)}, the search's own step count, its status, and its
    number of trials.  ``dt_start``: FIRE's first time step in every trial (None: the sampler's)."""
    from enumjam.discover import discover, start_phi
    from enumjam.fire import FireParams

    trace = np.zeros((100_000, 4))
    fire = None if dt_start is None else FireParams(dt_start=dt_start)
    res = discover(bc, n, seed=seed, p_target=p_target, trace=trace, fire=fire)
    t = trace[:min(res.n_compressions, len(trace))]
    phi = start_phi(bc, None, seed) * np.exp(t[:, 0])
    loaded = np.flatnonzero(t[:, 1] > PHASE_LOAD * p_target)
    k = int(loaded[0]) if len(loaded) else len(t)
    phase = np.empty(len(t), dtype=object)
    phase[:] = "approach"
    phase[phi < PHI_DILUTE] = "dilute"
    phase[k:] = "end game"
    if len(t):
        phase[-1] = "final"
    out = {p: (int((phase == p).sum()), int(t[phase == p, 2].sum())) for p in PHASES}
    return {"phases": out, "steps": int(res.n_fire_steps), "status": int(res.status), "trials": len(t)}


def table(n: int, seeds: int, dt_start: float | None = None) -> str:
    rows = ["| bc | N | seeds | FIRE steps per sample | " + " | ".join(
        f"{p}: trials / steps / share" for p in PHASES) + " |", "|" + "---|" * (4 + len(PHASES))]
    for bc in ("pbc", "fxw", "flw"):
        recs = [budget(bc, n, s, dt_start=dt_start) for s in range(seeds)]
        # a search that ended on a FIRE failure has no trace line for its last trial: left out
        recs = [r for r in recs if r["status"] == 0] or recs
        total = np.array([r["steps"] for r in recs], dtype=float)
        cells = []
        for p in PHASES:
            tr = np.array([r["phases"][p][0] for r in recs])
            st = np.array([r["phases"][p][1] for r in recs], dtype=float)
            share = np.median(st / np.maximum(total, 1))
            cells.append(f"{np.median(tr):.0f} / {np.median(st):,.0f} / {100 * share:.0f} %")
        rows.append(f"| {bc} | {n} | {len(recs)} | {np.median(total):,.0f} | " + " | ".join(cells) + " |")
        print(rows[-1], flush=True)
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--seeds", type=int, default=21)
    ap.add_argument("--dt-start", type=float, default=None,
                    help="FIRE's first time step in every trial (the samplers: 0.05); screen only")
    ap.add_argument("--no-write", action="store_true", help="do not touch studies/RESULTS.md")
    args = ap.parse_args(argv)
    if args.seeds < 1 or not 2 <= args.n <= 16 or args.n % 2:
        print("discovery_budget.py: want --seeds >= 1 and an even --n in [2, 16]", file=sys.stderr)
        return 2
    if args.dt_start is not None and not 0.0 < args.dt_start <= 0.5:
        print("discovery_budget.py: want 0 < --dt-start <= 0.5 (FIRE's dt_max)", file=sys.stderr)
        return 2
    md = table(args.n, args.seeds, args.dt_start)
    if not args.no_write and args.dt_start is None:
        from enumjam.report import machine, write_section
        head = (f"## discovery_budget: where a discovery sample's FIRE steps go ({machine()})\n"
                f"`python studies/discovery_budget.py --n {args.n} --seeds {args.seeds}`: the current samplers' "
                f"search (`discover.discover`, restarts and fallback left out), medians over the seeds; phases: "
                f"dilute phi < {PHI_DILUTE}; approach from there to the first trial with p > {PHASE_LOAD} p_t; "
                "end game to the last trial; final = the accepted state's own minimization; share = median "
                "over the seeds of the phase's share of the sample's steps.\n\n")
        write_section(RESULTS, "discovery_budget", head + md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
