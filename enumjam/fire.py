"""FIRE 2.0 energy minimization (Guenole et al., Comput. Mater. Sci. 175, 109584 (2020)), in Numba.

Unit masses (wall vertices: ``FireParams.vertex_mass``), semi-implicit Euler integration, velocity mixing
    v <- (1 - alpha) v + alpha |v| F/|F|,
and on an uphill step (P = F.v <= 0) the half step back x <- x - dt v / 2, v <- 0, dt <- dt f_dec,
alpha <- alpha_start (dt is not decreased during the first n_delay steps).  After n_delay downhill
steps in a row dt <- min(dt f_inc, dt_max) and alpha <- alpha f_alpha.  Clamped degrees of freedom
(``free`` False) never move.

Converged when the largest free force component max_i |F_i| < ftol (units eps_pp / sigma_s).  The
default ftol = 1e-13 is ~1e-6 of the contact forces at p = 1e-7, well inside the quadratic basin of
the Newton refinement in `enumjam.refine`.

Speed (none of this changes a single bit of the trajectory):

* Forces come from a Verlet candidate list (``skin``): the pp image pairs and pb disk-wall pairs
  closer than touching + skin when the list was built, kept in the loop order of
  `enumjam.potentials.forces` so that every sum is accumulated in the same order and the forces,
  energy and virial are bitwise those of `potentials.forces` (pairs left out of the list cannot
  overlap, so they contribute exactly nothing there either; `tests/test_fire.py` checks equality).
  The list is rebuilt when the accumulated displacement bound 2 D (D = sum over steps of
  sqrt(2) dt max_i |v_i|) reaches S skin - (1 - S) sigma_max, S the product of the affine scale
  factors applied since the build (`enumjam.verlet`).
* The FIRE state (v, dt, alpha, counters) lives in a small array ``st`` so that a minimization can
  be stopped at a loose tolerance and resumed at a tighter one; resuming reproduces the
  uninterrupted run bit for bit (the jamming loop uses this, `enumjam.protocols`).
* Each force evaluation runs in three passes over the list (`enumjam.fire_terms`): gather the
  separations into contiguous work arrays, evaluate the law of every candidate in a loop the compiler
  vectorizes (4-wide AVX2), and sum U, the virial and F over the candidates in contact in the list
  order.  Lane-wise IEEE arithmetic without fastmath is the scalar arithmetic, so nothing changes.
* The loops run over the free DOFs only; the clamped ones carry exactly zero force and velocity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from .criterion import stiffest  # noqa: F401  (re-exported: part of this module's API)
from .fire_terms import (
    K_AX,
    K_AY,
    K_BFX,
    K_BFY,
    K_BH2,
    K_BT,
    K_BU,
    K_BW,
    K_BX,
    K_BY,
    K_DX,
    K_DX0,
    K_DY,
    K_DY0,
    K_FM,
    K_O1,
    K_O2,
    K_PX,
    K_PY,
    K_R,
    K_R2,
    K_SIG,
    K_U,
    image_term,
    pair_term,
    wall_term,
    work_arrays,
)
from .potentials.pairs import inverse2_s, pair_force
from .potentials.springs import spring_term
from .potentials.walls import lever_force
from .verlet import (  # noqa: F401
    B_D,
    B_NBUILD,
    B_OK,
    B_S,
    B_SIGMAX,
    _fast,
    _nl_valid,
    nl_build,
    nl_margin,
    nl_new,
)


@dataclass
class FireParams:
    """Every FIRE 2.0 parameter (times in units sqrt(m sigma_s^2 / eps_pp)).

    ``skin`` (length, sigma_s) only sets how often the candidate list is rebuilt: results do not
    depend on it.  New fields are added at the end only, so that the ``P_*`` indices of the
    parameter array keep their values.

    ``vertex_mass`` (opt-in; 1.0 is the paper protocol, bit for bit): the mass of the flw wall
    vertices, whose velocity update becomes v += dt F / m_v.  A vertex carries, by the lever rule,
    the wall contacts of its two walls, so its stiffness grows with the number of disks on them;
    at flw N = 16 the largest eigenvalue of M^-1 H is ~10-12 with unit masses (stability limit of
    the integrator dt < 2 / sqrt(lambda_max) ~ 0.57-0.63, just above dt_max = 0.5) and ~6.5 with
    m_v = 3 (limit ~0.79).  Near that limit FIRE keeps stepping uphill: from bench_jam's seed-0
    start it took 13,150 steps with m_v = 1, 1,231 with m_v = 3 (jax-md's fire_descent: 1,310),
    see benchmarks/bench_vertex_mass.py.  Masses change the path, not the minima.
    """
    ftol: float = 1e-13        # max |F_i| over free DOFs at convergence
    dt_start: float = 0.05
    dt_max: float = 0.5
    dt_min: float = 1e-3
    f_inc: float = 1.1
    f_dec: float = 0.5
    alpha_start: float = 0.1
    f_alpha: float = 0.99
    n_delay: int = 5
    max_steps: int = 200_000
    n_uphill_max: int = 2000   # give up after this many uphill steps in a row
    skin: float = 0.3          # Verlet candidate-list skin (speed only)
    vertex_mass: float = 1.0   # mass of the wall vertices (disks have mass 1); opt-in, see above

    def array(self) -> np.ndarray:
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)


_DEFAULTS = FireParams().array()


@njit(cache=True)
def FireParams_default():
    return _DEFAULTS.copy()


# indices into the parameter array
P_FTOL, P_DT, P_DTMAX, P_DTMIN, P_FINC, P_FDEC, P_ASTART, P_FALPHA, P_NDELAY, P_MAXSTEPS, P_NUP, \
    P_SKIN, P_VMASS = range(13)
# what `fire_run` returns (4, a stale candidate list, never leaves it)
FIRE_STATUS = {0: "converged", 1: "max steps", 2: "too many uphill steps in a row",
               3: "non-finite energy (coincident bodies)"}
# indices into the FIRE state array ``st``
S_DT, S_ALPHA, S_NPOS, S_NNEG, S_STEP, S_U, S_W, S_WB, S_FMAX, S_VMAX, S_NEEDF = range(11)
# ------------------------------------------------------------------ FIRE 2.0
@njit(inline="always", **_fast)
def fire_schedule(P, step, dt, alpha, n_pos, n_neg, n_delay, n_up_max, dt_max, dt_min, f_inc, f_dec,
                  alpha_start, f_alpha):
    """The FIRE 2.0 time-step and mixing schedule after the power P = F.v of a step.

    Downhill (P > 0): n_pos += 1, n_neg = 0, and after n_delay such steps in a row
    dt <- min(dt f_inc, dt_max), alpha <- alpha f_alpha.  Uphill: n_pos = 0, n_neg += 1 and, unless
    n_neg exceeds n_up_max (the caller then gives up) or within the first n_delay steps,
    dt <- max(dt f_dec, dt_min), alpha <- alpha_start.  Returns (dt, alpha, n_pos, n_neg); the
    caller does the half step back and zeroes v on an uphill step.  Scalars only, inlined.
    """
    if P > 0.0:
        n_pos += 1
        n_neg = 0
        if n_pos > n_delay:
            dt = min(dt * f_inc, dt_max)
            alpha *= f_alpha
    else:
        n_pos = 0
        n_neg += 1
        if n_neg <= n_up_max and step >= n_delay:
            dt = max(dt * f_dec, dt_min)
            alpha = alpha_start
    return dt, alpha, n_pos, n_neg


@njit(**_fast)
def fire_init(prm):
    """A fresh FIRE state array (dt = dt_start, alpha = alpha_start, counters 0, forces pending)."""
    st = np.empty(11)
    fire_reset(st, prm)
    return st


@njit(inline="always", **_fast)
def fire_reset(st, prm):
    """Make ``st`` a fresh FIRE state in place (`fire_init` without the allocation: a jamming loop
    starts a minimization per compression)."""
    st[:] = 0.0
    st[S_DT] = prm[P_DT]
    st[S_ALPHA] = prm[P_ASTART]
    st[S_NEEDF] = 1.0


@njit(**_fast)
def _fire_steps(x, v, F, st, fidx, lattice, springs, rest, eps, periodic, n, prm, ftol,
                max_steps, pb, wk, jk, has_walls, nlb):
    """The FIRE 2.0 step loop on a fixed candidate list (no array is created or rebound here).

    Returns 0 converged, 1 max_steps, 2 too many uphill steps in a row, 3 non-finite energy,
    4 the candidate list went stale (forces pending at x; rebuild and call again).
    """
    dt_max, dt_min = prm[P_DTMAX], prm[P_DTMIN]
    f_inc, f_dec, alpha_start, f_alpha = prm[P_FINC], prm[P_FDEC], prm[P_ASTART], prm[P_FALPHA]
    n_delay, n_up_max, skin = int(prm[P_NDELAY]), int(prm[P_NUP]), prm[P_SKIN]
    # vertex DOFs (index >= 2n) are fidx[q_vert:] (fidx is sorted); their velocity update is
    # dt F / m_v (exact: multiplying by 1.0 changes no bit, so the default mass is the old loop)
    inv_mv = 1.0 / prm[P_VMASS]
    q_vert = 0
    while q_vert < len(fidx) and fidx[q_vert] < 2 * n:
        q_vert += 1
    i00 = i01 = i10 = i11 = 0.0
    if periodic:
        i00, i01, i10, i11 = inverse2_s(lattice)
    a00, a01, a10, a11 = lattice[0, 0], lattice[0, 1], lattice[1, 0], lattice[1, 1]
    dt = st[S_DT]
    alpha = st[S_ALPHA]
    n_pos = int(st[S_NPOS])
    n_neg = int(st[S_NNEG])
    step = int(st[S_STEP])
    vmax = st[S_VMAX]
    need_f = st[S_NEEDF] > 0.0
    U = st[S_U]
    W = st[S_W]
    Wb = st[S_WB]
    D = nlb[B_D]
    lim = nl_margin(nlb, skin)
    sq2 = math.sqrt(2.0)
    fmax = st[S_FMAX]
    status = 1
    while True:
        if need_f:
            # ---- forces: `potentials.forces` over the candidate list, same expressions and
            # accumulation order, hence bitwise the same F, U, W, Wb.  The loops are written out
            # here (an inlined kernel taking arrays costs reference counting on every step, and
            # each array passed to this function costs it on every call: the work arrays are one
            # array, wk); the per-candidate terms are the shared scalar helpers of `fire_terms`
            # (image_term, pair_term, wall_term), the sums pair_force, lever_force, spring_term.
            # Gather / terms / accumulate: the terms loop has no indexed load and no branch that
            # selects work, so it is vectorized (pbc N = 8, every candidate in contact: 0.47 -> 0.25 us a step).
            F[:] = 0.0
            U = 0.0
            W = 0.0
            e = eps[0]
            if periodic:
                for q in range(len(jk)):             # gather the pair separation of each image
                    j = jk[q, 0]
                    k = jk[q, 1]
                    wk[K_DX0, q] = x[2 * j] - x[2 * k]
                    wk[K_DY0, q] = x[2 * j + 1] - x[2 * k + 1]
                for q in range(len(jk)):             # the terms (vectorized)
                    wk[K_U, q], wk[K_FM, q], wk[K_DX, q], wk[K_DY, q], wk[K_R2, q] = image_term(
                        wk[K_DX0, q], wk[K_DY0, q], wk[K_O1, q], wk[K_O2, q], wk[K_SIG, q],
                        i00, i01, i10, i11, a00, a01, a10, a11, e)
                for q in range(len(jk)):             # accumulate in the list order
                    if wk[K_R2, q] < wk[K_SIG, q] * wk[K_SIG, q]:
                        U += wk[K_U, q]
                        W += wk[K_FM, q] * wk[K_R2, q]
                        j = jk[q, 0]
                        k = jk[q, 1]
                        if j != k:
                            pair_force(F, j, k, wk[K_FM, q], wk[K_DX, q], wk[K_DY, q])
            else:
                for q in range(len(jk)):
                    j = jk[q, 0]
                    k = jk[q, 1]
                    wk[K_DX, q] = x[2 * j] - x[2 * k]
                    wk[K_DY, q] = x[2 * j + 1] - x[2 * k + 1]
                for q in range(len(jk)):
                    wk[K_U, q], wk[K_FM, q], wk[K_R2, q] = pair_term(wk[K_DX, q], wk[K_DY, q], wk[K_SIG, q], e)
                for q in range(len(jk)):
                    if wk[K_R2, q] < wk[K_SIG, q] * wk[K_SIG, q]:
                        U += wk[K_U, q]
                        W += wk[K_FM, q] * wk[K_R2, q]
                        pair_force(F, jk[q, 0], jk[q, 1], wk[K_FM, q], wk[K_DX, q], wk[K_DY, q])
            if has_walls:
                u = 0.0
                w = 0.0
                e = eps[1]
                for p in range(len(pb)):
                    va = pb[p, 0]
                    vb = pb[p, 1]
                    j = pb[p, 2]
                    wk[K_AX, p] = x[2 * va]
                    wk[K_AY, p] = x[2 * va + 1]
                    wk[K_BX, p] = x[2 * vb]
                    wk[K_BY, p] = x[2 * vb + 1]
                    wk[K_PX, p] = x[2 * j]
                    wk[K_PY, p] = x[2 * j + 1]
                for q in range(len(pb)):
                    wk[K_BU, q], wk[K_BFX, q], wk[K_BFY, q], wk[K_BT, q], wk[K_BH2, q], wk[K_BW, q] = wall_term(
                        wk[K_PX, q], wk[K_PY, q], wk[K_AX, q], wk[K_AY, q], wk[K_BX, q], wk[K_BY, q], wk[K_R, q], e)
                for p in range(len(pb)):
                    if wk[K_BH2, p] < wk[K_R, p] * wk[K_R, p]:
                        u += wk[K_BU, p]
                        w += wk[K_BW, p]
                        lever_force(F, pb[p, 2], pb[p, 0], pb[p, 1], wk[K_BFX, p], wk[K_BFY, p], wk[K_BT, p])
                U += u
                W += w
            Wb = 0.0
            if len(springs) > 0:
                # `potentials.springs.bb_forces` with its loop written out here (inlining the
                # array-taking kernel was measured slower); the per-spring term is shared
                u = 0.0
                e = eps[2]
                for s in range(len(springs)):
                    i = n + springs[s, 0]
                    k = n + springs[s, 1]
                    du, dw = spring_term(F, i, k, x[2 * i] - x[2 * k], x[2 * i + 1] - x[2 * k + 1],
                                         rest[s], e)
                    u += du
                    Wb += dw
                U += u
            need_f = False
        fmax = 0.0
        P = 0.0
        for q in range(len(fidx)):
            i = fidx[q]
            a = abs(F[i])
            if a > fmax:
                fmax = a
            P += F[i] * v[i]
        if fmax < ftol:
            # NaN forces (coincident bodies: 0/0) never raise fmax, and NaN bodies then touch
            # nothing: test the energy, the power and the positions once, at convergence
            xsum = 0.0
            for q in range(len(fidx)):
                xsum += x[fidx[q]]
            status = 0 if U == U and P == P and xsum - xsum == 0.0 else 3
            break
        if step >= max_steps:
            status = 1
            break
        dt, alpha, n_pos, n_neg = fire_schedule(P, step, dt, alpha, n_pos, n_neg, n_delay, n_up_max,
                                                dt_max, dt_min, f_inc, f_dec, alpha_start, f_alpha)
        if not P > 0.0:
            if n_neg > n_up_max:
                status = 2
                break
            for q in range(len(fidx)):
                i = fidx[q]
                x[i] -= 0.5 * dt * v[i]
                v[i] = 0.0
            D += 0.5 * dt * vmax * sq2
        # semi-implicit Euler with FIRE mixing
        vn = 0.0
        fn = 0.0
        for q in range(q_vert):
            i = fidx[q]
            v[i] += dt * F[i]
            vn += v[i] * v[i]
            fn += F[i] * F[i]
        for q in range(q_vert, len(fidx)):
            i = fidx[q]
            v[i] += dt * F[i] * inv_mv
            vn += v[i] * v[i]
            fn += F[i] * F[i]
        vmax = 0.0
        if fn > 0.0:
            mix = alpha * math.sqrt(vn / fn)
            for q in range(len(fidx)):
                i = fidx[q]
                v[i] = (1.0 - alpha) * v[i] + mix * F[i]
                x[i] += dt * v[i]
                a = abs(v[i])
                if a > vmax:
                    vmax = a
        else:
            for q in range(len(fidx)):
                i = fidx[q]
                x[i] += dt * v[i]
                a = abs(v[i])
                if a > vmax:
                    vmax = a
        D += dt * vmax * sq2
        step += 1
        need_f = True
        if not 2.0 * D < lim:
            status = 4
            break
    st[S_DT] = dt
    st[S_ALPHA] = alpha
    st[S_NPOS] = n_pos
    st[S_NNEG] = n_neg
    st[S_STEP] = step
    st[S_FMAX] = fmax
    st[S_VMAX] = vmax
    st[S_NEEDF] = 1.0 if need_f else 0.0
    st[S_U] = U
    st[S_W] = W
    st[S_WB] = Wb
    nlb[B_D] = D
    return status


@njit(inline="always", **_fast)
def fire_run(x, v, F, st, fidx, radii, lattice, cell_start, cell_verts, springs, rest, eps,
             periodic, n, prm, ftol, max_steps, nl, nlb):
    """Advance FIRE 2.0 from the state (x, v, F, st) until max |F_free| < ftol or max_steps.

    A fresh ``st`` (`fire_init`) starts a minimization; a state left by a previous call is
    continued exactly (so stopping at a loose ftol and resuming at a tight one reproduces one
    uninterrupted run).  ``nl`` = (pb, wk, jk) is the candidate list in the form the kernel reads
    (the disk-wall rows of `nl_build` and the work arrays `fire_terms.work_arrays` made from its pp
    images), ``nlb`` its bookkeeping; it is rebuilt here when stale and the current one is returned.
    Returns (status, nl): 0 converged, 1 max_steps, 2 too many uphill steps in a row, 3 non-finite
    energy (coincident disks).  U, W, Wb and fmax of the last force evaluation are in st.

    Inlined into each caller: as a call of its own, the reference counting of its ~20 array arguments
    and of the returned list cost ~0.2 us, a third of the fixed cost of a compression where nothing
    touches (paper protocol, N = 8: ~0.53 -> ~0.35 us a compression; bench_jam's "us per compression").
    """
    skin = prm[P_SKIN]
    has_walls = len(cell_verts) > 0
    pb, wk, jk = nl
    while True:
        if not _nl_valid(nlb, skin):
            pp, pimg, pstart, pb = nl_build(x, radii, lattice, cell_start, cell_verts, n, periodic, skin)
            wk, jk = work_arrays(pp, pimg, pstart, pb, radii, periodic)
            nlb[B_S] = 1.0
            nlb[B_D] = 0.0
            nlb[B_OK] = 1.0
            nlb[B_NBUILD] += 1.0
        status = _fire_steps(x, v, F, st, fidx, lattice, springs, rest, eps, periodic, n,
                             prm, ftol, max_steps, pb, wk, jk, has_walls, nlb)
        if status != 4:
            return status, (pb, wk, jk)


@njit(**_fast)
def free_index(free):
    return np.flatnonzero(free)


@njit(**_fast)
def list_forces(x, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n, F,
                skin=0.3):
    """F, (U, W, Wb) as FIRE computes them (candidate list built at x): equals `potentials.forces`
    bit for bit (checked in tests/test_fire.py)."""
    prm = FireParams_default()
    prm[P_SKIN] = skin
    st = fire_init(prm)
    nl, nlb = nl_new(radii)
    v = np.zeros(len(x))
    fire_run(x, v, F, st, np.zeros(0, dtype=np.int64), radii, lattice, cell_start, cell_verts,
             springs, rest, eps, periodic, n, prm, -1.0, 0, nl, nlb)
    return st[S_U], st[S_W], st[S_WB]


@njit(**_fast)
def fire_minimize(x, free, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n,
                  prm):
    """Minimize U over the free DOFs of x (modified in place).

    Returns (n_steps, max_free_force, U, granular_virial_trace, spring_virial_trace, converged).
    """
    m = len(x)
    F = np.zeros(m)
    v = np.zeros(m)
    st = fire_init(prm)
    nl, nlb = nl_new(radii)
    status, nl = fire_run(x, v, F, st, free_index(free), radii, lattice, cell_start, cell_verts,
                          springs, rest, eps, periodic, n, prm, prm[P_FTOL], int(prm[P_MAXSTEPS]),
                          nl, nlb)
    return int(st[S_STEP]), st[S_FMAX], st[S_U], st[S_W], st[S_WB], status == 0


def params_for(cell, params: FireParams | None = None) -> FireParams:
    """FIRE parameters for ``cell``: the given ones, or the defaults with every time step scaled by
    min(1, 2 / sqrt(k_max)) so that stiff walls or springs (eps_pb, eps_bb >> 1) stay stable.

    The force tolerance is raised by the same factor squared (k_max / 4): the rounding noise of the forces
    grows with the stiffness.  At the default stiffnesses k_max = eps_pb / R_small^2 = 4, so the
    defaults are unchanged.
    """
    if params is not None:
        return params
    p = FireParams()
    f = min(1.0, 2.0 / math.sqrt(stiffest(cell)))
    if f < 1.0:
        p.dt_start *= f
        p.dt_max *= f
        p.dt_min *= f
        # float64 force noise grows with the stiffness (k |x| u): keep ftol above it
        p.ftol /= f * f
    return p


def minimize(cell, params: FireParams | None = None):
    """Relax the free DOFs of ``cell`` in place; returns (n_steps, max_force, U, converged)."""
    params = params_for(cell, params)
    x = cell.x
    steps, fmax, U, _, _, ok = fire_minimize(x, cell.free, *cell.kernel_args(), params.array())
    cell.set_x(x)
    return int(steps), float(fmax), float(U), bool(ok)


def __getattr__(name):
    """`reference_fire_minimize` lives in `enumjam.fire_reference` (imported on first use)."""
    if name == "reference_fire_minimize":
        from .fire_reference import reference_fire_minimize
        return reference_fire_minimize
    raise AttributeError(name)
