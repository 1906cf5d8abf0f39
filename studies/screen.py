"""Screen an end state against a committed catalog by phi at p_t and N_c (the studies' quick classifier).

Not the catalog's isomorphism test (`enumjam.sampling.Classifier`): a hit names the class whose phi at the
target pressure agrees to a relative ``rtol`` (1e-7) and whose contact number is the same.
"""
from __future__ import annotations

import numpy as np


class Screen:
    def __init__(self, cat: dict, rtol: float = 1e-7):
        self.entries = cat["packings"]
        self.phis = np.array([float(e["phi_at_target"]) for e in self.entries])
        self.rtol = rtol

    def __call__(self, cell, net):
        """The id of the catalog class of (cell, net), or None when none matches."""
        phi = cell.phi()
        k = int(np.argmin(abs(self.phis - phi)))
        if abs(self.phis[k] - phi) < self.rtol * phi and self.entries[k]["n_contacts"] == net.n_contacts:
            return self.entries[k]["id"]
        return None
