"""The former tessellation-only entry points, as thin adapters over `enumjam.mechanics`.

Studies written before the mechanics stack accepted assemblies call `linear_response`,
`shear_protocol` and `nonaffine_linear`; each one here delegates to the one stack (no solve, relaxation
or shear step of its own) and returns what it returned before.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cell import Cell
from ..fire import FireParams
from ..mechanics.elastic import Elastic, elastic, mechanics_cell
from ..mechanics.nonaffine import nonaffine_linear as _nonaffine_linear
from ..mechanics.shear import shear_modulus
from .construct import assembly_fire
from .sweep import contact_sets, shear_nonaffine


@dataclass
class LinearResponse:
    """`elastic` of an assembly with the former fields: M = D / A over (E_xx, E_xy, E_yx, E_yy)."""
    el: Elastic
    mc: Cell

    @property
    def M(self) -> np.ndarray:
        return self.el.D / self.el.area

    @property
    def solver(self) -> str:
        return self.el.solver

    def G(self, theta) -> np.ndarray:
        return self.el.G(theta)

    def C(self) -> np.ndarray:
        """Stiffness for F = I + [[e_xx, gamma], [0, e_yy]]: rows/cols (e_xx, e_yy, gamma)."""
        idx = [0, 3, 1]
        return self.M[np.ix_(idx, idx)]


def linear_response(cell: Cell, sparse: bool | None = None) -> LinearResponse:
    """G(theta) of any walled Cell by linear response (`enumjam.mechanics.elastic.elastic`)."""
    mc = mechanics_cell(cell, clamp=False)        # the cell's own vertex mask
    return LinearResponse(elastic(mc, prepared=True), mc)


def nonaffine_linear(cell: Cell, lr: LinearResponse, theta: float, gammas) -> np.ndarray:
    """(steps, C) F_xy - gamma predicted by linear response (`enumjam.mechanics.nonaffine`)."""
    return _nonaffine_linear(lr.mc, lr.el, theta, gammas)


def shear_protocol(cell: Cell, theta: float, n_steps: int = 10, dgamma: float = 5e-9,
                   fire: FireParams | None = None, polish: bool = True) -> dict:
    """The paper's one-sided quasistatic shear (`enumjam.mechanics.shear.shear_modulus`) as a dict."""
    fire = fire or assembly_fire(cell)
    mc = mechanics_cell(cell, clamp=False)        # the cell's own vertex mask
    r = shear_modulus(mc, theta, dgamma=dgamma, n_steps=n_steps, fire=fire, prepared=True,
                      centered=False, newton=4 if polish else 0)
    changed = list(range(cell.n_cells)) if r.network_changed else []
    return {"G": r.G, "one_minus_r2": r.one_minus_r2, "gamma": r.gamma, "sigma": r.sigma,
            "nonaffine": shear_nonaffine(mc, r), "rearranged_cells": changed}


__all__ = ["LinearResponse", "contact_sets", "linear_response", "nonaffine_linear", "shear_protocol"]
