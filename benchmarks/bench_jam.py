"""Benchmark of the jamming engine: jammed cells, FIRE steps, and two peer minimizers.

    python benchmarks/bench_jam.py            # full run (~3-5 min on 2 shared cores)
    python benchmarks/bench_jam.py --quick    # N = 2, 4, 8, fewer seeds and repeats (~1 min)

For N = 2, 4, 8, 16 and each boundary:

* ms per jammed cell, paper protocol (docs/model.md protocol 1 from phi0 = 5e-4), fast protocol
  (phi0 = 0.3) and the discovery protocol (`enumjam.discover`, phi0 = 0.05): median and interquartile
  range over seeds 0..S-1 (each seed is one cell; the seeds run interleaved, each by every protocol in
  turn), the paired ratio paper / discover, and the paper run's split into a fixed cost per compression
  (measured where nothing touches yet, `compression_cost`) and a cost per FIRE step.
* One minimization from the same start for every method: the paper-protocol cell of seed 0,
  compressed by 1% in phi (affine, L0 too for flw) and its free DOFs perturbed by N(0, 1e-3),
  relaxed to max |F_free| < --ftol (default 1e-12) by
  - enumjam FIRE (`enumjam.fire.fire_minimize`, candidate list, bitwise equal to the plain loop),
  - the plain reference loop `enumjam.fire.reference_fire_minimize` (calls potentials.forces on
    every step, no list; the code before this benchmark was written),
  - scipy.optimize.minimize(method="L-BFGS-B") with jac from enumjam.potentials.energy_forces over
    the free DOFs (clamped ones removed, no bounds; gtol = ftol, ftol = 0),
  - jax-md minimize.fire_descent (CPU, float64, its FIRE 1 with enumjam's dt_start/dt_max/...),
    energy written with jax.numpy for the same potentials (pp + pb + bb for walled cells, every
    periodic image for pbc), stepped in a jitted lax.while_loop until max |F| < ftol.
  BLAS and XLA run single-threaded (one core).  Times are medians over repeats in one run; ratios are
  peer / enumjam FIRE in the same run; "us/step" is time / steps.  jax is optional (pyproject extra
  "bench"): without it the jax-md
  columns read n/a.
"""
from __future__ import annotations

import os

# one core: BLAS (scipy's L-BFGS-B calls it on tiny vectors; threaded it is ~100x slower here) and
# XLA single-threaded, before numpy / jax are imported
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import argparse
import time

import numpy as np
from _results import CpuShare, machine, table, write_section

from enumjam.contacts import analyze
from enumjam.fire import FireParams, fire_minimize, reference_fire_minimize
from enumjam.potentials import energy_forces
from enumjam.protocols import jam

BCS = ("pbc", "fxw", "flw")
PROTOS = ("paper", "fast", "discover")


def q(a):
    """median and IQR of a list."""
    a = np.asarray(a, dtype=float)
    return float(np.median(a)), float(np.quantile(a, 0.75) - np.quantile(a, 0.25))


def fmt(med, iqr=None, digits=3):
    if med is None or not np.isfinite(med):
        return "n/a"
    s = f"{med:.{digits}g}"
    return s if iqr is None else f"{s} ± {iqr:.2g}"


# ------------------------------------------------------------------ per-compression cost
DILUTE = 1000     # compressions from phi0 = 5e-4: phi 3.7e-3, no contact yet at N <= 16


def compression_cost(bc, n, seeds=5):
    """us per compression of the paper protocol where nothing touches (0 FIRE steps): the median over the
    first ``seeds`` seeds whose run stopped after DILUTE compressions took no FIRE step of its time less
    that of a run stopped after one, over DILUTE - 1 (nan if fewer such seeds among the first 4 x seeds)."""
    from enumjam.cell import random_cell
    from enumjam.protocols import PROTOCOLS, jam_cell

    out = []
    for s in range(4 * seeds):
        if len(out) == seeds:
            break
        r = jam_cell(random_cell(bc, n, 1.4, s, PROTOCOLS["paper"]), max_compressions=DILUTE)
        if r.n_fire_steps or r.n_compressions != DILUTE:
            continue          # a walled seed with a disk next to a wall: the walls reach it early
        one = jam_cell(random_cell(bc, n, 1.4, s, PROTOCOLS["paper"]), max_compressions=1)
        out.append(1e6 * (r.seconds - one.seconds) / (DILUTE - 1))   # the call's own overhead cancels
    return float(np.median(out)) if len(out) == seeds else float("nan")


# ------------------------------------------------------------------ start state
def start_state(bc, n, seed=0, compress=0.01, noise=1e-3):
    res = jam(bc, n, seed=seed)
    cell = res.cell
    cell.affine(np.eye(2) * (1.0 + compress) ** -0.5, scale_rest=True)
    rng = np.random.default_rng(1000 + seed)
    x = cell.x + rng.normal(0.0, noise, cell.x.shape) * cell.free
    cell.set_x(x)
    return cell


# ------------------------------------------------------------------ scipy
def run_lbfgs(cell, ftol):
    from scipy.optimize import minimize as sp_minimize
    free = cell.free
    x0 = cell.x
    idx = np.flatnonzero(free)
    xf = x0.copy()
    count = [0]

    def fun(y):
        xf[idx] = y
        U, F = energy_forces(cell, xf)
        count[0] += 1
        return U, -F[idx]

    t0 = time.perf_counter()
    r = sp_minimize(fun, x0[idx], jac=True, method="L-BFGS-B",
                    options={"gtol": ftol, "ftol": 0.0, "maxiter": 200_000, "maxfun": 400_000, "maxcor": 20})
    dt = time.perf_counter() - t0
    xf[idx] = r.x
    _, F = energy_forces(cell, xf)
    return dt, int(r.nit), float(np.abs(F[idx]).max()), count[0]


# ------------------------------------------------------------------ jax-md
_JAX = None


def jax_available():
    global _JAX
    if _JAX is None:
        try:
            import jax
            jax.config.update("jax_enable_x64", True)
            jax.config.update("jax_platform_name", "cpu")
            import jax.numpy as jnp  # noqa: F401
            from jax_md import minimize, space  # noqa: F401
            _JAX = True
        except Exception:  # noqa: BLE001 - optional dependency, any import failure means absent
            _JAX = False
    return _JAX


def jax_energy(cell):
    """U(R) in jax.numpy over the free blocks R (nb, 2); clamped blocks fixed at their values."""
    import jax.numpy as jnp

    x0 = cell.x
    n = cell.n
    blocks_free = cell.free.reshape(-1, 2).all(axis=1)
    fb = np.flatnonzero(blocks_free)
    full0 = jnp.asarray(x0.reshape(-1, 2))
    radii = jnp.asarray(cell.radii)
    e_pp, e_pb, e_bb = cell.eps_pp, cell.eps_pb, cell.eps_bb
    jj, kk = np.triu_indices(n, 1)
    if cell.periodic:
        lat = cell.lattice
        from enumjam.potentials.pairs import image_range
        k1, k2 = image_range(lat, 2 * cell.radii.max() + 0.5)
        imgs = np.array([[a, b] for a in range(-k1, k1 + 1) for b in range(-k2, k2 + 1)], float)
        shifts = jnp.asarray(imgs @ lat.T)                           # (I, 2)
        self_imgs = np.array([[a, b] for a, b in imgs if a > 0 or (a == 0 and b > 0)], float)
        self_shift = jnp.asarray(self_imgs @ lat.T) if len(self_imgs) else jnp.zeros((0, 2))
    sig = jnp.asarray(cell.radii[jj] + cell.radii[kk])
    jj_, kk_ = jnp.asarray(jj), jnp.asarray(kk)
    if not cell.periodic:
        cv = cell.cell_verts[0] + n
        va = jnp.asarray(cv)
        vb = jnp.asarray(np.roll(cv, -1))
        spr = jnp.asarray(cell.springs + n) if len(cell.springs) else None
        rest = jnp.asarray(cell.rest)

    def harm(r, s, e):
        d = jnp.where(r < s, 1.0 - r / s, 0.0)
        return 0.5 * e * d * d

    def safe_norm(d):
        r2 = jnp.sum(d * d, axis=-1)
        return jnp.sqrt(jnp.where(r2 > 0, r2, 1.0)) * (r2 > 0)

    def energy(R):
        X = full0.at[fb].set(R)
        P = X[:n]
        if cell.periodic:
            d = (P[jj_] - P[kk_])[:, None, :] + shifts[None, :, :]     # every image
            U = jnp.sum(harm(safe_norm(d), sig[:, None], e_pp))
            if self_shift.shape[0]:
                rs = safe_norm(self_shift)
                U = U + jnp.sum(harm(rs[None, :], 2 * radii[:, None], e_pp))
            return U
        d = P[jj_] - P[kk_]
        U = jnp.sum(harm(safe_norm(d), sig, e_pp))
        A = X[va]
        B = X[vb]
        E = B - A                                                    # (4, 2)
        W = P[:, None, :] - A[None, :, :]                            # (n, 4, 2)
        t = jnp.clip(jnp.sum(W * E[None], -1) / jnp.sum(E * E, -1)[None], 0.0, 1.0)
        Q = A[None] + t[..., None] * E[None]
        h = safe_norm(P[:, None, :] - Q)
        U = U + jnp.sum(harm(h, radii[:, None], e_pb))
        if spr is not None:
            ds = X[spr[:, 0]] - X[spr[:, 1]]
            r = jnp.sqrt(jnp.sum(ds * ds, -1))
            U = U + jnp.sum(0.5 * e_bb * (1.0 - r / rest) ** 2)
        return U

    return energy, x0.reshape(-1, 2)[fb]


def run_jaxmd(cell, ftol, fp: FireParams, reps):
    import jax
    import jax.numpy as jnp
    from jax_md import minimize, space

    energy, R0 = jax_energy(cell)
    # check the jax energy against enumjam's
    U_ref = energy_forces(cell)[0]
    U_jax = float(energy(jnp.asarray(R0)))
    _, shift = space.free()
    init, apply = minimize.fire_descent(energy, shift, dt_start=fp.dt_start, dt_max=fp.dt_max,
                                        n_min=fp.n_delay, f_inc=fp.f_inc, f_dec=fp.f_dec,
                                        alpha_start=fp.alpha_start, f_alpha=fp.f_alpha)
    max_steps = fp.max_steps

    @jax.jit
    def solve(R):
        st = init(R)

        def cond(c):
            s, i = c
            return (jnp.max(jnp.abs(s.force)) >= ftol) & (i < max_steps)

        def body(c):
            s, i = c
            return apply(s), i + 1

        s, i = jax.lax.while_loop(cond, body, (st, 0))
        return s.position, i, jnp.max(jnp.abs(s.force))

    R0j = jnp.asarray(R0)
    out = solve(R0j)
    jax.block_until_ready(out)
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = solve(R0j)
        jax.block_until_ready(out)
        ts.append(time.perf_counter() - t0)
    _, steps, fm = out
    return ts, int(steps), float(fm), abs(U_jax - U_ref) / max(U_ref, 1e-300)


# ------------------------------------------------------------------ enumjam FIRE
def run_fire(fn, cell, prm, reps):
    args = cell.kernel_args()
    x0 = cell.x
    fn(x0.copy(), cell.free, *args, prm)
    ts = []
    for _ in range(reps):
        x = x0.copy()
        t0 = time.perf_counter()
        steps, fmax, _, _, _, ok = fn(x, cell.free, *args, prm)
        ts.append(time.perf_counter() - t0)
    return ts, int(steps), float(fmax), bool(ok)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 2, 4, 8; fewer seeds and repeats")
    ap.add_argument("--ns", type=int, nargs="+", default=None)
    ap.add_argument("--seeds", type=int, default=None, help="cells per (bc, N, protocol)")
    ap.add_argument("--ftol", type=float, default=1e-12, help="force tolerance of the peer comparison")
    ap.add_argument("--no-write", action="store_true", help="do not rewrite benchmarks/RESULTS.md")
    a = ap.parse_args(argv)
    ns = a.ns or ([2, 4, 8] if a.quick else [2, 4, 8, 16])
    seeds = a.seeds or (3 if a.quick else 9)
    reps = 3 if a.quick else 7
    fp = FireParams(ftol=a.ftol, max_steps=2_000_000, n_uphill_max=10**9)
    prm = fp.array()
    have_jax = jax_available()
    jam("fxw", 4, seed=0)  # compile / load caches
    jam("pbc", 4, seed=0)
    for bc in BCS:
        jam(bc, 4, seed=0, protocol="discover")
    rows_jam, rows_min = [], []
    share = CpuShare().start()     # what the rest of the machine took of the cores during the run
    t_start = time.perf_counter()
    for n in ns:
        for bc in BCS:
            s_here = max(3, seeds // 2) if n >= 16 else seeds
            rec = {}
            acc = {proto: {"ts": [], "steps": [], "ups": [], "comps": [], "bad": 0, "rej": 0, "lost": 0}
                   for proto in PROTOS}
            for s in range(s_here):
                for proto in PROTOS:      # seed by seed: a burst of the machine's noise hits every protocol
                    r = jam(bc, n, seed=s, protocol=proto)
                    c = acc[proto]
                    c["ts"].append(1e3 * r.seconds)
                    c["steps"].append(r.n_fire_steps)
                    c["comps"].append(r.n_compressions)
                    c["ups"].append(1e6 * r.seconds / max(1, r.n_fire_steps))
                    c["bad"] += r.status != 0
                    unstable = r.status == 0 and not analyze(r.cell).stable     # outside the timing
                    c["rej"] += unstable
                    # jam(protocol="discover") is one discovery sample, its restarts of unstable end states
                    # included (`discover.sample`; their searches are timed, their analyses are not)
                    c["lost"] += proto == "discover" and (r.status != 0 or unstable)
            for proto in PROTOS:
                c = acc[proto]
                rec[proto] = (q(c["ts"]), float(np.median(c["steps"])), c["bad"], c["rej"])
                rec[proto + " us"] = float(np.median(c["ups"]))
            c = acc["paper"]
            c0 = compression_cost(bc, n)
            rec["c0"] = c0
            # the run's time less its compressions' fixed cost, per FIRE step
            rec["net us"] = float(np.median([(t - k * c0 * 1e-3) / max(1, m) * 1e3
                                             for t, k, m in zip(c["ts"], c["comps"], c["steps"])]))
            rec["comps"] = float(np.median(c["comps"]))
            rec["lost"] = acc["discover"]["lost"]
            # paired: the median over seeds of each seed's paper / discover time
            rec["paired"] = float(np.median(np.array(c["ts"]) / np.array(acc["discover"]["ts"])))
            row = [bc, n, s_here]
            for proto in PROTOS:
                (m_, i_), st_, bad, rej = rec[proto]
                row += [fmt(m_, i_), f"{st_:.3g}", f"{bad}/{rej}"]
            row.append(rec["lost"])
            row.append(f"{rec['paper'][0][0] / rec['discover'][0][0]:.3g}x")
            row.append(f"{rec['paired']:.3g}x")
            row += [f"{rec['paper us']:.3f}", f"{rec['discover us']:.3f}", f"{rec['comps']:.0f}",
                    fmt(rec["c0"]), fmt(rec["net us"])]
            rows_jam.append(row)
            print("jam", rows_jam[-1], flush=True)

            cell = start_state(bc, n)
            tf, steps_f, _, _ = run_fire(fire_minimize, cell, prm, reps)
            tr, _steps_r, _, _ = run_fire(reference_fire_minimize, cell, prm, max(2, reps // 2))
            run_lbfgs(cell.copy(), a.ftol)  # warm-up (imports, first calls)
            tl = []
            for _ in range(max(2, reps // 2)):
                dt, nit, fmax_l, nfev = run_lbfgs(cell.copy(), a.ftol)
                tl.append(dt)
            if have_jax:
                tj, steps_j, _, uerr = run_jaxmd(cell, a.ftol, fp, max(2, reps // 2))
            else:
                tj, steps_j, uerr = [np.nan], 0, np.nan
            mf = float(np.median(tf))
            mr = float(np.median(tr))
            ml = float(np.median(tl))
            mj = float(np.median(tj))
            us_f = 1e6 * mf / max(steps_f, 1)
            us_j = 1e6 * mj / max(steps_j, 1) if have_jax else np.nan
            rows_min.append([
                bc, n, f"{steps_f}", fmt(1e3 * mf),
                fmt(us_f, 1e6 * (np.quantile(tf, .75) - np.quantile(tf, .25)) / max(steps_f, 1)),
                f"{mr / mf:.2g}x",
                f"{nit} it / {nfev} ev", fmt(1e3 * ml), f"{ml / mf:.3g}x", f"{fmax_l:.1e}",
                f"{steps_j}" if have_jax else "n/a", fmt(1e3 * mj), f"{mj / mf:.3g}x" if have_jax else "n/a",
                fmt(us_j), f"{us_j / us_f:.3g}x" if have_jax else "n/a",
                f"{uerr:.0e}" if have_jax else "n/a",
            ])
            print("min", rows_min[-1], flush=True)
    wall = time.perf_counter() - t_start
    share.stop()
    cmd = "python benchmarks/bench_jam.py" + (" --quick" if a.quick else "") + \
        ("" if a.ns is None else " --ns " + " ".join(map(str, a.ns))) + \
        ("" if a.seeds is None else f" --seeds {a.seeds}")
    md = [
        "## bench_jam: jamming engine",
        "",
        f"Command: `{cmd}`  ",
        f"Machine: {machine()}; {share.line()} (compare ratios from the same run)  ",
        f"Wall time: {wall:.0f} s",
        "",
        "### Jammed cells (docs/model.md protocol 1 to p_t = 1e-7 within 1e-4)",
        "",
        ("ms per jammed cell, median ± IQR over seeds 0..S-1 (same seeds for every protocol); steps = median "
        "FIRE steps per cell; fail/rej = cells that did not reach the target (status != 0) / reached it "
        "but are not mechanically stable (contacts.analyze, not timed); a discovery cell is one discovery "
        "sample (`discover.sample`: its restarts of unstable end states timed in, as a catalog run takes "
        "it), so its fail/rej are what is lost after restarts; "
        "the seeds run interleaved (each seed by every protocol in turn), so that the machine's noise falls "
        "on all of them alike; paper/discover = ratio of the median times, paired = median over the seeds of "
        "each seed's paper / discover time; us/step = median over the cells of the cell's time "
        "over its FIRE steps (every per-compression cost included); paper compressions = median compressions "
        "of a paper run; us per compression = the fixed cost of one compression (scale, state copies, one "
        "force evaluation, the pressure test): the median over the first 5 seeds that take no FIRE step "
        f"of the time of a paper-protocol run stopped after {DILUTE} compressions from phi0 = 5e-4, where no "
        "disk touches anything yet (0 FIRE steps), less that of a run stopped after one, over the difference; paper "
        "us/step net = median over the cells of (time - compressions x that cost) / FIRE steps."),
        "",
        table(["bc", "N", "S", "paper ms", "paper steps", "fail/rej", "fast ms", "fast steps", "fail/rej",
               "discover ms", "discover steps", "fail/rej", "lost after restarts", "paper/discover",
               "paired",
               "paper us/step", "discover us/step", "paper compressions", "us per compression",
               "paper us/step net"], rows_jam),
        "",
        f"### One minimization to max |F| < {a.ftol:g} from the same start",
        "",
        ("Start: the seed-0 paper-protocol cell compressed by 1% in phi, free DOFs perturbed by "
        "N(0, 1e-3). FIRE = enumjam.fire.fire_minimize; ref = the plain FIRE loop calling "
        "potentials.forces (identical trajectory, reported as its time ratio); ratios are "
        "peer time / enumjam FIRE time in this run; us/step ± IQR over repeats. "
        "jax-md runs its FIRE (not 2.0) with the same dt/alpha parameters, so its step count differs; "
        "'dU' is the relative difference of the jax energy and enumjam's at the start. "
        "L-BFGS-B ends on its line search before the tolerance wherever its max F is above it; "
        "its time is the time to that stop."),
        "",
        table(["bc", "N", "FIRE steps", "FIRE ms", "FIRE us/step", "ref/FIRE", "L-BFGS-B", "L-BFGS-B ms",
               "ratio", "L-BFGS-B max F", "jax-md steps", "jax-md ms", "ratio", "jax-md us/step",
               "step ratio", "dU"], rows_min),
    ]
    md = "\n".join(md)
    print(md)
    if not a.no_write:
        write_section("bench_jam", md)


if __name__ == "__main__":
    main()
