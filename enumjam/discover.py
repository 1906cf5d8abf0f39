"""The discovery protocol: a jammed state at p_t by a short route (``--protocol discover``).

The paper protocol (protocol 1 of docs/model.md) compresses by d phi / phi = 2e-3 from phi0 = 5e-4,
restores and halves on every overshoot, and so spends ~3,000 dilute compressions and a long
restore-and-halve ladder per cell.  Discovery is not bound to those trajectories; it keeps what
makes a state a packing: every accepted state is a FIRE minimum at max |F_free| < ftol with
|p - p_t| / p_t < p_tol (p the granular pp + pb pressure), and the caller tests and classifies it
exactly as a paper-protocol state (rattlers, Maxwell count, stability, verification).

Control variable q = ln(phi / phi0) (phi -> phi e^dq is the affine scale s = e^(-dq/2) of disks,
vertices, lattice and rest lengths, as in protocol 1).  From random centres at phi0 (default 0.5):

1. Growth: while the minimized state carries no load (p < ``p_load`` p_t) the step grows,
   dq <- min(grow dq, dq_max), from the last minimized state.
2. Bracket: the last state below the band (lo) and the last above it (hi).  Once both exist the next
   q is the regula-falsi (secant) root of p(q) between them, with the Illinois halving of the stale
   end's pressure so the bracket always shrinks.  Near jamming p(q) = k (q - q_J) + O(p^2) while the
   contact network holds, so two loaded points give the target in one secant step; when it changes
   the bracket keeps the search safe (the fallback of the paper's restore-and-halve ladder).
3. Start of each trial: the bracket end nearest the trial q that carries load (hi, or lo when it is
   loaded), scaled affinely to q: a decompression of a jammed state along its own network converges
   in a few hundred FIRE steps, where compressing an unjammed state onto the jamming manifold takes
   thousands.
4. Staged tolerances: each trial runs FIRE to ``ftol_loose`` first; a state whose pressure is outside
   the band by more than ``decide`` times the band is decided there (its p only sets the next secant
   step, it is never accepted).  A state inside or near the band is minimized on to the full ftol.

All of it is one Numba call per cell (`discover_loop`), calling the FIRE kernel `enumjam.fire.fire_run`.
"""
from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from .cell import random_cell, validate
from .fire import (
    B_D,
    B_NBUILD,
    B_OK,
    B_S,
    P_FTOL,
    P_MAXSTEPS,
    S_FMAX,
    S_STEP,
    S_W,
    FireParams,
    fire_init,
    fire_reset,
    fire_run,
    free_index,
    nl_new,
    params_for,
)
from .protocols import JamResult, _area, _scale, contained, degenerate

RETRIES = 3           # restarts of a discovery that ends on an unstable state (`retry_unstable`)
# start (random centres).  The start decides which packings discovery can reach: from a moderate start
# some classes are unreachable.  A walled cell cannot reach a packing of phi_J below its start (fxw N = 4
# class 5 has phi_J = 0.409), and even above it the overlapping random state relaxes into a subset:
# from 0.3, 4000 samples at flw N = 4 missed two of the seven classes; from 0.5, pbc N = 6 class 6
# (phi_J 0.740, 4.7 % of the paper's samples) never appeared in 400 samples.  From 0.05 every one of
# them does (pbc class 6: 10 of 400).
PHI0 = {"pbc": 0.05, "fxw": 0.05, "flw": 0.05}
DQ0 = 0.02            # first step in ln phi
DQ_MAX = 0.04         # largest step while unloaded (0.08: 10 % of N = 8 cells rejected, 0.04: 6 %, bench_jam)
GROW = 2.0            # step growth while unloaded
PHI_RUNAWAY = 1.0     # an unloaded state cannot be denser than this with its disks inside the cell
P_LOAD = 0.05         # a state with p < P_LOAD p_t carries no load (loose-stage residuals reach 1e-9)
# Every version of each boundary's discovery sampler, by the defaults that decide which states it samples
# (a version is bumped whenever one changes, so that a discovery log is never resumed by another sampler,
# `catalog.DiscoverLog`, and every catalog seed stays reproducible with the version that found it,
# ``seed_version``):
# * phi_slow, dq_slow: above phi_slow the growth steps are at most dq_slow.  Walled cells select their
#   packing in the last stretch of the compression: steps of 0.04 there (version 1) never reached 9 fxw
#   and 8 flw N = 6 classes of the paper protocol in 4 x 10^5 and 10^5 samples; 0.005 / 0.002 above 0.5
#   (version 2) reach them but fxw N = 6 class 36 (phi_J 0.507), which is selected between phi = 0.3 and
#   0.5 and only by steps as small as the paper's: fxw version 3 takes 0.002 from 0.3 (docs/discovery.md,
#   Equivalence).  pbc reached every N <= 6 class with 0.04 (version 1) but, in 10^6 samples, not 24
#   N = 8 paper classes (66 of 10^4 paper samples, loose packings of phi_J 0.69-0.74): 0.005 above 0.5
#   (pbc version 2) reaches them at about the paper's rate.
# * p_over: an overshoot to p > p_over p_t from an unloaded state is retaken from below with the step
#   shrunk by SHRINK.  Decompressing from deep overshoots ends on unstable states (chains, saddles) in
#   4-10 % of pbc and fxw N = 8 cells, none with 1e4 (100 seeds); flw keeps the decompression (its
#   compressions from below cost 2-4x more; its rare unstable ends are restarted by `retry_unstable`).
#   fxw version 3 retakes every overshoot from below, as the paper's ladder does: decompressed from above,
#   the paper seeds of fxw N = 6 class 59 (phi_J 0.6099) all end in a neighbouring packing (phi_J 0.6103)
#   even with the paper's own start and steps; approached from below they reach 59.
# * ladder, p_load, ftol_loose (pbc version 4): every state below p_t counts as unloaded (p_load inf: no
#   secant), every trial is minimized to the full ftol, and after the first overshoot the step follows the
#   paper's ladder (halved on an overshoot, kept after a state below p_t) instead of bisecting towards
#   the overshoot.  pbc version 2 (and 3) never reached 6 paper classes of pbc N = 8 (9 of 10^4 paper
#   samples) in 2 x 10^5 samples, nor version 1 in 10^6; the ladder with steps of 0.002 above phi = 0.5
#   reaches them at about the paper's rate (docs/discovery.md, *Version 4 of the pbc sampler*).
# * phase (pbc version 5, fxw 6, flw 5): the start is phi0 e^(u dq_slow), u uniform in [0, 1) from the seed
#   (`start_phi`).  The schedule of q = ln(phi / phi_start) is the same for every seed up to the first
#   loaded state (pbc: the first overshoot), so without
#   a phase every sample visits the same grid of packing fractions -- as the paper protocol does, phi0 (1 +
#   2e-3)^k -- and a packing that is selected only from an overshoot of a certain depth above its phi_J is
#   reached on some grids and never on others.  pbc N = 8 classes 116 and 139: the paper protocol reaches
#   them (5 and 4 in 20,000 fresh seeds); the discovery loop on the paper's path reproduces the paper pass
#   exactly, but the same path with the start shifted by a quarter or half of its step reaches neither in
#   10,000 seeds, nor version 4 in 144,000; with a random phase both come back (the N = 8 pass: 17 and 10
#   in 214,796 samples), and states outside the paper's catalog appear (docs/discovery.md, *The
#   compression grid*).  fxw version 6 and flw version 5 are fxw 5 and flw 4 with the phase: no walled
#   class is yet shown to be grid-selected (fxw N = 8, 4000 seeds on two grids: none significant), but
#   their grids are as fixed as pbc's, and a phase costs one random number a sample.
# * restarts: how many times a search that ends on an unstable state (or fails) is restarted from it
#   (`retry_unstable`).  The fxw searches of versions 1-3 (and the base search of 4) restart nothing: the
#   test for a collapsed flexible ring took every fixed-wall cell for one (vertices and no springs), so
#   they were never restarted; the versions keep what their logs sampled.
# * phi0 (fxw version 5, flw 4): the random centres start at the paper's phi0 = 5e-4 instead of PHI0.  In a
#   walled cell random centres at 0.05 overlap and are pushed apart by the first minimization, which
#   changes the configuration the rest of the search starts from: from 5e-4 the search ends in the paper
#   seed's own class for 292 of 300 fxw N = 8 paper seeds and 190 of 200 flw N = 8 ones, from 0.05 for 207
#   and 153 (pbc: 287 and 286 of 300, no difference); fxw N = 8 class 579 (phi_J 0.487, never reached in
#   3 x 10^5 samples from 0.05) is reached from its paper seed only from 5e-4.  The extra compressions
#   from 5e-4 to 0.05 touch nothing and cost ~100 trials of 0 FIRE steps.
# * fallback: lost samples are retaken by the fallback search (below).
# * extends: a version that keeps every sample its base version accepts and retakes the samples the base
#   version loses (failed, or ended unstable after its restarts) by the fallback search: the same
#   search from the same seeded start with no loose stage (every trial minimized to the full ftol), then
#   up to RETRIES restarts.  The base's loose stage can end a search on a state minimized only to 1e-9:
#   on a jump of p(q) across the band the bracket then shrinks onto that state forever (fxw N = 8: every
#   one of 30 failed samples looked at), or accepts a saddle; the fallback reached a stable packing from
#   all 30 and from 16 of 20 rejected ones.  Because accepted samples are the base's, a base log becomes
#   a log of the extending version by retaking only its lost lines (`upgrade`).
SAMPLERS = {
    "pbc": {1: {"phi_slow": 1.0, "dq_slow": DQ_MAX, "p_over": 1e4, "restarts": 3},
            2: {"phi_slow": 0.5, "dq_slow": 0.005, "p_over": 1e4, "restarts": 3},
            3: {"phi_slow": 0.5, "dq_slow": 0.005, "p_over": 1e4, "restarts": 3, "extends": 2, "fallback": True},
            4: {"phi_slow": 0.5, "dq_slow": 0.002, "p_over": 0.0, "restarts": 3, "p_load": math.inf,
                "ftol_loose": 0.0, "ladder": True},
            5: {"phi_slow": 0.5, "dq_slow": 0.002, "p_over": 0.0, "restarts": 3, "p_load": math.inf,
                "ftol_loose": 0.0, "ladder": True, "phase": True}},
    "fxw": {1: {"phi_slow": 1.0, "dq_slow": DQ_MAX, "p_over": 1e4, "restarts": 0},
            2: {"phi_slow": 0.5, "dq_slow": 0.005, "p_over": 1e4, "restarts": 0},
            3: {"phi_slow": 0.3, "dq_slow": 0.002, "p_over": 0.0, "restarts": 0},
            4: {"phi_slow": 0.3, "dq_slow": 0.002, "p_over": 0.0, "restarts": 0, "extends": 3, "fallback": True},
            5: {"phi_slow": 0.3, "dq_slow": 0.002, "p_over": 0.0, "restarts": RETRIES, "fallback": True,
                "phi0": 5e-4},
            6: {"phi_slow": 0.3, "dq_slow": 0.002, "p_over": 0.0, "restarts": RETRIES, "fallback": True,
                "phi0": 5e-4, "phase": True}},
    "flw": {1: {"phi_slow": 1.0, "dq_slow": DQ_MAX, "p_over": math.inf, "restarts": 3},
            2: {"phi_slow": 0.5, "dq_slow": 0.002, "p_over": math.inf, "restarts": 3},
            3: {"phi_slow": 0.5, "dq_slow": 0.002, "p_over": math.inf, "restarts": 3, "extends": 2, "fallback": True},
            4: {"phi_slow": 0.5, "dq_slow": 0.002, "p_over": math.inf, "restarts": RETRIES, "fallback": True,
                "phi0": 5e-4},
            5: {"phi_slow": 0.5, "dq_slow": 0.002, "p_over": math.inf, "restarts": RETRIES, "fallback": True,
                "phi0": 5e-4, "phase": True}},
}
VERSION = {bc: max(v) for bc, v in SAMPLERS.items()}        # the current sampler of each boundary
SHRINK = 0.5
PHASE_STREAM = 1_000_003   # second seed word of the grid phase of a ``phase`` sampler (`start_phi`)
# `discover_cell` keyword arguments that make the loop walk the paper protocol's path from a start at the
# paper's phi0: its step phi -> phi (1 + 2e-3) throughout, every trial at the full ftol, no secant, and its
# restore-and-halve ladder (tests/test_discover.py checks the end state against `protocols.jam_cell`)
PAPER_PATH = {"p_load": math.inf, "p_over": 0.0, "ftol_loose": 0.0, "dq0": math.log1p(2e-3),
              "dq_max": math.log1p(2e-3), "dq_slow": math.log1p(2e-3), "grow": 1.0, "ladder": True,
              "max_trials": 100_000}
FTOL_LOOSE = 1e-9     # first-stage FIRE tolerance of a trial
RETRY_DQ = 0.05       # decompression in ln phi before a restart
RETRY_NOISE = 1e-2    # displacement of the free DOFs before a restart (sigma_s)
DECIDE = 500.0        # decide a trial at the loose stage when |p - p_t| > DECIDE p_tol p_t (5 %)


@njit(cache=True, error_model="numpy")
def _affine_slope(xb, lb, rb, q, free, fidx, radii, cell_start, cell_verts, springs, eps, periodic, n, nv,
                  prm, pb, xw, lw, rw, vw, Fw):
    """dp/dq of the state (xb, lb, rb) under affine decompression (no relaxation): an upper bound of
    the relaxed slope, so the first step from a state above the band stays above it."""
    h = 1e-2 * pb + 1e-12
    xw[:] = xb
    lw[:, :] = lb
    rw[:] = rb
    _scale(xw, lw, rw, n, nv, math.exp(0.5 * h), periodic)
    st = fire_init(prm)
    nl, nlb = nl_new(radii)
    fire_run(xw, vw, Fw, st, fidx, radii, lw, cell_start, cell_verts, springs, rw, eps, periodic, n, prm,
             -1.0, 0, nl, nlb)
    pa = st[S_W] / (2.0 * _area(xw, lw, cell_verts, n, periodic))
    return (pb - pa) / h


@njit(cache=True, error_model="numpy")
def discover_loop(x, free, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n, prm,
                  p_target, p_tol, dq0, dq_max, grow, p_load, p_over, shrink, ftol_loose, decide, max_trials,
                  trace, q_slow, dq_slow, q_max, ladder):
    """Growth, bracket and secant to the target pressure (x, lattice, rest modified in place).

    Returns (status, pressure, n_trials, n_fire_steps, max_force): status 0 reached the target,
    1 bracket collapsed, 2 too many trials, 3 FIRE did not converge (`discover_cell` adds 6,
    `protocols.ESCAPED`: a disk outside the walls, `protocols.contained`).
    """
    nv = (len(x) - 2 * n) // 2
    m = len(x)
    F = np.zeros(m)
    v = np.zeros(m)
    fidx = free_index(free)
    nl, nlb = nl_new(radii)
    ftol = prm[P_FTOL]
    max_steps = int(prm[P_MAXSTEPS])
    band = p_tol * p_target
    xl = x.copy()
    ll = lattice.copy()
    rl = rest.copy()
    xh = x.copy()
    lh = lattice.copy()
    rh = rest.copy()
    ql = 0.0
    pl = -1.0          # lo pressure; < 0: no lo state yet
    qh = 0.0
    ph = -1.0          # hi pressure; < 0: no hi state yet
    q1 = p1 = q2 = p2 = 0.0   # the two latest loaded trials (secant)
    n_loaded = 0
    loose = ftol_loose
    el = True          # the lo / hi ends were minimized to the full tolerance
    eh = True
    # the candidate list's bookkeeping at each bracket end (displacement and scale since the list was
    # built, and which build): restoring an end the list has not been rebuilt since keeps the list
    dl = sl = dh = sh = 0.0
    bl = bh = -1.0
    xw = x.copy()      # work arrays of the affine slope
    lw = lattice.copy()
    rw = rest.copy()
    vw = np.zeros(m)
    Fw = np.zeros(m)
    q = 0.0
    dq = dq0
    total = 0
    p = 0.0
    fmax = 0.0
    st = fire_init(prm)
    for it in range(max_trials):
        # ---- minimize the trial state at q (loose stage, then full tolerance if needed)
        v[:] = 0.0
        fire_reset(st, prm)
        t = max(ftol, loose)
        while True:
            status, nl = fire_run(x, v, F, st, fidx, radii, lattice, cell_start, cell_verts, springs,
                                  rest, eps, periodic, n, prm, t, max_steps, nl, nlb)
            if status != 0:
                total += int(st[S_STEP])
                return 3, p, it + 1, total, st[S_FMAX]
            p = st[S_W] / (2.0 * _area(x, lattice, cell_verts, n, periodic))
            if t <= ftol or st[S_FMAX] < ftol or abs(p - p_target) > decide * band:
                break
            t = ftol
        total += int(st[S_STEP])
        fmax = st[S_FMAX]
        if it < len(trace):
            trace[it, 0] = q
            trace[it, 1] = p
            trace[it, 2] = st[S_STEP]
            trace[it, 3] = fmax
        converged = t <= ftol or fmax < ftol
        if converged and abs(p - p_target) < band:
            return 0, p, it + 1, total, fmax
        # ---- update the bracket
        built = nlb[B_NBUILD] if nlb[B_OK] > 0.0 else -1.0
        if p > p_target:
            xh[:] = x
            lh[:, :] = lattice
            rh[:] = rest
            qh = q
            ph = p
            eh = converged
            dh, sh, bh = nlb[B_D], nlb[B_S], built
        else:
            xl[:] = x
            ll[:, :] = lattice
            rl[:] = rest
            ql = q
            pl = p
            el = converged
            dl, sl, bl = nlb[B_D], nlb[B_S], built
        # ---- next q
        loaded = p > p_load * p_target
        if loaded:                      # remember the two latest loaded points for the secant
            q2, p2 = q1, p1
            q1, p1 = q, p
            n_loaded += 1
        if ph < 0.0 and pl < p_load * p_target:
            # growth: nothing loaded yet
            cap = dq_max if ql < q_slow else dq_slow
            dq = min(dq * grow, cap) if it > 0 else min(dq, cap)
            qn = ql + dq
            base = -1
            if qn > q_max:
                # unloaded beyond phi = PHI_RUNAWAY: disks that fill more than the cell and do not touch
                # have left it (a flexible ring closing around nothing); stop before it collapses
                return 2, p, it + 1, total, fmax
        elif pl >= 0.0 and pl < p_load * p_target and ph > p_over * p_target:
            # overshoot far above the target from an unloaded state: shrink the step, from below
            if ladder:
                # the paper's ladder: halve the step after an overshoot, keep it after a state below
                if p > p_target:
                    dq *= shrink
                    if dq < 1e-15:
                        return 1, p, it + 1, total, fmax
            else:
                dq = (qh - ql) * shrink
            qn = ql + dq
            base = -1
        else:
            # base: the loaded bracket end closest to the target in ln p
            if ph > 0.0 and (pl < p_load * p_target or math.log(ph / p_target) < math.log(p_target / pl)):
                base = 1
                qb, pb = qh, ph
            else:
                base = -1
                qb, pb = ql, pl
            k = -1.0
            if n_loaded >= 2 and q1 != q2:
                k = (p1 - p2) / (q1 - q2)
            if not k > 0.0:
                if base == 1:
                    k = _affine_slope(xh, lh, rh, q, free, fidx, radii, cell_start, cell_verts, springs,
                                      eps, periodic, n, nv, prm, pb, xw, lw, rw, vw, Fw)
                else:
                    k = _affine_slope(xl, ll, rl, q, free, fidx, radii, cell_start, cell_verts, springs,
                                      eps, periodic, n, nv, prm, pb, xw, lw, rw, vw, Fw)
            qn = qb - (pb - p_target) / k
            if ph > 0.0 and pl >= 0.0:
                # keep it inside the bracket; outside: bisect (the ladder's fallback)
                if not (ql < qn < qh):
                    qn = 0.5 * (ql + qh)
                if qh - ql < 1e-12:
                    if eh and el:       # a jump of p(q) across the band at fixed q: give up
                        return 1, p, it + 1, total, fmax
                    # a bracket end decided at the loose tolerance was wrong (the pressure of an
                    # unconverged state near a change of network): forget it, no more loose stages
                    loose = 0.0
                    if not eh:
                        ph = -1.0
                        qn = ql + dq0 * 1e-3
                    if not el:
                        pl = 0.0
            elif ph > 0.0 and not qn < qh:
                qn = qh - dq0
        # ---- start state: the chosen base (or the lo state while growing)
        if base == 1:
            x[:] = xh
            lattice[:, :] = lh
            rest[:] = rh
            qb = qh
            d0, s0, b0 = dh, sh, bh
        else:
            x[:] = xl
            lattice[:, :] = ll
            rest[:] = rl
            qb = ql
            d0, s0, b0 = dl, sl, bl
        f = math.exp(-0.5 * (qn - qb))
        _scale(x, lattice, rest, n, nv, f, periodic)
        if b0 >= 0.0 and b0 == nlb[B_NBUILD]:
            nlb[B_OK] = 1.0             # the list holds for the restored end, scaled by f
            nlb[B_D] = d0
            nlb[B_S] = s0 * f
        else:
            nlb[B_OK] = 0.0             # rebuilt since: rebuild the candidate list
        q = qn
    return 2, p, max_trials, total, fmax


def sampler(bc: str, version: int | None = None) -> dict:
    """The defaults of version ``version`` of the ``bc`` discovery sampler (`SAMPLERS`; None: current)."""
    versions = SAMPLERS[bc]
    v = VERSION[bc] if version is None else version
    if v not in versions:
        from .errors import EnumjamError
        raise EnumjamError(f"no version {version!r} of the {bc} discovery sampler: choose one of "
                           f"{', '.join(map(str, versions))}")
    return versions[v]


def start_phi(bc: str, version: int | None = None, seed: int | None = None) -> float:
    """The packing fraction of the random centres a discovery sample of ``version`` starts from.

    A version with ``phase`` starts sample ``seed`` at phi0 e^(u dq_slow), u uniform in [0, 1) drawn from
    the seed (its own stream, `PHASE_STREAM`; the centres are drawn from the seed as always, so they are
    the same fractions of the cell, of its inner square in a walled cell): every trial's
    q = ln(phi / phi_start) follows the same schedule up to the first state that carries load, so the
    phase shifts the grid of packing fractions the search visits by a random fraction of its step.
    ``seed`` None: phi0 itself."""
    d = sampler(bc, version)
    phi0 = d.get("phi0", PHI0[bc])
    if d.get("phase") and seed is not None:
        u = np.random.default_rng([seed, PHASE_STREAM]).random()
        phi0 *= math.exp(u * d["dq_slow"])
    return phi0


def discover_cell(cell, p_target: float = 1e-7, p_tol: float = 1e-4, fire: FireParams | None = None,
                  dq0: float = DQ0, dq_max: float = DQ_MAX, grow: float = GROW, p_load: float | None = None,
                  p_over: float | None = None, shrink: float = SHRINK,
                  ftol_loose: float | None = None, decide: float = DECIDE, max_trials: int = 10_000,
                  trace: np.ndarray | None = None, phi_slow: float | None = None,
                  dq_slow: float | None = None, version: int | None = None, ladder: bool | None = None) -> JamResult:
    """Run the discovery protocol on ``cell`` (modified in place); n_compressions counts trials.
    ``version``: the sampler (`SAMPLERS`) whose phi_slow, dq_slow, p_over (and p_load, ftol_loose, ladder
    where it sets them) are the defaults (the current one, `VERSION`, when None).  ``ladder``: after the
    first overshoot, the paper's restore-and-halve ladder (halve the step on an overshoot, keep it after a
    state below p_t) in place of the bisection towards the overshoot."""
    d = sampler(cell.bc, version)
    fire = params_for(cell, fire)
    p_over = d["p_over"] if p_over is None else p_over
    p_load = d.get("p_load", P_LOAD) if p_load is None else p_load
    ftol_loose = d.get("ftol_loose", FTOL_LOOSE) if ftol_loose is None else ftol_loose
    phi_slow = d["phi_slow"] if phi_slow is None else phi_slow
    dq_slow = d["dq_slow"] if dq_slow is None else dq_slow
    ladder = d.get("ladder", False) if ladder is None else ladder
    phi_start = cell.phi()                     # q is ln(phi / phi_start)
    t0 = time.perf_counter()
    x = cell.x
    lattice = cell.lattice.copy()
    rest = cell.rest.copy()
    radii, _, cs, cv, spr, _, eps, per, n = cell.kernel_args()
    status, p, nt, ns, fmax = discover_loop(x, cell.free, radii, lattice, cs, cv, spr, rest, eps, per, n,
                                            fire.array(), p_target, p_tol, dq0, dq_max, grow, p_load,
                                            p_over, shrink, ftol_loose, decide, max_trials,
                                            np.zeros((0, 4)) if trace is None else trace,
                                            math.log(phi_slow / phi_start), dq_slow,
                                            math.log(PHI_RUNAWAY / phi_start), bool(ladder))
    cell.set_x(x)
    cell.lattice = lattice
    cell.rest = rest
    return JamResult(cell, contained(cell, status), float(p), int(nt), int(ns), float(fmax),
                     time.perf_counter() - t0)


def discover(bc: str, n: int, ratio: float = 1.4, seed: int = 0, p_target: float = 1e-7, eps_pb: float = 1.0,
             eps_bb: float = 1.0, p_tol: float = 1e-4, fire: FireParams | None = None, phi0: float | None = None,
             **kw) -> JamResult:
    """A seeded jammed cell by the discovery protocol: random centres at ``phi0``, then `discover_cell`."""
    validate(bc, n, ratio, eps_pb, eps_bb, p_target)
    if phi0 is None:
        phi0 = start_phi(bc, kw.get("version"), seed)
    cell = random_cell(bc, n, ratio, seed, phi0, eps_pb=eps_pb, eps_bb=eps_bb)
    return discover_cell(cell, p_target=p_target, p_tol=p_tol, fire=fire, **kw)


def retry_unstable(res: JamResult, seed: int, p_target: float = 1e-7, p_tol: float = 1e-4,
                   fire: FireParams | None = None, retries: int = RETRIES, version: int | None = None,
                   ftol_loose: float | None = None):
    """Test a discovery result as every sample is tested (`enumjam.contacts.analyze`) and, while it is
    not a mechanically stable packing, restart the search from it: decompress by ``RETRY_DQ`` in ln phi,
    displace the free DOFs by N(0, ``RETRY_NOISE``) (seeded by (seed, attempt)) and run `discover_cell`
    again.  A state that reaches p_t but is unstable (a saddle of the decompression, or a chain jammed in
    one direction only) is never accepted; it only seeds the next attempt.  Returns (result, network,
    attempts); times and FIRE steps of every attempt are summed into the result."""
    from .contacts import analyze

    net = analyze(res.cell) if res.ok else None
    attempt = 0
    while attempt < retries and (net is None or not net.stable) and not degenerate(res.cell):
        attempt += 1
        cell = res.cell
        rng = np.random.default_rng([seed, attempt])
        cell.affine(np.eye(2) * math.exp(0.5 * RETRY_DQ), scale_rest=True)
        cell.set_x(cell.x + rng.normal(0.0, RETRY_NOISE, cell.x.shape) * cell.free)
        nxt = discover_cell(cell, p_target=p_target, p_tol=p_tol, fire=fire, version=version,
                            ftol_loose=ftol_loose)
        nxt.seconds += res.seconds
        nxt.n_fire_steps += res.n_fire_steps
        nxt.n_compressions += res.n_compressions
        res = nxt
        net = analyze(res.cell) if res.ok else None
    return res, net, attempt


def fallback(bc: str, n: int, ratio: float = 1.4, seed: int = 0, p_target: float = 1e-7, eps_pb: float = 1.0,
             eps_bb: float = 1.0, p_tol: float = 1e-4, fire: FireParams | None = None,
             version: int | None = None):
    """The fallback search of a sampler with ``fallback`` (`SAMPLERS`): `discover` from the seeded
    start with no loose stage (every trial minimized to the full ftol), then up to ``RETRIES`` restarts,
    also without it.  Returns (result, network, restarts)."""
    res = discover(bc, n, ratio, seed, p_target, eps_pb, eps_bb, p_tol, fire, version=version, ftol_loose=0.0)
    return retry_unstable(res, seed, p_target, p_tol, fire, RETRIES, version, ftol_loose=0.0)


def sample(bc: str, n: int, ratio: float = 1.4, seed: int = 0, p_target: float = 1e-7, eps_pb: float = 1.0,
           eps_bb: float = 1.0, p_tol: float = 1e-4, fire: FireParams | None = None, version: int | None = None,
           lost: bool = False):
    """One discovery sample, as a discovery pass takes it: `discover` from the seeded start, then the
    version's ``restarts`` (`retry_unstable`); a version with ``fallback`` retakes a sample so lost (failed,
    or unstable after the restarts) by the `fallback` search.  ``lost``: the search is known to lose this
    seed (a lost line of the log of the version this one ``extends``, `logs.DiscoverLog.upgrade`): only the
    fallback is run.  Returns (result,
    network, restarts); ``enumjam jam --protocol discover`` is this."""
    d = sampler(bc, version)
    if not lost:
        res = discover(bc, n, ratio, seed, p_target, eps_pb, eps_bb, p_tol, fire, version=version)
        res, net, k = retry_unstable(res, seed, p_target, p_tol, fire, d["restarts"], version)
        if not d.get("fallback") or (net is not None and net.stable):
            return res, net, k
    elif not d.get("fallback"):
        raise ValueError(f"version {version} of the {bc} sampler has no fallback")
    first = None if lost else res
    res, net, k2 = fallback(bc, n, ratio, seed, p_target, eps_pb, eps_bb, p_tol, fire, version)
    if first is not None:
        res.seconds += first.seconds
        res.n_fire_steps += first.n_fire_steps
        res.n_compressions += first.n_compressions
        k2 += k
    return res, net, k2


__all__ = ["PAPER_PATH", "SAMPLERS", "VERSION", "discover", "discover_cell", "discover_loop", "fallback",
           "retry_unstable", "sample", "sampler", "start_phi"]
