"""Peers of the fronts, measured in the same run: the minimization step and the linear response.

Minimization step: the relaxation after one affine shear step (d gamma = 1e-6, every vertex clamped) of a
compressed N=8 cell, from the same start, by enumjam FIRE (`enumjam.fire.minimize`), scipy L-BFGS-B on
enumjam's energy and forces, and jax-md `fire_descent` on a JAX energy of the same potential (pbc only:
the sum over every periodic image, docs/model.md).  Error: max |x - x*| over the disks, x* the
Newton-polished minimum (`newton_polish`, residual ~1e-16), in units of sigma_s.

Linear response: G(theta) of the pbc cell by enumjam `elastic` and by jax-md `elasticity.athermal_moduli`
(autodiff affine term, conjugate-gradient non-affine term with a tether), G = sym(M):C:sym(M) minus the
prestress term (M^T M - sym(M)^T sym(M)) : Sigma, with Sigma the virial stress of the same state.
"""
from __future__ import annotations

import time
from collections import defaultdict

import numpy as np
import scipy.optimize as so
from fronts import FIG, figure

from enumjam import potentials as P
from enumjam.fire import FireParams, minimize
from enumjam.mechanics import compression as CP
from enumjam.mechanics import elastic as E
from enumjam.protocols import jam
from enumjam.report import machine, table

CASES = (("pbc", 8, 0, 1e-5), ("fxw", 8, 1, 1e-5), ("flw", 8, 3, 1e-6))
TOLS = (1e-8, 1e-10, 1e-12, 1e-13)


def _start(bc, n, seed, p, dgamma=1e-6):
    cell = jam(bc, n, 1.4, seed).cell
    mc = E.mechanics_cell(CP.compress_series(cell, [1e-7, p])[-1].cell)
    E.relax(mc)
    mc.shear(dgamma)
    ref = mc.copy()
    E.relax(ref)
    return mc, ref


def _err(c, ref):
    return float(np.abs(c.pos - ref.pos).max())


def run_enumjam(c0, tol):
    c = c0.copy()
    t = time.perf_counter()
    minimize(c, FireParams(ftol=tol))
    return c, time.perf_counter() - t


def run_scipy(c0, tol):
    c = c0.copy()
    free = c.free
    x0 = c.x

    def fun(u):
        x = x0.copy()
        x[free] = u
        U, F = P.energy_forces(c, x)
        return U, -F[free]
    t = time.perf_counter()
    res = so.minimize(fun, x0[free], jac=True, method="L-BFGS-B",
                      options={"gtol": tol, "ftol": 0.0, "maxiter": 100000, "maxcor": 20})
    dt = time.perf_counter() - t
    x = x0.copy()
    x[free] = res.x
    c.set_x(x)
    return c, dt


def jax_energy(cell):
    """U_pp of a periodic cell summed over every image pair (n1, n2 in -2..2), as a JAX function of the
    fractional coordinates S (N, 2) and an optional deformation F of the lattice (jax-md convention)."""
    import jax.numpy as jnp

    B = jnp.asarray(cell.lattice)
    sig = jnp.asarray(cell.radii[:, None] + cell.radii[None, :])
    k = jnp.arange(-2, 3)
    imgs = jnp.stack(jnp.meshgrid(k, k, indexing="ij"), -1).reshape(-1, 2).astype(float)
    n = cell.n
    self_img = (jnp.eye(n, dtype=bool)[:, :, None]) & jnp.all(imgs == 0, axis=1)[None, None, :]

    def energy(S, perturbation=None, **kw):
        L = B if perturbation is None else perturbation @ B
        X = S @ L.T
        shift = imgs @ L.T
        d = X[:, None, None, :] - X[None, :, None, :] + shift[None, None, :, :]
        r2 = jnp.sum(d * d, -1)
        r = jnp.sqrt(jnp.where(self_img, 1.0, r2))
        ov = jnp.where(self_img, 0.0, jnp.maximum(1.0 - r / sig[:, :, None], 0.0))
        return 0.25 * cell.eps_pp * jnp.sum(ov * ov)       # 1/2 U_pp, each pair counted twice
    return energy


def run_jax(c0, tol, cache):
    import jax
    import jax.numpy as jnp
    from jax_md import minimize as jm
    from jax_md import space

    if "step" not in cache:
        B = np.asarray(c0.lattice)
        Binv = np.linalg.inv(B)
        en = jax_energy(c0)
        efx = jax.jit(lambda X: en(X @ Binv.T))               # energy of real coordinates
        _, shift = space.free()
        init, apply = jm.fire_descent(efx, shift, dt_start=0.05, dt_max=0.5)
        force = jax.jit(jax.grad(lambda X: -efx(X)))

        @jax.jit
        def run(X, tol):
            def cond(s):
                st, i = s
                return (jnp.max(jnp.abs(st.force)) > tol) & (i < 200_000)

            def body(s):
                st, i = s
                return apply(st), i + 1
            st, i = jax.lax.while_loop(cond, body, (init(X), 0))
            return st.position, i
        cache.update(step=run, force=force)
        cache["step"](jnp.asarray(c0.pos), 1e-8)[0].block_until_ready()      # compile
    c = c0.copy()
    t = time.perf_counter()
    X, _ = cache["step"](jnp.asarray(c.pos), tol)
    X = np.asarray(X.block_until_ready())
    dt = time.perf_counter() - t
    c.pos = np.ascontiguousarray(X)
    return c, dt


def jax_G(mc, theta):
    import jax
    import jax.numpy as jnp
    from jax_md import elasticity

    en = jax_energy(mc)
    Binv = np.linalg.inv(mc.lattice)
    S = jnp.asarray(mc.pos @ Binv.T)
    emt = jax.jit(elasticity.athermal_moduli(en, tether_strength=1e-12, cg_tol=1e-13))
    box = jnp.asarray(mc.lattice)
    emt(S, box).block_until_ready()                          # compile
    t = time.perf_counter()
    C = np.asarray(emt(S, box).block_until_ready())
    dt = time.perf_counter() - t
    M = E.shear_gradient(theta)
    Ms = 0.5 * (M + M.T)
    Sig = P.stress(mc)
    G = np.einsum("ab,abcd,cd->", Ms, C, Ms) - np.sum((M.T @ M - Ms.T @ Ms) * Sig)
    return float(G), dt


def peers_front(quick=False):
    import jax
    jax.config.update("jax_enable_x64", True)
    rows, pts = [], defaultdict(lambda: ([], []))
    cache = {}
    for bc, n, seed, p in (CASES[:1] if quick else CASES):
        c0, ref = _start(bc, n, seed, p)
        run_enumjam(c0, 1e-8)                                # compile
        for tol in TOLS:
            for name, fn in (("enumjam FIRE", run_enumjam), ("scipy L-BFGS-B", run_scipy),
                             ("jax-md fire_descent", lambda c, t: run_jax(c, t, cache))):
                if name.startswith("jax") and bc != "pbc":
                    continue
                best, c = np.inf, None
                for _ in range(2):
                    c, dt = fn(c0, tol)
                    best = min(best, dt)
                _, F = P.energy_forces(c)
                fm = float(np.abs(F[c.free]).max())
                err = _err(c, ref)
                rows.append([f"{bc} N={n}", name, f"{tol:g}", f"{fm:.1e}", f"{err:.1e}", f"{best * 1e3:.2f}"])
                pts[f"{name}, tol {tol:g}"][0].append(best)
                pts[f"{name}, tol {tol:g}"][1].append(err)
    md = [f"## fronts: peers ({machine()})", "",
          (f"`python studies/fronts.py peers{' --quick' if quick else ''}`. Minimization step: relax after one "
          f"affine shear step d gamma = 1e-6 of a compressed N=8 cell (vertices clamped) from the same start; "
          f"tolerance = max |F_i| (FIRE, jax-md) or projected gradient (L-BFGS-B `gtol`); error = max |x - x*| "
          f"of the disks against the Newton-polished minimum. jax-md only for pbc (its energy here is "
          f"a JAX sum over every periodic image; walls are not written in JAX). Times: best of 2, after "
          f"compilation. Figure docs/figures/front_minimize.png."), "",
          table(["cell", "method", "tolerance", "max |F| reached", "max |x - x*|", "ms"], rows)]
    figure(FIG / "front_minimize.png", dict(pts), "wall time of one relaxation [s]", "max |x - x*| [sigma_s]",
           "minimization step after d gamma = 1e-6: enumjam FIRE vs scipy vs jax-md (N=8; bars over cells)")
    # linear response: enumjam elastic vs jax-md athermal_moduli, pbc cell
    c0, ref = _start(*CASES[0])
    theta = 1.1
    g_e = E.elastic(ref, prepared=True).G(theta)[0]
    t = time.perf_counter()
    for _ in range(20):
        E.elastic(ref, prepared=True).G(theta)
    t_e = (time.perf_counter() - t) / 20
    g_j, t_j = jax_G(ref, theta)
    md += ["", (f"Linear response, pbc N=8 seed 0 at p = 1e-5, theta = {theta}: enumjam `elastic` G = {g_e:.15g} "
           f"({t_e * 1e3:.2f} ms), jax-md `athermal_moduli` (tether 1e-12, cg_tol 1e-13) G = {g_j:.15g} "
           f"({t_j * 1e3:.1f} ms after compilation); relative difference {abs(g_j - g_e) / abs(g_e):.1e}.")]
    return "\n".join(md)
