"""Screen an end state against a committed catalog by phi at p_t and N_c (the studies' quick classifier),
and read the class of every seed of a catalog's paper pass.

Not the catalog's isomorphism test (`enumjam.sampling.Classifier`): a hit names the class whose phi at the
target pressure agrees to a relative ``rtol`` (1e-7) and whose contact number is the same.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def paper_classes(catalog: Path) -> dict:
    """{seed: class} of the paper pass of ``catalog`` (catalog/<bc>/N<n>.json), read from its resume log
    N<n>.log.jsonl; a seed whose sample was rejected or failed has class < 0."""
    out = {}
    for line in catalog.with_name(catalog.stem + ".log.jsonl").read_text().splitlines():
        rec = json.loads(line)
        if rec.get("type") == "sample":
            out[rec["seed"]] = rec["class"]
    return out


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
