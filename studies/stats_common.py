"""The ensemble of the catalog statistics study (studies/catalog_statistics.py): boundaries, N,
stability classes, lambda-positivity settings and the paper's packing counts.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

BCS = ("pbc", "fxw", "flw")
NS = (2, 4, 6, 8)
STABS = ("isostatic", "hyperstatic", "hypostatic")
DEFS = ("low", "onset", "full")
P_LOW = 1e-4
FINE = np.linspace(0.0, np.pi / 2, 2001)[:-1]        # the paper's theta range [0, pi/2)
POS_TOL = 1e-6                                       # relative to max |lambda|
PAPER_COUNTS = {("pbc", 2): 1, ("fxw", 2): 1, ("flw", 2): 1, ("pbc", 4): 3, ("fxw", 4): 6, ("flw", 4): 7}
